"""Output files: checked before the work, written atomically after it.

Every command that writes a result calls :func:`check_output_path` before it computes
anything, so an unwritable, missing or directory path fails in a second instead of after
the work, and :func:`atomic_output` to write, so an interrupted write never leaves a
half-written file where a previous good one stood. After the work, :func:`write_files`
writes a command's files so that one that cannot be written (a full disk) is reported in
the printed result instead of losing it.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # matplotlib is imported only when a figure is saved
    from matplotlib.figure import Figure

FIGURE_SUFFIXES = (".pdf", ".svg", ".png")
"""The figure formats every command and ``capsule.figures.save_figure`` write."""


RESULT_SUFFIX = ".nc"
"""The suffix of every result file (NetCDF): ``sweep``, ``continue``, ``ocp``, ``pareto``."""

NAME_MAX = 255
"""Longest file name (bytes) when the file system does not say (POSIX ``NAME_MAX``)."""


class OutputPathError(ValueError):
    """An output path that cannot be written; the message names the option and the path."""


def expand_path(path: str | os.PathLike, option: str = "--out") -> Path:
    """``path`` with ``~`` / ``~user`` expanded; an unknown user is an OutputPathError."""
    try:
        return Path(path).expanduser()
    except RuntimeError:  # pathlib: "Could not determine home directory"
        user = str(path).split(os.sep, 1)[0]
        raise OutputPathError(
            f"{option} {str(path)!r}: cannot expand {user!r} (no such user or no home folder)"
        ) from None


def _name_limit(folder: Path) -> int:
    """The longest file name (bytes) of the first existing folder from ``folder`` up."""
    for candidate in (folder, *folder.parents):
        try:
            if candidate.is_dir():
                return os.pathconf(candidate, "PC_NAME_MAX")
        except (OSError, ValueError):  # a name too long for the file system, among others
            continue
    return NAME_MAX


PATH_MAX = 4096
"""Longest path (bytes, with its final NUL) the system calls take (Linux ``PATH_MAX``)."""


def _check_name_lengths(target: Path, option: str) -> None:
    length = len(os.fsencode(str(target.absolute())))
    if length >= PATH_MAX:
        raise OutputPathError(
            f"{option} {str(target)[:60]!r}...: the path is {length} bytes long; "
            f"the system allows fewer than {PATH_MAX}"
        )
    limit = _name_limit(target.parent if str(target.parent) else Path("."))
    for part in target.parts:
        if len(os.fsencode(part)) > limit:
            raise OutputPathError(
                f"{option} {str(target)[:60]!r}...: the name {part[:20]!r}... is "
                f"{len(os.fsencode(part))} bytes long; the file system allows at most {limit}"
            )


def _probe_folder(folder: Path, option: str, target: Path) -> None:
    """Create and remove a file in ``folder``: the one test that sees read-only mounts,
    immutable folders and a root user's permissions as the write will."""
    try:
        handle, name = tempfile.mkstemp(prefix=".capsule-probe.", dir=folder)
    except OSError as error:
        raise OutputPathError(
            f"{option} {str(target)!r}: cannot write in folder {str(folder)!r} "
            f"({error.strerror or type(error).__name__})"
        ) from None
    os.close(handle)
    os.unlink(name)


def check_output_path(
    path: str | os.PathLike,
    option: str = "--out",
    *,
    suffixes: tuple[str, ...] | None = None,
    overwrite: bool = True,
    inputs: tuple[str | os.PathLike, ...] = (),
) -> Path:
    """Return ``path`` as a Path after checking it can be written.

    Creates missing parent folders. Raises :class:`OutputPathError` (a ValueError, so the
    command line prints one line and exits 2) when ``~user`` names no user, a name is
    longer than the file system allows, the path is a directory, a parent is a file, the
    folder cannot be written (tested by creating a file there), (with ``suffixes``, e.g.
    ``FIGURE_SUFFIXES``) the file name does not end in one of them, the path is one of
    ``inputs`` (files the command reads), or (``overwrite=False``) a file exists there.
    A wrong format fails before any folder is made. Nothing is written at ``path`` itself.
    """
    target = expand_path(path, option)
    _check_name_lengths(target, option)
    if target.is_dir():
        raise OutputPathError(f"{option} {str(target)!r} is a directory; give a file name")
    if suffixes is not None and target.suffix.lower() not in suffixes:
        raise OutputPathError(f"{option} {str(target)!r}: the format must be {', '.join(suffixes)}")
    for source in inputs:
        if _same_file(target, expand_path(source, option)):
            raise OutputPathError(
                f"{option} {str(target)!r} is the input file {str(source)!r}; "
                "give another name (the input would be replaced)"
            )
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
    except OSError as error:  # a read-only or full file system, an immutable folder
        raise OutputPathError(
            f"{option} {str(target)!r}: cannot create folder {str(parent)!r} "
            f"({error.strerror or type(error).__name__})"
        ) from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{option} {str(target)!r}: folder {str(parent)!r} is not writable")
    _probe_folder(parent, option, target)
    if target.exists() or target.is_symlink():
        if not overwrite:
            raise OutputPathError(
                f"{option} {str(target)!r} exists; pass --overwrite to replace it"
            )
        if not os.access(target, os.W_OK):
            raise OutputPathError(f"{option} {str(target)!r}: the file exists and is not writable")
    return target


def check_result_path(
    path: str | os.PathLike, option: str = "--out", *, overwrite: bool = False
) -> Path:
    """:func:`check_output_path` for a result file: it must end in ``.nc`` (NetCDF), and
    an existing file is refused unless ``overwrite`` (as ``capsule sweep --overwrite``)."""
    return check_output_path(path, option, suffixes=(RESULT_SUFFIX,), overwrite=overwrite)


def check_output_folder(path: str | os.PathLike, option: str = "--out") -> Path:
    """Return the folder ``path`` after checking files can be written in it.

    Creates it (and missing parents). Raises :class:`OutputPathError` when ``~user``
    names no user, a name is too long, the path or a parent is a file, or the folder
    cannot be written (tested by creating a file there, so immutable folders count).
    """
    folder = expand_path(path, option)
    _check_name_lengths(folder / "x", option)
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(f"{option} {str(folder)!r} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputPathError(
            f"{option} {str(folder)!r}: a parent of the path is a file, not a folder"
        ) from None
    except OSError as error:
        raise OutputPathError(
            f"{option} {str(folder)!r}: cannot create the folder "
            f"({error.strerror or type(error).__name__})"
        ) from None
    _probe_folder(folder, option, folder)
    return folder


def _same_file(a: Path, b: Path) -> bool:
    """``a`` and ``b`` name one file (the same path, or links to one file)."""
    if a.absolute() == b.absolute():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def result_and_figure_paths(
    out: str | os.PathLike | None, option: str = "--out", *, overwrite: bool = False
) -> tuple[Path, Path] | tuple[None, None]:
    """``(FILE.nc, FILE.png)`` of a command's ``--out`` (``(None, None)`` without one), both
    checked before the work: the result must end in ``.nc``, so its figure beside it is
    another file; an existing result or figure is refused unless ``overwrite``."""
    if not out:
        return None, None
    result = check_result_path(out, option, overwrite=overwrite)
    return result, derived_path(result, ".png", option, overwrite=overwrite)


def derived_path(
    result: Path, suffix: str, option: str = "--out", *, overwrite: bool = True
) -> Path:
    """The file written beside ``result`` with ``suffix`` (a command's figure), checked
    like ``result`` before the work: never ``result`` itself, not a directory, and
    (``overwrite=False``) not an existing file."""
    derived = result.with_suffix(suffix)
    if _same_file(derived, result):
        raise OutputPathError(
            f"{option} {str(result)!r}: the derived file {str(derived)!r} would replace it"
        )
    if derived.is_dir():
        raise OutputPathError(
            f"{option} {str(result)!r}: {str(derived)!r}, the file written beside it, "
            "is a directory"
        )
    if derived.exists() and not overwrite:
        raise OutputPathError(
            f"{option} {str(result)!r}: {str(derived)!r}, the file written beside it, "
            "exists; pass --overwrite to replace it"
        )
    if derived.exists() and not os.access(derived, os.W_OK):
        raise OutputPathError(
            f"{option} {str(result)!r}: {str(derived)!r}, the file written beside it, "
            "is not writable"
        )
    return derived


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


def write_files(
    summary: dict[str, Any], writers: list[tuple[str, Callable[[], Any]]]
) -> str | None:
    """Run ``writers`` (``(key, function returning the path written)``) in order, adding
    each path to ``summary`` under its key; stop at the first OSError (a full disk, a
    folder removed meanwhile) and return its one-line message, else None.

    The command prints its result after this whatever happens: a computed result is never
    lost because a file could not be written, and the printed result names only the
    files that were written (``write_error`` says what was not).
    """
    for key, write in writers:
        try:
            summary[key] = str(write())
        except OSError as error:
            reason = error.strerror or str(error) or type(error).__name__
            message = f"could not write the {key} file: {reason}"
            summary["write_error"] = message
            return message
    return None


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


def save_figure(fig: Figure, path: str | Path, *, rc: dict | None = None) -> Path:
    """Write ``fig`` to ``path`` (.pdf, .svg or .png) deterministically; returns the path.

    The file is written beside ``path`` and renamed into place (``capsule.outputs``), so an
    interrupted save never leaves a truncated figure where a previous one stood. ``rc``:
    matplotlib settings for the save (the report's fonts). The toolkit's one way to save
    a figure: the command line and the report both use it.
    """
    import matplotlib

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    if suffix not in FIGURE_SUFFIXES:
        raise ValueError(f"figure format must be {', '.join(FIGURE_SUFFIXES)}, got {path.name!r}")
    metadata = {
        ".pdf": {"CreationDate": None, "ModDate": None, "Producer": None, "Creator": None},
        ".svg": {"Date": None, "Creator": None},
        ".png": {"Software": None},
    }[suffix]
    with (
        matplotlib.rc_context({"svg.hashsalt": "capsule", "pdf.compression": 6, **(rc or {})}),
        atomic_output(path) as temporary,
    ):
        if suffix != ".svg":
            fig.savefig(temporary, format=suffix[1:], metadata=metadata)
            return path
        buffer = io.StringIO()
        fig.savefig(buffer, format="svg", metadata=metadata)
        # Clip-path ids hash object ids (memory addresses): renumber them in order of use.
        text = buffer.getvalue()
        ids: dict[str, str] = {}
        for match in re.finditer(r"\bp[0-9a-f]{10}\b", text):
            ids.setdefault(match.group(0), f"clip{len(ids) + 1}")
        text = re.sub(r"\bp[0-9a-f]{10}\b", lambda m: ids[m.group(0)], text)
        temporary.write_text(text, encoding="utf-8")
    return path
