"""The report as typeset: order of sections and figures, symbols, settings, figure details.

The tests that need a build read the session's ``--quick`` build (``quick_report``); the
others draw one figure or evaluate one helper.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pypdf
import pytest
from pypdf.generic import NameObject

# Lower-case Greek in the PDF's text comes from plain text: Typst sets math letters in
# the mathematical italic block (U+1D6FC...), never as U+03B1-U+03C9.
PLAIN_GREEK = re.compile(r"[\u03b1-\u03c9]")
ASCII_SYMBOL = re.compile(
    r"\b(Omega\w*|omega\d*|beta\d*|betamax|mu|eta|delta|Xp|Vp|alpha\d*|tau)\b|\w+ ~ \d"
)


def body_text(pdf: Path) -> list[str]:
    """Each page's text without the figures (embedded as form XObjects) and without text
    in the monospace font (code), as pypdf extracts it."""
    pages = []
    for page in pypdf.PdfReader(pdf).pages:
        resources = page.get("/Resources")
        if resources is not None and "/XObject" in resources.get_object():
            del resources.get_object()[NameObject("/XObject")]
        parts: list[str] = []

        def visit(text, cm, tm, font, size, parts=parts):
            code = "Mono" in str((font or {}).get("/BaseFont", ""))
            parts.append(" " if code else text)

        page.extract_text(visitor_text=visit)
        pages.append("".join(parts))
    return pages


def test_body_text_sees_plain_greek_and_skips_figures_and_code(tmp_path: Path) -> None:
    """The checker itself: plain Greek and ASCII names in text are found, math, code and
    a figure's own text are not."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import typst

    fig, ax = plt.subplots(figsize=(2, 1))
    ax.set_title("μ = 0.4, Xp")
    fig.savefig(tmp_path / "f.pdf")
    plt.close(fig)
    (tmp_path / "a.typ").write_text(
        '$mu = 0.4$, `beta = 0.3` #image("f.pdf", width: 30%)\n\nplain: η = 2, Xp here\n'
    )
    typst.compile(str(tmp_path / "a.typ"), output=str(tmp_path / "a.pdf"))
    (text,) = body_text(tmp_path / "a.pdf")
    assert PLAIN_GREEK.findall(text) == ["η"]
    assert [m.group(0) for m in ASCII_SYMBOL.finditer(text)] == ["Xp"]


@pytest.mark.slow
def test_sections_run_and_print_in_document_order(quick_report) -> None:
    from reports.build import _section_identity, document_order
    from reports.contents import default_sections

    keys = [_section_identity(b)[0] for b in document_order(list(default_sections()))]
    assert len(keys) >= 10
    run = [key for key in quick_report.run_times_s if key in keys]
    assert run == keys
    source = (quick_report.files_dir / "report.typ").read_text(encoding="utf-8")
    printed = sorted(keys, key=lambda key: source.index(f"<sec-{key}>"))
    assert printed == keys


@pytest.mark.slow
def test_figures_and_tables_are_numbered_in_the_order_they_appear(quick_report) -> None:
    """Reading the pages top to bottom, Figure 1, 2, 3, ... and Table 1, 2, ... each
    once and in order (a float never lands before one numbered below it)."""
    text = "\n".join(body_text(quick_report.pdf))
    for kind in ("Figure", "Table"):
        # A caption's "Figure 3:" has a no-break space (Typst's supplement); a quote in
        # the text ("the paper's Table 2: ...") has a plain one.
        numbers = [int(n) for n in re.findall(rf"{kind}\u00a0(\d+):", text)]
        assert numbers == list(range(1, len(numbers) + 1)), (kind, numbers)
        assert len(numbers) >= 5


@pytest.mark.slow
def test_no_plain_text_greek_or_ascii_symbol_names_in_the_pdf_text(quick_report) -> None:
    """Outside figures and code, every symbol is typeset as math: no ``μ = 0.4`` in plain
    text, no ``Omega_max``, ``beta2 ~ 0.24`` or ``Xp``."""
    hits = []
    for number, text in enumerate(body_text(quick_report.pdf), 1):
        for pattern in (PLAIN_GREEK, ASCII_SYMBOL):
            hits += [
                (number, text[max(0, m.start() - 30) : m.end() + 15])
                for m in pattern.finditer(text)
            ]
    assert hits == [], hits[:8]


@pytest.mark.slow
def test_no_math_subscript_swallows_a_function_argument(quick_report) -> None:
    """``$F_X(alpha_1)$`` typesets the argument inside the subscript; the report writes
    ``F_X (alpha_1)``."""
    source = (quick_report.files_dir / "report.typ").read_text(encoding="utf-8")
    math = re.findall(r"\$[^$]*\$", source)
    swallowed = [m for m in math if re.search(r"_[A-Za-z]\(", m)]
    assert swallowed == []


@pytest.mark.slow
def test_no_empty_setting_values(quick_report) -> None:
    from reports.sections.provenance import setting_value

    def leaves(value, path):
        if isinstance(value, dict):
            for key, item in value.items():
                yield from leaves(item, (*path, key))
        else:
            yield path, value

    settings = [
        (key, path, value)
        for key, section in quick_report.sections.items()
        for path, value in leaves(section.numbers.get("settings", {}), ())
    ]
    assert len(settings) >= 10
    for key, path, value in settings:
        printed = setting_value(value).strip()
        assert printed and not printed.endswith("="), (key, path, value)


@pytest.mark.slow
def test_solver_bookkeeping_is_in_the_appendix(quick_report) -> None:
    """The optimal-control section speaks of the stroke; its solver counts are in the
    appendix, after the references."""
    section = quick_report.sections["optimal_control"]
    assert "IPOPT iterations" not in section.markup
    assert "IPOPT iterations" in section.appendix
    source = (quick_report.files_dir / "report.typ").read_text(encoding="utf-8")
    heading = source.index("<sec-records-optimal_control>\n")  # not the section's reference
    assert source.index("#bibliography(") < heading


def test_the_limits_are_printed_without_a_minus_sign_under_the_root() -> None:
    """Omega_2 = sqrt(sqrt(2) mu (2 beta + 1) / (2 beta (1 - mu))), as the paper's Eq. (11),
    not sqrt(-... / (mu - 1)); beta_2 with (1 - mu) likewise."""
    from derivation.artifacts import stored_derivation
    from derivation.typst import typst_math
    from reports.sections.derivation import _limit_form, _ratio_form, _verified

    limits = stored_derivation().limits
    omega2 = typst_math(_verified(_limit_form(limits.omega2), limits.omega2))
    beta2 = typst_math(_verified(_ratio_form(limits.beta2), limits.beta2))
    for printed in (omega2, beta2):
        assert "1 - mu" in printed and "mu - 1" not in printed, printed
    assert not omega2.startswith("sqrt(-") and not beta2.startswith("-")


def test_schematic_names_the_zero_resultant_instead_of_a_dot() -> None:
    """Paper Fig. 2 (b), (d): F_X = 0 at alpha = 3 pi/4, 7 pi/4, written, not drawn as a
    zero-length arrow; (a), (c) have the arrow."""
    import matplotlib.pyplot as plt

    from reports.sections.derivation import schematic_figure

    fig = schematic_figure()
    try:
        for index, ax in enumerate(fig.axes):
            arrows = [
                a
                for a in ax.texts
                if getattr(a, "arrow_patch", None) is not None
                and a.arrow_patch.get_edgecolor()[:3] == (0.0, 0.0, 0.0)
            ]
            zero = [t for t in ax.texts if t.get_text() == "$F_X = 0$"]
            assert (len(arrows), len(zero)) == ((1, 0) if index % 2 == 0 else (0, 1)), index
    finally:
        plt.close(fig)


def test_limit_labels_of_a_map_do_not_overlap(tmp_path: Path) -> None:
    """On the (Omega, beta) plane at mu = 0.4 the beta_2 and beta_max curves end close
    together at Omega = 2.5 (0.089 and 0.146 on a 0.05-1.5 axis): their labels are set
    apart."""
    import matplotlib.figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from capsule import maps
    from capsule.sweep import grid_from_strings, run_sweep

    grid = grid_from_strings(mu="0.4", beta="0.05:1.5:0.29", omega="0.5:2.5:0.5")
    ds = run_sweep(grid, tmp_path / "plane.nc", progress=False)
    fig = matplotlib.figure.Figure(figsize=(3.0, 2.0))  # a panel of the report's map figures
    maps.plane_map(ds, ("omega", "beta"), "Xp", ax=fig.add_subplot())
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    boxes = [
        text.get_window_extent(canvas.get_renderer())
        for ax in fig.axes
        for text in ax.texts
        if text.get_text() in maps.LIMIT_LABELS.values()
    ]
    assert len(boxes) == 3
    for i, first in enumerate(boxes):
        for second in boxes[i + 1 :]:
            assert not first.overlaps(second), (first, second)


def test_spread_labels_keeps_far_apart_labels_where_they_are() -> None:
    from capsule.maps import LIMIT_LABEL_HEIGHT, _spread_labels

    ends = [("a", 2.5, 0.10), ("b", 2.5, 0.12), ("c", 1.0, 0.11), ("d", 2.5, 0.60)]
    placed = {name: centre for name, _, centre in _spread_labels(ends, 2.0)}
    assert placed["a"] == 0.10 and placed["c"] == 0.11 and placed["d"] == 0.60
    assert placed["b"] == pytest.approx(0.10 + LIMIT_LABEL_HEIGHT)
    assert np.isfinite(list(placed.values())).all()


def test_bang_switching_and_its_ramp_keep_the_rotor_speed_and_angle() -> None:
    """The stretch where u jumps +10, -10, +10, -10 is found (3 switches); the ramp put
    in its place has the same integral (speed change) and first moment (angle), and the
    intervals outside are untouched."""
    from reports.sections.optimal_control import bang_switching, ramp_replacement

    knots = np.linspace(0.0, 1.0, 11)
    u = np.array([0.5, 1.0, 10.0, -10.0, 10.0, -9.5, 2.0, 10.0, 0.0, -1.0])
    start, end, switches = bang_switching(knots, u, 10.0)
    assert (start, end, switches) == (pytest.approx(0.2), pytest.approx(0.6), 3)
    ramp = ramp_replacement(knots, u, start, end)
    a, b = knots[:-1], knots[1:]
    for weight in (b - a, (b**2 - a**2) / 2):
        assert np.sum(ramp * weight) == pytest.approx(np.sum(u * weight), abs=1e-12)
    inside = (a >= start - 1e-12) & (b <= end + 1e-12)
    assert np.array_equal(ramp[~inside], u[~inside])
    assert np.ptp(np.diff(ramp[inside])) == pytest.approx(0.0, abs=1e-12)  # a straight line


def test_each_fig10_case_runs_just_short_of_the_limit_it_is_named_after() -> None:
    """The Fig. 10 caption says each case runs just short of the characteristic value of
    its label (``beta_max ~ 0.48`` at beta = 0.47): below it, within 0.05."""
    from capsule import maps
    from capsule.paper_cases import FIGURE10_CASES

    names = {"Ωmax": "omega_max", "Ω2": "omega2", "βmax": "beta_max", "β2": "beta2"}
    for case in FIGURE10_CASES:
        name = names[case.label.split()[0]]
        p = case.parameters
        # A mass-ratio limit at the case's speed; a speed limit at the case's mass ratio.
        limit = float(maps.limit_values(p.mu, p.beta, p.omega)[name])
        value = p.omega if name.startswith("omega") else p.beta
        assert limit - 0.05 < value < limit, (case.label, value, limit)


def test_a_constant_speed_reference_shared_by_both_laws_is_recognised() -> None:
    """F_X at constant speed, sampled on two different time grids, is one curve (drawn
    once); shifted by a tenth of a radian it is another."""
    from reports.sections.optimal_control import _same_reference

    def reference(points: int, phase: float) -> dict:
        tau = np.linspace(0.0, 2 * np.pi / 1.7, points)
        alpha = 1.7 * tau + phase
        return {"tau": list(tau), "FX": list(0.3 * 1.7**2 * (np.sin(alpha) + np.cos(alpha)))}

    assert _same_reference([reference(404, 0.0), reference(403, 0.0)], "FX")
    assert not _same_reference([reference(404, 0.0), reference(403, 0.1)], "FX")
