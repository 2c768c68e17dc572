"""How long commands and their worker processes end: on Ctrl-C, on SIGTERM, on the parent's death.

``SIGTERM`` (what ``timeout``, batch schedulers and container stops send) is handled like
``SIGINT``: inside :func:`terminate_as_interrupt` it raises :class:`Terminated`, a
``KeyboardInterrupt``, so every clean-up path written for Ctrl-C (workers stopped, staging
folders removed, finished results kept) runs for it too; the command line exits with 143
(128 + 15) instead of 130.

``SIGKILL`` cannot be caught: a worker process calls :func:`watch_parent` when it starts,
so that it dies with the process that started it instead of living on with parent 1,
holding the caller's pipes.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
from collections.abc import Iterator

EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C (128 + SIGINT)."""
EXIT_TERMINATED = 143
"""Exit status after SIGTERM (128 + SIGTERM)."""

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
_PARENT_POLL_SECONDS = 0.5


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: the work stops as after Ctrl-C, with exit status 143."""


def exit_status(interrupt: KeyboardInterrupt) -> int:
    """143 for a :class:`Terminated`, else 130."""
    return EXIT_TERMINATED if isinstance(interrupt, Terminated) else EXIT_INTERRUPTED


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated(f"terminated by signal {signum}")


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` in the main thread.

    Outside the main thread (where Python cannot install handlers) the block runs
    unchanged. The previous handler is restored on exit.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _poll_parent(parent: int) -> None:
    while True:
        if os.getppid() != parent:
            os._exit(EXIT_TERMINATED)
        threading.Event().wait(_PARENT_POLL_SECONDS)


def watch_parent(parent: int | None = None) -> None:
    """Make this (worker) process die when ``parent`` (default: its parent now) dies.

    On Linux the kernel sends SIGKILL at the parent's death (``prctl(PR_SET_PDEATHSIG)``);
    elsewhere, and as a second guard (the death signal follows the thread that forked,
    not the process), a daemon thread polls the parent id. A worker whose parent is
    already gone exits at once. Call it from a pool's initializer.
    """
    parent = os.getppid() if parent is None else parent
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:
        os._exit(EXIT_TERMINATED)
    threading.Thread(
        target=_poll_parent, args=(parent,), name="capsule-watch-parent", daemon=True
    ).start()
