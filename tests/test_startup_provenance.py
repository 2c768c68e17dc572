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
