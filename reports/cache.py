"""Finished computations of a report build, kept for the next build of the same code.

A build's heavy work runs as background jobs (``BuildContext.submit``: the OCP searches,
the robust solve, the Pareto front, the exact cubes). Each finished job's result is
stored here under a key made of

* the job: its key, its function (module and name) and its arguments (pickled);
* the code that computed it: the toolkit's version and a SHA-256 of the source files of
  ``derivation``, ``capsule``, ``ocp`` and ``reports/sections`` (the sections' compute
  functions), beside the Python, NumPy, SciPy, numba and CasADi versions.

A later build (``capsule report``) that submits the same job with the same code reads the
result instead of computing it: an interrupted build, re-run, loses none of its finished
jobs, and a build after an edit of the report's text (its template, markup or layout)
recomputes nothing. Any change to the code that computes invalidates every entry; the
results are deterministic (iteration limits, no wall clock), so a reused result is the
one a new computation gives. ``capsule report --recompute`` ignores the stored results
(and replaces them). ``STEM.json`` records, per job, whether it was reused.

The folder: ``$XDG_CACHE_HOME/capsule/report`` or ``~/.cache/capsule/report`` (or
``$CAPSULE_REPORT_CACHE``; ``off`` for none), private to the user (entries are pickles, which run code when loaded: a folder another user can
write is never read).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

FORMAT = 1
"""Bumped when the layout of an entry changes."""


@functools.cache
def code_stamp() -> str:
    """SHA-256 (hex, 16 digits) of the code and libraries whose results the cache keeps."""
    import casadi
    import numba
    import numpy
    import scipy

    import capsule
    import derivation
    import ocp

    sections = Path(__file__).resolve().parent / "sections"
    digest = hashlib.sha256()
    digest.update(f"{FORMAT} {capsule.__version__} {sys.version}".encode())
    for module in (numpy, scipy, numba, casadi):
        digest.update(f"{module.__name__} {getattr(module, '__version__', '?')}".encode())
    roots = [Path(package.__file__).resolve().parent for package in (derivation, capsule, ocp)]
    for root in [*roots, sections]:
        for source in sorted(root.rglob("*.py")):
            digest.update(source.relative_to(root).as_posix().encode())
            digest.update(source.read_bytes())
    return digest.hexdigest()[:16]


def default_folder() -> Path | None:
    """The user's report cache folder (created private), or ``None`` if it cannot be used.

    ``CAPSULE_REPORT_CACHE`` names another folder, or ``off`` for none.
    """
    chosen = os.environ.get("CAPSULE_REPORT_CACHE", "")
    if chosen.lower() == "off":
        return None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    folder = Path(chosen) if chosen else Path(base) / "capsule" / "report"
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        info = folder.lstat()
    except OSError:
        return None
    private = folder.is_dir() and not folder.is_symlink() and not info.st_mode & 0o022
    if hasattr(os, "getuid"):
        private = private and info.st_uid == os.getuid()
    return folder if private and os.access(folder, os.W_OK) else None


class ResultCache:
    """Results of background jobs by job and code (see the module docstring).

    ``read=False`` (``--recompute``) computes every job again and stores the new results.
    """

    def __init__(self, folder: Path, *, read: bool = True) -> None:
        self.folder = Path(folder)
        self.read = read

    def key(self, name: str, function: Callable[..., Any], args: tuple, kwargs: dict) -> str | None:
        """The entry's name: the code stamp and a SHA-256 of the pickled job (its name,
        function and arguments, exact to the last bit of every number), or ``None`` for
        arguments that cannot be pickled."""
        job = (name, function.__module__, function.__qualname__, args, sorted(kwargs.items()))
        try:
            data = pickle.dumps(job, protocol=4)
        except Exception:
            return None
        return f"{code_stamp()}-{hashlib.sha256(data).hexdigest()[:24]}"

    def load(self, key: str | None) -> tuple[bool, Any]:
        """``(True, result)`` for a stored entry, ``(False, None)`` otherwise (a damaged
        entry is removed)."""
        if key is None or not self.read:
            return False, None
        path = self.folder / f"{key}.pickle"
        try:
            data = path.read_bytes()
        except OSError:
            return False, None
        try:
            return True, pickle.loads(data)
        except Exception:
            path.unlink(missing_ok=True)
            return False, None

    def store(self, key: str | None, result: Any) -> None:
        """Keep ``result`` under ``key`` (written whole or not at all; never raises), and
        remove the entries of other code (they can never be read by this code again)."""
        if key is None:
            return
        stamp = key.split("-", 1)[0]
        try:
            self.folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        except OSError:
            return
        for old in self.folder.glob("*.pickle"):
            if not old.name.startswith(stamp):
                old.unlink(missing_ok=True)
        try:
            data = pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
            handle, temporary = tempfile.mkstemp(dir=self.folder, suffix=".part")
            with os.fdopen(handle, "wb") as file:
                file.write(data)
            os.replace(temporary, self.folder / f"{key}.pickle")
        except Exception:  # a full disk or an unpicklable result: the build goes on
            try:
                os.unlink(temporary)
            except (OSError, UnboundLocalError):
                pass
