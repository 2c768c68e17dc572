"""Provenance of result files: package version, git commit, model name.

``provenance()`` never fails: outside a git checkout the commit is ``"unknown"``.
"""

from __future__ import annotations

import subprocess
from functools import cache
from pathlib import Path

MODEL_NAME = "capsule-rigid-box-two-counter-rotating-particles (Starosta & Fritzkowski 2025)"


@cache
def git_commit(path: str | None = None) -> str:
    """``git rev-parse HEAD`` of the source tree holding this package, or ``"unknown"``."""
    where = Path(path) if path else Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    commit = out.stdout.strip()
    if out.returncode != 0 or len(commit) != 40:
        return "unknown"
    return commit


def git_dirty(path: str | None = None) -> bool | None:
    """Whether the source tree has uncommitted changes (None if unknown)."""
    where = Path(path) if path else Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return None if out.returncode != 0 else bool(out.stdout.strip())


def provenance() -> dict[str, object]:
    """``{"package", "version", "commit", "model"}`` for result files."""
    from capsule import __version__

    return {
        "package": "capsule",
        "version": __version__,
        "commit": git_commit(),
        "model": MODEL_NAME,
    }
