"""Provenance of result files: package version, git commit, model name.

``provenance()`` never fails: outside a git checkout the commit is ``"unknown"`` and
``dirty`` is ``None`` (unknown).
"""

from __future__ import annotations

import functools
import hashlib
import subprocess
from pathlib import Path

MODEL_NAME = "capsule-rigid-box-two-counter-rotating-particles (Starosta & Fritzkowski 2025)"


def _git(arguments: list[str], path: str | None) -> str | None:
    """Standard output of ``git ARGUMENTS`` in the source tree, or None if git fails."""
    where = Path(path) if path else Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", *arguments], cwd=where, capture_output=True, text=True, timeout=10, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def git_commit(path: str | None = None) -> str:
    """``git rev-parse HEAD`` of the source tree holding this package, or ``"unknown"``.

    Not cached: a long session (notebook, Dask worker) may see new commits.
    """
    commit = (_git(["rev-parse", "HEAD"], path) or "").strip()
    return commit if len(commit) == 40 else "unknown"


def git_dirty(path: str | None = None) -> bool | None:
    """Whether ``git status --porcelain`` of the source tree is non-empty (None if unknown).

    Untracked files count: a new, uncommitted module can change the results too.
    """
    status = _git(["status", "--porcelain"], path)
    return None if status is None else bool(status.strip())


def provenance(path: str | None = None) -> dict[str, object]:
    """``{"package", "version", "commit", "dirty", "model"}`` for result files.

    ``path``: a directory inside the source tree (default: this package's). ``dirty`` is
    True when the checkout has uncommitted changes (the commit alone does not reproduce
    the result), False when clean and None outside a git checkout.
    """
    from capsule import __version__

    return {
        "package": "capsule",
        "version": __version__,
        "commit": git_commit(path),
        "dirty": git_dirty(path),
        "model": MODEL_NAME,
    }


@functools.cache
def derivation_hash() -> str:
    """SHA-256 (hex, first 16 digits) of the ``derivation`` package's source files.

    Changes whenever an equation, friction law or generated source changes, so results
    (sweep chunks, compiled-kernel caches) made by another derivation can be told apart.
    """
    import derivation

    digest = hashlib.sha256()
    for source in sorted(Path(derivation.__file__).resolve().parent.glob("*.py")):
        digest.update(source.name.encode())
        digest.update(source.read_bytes())
    return digest.hexdigest()[:16]
