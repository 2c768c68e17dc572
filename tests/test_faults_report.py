"""``capsule report --out``: the folder beside the PDF is built aside and never taken over."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import pytest

from capsule.cli import main
from reports.build import FILES_MARKER, build_report
from reports.sections import BuildContext, Section

CALLS: list[str] = []


def small_section(ctx: BuildContext) -> Section:
    CALLS.append("small")
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    body = ctx.figure(fig, "line", caption="a line")
    return Section("small", "A small section", "Some text.\n" + body)


def interrupted_section(ctx: BuildContext) -> Section:
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    ctx.figure(fig, "half_done", caption="written before the interruption")
    raise KeyboardInterrupt


def _siblings(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_a_folder_the_report_did_not_make_is_never_touched(tmp_path, capsys, monkeypatch):
    import reports.build

    out = tmp_path / "paper.pdf"
    user = tmp_path / "paper_files"
    (user / "figures").mkdir(parents=True)
    (user / "figures" / "mine.pdf").write_bytes(b"my own figure")
    (user / "notes.txt").write_text("my notes")
    monkeypatch.setattr(reports.build, "default_sections", lambda: [small_section])
    CALLS.clear()
    assert main(["report", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "paper_files" in err and "\n" not in err
    assert CALLS == []  # refused before computing anything
    assert (user / "figures" / "mine.pdf").read_bytes() == b"my own figure"
    assert (user / "notes.txt").read_text() == "my notes"
    assert _siblings(tmp_path) == ["paper_files"]


def test_a_rebuild_replaces_the_previous_report_folder(tmp_path):
    out = tmp_path / "paper.pdf"
    first = build_report(out, sections=[small_section])
    assert (first.files_dir / FILES_MARKER).is_file()
    stale = first.files_dir / "figures" / "stale.pdf"
    stale.write_bytes(b"from an older build")
    second = build_report(out, sections=[small_section])
    assert second.files_dir == tmp_path / "paper_files"
    assert (second.files_dir / "figures" / "line.pdf").is_file()
    assert not stale.exists()
    assert _siblings(tmp_path) == ["paper.json", "paper.pdf", "paper_files"]


def test_an_interrupted_build_leaves_the_previous_report_intact(tmp_path):
    out = tmp_path / "paper.pdf"
    build_report(out, sections=[small_section])
    before = {
        p.relative_to(tmp_path).as_posix(): p.read_bytes()
        for p in tmp_path.rglob("*")
        if p.is_file()
    }
    with pytest.raises(KeyboardInterrupt):
        build_report(out, sections=[interrupted_section])
    after = {
        p.relative_to(tmp_path).as_posix(): p.read_bytes()
        for p in tmp_path.rglob("*")
        if p.is_file()
    }
    assert after == before  # the same files, byte for byte, and no temporary folder left
