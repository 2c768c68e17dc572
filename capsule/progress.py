"""Progress on stderr for every step that can take more than a couple of seconds.

One line per stage (``capsule: compiling map kernels ...``), a tqdm bar for loops
over many items, or, for one long simulation, a line every couple of seconds with the
work done (:func:`running`). ``--quiet`` on the command line, or ``CAPSULE_QUIET=1``
in the environment, silences all of them; ``--json`` output on stdout is never touched.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterator

_quiet = os.environ.get("CAPSULE_QUIET", "") not in ("", "0")


def set_quiet(quiet: bool) -> None:
    """Silence (True) or restore (False) progress output for this process and the worker
    processes it starts from now on (spawned workers read ``CAPSULE_QUIET``; they do not
    inherit this module's state)."""
    global _quiet
    _quiet = bool(quiet)
    if _quiet:
        os.environ["CAPSULE_QUIET"] = "1"
    else:
        os.environ.pop("CAPSULE_QUIET", None)


def is_quiet() -> bool:
    """Whether progress output is silenced (pass as tqdm's ``disable=``)."""
    return _quiet


def step(message: str) -> None:
    """Print one progress line, ``capsule: MESSAGE``, on stderr unless quiet."""
    if not _quiet:
        print(f"capsule: {message}", file=sys.stderr, flush=True)


LINE_INTERVAL_S = 2.0
"""Seconds between two :func:`running` lines; a run shorter than this prints none."""

_line = None


@contextlib.contextmanager
def running(what: str) -> Iterator[None]:
    """Within it, :func:`advance` prints ``capsule: WHAT: DETAIL`` on stderr once the run
    has lasted ``LINE_INTERVAL_S``, then at most once per interval (the command line wraps
    a simulation or a continuation in it; library calls print nothing). Only what is
    printed depends on the clock, never what is computed."""
    global _line
    next_line = time.monotonic() + LINE_INTERVAL_S

    def line(template: str, values: tuple) -> None:
        nonlocal next_line
        now = time.monotonic()
        if now >= next_line:
            step(f"{what}: {template.format(*values)}")
            next_line = now + LINE_INTERVAL_S

    saved, _line = _line, line
    try:
        yield
    finally:
        _line = saved


def advance(template: str, *values: object) -> None:
    """One more piece of a long run done (the solvers: a period);
    ``template.format(*values)`` says how far (formatted only when printed)."""
    if _line is not None:
        _line(template, values)
