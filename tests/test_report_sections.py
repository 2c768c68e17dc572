"""The section API: custom sections, failed sections (a missing function included)
marked in the PDF and in the build's status, background jobs, deterministic figures and
markup helpers."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pypdf
import pytest
import typst

from reports import markup
from reports.build import build_report
from reports.contents import default_sections
from reports.sections import BuildContext, Section


def _square(x: float) -> float:
    return x * x


def tiny_section(ctx: BuildContext) -> Section:
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1, 2], [0, 1, 4])
    body = ctx.figure(fig, "tiny", caption="A parabola, $y = x^2$.", paper_item="Fig. 3")
    body += markup.table(
        ["x", "x squared"], [["3", markup.number(ctx.result("sq", _square, 3.0), 1)]]
    )
    return Section("tiny", "A tiny section", body, numbers={"answer": 9.0})


def missing_function(ctx: BuildContext) -> Section:
    from capsule import no_such_function  # noqa: F401

    raise AssertionError("not reached")


def broken(ctx: BuildContext) -> Section:
    raise ZeroDivisionError("deliberately broken")


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("api") / "api.pdf"
    return build_report(out, sections=[tiny_section, missing_function, broken])


@pytest.mark.slow
def test_status_of_each_section(build) -> None:
    assert build.status == {"tiny": "ok", "missing_function": "failed", "broken": "failed"}
    assert build.failed == ["missing_function", "broken"]


@pytest.mark.slow
def test_report_json_summary_has_an_integer_status(build) -> None:
    from reports.cli import json_summary

    summary = json_summary(build)
    assert summary["status"] == -1 and summary["success"] is False
    assert summary["merit_valid"] is False
    assert summary["message"] == "sections failed: missing_function, broken"
    assert summary["section_status"] == build.status


@pytest.mark.slow
def test_gaps_are_labelled_in_the_pdf(build) -> None:
    text = " ".join(
        " ".join(page.extract_text() for page in pypdf.PdfReader(build.pdf).pages).split()
    )
    assert text.count("Failed in this build") == 2
    assert "no_such_function" in text
    assert "deliberately broken" in text
    assert "A tiny section" in text


@pytest.mark.slow
def test_json_records_numbers_figures_and_gaps(build) -> None:
    record = json.loads(Path(build.json_path).read_text())
    tiny = record["sections"]["tiny"]
    assert tiny["numbers"] == {"answer": 9.0}
    assert tiny["figures"][0]["file"] == "figures/tiny.pdf"
    assert record["paper_index"]["Fig. 3"] == "fig-tiny"
    assert record["sections"]["broken"]["missing"] == [
        "section failed: ZeroDivisionError: deliberately broken"
    ]


@pytest.mark.slow
def test_background_jobs_run_in_a_worker(tmp_path: Path) -> None:
    ctx = BuildContext(files_dir=tmp_path)
    try:
        ctx.submit("a", _square, 4.0, lane="one")
        ctx.submit("b", _square, 5.0, lane="two")
        with pytest.raises(ValueError, match="twice"):
            ctx.submit("a", _square, 1.0)
        assert ctx.result("b") == 25.0
        assert ctx.result("a") == 16.0
        assert ctx.result("c", _square, 6.0) == 36.0  # never submitted: computed here
        with pytest.raises(KeyError):
            ctx.result("d")
    finally:
        ctx.shutdown()


@pytest.mark.slow
def test_figures_are_deterministic(tmp_path: Path) -> None:
    paths = []
    for name in ("one", "two"):
        ctx = BuildContext(files_dir=tmp_path / name)
        fig, ax = plt.subplots()
        ax.plot([0, 1], [1, 0], label="a line")
        ax.legend()
        ctx.figure(fig, "f", caption="x")
        paths.append(tmp_path / name / "figures" / "f.pdf")
    assert paths[0].read_bytes() == paths[1].read_bytes()
    assert b"CreationDate" not in paths[0].read_bytes()


def test_every_section_imports_what_it_uses() -> None:
    """The report's sections and what they call exist (an import error, not a gap)."""
    from capsule.figures import FIGURES
    from reports.sections import paper_figures

    keys = [sys.modules[builder.__module__].KEY for builder in default_sections()]
    assert len(set(keys)) == len(keys) and "paper_figures" in keys
    assert set(paper_figures.PAPER_CAPTIONS) <= set(FIGURES)


@pytest.mark.parametrize(
    ("value", "digits", "expected"),
    [
        (0.75594, 4, "0.7559"),
        (-0.00004, 4, "0.0000"),
        (None, 3, "–"),
        (float("nan"), 3, "–"),
        (-1.5, 1, "−1.5"),
    ],
)
def test_numbers(value, digits, expected) -> None:
    assert markup.number(value, digits) == expected


def test_scientific() -> None:
    assert markup.scientific(-0.0045) == "$-4.5 times 10^(-3)$"
    assert markup.scientific(9.96e-5) == "$1.0 times 10^(-4)$"
    assert markup.scientific(0.0) == "0"


def test_escaped_text_survives_typst() -> None:
    nasty = "a_b *c* #d $e$ [f] <g> @h `i` = j - k + l / m 'n' \"o\" \\p ~q"
    pdf = typst.compile(f"#set document(date: none)\n{markup.text(nasty)}\n".encode())
    page = pypdf.PdfReader(__import__("io").BytesIO(pdf)).pages[0].extract_text()
    assert "a_b *c* #d $e$ [f] <g> @h" in page


def test_schematic_arrow_is_the_generated_propelling_force() -> None:
    """Fig. 2's black arrow: 0.9 (sin a + cos a), the paper's F_X / (beta Omega^2) (Eq. 9)."""
    import numpy as np

    from reports.sections.derivation import schematic_figure

    fig = schematic_figure()
    try:
        for ax, a in zip(fig.axes, np.pi / 4 * np.array([1, 3, 5, 7]), strict=True):
            arrows = [t for t in ax.texts if getattr(t, "arrow_patch", None) is not None]
            black = [t for t in arrows if t.arrow_patch.get_edgecolor()[:3] == (0.0, 0.0, 0.0)]
            expected = 0.9 * (np.sin(a) + np.cos(a))
            if abs(expected) < 1e-9:  # (b), (d): no arrow of zero length, F_X = 0 written
                assert black == [] and any(t.get_text() == "$F_X = 0$" for t in ax.texts)
                continue
            assert len(black) == 1
            assert black[0].xy[0] == pytest.approx(expected, abs=1e-12)
    finally:
        plt.close(fig)


def _ocp_section(omega: float) -> Section:
    problem = {"omega": omega, "w_max": 3.0, "u_max": 5.0}
    summary = {"gain_over_constant_speed": 1.5, "verification_passed": True, "problem": problem}
    return Section("optimal_control", "OCP", "", numbers={"coulomb": {"summary": summary}})


def _table1_section(flags: list[tuple[bool, bool]]) -> Section:
    figure10 = {
        f"case {i}": {"reproduced": reproduced, "label_differs": differs}
        for i, (reproduced, differs) in enumerate(flags)
    }
    return Section("table1", "T1", "", numbers={"table1": {}, "figure10": figure10})


def test_summary_quotes_the_ocp_problem_omega() -> None:
    from reports.document import findings

    text = "\n".join(findings({"optimal_control": _ocp_section(1.25)}))
    assert "same mean (1.25)" in text
    assert "1.7" not in text


@pytest.mark.parametrize(
    ("flags", "expected", "absent"),
    [
        (
            [(True, True), (True, False)],
            "All 2 quotes given with the paper's Fig. 10 are reproduced; 1 of the runs uses",
            "Only",
        ),
        ([(True, False), (True, False)], "at the parameter values their labels name", "other"),
        ([(True, True), (False, True)], "Only 1 of the 2 quotes given with the paper's", "All"),
        (
            [(True, True)],
            "The quote given with the paper's Fig. 10 is reproduced; 1 of the runs uses",
            "All",
        ),
    ],
)
def test_summary_figure10_sentence_follows_the_rows(flags, expected, absent) -> None:
    from reports.document import findings

    (line,) = [line for line in findings({"table1": _table1_section(flags)}) if "Fig. 10" in line]
    assert expected in line
    assert absent not in line


def test_page_count_fallback_agrees_with_pypdf() -> None:
    from reports.build import _count_page_objects, _count_pages

    pdf = typst.compile(b"#set document(date: none)\none\n#pagebreak()\ntwo\n#pagebreak()\nthree\n")
    assert _count_pages(pdf) == len(pypdf.PdfReader(__import__("io").BytesIO(pdf)).pages) == 3
    assert _count_page_objects(pdf) == 3


_OMP_SCRIPT = """
import numba, numpy as np
from pathlib import Path
from reports.sections import BuildContext

@numba.njit(parallel=True)
def total(x):
    s = 0.0
    for i in numba.prange(x.size):
        s += x[i]
    return s

assert total(np.ones(1000)) == 1000.0  # starts numba's thread pool in this process
if numba.threading_layer() != "omp":
    print("no OpenMP layer: fork is safe here")
ctx = BuildContext(files_dir=Path("."))
try:
    ctx.submit("job", abs, -3.0)
    print("worker result", ctx.result("job"))
finally:
    ctx.shutdown()
"""


@pytest.mark.slow
def test_background_jobs_survive_an_openmp_parent(tmp_path: Path) -> None:
    """A build in a process that already ran a parallel kernel (as in a full test session)
    still gets its worker results: forking under GNU OpenMP would kill the worker."""
    import subprocess
    import sys

    completed = subprocess.run(
        [sys.executable, "-c", _OMP_SCRIPT],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert completed.returncode == 0, completed.stderr[-3000:]
    assert "worker result 3.0" in completed.stdout


def test_fig10_caption_gives_each_case_its_own_beta() -> None:
    """The report's Fig. 10 caption names every run's Omega and beta (capsule.paper_cases),
    not the basic dataset's beta = 0.3 for all."""
    from capsule.paper_cases import FIGURE10_CASES
    from reports.sections.paper_figures import _caption

    caption = _caption("10", None, "smoothed")
    for case in FIGURE10_CASES:
        values = f"$Omega = {case.parameters.omega:g}$, $beta = {case.parameters.beta:g}$"
        assert f"{markup.caption_symbols(case.label)}: run at {values}" in caption
    assert {case.parameters.beta for case in FIGURE10_CASES} - {0.3}  # the point of it
    assert "smoothed with $eta = 10^(4)$" in caption
    assert "exact stick-slip" in _caption("10", None, "exact")


def _stroke_case() -> dict:
    """A synthetic optimum: forward slip with N = 0 on its first half, braking, stick."""
    tau = np.linspace(0.0, 4.0, 401)
    forward = tau < 2.0
    stick = tau >= 3.0
    velocity = np.where(forward, 0.5, np.where(stick, 0.0, -0.2))
    normal = np.where(tau < 1.0, 0.0, 2.0)
    mu = 0.4
    fx = np.where(stick, -mu * normal, 0.3)  # held on the static-friction limit in the stick
    summary = {
        "T": 4.0,
        "modes": ["forward", "backward", "forward", "stick", "backward"],
        "durations": [2.0, 1.0, 0.0, 1.0, 0.0],
        "problem": {"mu": mu, "beta": 0.3},
    }
    profiles = {"tau": tau, "V": velocity, "N": normal, "FX": fx, "w": 1 + tau}
    return {
        "summary": summary,
        "profiles": profiles,
        "knots": [0, 2, 3, 4],
        "u_intervals": [3, -3, 0],
    }


def test_phases_drop_vanished_ones_and_join_their_neighbours() -> None:
    from reports.sections.optimal_control import _phases

    summary = {
        "T": 4.0,
        "modes": ["backward", "forward", "stick", "backward"],
        "durations": [1.0, 0.0, 0.0, 1.0],
    }
    assert _phases(summary) == [("backward", 0.0, 2.0)]
    assert [p[0] for p in _phases(_stroke_case()["summary"])] == ["forward", "backward", "stick"]


def test_stroke_description_reads_the_profiles() -> None:
    from reports.sections.optimal_control import stroke_description

    text = stroke_description(_stroke_case(), u_max=3.0)
    assert "forward slip (50~%), backward slip (25~%), stick (25~%)" in text
    assert "For 50~% of the forward slip the box is on the edge of lift-off" in text
    assert "brakes at the bound $u = -3$ for 25~% of the period" in text
    assert "$|F_X| = mu N$ for 100~% of the stick" in text


@pytest.mark.slow
def test_smoothed_measures_agree_with_the_simulator(tmp_path: Path) -> None:
    """The report's tables take the smoothed method's measures from the compiled Radau IIA
    kernel; the simulator's LSODA (an independent integrator) gives the same numbers to
    well within the printed digits (at most 6 decimals): here within 1e-8."""
    from capsule.limits import characteristic_limits
    from capsule.parameters import Parameters
    from capsule.simulation import simulate
    from reports.sections import BuildContext

    ctx = BuildContext(files_dir=tmp_path, quick=True)
    omega2 = characteristic_limits(0.4, 0.3)["omega2"]
    cases = [
        (Parameters(omega=1.3), 2),
        (Parameters(omega=omega2), 2),
        (Parameters(omega=1.7, friction="stribeck", delta=2.0), 2),
        (Parameters(omega=1.0, eta=1e3), 5),  # creep below Omega1
    ]
    for params, k in cases:
        kernel = ctx.measure(simulate, params, solver="smoothed", k=k, record=False)
        lsoda = simulate(params, solver="smoothed", k=k, record=False)
        assert type(kernel).__name__ == "KernelMeasures"  # not the simulator's result
        assert kernel.regime is lsoda.regime and kernel.status == lsoda.status == 0
        assert abs(kernel.tau_p - lsoda.tau_p) < 1e-14
        assert abs(kernel.Xp - lsoda.Xp) < 1e-8 and abs(kernel.Vp - lsoda.Vp) < 1e-8
    # Runs that need more than the measures still go to the simulator.
    recorded = ctx.measure(simulate, Parameters(omega=1.3), solver="smoothed", k=2)
    assert recorded.X.size > 0
    # A point the kernel does not integrate (lift-off) is the simulator's verdict.
    lifted = ctx.measure(simulate, Parameters(omega=2.5), solver="smoothed", k=2, record=False)
    assert lifted.regime.value == "lift_off" and lifted.status == 1


@pytest.mark.slow
def test_exact_measures_agree_with_the_simulator(tmp_path: Path) -> None:
    """The tables' exact measures come from the compiled exact kernel (closed-form Coulomb
    arcs, compiled DOP853 Stribeck arcs); the simulator (SciPy-integrated slip arcs)
    gives the same numbers: here within 1e-9 relative, and the same regime."""
    from capsule.limits import characteristic_limits
    from capsule.parameters import Parameters
    from capsule.simulation import simulate
    from reports.sections import BuildContext

    ctx = BuildContext(files_dir=tmp_path, quick=True)
    omega_max = characteristic_limits(0.4, 0.3)["omega_max"]
    cases = [
        (Parameters(omega=1.3), 2),
        (Parameters(omega=1.7), 5),
        (Parameters(omega=1.0), 5),  # rest below Omega1
        (Parameters(omega=1.3, friction="stribeck", delta=2.0), 2),
        (Parameters(omega=omega_max, friction="stribeck", delta=3.0), 2),
    ]
    for params, k in cases:
        kernel = ctx.measure(simulate, params, solver="exact", k=k, record=False)
        reference = simulate(params, solver="exact", k=k, record=False)
        assert type(kernel).__name__ == "KernelMeasures"
        assert kernel.regime is reference.regime and reference.status == 0
        assert abs(kernel.Xp - reference.Xp) <= 1e-9 * max(abs(reference.Xp), 1e-3)
        assert abs(kernel.Vp - reference.Vp) <= 1e-9 * max(abs(reference.Vp), 1e-3)
    # What the measures do not hold is the simulator's (run on first access).
    measures = ctx.measure(simulate, Parameters(mu=0.05), solver="exact", k=29, record=False)
    boundaries = simulate(Parameters(mu=0.05), solver="exact", k=29, record=False).boundary_X
    assert np.array_equal(measures.boundary_X, boundaries) and boundaries.size == 31


def _static_section(regime_top: str) -> Section:
    study = {
        "mu": 0.4,
        "by_mu_static": {
            "0.4": {"omega1": 1.038, "regime": {"1.70": "forward_backward"}},
            "0.6": {"omega1": 1.189, "regime": {"1.70": regime_top}},
        },
        "Xp_change_percent_at_top": {"1.30": -12.34, "1.70": 0.25},
        "onset_agrees_with_omega1": True,
    }
    return Section("beyond", "B", "", numbers={"static_friction": study})


@pytest.mark.parametrize(("regime_top", "stops"), [("forward", True), ("forward_backward", False)])
def test_static_friction_finding_follows_the_data(regime_top, stops) -> None:
    from reports.document import conclusions_markup, findings

    results = {"beyond": _static_section(regime_top)}
    (line,) = [item for item in findings(results) if "Static friction" in item]
    assert "$mu_s = 0.6$" in line and "1.189" in line and "−12.3~%" in line and "+0.2~%" in line
    assert "as the paper's Eq. (11) with $mu_s$ predicts" in line
    conclusion = conclusions_markup(results)
    assert ("stops the backward slip" in conclusion) is stops


def test_energy_and_atlas_findings_need_their_numbers() -> None:
    """A sentence whose numbers a build lacks is left out, never filled in."""
    from reports.document import findings

    summary = {
        "min_cost_of_transport": 0.5386,
        "constant_speed_best_cost_of_transport": 1.1467,
        "speed_optimum_cost_of_transport": 3.1643,
        "speed_optimum_mean_velocity": 0.3622,
    }
    energy = Section("energy", "E", "", numbers={"summary": summary, "profiles": {}})
    assert not [item for item in findings({"energy": energy}) if "cost of transport" in item]
    energy.numbers["profiles"] = {"cheapest": {"Vp": 0.174}}
    (line,) = [item for item in findings({"energy": energy}) if "cost of transport" in item]
    assert "0.539" in line and "1.147" in line and "3.164" in line and "0.362" in line
    comparison = [{"max_gap": 7.9e-11}, {"max_gap": 2.2e-16}]
    curves = [{"modes_before": "+-0", "modes_after": "+-", "mu": [0.1, 0.36], "omega": [1, 2]}]
    atlas = {"omega,mu": {"paper_comparison": comparison, "curves": curves}}
    section = Section("steady_atlas", "S", "", numbers={"atlas": atlas})
    (line,) = [item for item in findings({"steady_atlas": section}) if "mode boundaries" in item]
    assert "$7.9 times 10^(-11)$" in line and "0.36" in line
    atlas["omega,mu"]["curves"] = []
    (line,) = [item for item in findings({"steady_atlas": section}) if "mode boundaries" in item]
    assert "never sticks" not in line


@pytest.mark.slow
def test_figure_row_sets_related_figures_side_by_side(tmp_path: Path) -> None:
    ctx = BuildContext(files_dir=tmp_path)
    figures = []
    for name in ("left", "right"):
        fig, ax = plt.subplots(figsize=(3, 2))
        ax.plot([0, 1], [0, 1])
        figures.append((fig, name))
    body = ctx.figure_row(figures, caption="(a) one line, (b) another.")
    assert body.count("#image(") == 2 and body.count("<fig-left>") == 1
    assert "grid(columns: 2" in body
    assert [f.name for f in ctx._figures] == ["left", "right"]
    assert all((tmp_path / f.path).read_bytes().startswith(b"%PDF") for f in ctx._figures)
    (tmp_path / "doc.typ").write_text(f"#set document(date: none)\n{body}See @fig-left.\n")
    pdf = typst.compile(str(tmp_path / "doc.typ"), root=str(tmp_path), ignore_system_fonts=True)
    text = pypdf.PdfReader(__import__("io").BytesIO(pdf)).pages[0].extract_text()
    text = text.replace("\xa0", " ")
    assert "Figure 1: (a) one line" in text and "See Figure 1" in text


@pytest.mark.parametrize(
    ("kind", "words"),
    [
        ("motion_starts", "motion starts"),
        ("stick_vanishes", "a stick phase vanishes"),
        ("backward_appears", "a backward-slip phase appears"),
        ("lift_off", "lift-off"),
    ],
)
def test_boundary_kinds_read_as_words(kind, words) -> None:
    from reports.sections.steady_atlas import boundary_name

    assert boundary_name(kind) == words


def test_solver_message_sets_the_status_as_code_and_counts_rejections() -> None:
    from reports.sections.optimal_control import solver_message

    summary = {
        "message": "IPOPT: Solved_To_Acceptable_Level; better orbits rejected: +-0+- 1.91 (...)",
        "Xp": 1.8977,
        "candidates": [
            {"status": "rejected", "value": 1.9144, "Xp_from_rest": 1.1032},
            {"status": "rejected", "value": 1.9201, "Xp_from_rest": 1.1086},
            {"status": "rejected", "value": 1.2, "Xp_from_rest": 1.0},  # below the optimum
            {"status": "accepted", "value": 1.8977},
        ],
    }
    text = solver_message(summary)
    assert "IPOPT returned `Solved_To_Acceptable_Level`" in text
    assert "2 candidate orbits with a larger $X_p$ (up to 1.9201) were rejected" in text
    assert "$X_p = 1.103$ to 1.109" in text
    summary["candidates"] = summary["candidates"][1:]
    assert "1 candidate orbit with a larger $X_p$ (up to 1.9201) was rejected" in solver_message(
        summary
    )


@pytest.mark.slow
@pytest.mark.parametrize("case", ["coulomb", "stribeck2"])
def test_quick_build_sequence_is_the_quick_searchs_optimum(case: str) -> None:
    # The quick build solves one mode sequence per case instead of searching; its text
    # says that sequence is the search's verified optimum on the quick meshes. Here the
    # search runs (every sequence, constant-speed starts, verified, as the quick build
    # would search) and must pick that sequence, with the same X_p as the
    # single-sequence solve to 1e-9.
    import dataclasses

    from ocp.problem import RotorProblem
    from ocp.search import code_of
    from ocp.solver import QUICK, solve
    from reports.sections.optimal_control import CASES, MAX_ITER, QUICK_SEQUENCES

    problem = RotorProblem.from_parameters(CASES[case])
    searched = dataclasses.replace(
        QUICK, max_iter=min(QUICK.max_iter, MAX_ITER), pumped_start=False
    )
    best = solve(problem, searched)
    single = solve(problem, dataclasses.replace(searched, mode_sequences=(QUICK_SEQUENCES[case],)))
    assert best.success and single.success, (best.message, single.message)
    assert code_of(best.modes) == QUICK_SEQUENCES[case]
    assert single.Xp == pytest.approx(best.Xp, rel=1e-9)


@pytest.mark.slow
def test_a_prime_in_a_full_build_figure_logs_no_font_warning(tmp_path: Path, caplog) -> None:
    """matplotlib draws ``$w'$`` with a bundled font whose timestamps fontTools warns
    about when the full build embeds it (Type 42): the report's save says nothing."""
    import logging

    from reports.sections import save_figure

    fig, ax = plt.subplots(figsize=(2, 1.5))
    ax.set_xlabel(r"$w'$ and $\alpha''$")
    with caplog.at_level(logging.WARNING):
        save_figure(fig, tmp_path / "prime.pdf", quick=False)
    assert [r.getMessage() for r in caplog.records if r.name.startswith("fontTools")] == []
    assert (tmp_path / "prime.pdf").read_bytes().startswith(b"%PDF")
