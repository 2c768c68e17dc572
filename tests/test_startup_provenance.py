"""Provenance runs git once per process, only in the package's own checkout, and copes
without git."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

import capsule.provenance as prov

GIT = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]


def _repository(folder: Path) -> str:
    folder.mkdir(parents=True, exist_ok=True)
    subprocess.run([*GIT, "init", "-q"], cwd=folder, check=True)
    (folder / "a.txt").write_text("a\n")
    subprocess.run([*GIT, "add", "a.txt"], cwd=folder, check=True)
    subprocess.run([*GIT, "commit", "-qm", "a"], cwd=folder, check=True)
    return subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=folder, capture_output=True, text=True, check=True
    ).stdout.strip()


@pytest.fixture
def git_calls(monkeypatch) -> list[list[str]]:
    """Every command ``capsule.provenance`` runs, recorded (and still run)."""
    calls: list[list[str]] = []
    real_run = subprocess.run

    def recording_run(argv, *args, **kwargs):
        calls.append(list(argv))
        return real_run(argv, *args, **kwargs)

    monkeypatch.setattr(prov.subprocess, "run", recording_run)
    prov._package_state.cache_clear()
    yield calls
    prov._package_state.cache_clear()


def test_package_checkout_is_read_once_per_process(monkeypatch, tmp_path, git_calls) -> None:
    commit = _repository(tmp_path / "checkout")
    monkeypatch.setattr(prov, "PACKAGE_ROOT", tmp_path / "checkout")
    git_calls.clear()
    first = prov.provenance()
    assert first["commit"] == commit and first["dirty"] is False
    runs = len(git_calls)
    assert runs == 3  # HEAD with the top folder, the status, the commit date
    (tmp_path / "checkout" / "a.txt").write_text("b\n")
    assert prov.provenance() == first and prov.git_commit() == commit
    assert len(git_calls) == runs


def test_installed_copy_inside_another_repository_runs_no_git(
    monkeypatch, tmp_path, git_calls
) -> None:
    _repository(tmp_path / "project")
    installed = tmp_path / "project" / "venv" / "site-packages"
    installed.mkdir(parents=True)
    monkeypatch.setattr(prov, "PACKAGE_ROOT", installed)
    git_calls.clear()
    info = prov.provenance()
    assert info["commit"] == "unknown" and info["dirty"] is None
    assert git_calls == []


def test_stray_git_entry_below_another_checkout_is_not_its_checkout(
    monkeypatch, tmp_path, git_calls
) -> None:
    """A ``.git`` next to the package that git does not take as the top of a checkout
    (here an empty folder inside another repository) must not give that repository's commit."""
    _repository(tmp_path / "project")
    installed = tmp_path / "project" / "lib"
    (installed / ".git").mkdir(parents=True)
    monkeypatch.setattr(prov, "PACKAGE_ROOT", installed)
    git_calls.clear()
    info = prov.provenance()
    assert info["commit"] == "unknown" and info["dirty"] is None
    assert all("status" not in call for call in git_calls)


def test_missing_git_is_fine(monkeypatch, tmp_path, git_calls) -> None:
    _repository(tmp_path / "checkout")
    monkeypatch.setattr(prov, "PACKAGE_ROOT", tmp_path / "checkout")
    monkeypatch.setenv("PATH", str(tmp_path / "no-programs-here"))
    git_calls.clear()
    info = prov.provenance()
    assert info["commit"] == "unknown" and info["dirty"] is None
    assert git_calls  # it tried, and the missing program was no error


def test_light_commands_never_read_provenance(monkeypatch, git_calls) -> None:
    from capsule.cli import main

    assert main(["limits", "--mu", "0.4", "--beta", "0.3", "--json"]) == 0
    with pytest.raises(SystemExit):
        main(["--help"])
    assert git_calls == []


# Three builds in a fresh clone, each of the provenance section alone (the cheapest build
# that records the checkout's state), then one with an untracked source file beside them.
# The checkout's state is read afresh for each build, as by a new process.
_CLONE_BUILDS = """
import json, pathlib, sys
from capsule import provenance as checkout
from reports.build import build_report
from reports.sections import provenance

def record(out):
    checkout._package_state.cache_clear()
    build_report(out, sections=[provenance.build])
    return json.loads(pathlib.Path(out).with_suffix(".json").read_text())["provenance"]

records = [record("report.pdf"), record("paper.pdf"), record("paper.pdf")]
pathlib.Path("new_module.py").write_text("x = 1\\n")
records.append(record("paper.pdf"))
print(json.dumps(records))
"""


@pytest.mark.slow
def test_a_report_built_in_a_clean_clone_records_a_clean_checkout(tmp_path) -> None:
    """The README's build, in the top folder of a fresh clone: ``dirty`` is false while
    the build's own staging folder and, on a rebuild, its earlier outputs are there; an
    untracked source file does make it dirty."""
    import json
    import os
    import sys

    root = Path(prov.PACKAGE_ROOT)
    if not (root / ".git").exists():
        pytest.skip("the package is not a git checkout here")
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(root), str(clone)], check=True)
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=clone, capture_output=True, text=True, check=True
    ).stdout.strip()
    env = {**os.environ, "PYTHONPATH": str(clone), "CAPSULE_QUIET": "1"}
    run = subprocess.run(
        [sys.executable, "-c", _CLONE_BUILDS],
        cwd=clone,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    records = json.loads(run.stdout.strip().splitlines()[-1])
    assert [r["commit"] for r in records] == [head] * 4  # the clone's code, not this tree's
    assert [r["dirty"] for r in records] == [False, False, False, True]
