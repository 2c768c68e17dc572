"""The section API: custom sections, labelled gaps for missing capabilities, failed
sections marked in the PDF, background jobs, deterministic figures and markup helpers."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import pypdf
import pytest
import typst

from reports import markup
from reports.build import build_report
from reports.sections import BuildContext, Section, Unavailable, require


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


def missing_capability(ctx: BuildContext) -> Section:
    require("capsule.no_such_module")
    raise AssertionError("not reached")


def partly_missing(ctx: BuildContext) -> Section:
    body = ctx.unavailable("the frobnicator plot", "capsule.frobnicate is not in this build")
    return Section("partial", "A partial section", body)


def broken(ctx: BuildContext) -> Section:
    raise ZeroDivisionError("deliberately broken")


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("api") / "api.pdf"
    return build_report(out, sections=[tiny_section, missing_capability, partly_missing, broken])


def test_status_of_each_section(build) -> None:
    assert build.status == {
        "tiny": "ok",
        "missing_capability": "unavailable",
        "partial": "partial",
        "broken": "failed",
    }
    assert build.failed == ["broken"]


def test_gaps_are_labelled_in_the_pdf(build) -> None:
    text = " ".join(
        " ".join(page.extract_text() for page in pypdf.PdfReader(build.pdf).pages).split()
    )
    assert text.count("Not available in this build") == 2
    assert text.count("Failed in this build") == 1
    assert "capsule.no_such_module" in text
    assert "deliberately broken" in text
    assert "A tiny section" in text


def test_json_records_numbers_figures_and_gaps(build) -> None:
    record = json.loads(Path(build.json_path).read_text())
    tiny = record["sections"]["tiny"]
    assert tiny["numbers"] == {"answer": 9.0}
    assert tiny["figures"][0]["file"] == "figures/tiny.pdf"
    assert record["paper_index"]["Fig. 3"] == "fig-tiny"
    assert record["sections"]["partial"]["missing"] == [
        "the frobnicator plot: capsule.frobnicate is not in this build"
    ]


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


def test_require_names_the_missing_function() -> None:
    with pytest.raises(Unavailable, match="math has no no_such_function"):
        require("math", "sqrt", "no_such_function")
    assert require("math", "sqrt").sqrt(4.0) == 2.0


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
