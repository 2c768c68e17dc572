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


@pytest.mark.slow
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


@pytest.mark.slow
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


# ``capsule report`` with one section that waits on a background job sleeping for ten
# minutes: the build has its worker server and a worker (the report's own machinery) for
# as long as the test needs them.
_NAPPING_REPORT = """
import sys, time
import reports.build
from reports.sections import Section

def napping(ctx):
    ctx.submit("nap", time.sleep, 600, lane="nap")
    ctx.result("nap")
    return Section("nap", "Napping", "never reached")

reports.build.default_sections = lambda: [napping]

# The multiprocessing idiom (the ``capsule`` entry point has it too): the worker server
# may import this file as its main module; only the process started as a script builds.
if __name__ == "__main__":
    from capsule.cli import main

    sys.exit(main(["report", "--out", sys.argv[1]]))
"""


def _children() -> dict[int, list[int]]:
    """Parent id -> ids of its living (not zombie) children, from /proc."""
    tree: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        state, parent = stat.rsplit(")", 1)[1].split()[:2]
        if state != "Z":
            tree.setdefault(int(parent), []).append(int(entry.name))
    return tree


def _descendants(pid: int) -> set[int]:
    tree, found, todo = _children(), set(), [pid]
    while todo:
        for child in tree.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def _alive(pids: set[int]) -> set[int]:
    living = {child for children in _children().values() for child in children}
    return pids & living


def _start_napping_report(tmp_path: Path):
    """The napping build as a process, once its worker (a grandchild) is running."""
    import os
    import subprocess
    import sys
    import time

    script = tmp_path / "napping_report.py"
    script.write_text(_NAPPING_REPORT)
    build = subprocess.Popen(
        [sys.executable, str(script), str(tmp_path / "r.pdf")],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "CAPSULE_QUIET": ""},
    )
    deadline = time.monotonic() + 240  # the worker server loads the jobs' libraries first
    while time.monotonic() < deadline and build.poll() is None:
        processes = _descendants(build.pid)
        tree = _children()
        if any(child in processes for pid in processes for child in tree.get(pid, [])):
            return build, processes  # the server and its worker
        time.sleep(0.2)
    build.kill()
    _, err = build.communicate()
    raise AssertionError(f"no background worker started: {err.decode()[-2000:]}")


def _gone_within(pids: set[int], seconds: float) -> set[int]:
    import time

    deadline = time.monotonic() + seconds
    while _alive(pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return _alive(pids)


@pytest.mark.slow
def test_sigterm_stops_the_workers_removes_the_staging_and_exits_143(tmp_path) -> None:
    import signal

    build, workers = _start_napping_report(tmp_path)
    assert list(tmp_path.glob(".r_files.*.building"))  # the build is under way
    build.send_signal(signal.SIGTERM)
    # communicate() returns once every holder of the pipes is gone: no orphan keeps them.
    _, err = build.communicate(timeout=60)
    assert build.returncode == 143, err.decode()[-2000:]
    assert "capsule report: terminated" in err.decode()
    assert "Traceback" not in err.decode(), err.decode()[-6000:]
    assert _gone_within(workers, 10) == set()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["napping_report.py"]


@pytest.mark.slow
def test_after_sigkill_no_worker_outlives_the_build_and_the_next_build_cleans_up(
    tmp_path,
) -> None:
    import signal

    build, workers = _start_napping_report(tmp_path)
    build.send_signal(signal.SIGKILL)
    build.communicate(timeout=60)  # the worker server and its worker let go of the pipes
    assert _gone_within(workers, 10) == set()
    (stale,) = tmp_path.glob(f".r_files.{build.pid}.*.building")
    # A build of another report in the folder leaves the dead build's staging alone (it
    # cleans up after its own files only); the next build of r.pdf removes it.
    build_report(tmp_path / "other.pdf", sections=[small_section])
    assert stale.is_dir()
    build_report(tmp_path / "r.pdf", sections=[small_section])
    assert not stale.exists()
    assert _siblings(tmp_path) == [
        "napping_report.py",
        "other.json",
        "other.pdf",
        "other_files",
        "r.json",
        "r.pdf",
        "r_files",
    ]


def test_only_a_dead_builds_staging_folders_are_removed(tmp_path) -> None:
    import os
    import subprocess

    finished = subprocess.Popen(["true"])
    finished.wait()  # its id belongs to no process now
    dead, living = finished.pid, os.getpid()
    folders = {
        "dead": tmp_path / f".paper_files.{dead}.abc.building",
        "dead_old": tmp_path / f".paper_files.{dead}.def.old",
        "dead_empty": tmp_path / f".paper_files.{dead}.ghi.building",
        "living": tmp_path / f".paper_files.{living}.jkl.building",
        "not_ours": tmp_path / f".paper_files.{dead}.mno.building",
    }
    for name, folder in folders.items():
        folder.mkdir()
        if name in ("dead", "dead_old", "living"):
            (folder / FILES_MARKER).write_text("made by a build\n")
    (folders["not_ours"] / "notes.txt").write_text("a user's folder of that name\n")
    build_report(tmp_path / "paper.pdf", sections=[small_section])
    left = {name for name, folder in folders.items() if folder.exists()}
    assert left == {"living", "not_ours"}
