"""Progress on stderr for every step that can take more than a couple of seconds.

One line per stage (``capsule: compiling map kernels ...``) or a tqdm bar for loops
over many items. ``--quiet`` on the command line, or ``CAPSULE_QUIET=1`` in the
environment, silences both; ``--json`` output on stdout is never touched.
"""

from __future__ import annotations

import os
import sys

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
