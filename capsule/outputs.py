"""Output files: checked before the work, written atomically after it.

Every command that writes a result calls :func:`check_output_path` before it computes
anything, so an unwritable, missing or directory path fails in a second instead of after
the work, and :func:`atomic_output` to write, so an interrupted write never leaves a
half-written file where a previous good one stood.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

FIGURE_SUFFIXES = (".pdf", ".svg", ".png")
"""The figure formats every command and ``capsule.figures.save_figure`` write."""


class OutputPathError(ValueError):
    """An output path that cannot be written; the message names the option and the path."""


def check_output_path(
    path: str | os.PathLike, option: str = "--out", *, suffixes: tuple[str, ...] | None = None
) -> Path:
    """Return ``path`` as a Path after checking it can be written.

    Creates missing parent folders. Raises :class:`OutputPathError` (a ValueError, so the
    command line prints one line and exits 2) when the path is a directory, a parent is a
    file, the folder is not writable, or (with ``suffixes``, e.g. ``FIGURE_SUFFIXES``) the
    file name does not end in one of them; a wrong format fails before any folder is made.
    Nothing is written at ``path`` itself.
    """
    target = Path(path).expanduser()
    if target.is_dir():
        raise OutputPathError(f"{option} {str(target)!r} is a directory; give a file name")
    if suffixes is not None and target.suffix.lower() not in suffixes:
        raise OutputPathError(f"{option} {str(target)!r}: the format must be {', '.join(suffixes)}")
    parent = target.parent if str(target.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputPathError(
            f"{option} {str(target)!r}: a parent of the path is a file, not a folder"
        ) from None
    except PermissionError:
        raise OutputPathError(
            f"{option} {str(target)!r}: no permission to create folder {str(parent)!r}"
        ) from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option} {str(target)!r}: folder {str(parent)!r} is not writable")
    if target.exists() and not os.access(target, os.W_OK):
        raise OutputPathError(f"{option} {str(target)!r}: the file exists and is not writable")
    return target


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    The temporary file is in the same folder (so the rename is atomic on one file system)
    and is removed if the body raises, so ``path`` either keeps its previous content or
    holds the complete new one.
    """
    target = Path(path)
    handle, name = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=".partial", dir=target.parent or Path(".")
    )
    os.close(handle)
    temporary = Path(name)
    # mkstemp makes the file private (0600); a result file gets the usual umask mode.
    umask = os.umask(0)
    os.umask(umask)
    temporary.chmod(0o666 & ~umask)
    try:
        yield temporary
        os.replace(temporary, target)
    finally:
        temporary.unlink(missing_ok=True)


def attach_caption(fig: Any, caption: str) -> Any:
    """Give a figure its caption (plain text stating what made it); returns the figure.

    The one caption mechanism of the toolkit: ``capsule.figures``, ``capsule.maps`` and
    the report read it back with ``caption_of``.
    """
    fig.caption = caption
    return fig


def caption_of(fig: Any) -> str:
    """The caption ``attach_caption`` gave ``fig``; a figure without one is an error."""
    try:
        return fig.caption
    except AttributeError:
        raise ValueError("the figure has no caption (capsule.outputs.attach_caption)") from None
