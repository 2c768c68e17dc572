"""The PDF report: it builds, opens, has its sections, Table 1's values and its figures,
and it does not depend on the machine's load (byte-identical figures and numbers).

The quick build runs once per test session (``quick_report`` in conftest.py, ``--quick``:
coarse grids, few stages); its optimal-control section is built a second time under load
(``quick_report_under_load``).
"""

from __future__ import annotations

import json

import pypdf
import pytest

from derivation import paper
from reports.build import PAPER_ITEMS
from reports.contents import default_sections


@pytest.fixture(scope="module")
def builds(quick_report) -> tuple:
    return (quick_report,)


@pytest.fixture(scope="module")
def pdf_text(builds: tuple) -> str:
    reader = pypdf.PdfReader(builds[0].pdf)
    return "\n".join(page.extract_text() for page in reader.pages)


def _without_times(value):
    """A JSON record without its run times (``*time_s``: machine-dependent by nature)."""
    if isinstance(value, dict):
        return {k: _without_times(v) for k, v in value.items() if not k.endswith("time_s")}
    if isinstance(value, list):
        return [_without_times(v) for v in value]
    return value


@pytest.mark.slow
def test_a_section_built_under_load_gives_the_same_bytes(quick_report, quick_report_under_load):
    """The optimal-control section built again beside a busy process: the same markup,
    numbers and figure files, byte for byte (a wall-clock limit anywhere would differ)."""
    key = "optimal_control"
    first = quick_report.sections[key]
    again = quick_report_under_load.sections[key]
    assert quick_report_under_load.status == {key: "ok"}
    assert again.markup == first.markup
    records = [
        _without_times(json.loads(b.json_path.read_text())["sections"][key])
        for b in (quick_report, quick_report_under_load)
    ]
    assert records[1] == records[0]
    assert again.figures and [f.path for f in again.figures] == [f.path for f in first.figures]
    for figure in first.figures:
        assert (quick_report_under_load.files_dir / figure.path).read_bytes() == (
            quick_report.files_dir / figure.path
        ).read_bytes(), figure.path


@pytest.mark.slow
def test_the_pdf_is_its_typst_source_compiled_again(builds: tuple) -> None:
    """Identical inputs give identical bytes: the source beside the PDF compiles to it."""
    import typst

    files_dir = builds[0].files_dir
    again = typst.compile(
        str(files_dir / "report.typ"), root=str(files_dir), ignore_system_fonts=True
    )
    assert again == builds[0].pdf.read_bytes()


@pytest.mark.slow
def test_pdf_opens_and_counts_its_pages(builds: tuple) -> None:
    reader = pypdf.PdfReader(builds[0].pdf)
    assert len(reader.pages) == builds[0].pages
    assert builds[0].pages >= 5


@pytest.mark.slow
def test_no_section_failed(builds: tuple) -> None:
    assert builds[0].failed == [], builds[0].status


@pytest.mark.slow
def test_section_titles_are_in_the_text(builds: tuple, pdf_text: str) -> None:
    flat = " ".join(pdf_text.split()).replace("’", "'")
    for section in builds[0].sections.values():
        assert " ".join(section.title.split()) in flat, section.title
    assert "Where the paper's figures and tables appear" in flat


@pytest.mark.slow
def test_table1_paper_values_and_reproduction_are_in_the_text(builds: tuple, pdf_text: str) -> None:
    for tau_p, xp, vp in paper.TABLE1.values():
        for value in (f"{tau_p:.2f}", f"{xp:.3f}", f"{vp:.3f}"):
            assert value in pdf_text, value
    table1 = builds[0].sections["table1"]
    rows = table1.numbers["table1"]
    assert set(rows) == {f"{label:.2f}" for label in paper.TABLE1}
    for label, row in rows.items():
        # The smoothed solver reproduces the printed digits (paper Table 1, at Omega2 and
        # Omegamax unrounded for the rows labelled 1.59 and 1.94); tolerance: half a unit
        # in the last printed digit.
        assert abs(row["smoothed"]["Xp"] - row["paper"]["Xp"]) <= 5e-4, label
        assert abs(row["smoothed"]["Vp"] - row["paper"]["Vp"]) <= 5e-4, label
        assert f"{row['smoothed']['Xp']:.4f}" in pdf_text
        assert f"{row['exact']['Xp']:.4f}" in pdf_text


@pytest.mark.slow
def test_figures_are_embedded_as_vector_objects(builds: tuple) -> None:
    record = json.loads(builds[0].json_path.read_text())
    figures = [f for s in record["sections"].values() for f in s["figures"]]
    reader = pypdf.PdfReader(builds[0].pdf)
    forms = 0
    for page in reader.pages:
        xobjects = page.get("/Resources", {}).get("/XObject", {})
        for ref in xobjects.values():
            if ref.get_object().get("/Subtype") == "/Form":
                forms += 1
    assert forms >= len(figures)
    for figure in figures:
        path = builds[0].files_dir / figure["file"]
        assert path.read_bytes().startswith(b"%PDF"), path


@pytest.mark.slow
def test_json_beside_the_pdf_has_numbers_and_run_times(builds: tuple) -> None:
    record = json.loads(builds[0].json_path.read_text())
    assert record["pages"] == builds[0].pages
    assert set(record["sections"]) == {s.key for s in builds[0].sections.values()}
    assert record["run_times_s"]["total"] > 0
    assert set(record["paper_index"]) == {item for item, _ in PAPER_ITEMS}
    assert record["paper_index"]["Table 1"] == "tab-table1"


@pytest.mark.slow
def test_every_paper_figure_and_table_has_a_place(builds: tuple) -> None:
    """Figs. 1-13 and Tables 1-2 of the paper each appear somewhere in the report."""
    record = json.loads(builds[0].json_path.read_text())
    missing = [item for item, label in record["paper_index"].items() if label is None]
    assert missing == []
    assert record["paper_index"]["Fig. 9"] == "fig-paper-fig09"


@pytest.mark.slow
def test_typst_compiles_without_warnings(builds: tuple) -> None:
    record = json.loads(builds[0].json_path.read_text())
    assert record["typst_warnings"] == []


@pytest.mark.slow
def test_run_times_are_not_in_the_pdf(builds: tuple, pdf_text: str) -> None:
    """Machine-dependent numbers stay out of the PDF (they live in the JSON)."""
    assert "run_times_s" in pdf_text.replace("\n", "")
    total = builds[0].run_times_s["total"]
    assert f"{total:.3f}" not in pdf_text


def test_default_sections_have_distinct_keys() -> None:
    keys = [builder.__module__ for builder in default_sections()]
    assert len(keys) == len(set(keys))


@pytest.mark.slow
def test_the_report_has_the_parts_of_a_paper(builds: tuple, pdf_text: str) -> None:
    flat = " ".join(pdf_text.split()).replace("’", "'")
    parts = [
        "Abstract",
        "Contents",
        "Introduction",
        "Model and derivation",
        "Methods",
        "Reproduction of the paper",
        "New results",
        "Conclusions",
        "References",
        "A Provenance",
        "B Where the paper's figures and tables appear",
    ]
    positions = [flat.find(part, flat.find("Introduction")) for part in parts[2:]]
    assert all(position >= 0 for position in positions), dict(
        zip(parts[2:], positions, strict=True)
    )
    assert "Abstract" in flat and "Contents" in flat
    # The body in reading order (the contents list names the parts first).
    body = flat[flat.rfind("Introduction Vibration-driven") :]
    order = [body.find(part) for part in parts[3:]]
    assert order == sorted(order) and order[0] >= 0, dict(zip(parts[3:], order, strict=True))
    # Every section sits in its part, in the order of the sections' list.
    from reports.document import PARTS

    for part, heading, keys in PARTS[1:]:  # the model part is its one section
        start = body.find(heading)
        later = [body.find(h, start + 1) for _, h, _ in PARTS] + [body.find("Conclusions")]
        end = min(p for p in later if p > start)
        titles = [" ".join(builds[0].sections[key].title.split()) for key in keys]
        found = [body.find(title, start) for title in titles]
        assert all(start < p < end for p in found) and found == sorted(found), (part, found)
    # The source paper and the methods it relies on are cited.
    references = body[body.find("References") :]
    for reference in ("Starosta", "Andersson", "Wächter", "Meurer", "Lam", "Typst", "Filippov"):
        assert reference in references, reference
    # The methods of the steady-state and energy sections: continuation, piecewise-smooth
    # dynamics, the cost of transport and the epsilon-constraint method.
    for reference in ("Keller", "Bernardo", "Gabrielli", "Haimes"):
        assert reference in references, reference


@pytest.mark.slow
def test_every_figure_is_printed_before_the_conclusions(builds: tuple, pdf_text: str) -> None:
    """No float of the last section drifts below the conclusions' heading."""
    import re

    flat = " ".join(pdf_text.split()).replace("\xa0", " ")
    conclusions = flat.index("Conclusions 1. ")
    captions = [m.start() for m in re.finditer(r"Figure \d+: ", flat)]
    assert captions and max(captions) < conclusions, [
        flat[p : p + 40] for p in captions if p > conclusions
    ]


@pytest.mark.slow
def test_abstract_and_conclusions_give_the_new_results_in_numbers(builds: tuple) -> None:
    """The steady-state atlas, the energy-optimal gaits and static friction are in the
    abstract and the conclusions, with the numbers their sections computed."""
    from reports import markup

    source = (builds[0].files_dir / "report.typ").read_text()
    abstract = source[source.index("*Abstract*") : source.index("#outline(")]
    conclusions = source[source.index("= Conclusions") : source.index("#bibliography(")]
    sections = builds[0].sections
    atlas = sections["steady_atlas"].numbers["atlas"]
    worst = max(row["max_gap"] for plane in atlas.values() for row in plane["paper_comparison"])
    energy = sections["energy"].numbers["summary"]
    static = sections["beyond"].numbers["static_friction"]["by_mu_static"]
    expected = {
        "atlas": markup.scientific(worst),
        "cost of transport": markup.number(energy["min_cost_of_transport"], 3),
        "constant speed": markup.number(energy["constant_speed_best_cost_of_transport"], 3),
        "static friction": markup.number(static[max(static, key=float)]["omega1"], 3),
    }
    for part, text in (("abstract", abstract), ("conclusions", conclusions)):
        for what, number in expected.items():
            assert number in text, (part, what, number)
    assert "cost of transport" in abstract and "Static friction" in abstract
    assert "@sec-steady_atlas" in abstract and "@sec-energy" in abstract


@pytest.mark.slow
def test_no_page_is_more_than_half_empty(builds: tuple) -> None:
    """Rendered pages: none (the last aside) has a blank band over half of the text area,
    whether below the last line or between floats and text (tables continue on the next
    page rather than leave a band above them)."""
    import io

    import matplotlib.image
    import numpy as np
    import typst

    files_dir = builds[0].files_dir
    pages = typst.compile(
        str(files_dir / "report.typ"),
        root=str(files_dir),
        format="png",
        ppi=30,
        ignore_system_fonts=True,
    )
    assert len(pages) == builds[0].pages
    fills = []
    for png in pages:
        grey = matplotlib.image.imread(io.BytesIO(png))[..., :3].mean(axis=2)
        height = grey.shape[0]
        margin = int(height * 2.4 / 29.7) + 2  # the template's A4 top and bottom margins
        inked = (grey[margin : height - margin] < 0.9).any(axis=1)
        ink = np.concatenate(([-1], inked.nonzero()[0], [inked.size]))
        fills.append(1.0 - (np.diff(ink) - 1).max() / inked.size)  # 1 - the largest gap
    half_empty = [number for number, fill in enumerate(fills[:-1], 1) if fill < 0.5]
    assert half_empty == [], (half_empty, [round(f, 2) for f in fills])


def _prose(source: str) -> str:
    """The typeset words of a Typst source: math, code calls, labels and references removed."""
    import re

    source = re.sub(r"\$[^$]*\$", " ", source)  # math is typeset, whatever its names
    source = re.sub(r"`[^`]*`", " ", source)  # raw text: code names, commit hashes
    source = re.sub(r'"[^"\n]*"', " ", source)  # strings: file names, options
    source = re.sub(r"<[a-z0-9_-]+>|@[a-z0-9_-]+", " ", source)  # labels and references
    source = re.sub(r"#[a-z.]+", " ", source)  # function names
    return source


@pytest.mark.slow
def test_no_raw_values_or_ascii_symbol_names_in_the_text(builds: tuple) -> None:
    """Symbols are typeset as math and numbers are formatted: no repr() slips through."""
    import re

    source = (builds[0].files_dir / "report.typ").read_text()
    start = source.index("#show: report.with(")
    prose = _prose(source[start:])
    patterns = {
        "Python None": r"\bNone\b",
        "nan": r"\b[Nn]a[Nn]\b",
        "repr float": r"\d[eE][+-]?\d",
        "Python bool": r"\b(True|False)\b",
        "ASCII symbol": r"\b(Omega\w*|omega|beta\w*|mu|eta|delta|Xp|Vp|alpha0?|tau)\b",
        # A Greek letter outside math is set upright in the text font ("μ = 0.4"): the
        # figure functions' Unicode captions and case labels go through caption_symbols.
        "plain Greek": r"[\u0391-\u03a9\u03b1-\u03c9]",
        "ASCII approximation": r"\w ~ \d",
        # Code names typeset as words ("lift_off", "motion_starts", a solver's status):
        # the text names them, or sets them as code.
        "identifier": r"\b[A-Za-z]+(?:\\?_[A-Za-z0-9]+)+\b",
        "lower-case bool": r"[:=]\s*(true|false)\b",
    }
    for what, pattern in patterns.items():
        hits = [prose[max(0, m.start() - 40) : m.end() + 20] for m in re.finditer(pattern, prose)]
        assert hits == [], (what, hits[:5])


@pytest.mark.slow
def test_figures_name_things_in_words(builds: tuple) -> None:
    """The figures' own text (axis labels, legends, titles) has no code names or repr()
    values either: every figure file beside the report is read back."""
    import re

    patterns = {
        "identifier": r"\b[a-z]+(?:_[a-z0-9]+)+\b",
        "Python None": r"\bNone\b",
        "nan": r"\b[Nn]a[Nn]\b",
        "repr float": r"\d[eE][+-]?\d",
    }
    figures = sorted((builds[0].files_dir / "figures").glob("*.pdf"))
    assert len(figures) >= 20
    for path in figures:
        text = " ".join(page.extract_text() for page in pypdf.PdfReader(path).pages)
        for what, pattern in patterns.items():
            hits = [text[max(0, m.start() - 30) : m.end() + 10] for m in re.finditer(pattern, text)]
            assert hits == [], (path.name, what, hits[:5])


@pytest.mark.slow
def test_the_fig10_verdict_counts_the_list_it_introduces(builds: tuple) -> None:
    """'for N of them the run uses a value other than ...:' is followed by N items."""
    import re

    section = builds[0].sections["table1"]
    match = re.search(r"for (\d+) of them the run uses a value other than[^\n]*:\n", section.markup)
    flagged = sum(row["label_differs"] for row in section.numbers["figure10"].values())
    assert match is not None and int(match.group(1)) == flagged
    following = section.markup[match.end() :].lstrip("\n").split("\n\n")[0]
    items = [line for line in following.splitlines() if line.startswith("- ")]
    assert len(items) == flagged, items


@pytest.mark.slow
def test_coulomb_and_stribeck_maps_share_one_colour_scale_per_panel(builds: tuple) -> None:
    """Each panel's scale covers both friction laws' values on that plane (the NetCDF data)."""
    import numpy as np

    from capsule.maps import select_plane
    from capsule.sweep import open_sweep

    scales = builds[0].sections["maps"].numbers["map_colour_scales"]
    files_dir = builds[0].files_dir
    laws = [open_sweep(files_dir / f"cube_{law}_exact.nc") for law in ("coulomb", "stribeck2")]
    assert len(scales) == 6
    for key, (low, high) in scales.items():
        plane, variable = key.split()
        values = np.concatenate(
            [np.ravel(select_plane(ds, tuple(plane.split(",")))[0][variable].values) for ds in laws]
        )
        values = values[np.isfinite(values)]
        assert low <= values.min() and values.max() <= high, key
        # Round steps, no wider than needed: the top is within one step of the largest value.
        assert high - values.max() <= (high - low) / 6, key


@pytest.mark.slow
def test_fig12_caption_lists_the_fig10_cases_once(builds: tuple) -> None:
    from capsule.paper_cases import FIGURE10_CASES
    from reports import markup

    source = (builds[0].files_dir / "report.typ").read_text()
    (caption,) = [
        line
        for line in source.splitlines()
        if line.startswith("#figure(") and line.endswith("<fig-paper-fig12>")
    ]
    for case in FIGURE10_CASES:
        # Panel (b) reruns the cases at their own beta, not all at the basic 0.3.
        label = markup.caption_symbols(case.label)
        assert caption.count(label) == 1, case.label
        assert (
            markup.caption_symbols(
                f"{case.label}: Ω = {case.parameters.omega:g}, β = {case.parameters.beta:g}"
            )
            in caption
        )


@pytest.mark.slow
def test_the_index_gives_the_page_each_figure_is_on(builds: tuple) -> None:
    """The paper-to-report index: a floating figure is listed with the page its caption is
    printed on (not the page where it was placed in the flow)."""
    import re

    reader = pypdf.PdfReader(builds[0].pdf)
    pages = [page.extract_text().replace("\xa0", " ") for page in reader.pages]
    start = max(i for i, text in enumerate(pages) if "B Where the paper" in text)
    index = "\n".join(pages[start:])
    rows = re.findall(r"^(Fig\. \d+) .*?Figure (\d+) (\d+)$", index, flags=re.MULTILINE)
    assert len(rows) >= 13, rows
    for item, figure, page in rows:
        printed = [n for n, text in enumerate(pages, 1) if f"Figure {figure}: " in text]
        assert printed == [int(page)], (item, figure, page, printed)
