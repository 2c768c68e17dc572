"""Provenance of result files: package version, git commit, model name.

``provenance()`` never fails: outside a git checkout the commit is ``"unknown"`` and
``dirty`` is ``None`` (unknown); so it is without git installed.

Git runs only for the package's own checkout: the folder holding the ``capsule``
package must have a ``.git`` entry and be the top of that checkout (an installed copy
inside some other repository, e.g. a virtual environment in a project folder, would
otherwise record that project's commit). The package's state is read once per process,
when a result first asks for it, and then reused.
"""

from __future__ import annotations

import functools
import hashlib
import subprocess
from pathlib import Path

MODEL_NAME = "capsule-rigid-box-two-counter-rotating-particles (Starosta & Fritzkowski 2025)"
PACKAGE_ROOT = Path(__file__).resolve().parents[1]
"""The folder holding the ``capsule`` package: a checkout's top folder in a source tree."""


def _git(arguments: list[str], root: Path) -> str | None:
    """Standard output of ``git ARGUMENTS`` run in ``root``, or None if git fails or is absent."""
    try:
        out = subprocess.run(
            ["git", *arguments], cwd=root, capture_output=True, text=True, timeout=10, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def _checkout_state(root: Path) -> tuple[str, bool | None, str | None]:
    """``(commit, dirty, commit date)`` of the checkout whose top folder is ``root``."""
    unknown = ("unknown", None, None)
    if not (root / ".git").exists():  # a plain folder or an installed copy: no git at all
        return unknown
    lines = (_git(["rev-parse", "--show-toplevel", "HEAD"], root) or "").splitlines()
    if len(lines) != 2 or len(lines[1]) != 40:
        return unknown
    try:
        if Path(lines[0]).resolve() != root.resolve():
            return unknown
    except OSError:
        return unknown
    status = _git(["status", "--porcelain"], root)
    # The committer's date in the committer's time zone: one commit, one date, wherever read.
    date = (_git(["show", "-s", "--format=%cs", "HEAD"], root) or "").strip()
    # Untracked files count: a new, uncommitted module can change the results too.
    return lines[1], (None if status is None else bool(status.strip())), (date or None)


@functools.cache
def _package_state() -> tuple[str, bool | None, str | None]:
    return _checkout_state(PACKAGE_ROOT)


def _state(path: str | None) -> tuple[str, bool | None, str | None]:
    return _package_state() if path is None else _checkout_state(Path(path))


def git_commit(path: str | None = None) -> str:
    """``git rev-parse HEAD`` of the package's checkout (or of the checkout whose top
    folder is ``path``), or ``"unknown"``. The package's is read once per process."""
    return _state(path)[0]


def git_dirty(path: str | None = None) -> bool | None:
    """Whether ``git status --porcelain`` of that checkout is non-empty (None if unknown)."""
    return _state(path)[1]


def provenance(path: str | None = None) -> dict[str, object]:
    """``{"package", "version", "commit", "commit_date", "dirty", "model"}`` for result files.

    ``path``: the top folder of a git checkout to describe instead of the package's own
    (read afresh on every call). ``dirty`` is True when the checkout has uncommitted
    changes (the commit alone does not reproduce the result), False when clean and None
    outside a git checkout.
    """
    from capsule import __version__

    commit, dirty, date = _state(path)
    return {
        "package": "capsule",
        "version": __version__,
        "commit": commit,
        "commit_date": date,
        "dirty": dirty,
        "model": MODEL_NAME,
    }


def netcdf_attributes(path: str | None = None) -> dict[str, str]:
    """:func:`provenance` as NetCDF attributes: the same keys, every value a string.

    NetCDF has no bool or None: ``dirty`` is ``"true"``, ``"false"`` or ``"unknown"`` and
    a missing commit date is ``"unknown"``.
    """
    attributes = {}
    for key, value in provenance(path).items():
        if key == "dirty":
            attributes[key] = {True: "true", False: "false"}.get(value, "unknown")
        else:
            attributes[key] = "unknown" if value is None else str(value)
    return attributes


def _digest_of_sources(folder: Path, pattern: str) -> str:
    """SHA-256 (hex, first 16 digits) of the files of ``folder`` matching ``pattern``:
    their paths relative to ``folder`` and their bytes, in sorted order."""
    digest = hashlib.sha256()
    for source in sorted(folder.glob(pattern)):
        if "__pycache__" in source.parts:
            continue
        digest.update(source.relative_to(folder).as_posix().encode() + b"\0")
        digest.update(source.read_bytes())
    return digest.hexdigest()[:16]


@functools.cache
def source_hash() -> str:
    """SHA-256 (hex, first 16 digits) of the ``capsule`` package's own source files.

    Identifies the code of this process in every install: a clean or edited checkout, a
    wheel or a source tarball (where the git commit is unknown or does not describe the
    files). Computed once per process; with :func:`derivation_hash` it stamps the results
    that may be reused by a later process (sweep chunks).
    """
    return _digest_of_sources(Path(__file__).resolve().parent, "**/*.py")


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
