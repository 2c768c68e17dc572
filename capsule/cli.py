"""The ``capsule`` command line: ``capsule SUBCOMMAND ...`` or ``python -m capsule``.

Subcommands of this package live in ``capsule.commands``; packages above ``capsule`` in the
import direction (``ocp``, ``reports``) contribute theirs through the
``capsule.commands`` entry-point group, so ``capsule`` never imports them.
Every subcommand that computes something has ``--json``; ``--quiet`` (before or after
the subcommand) silences the progress lines on stderr; ``--version`` prints the version.

Starting is cheap: registering the subcommands imports no numerical library (numba,
SciPy, SymPy, CasADi, xarray, Dask, matplotlib); each handler imports what it uses.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points
from typing import Any

from capsule.commands import register_all
from capsule.lifecycle import Terminated, exit_status, terminate_as_interrupt
from capsule.parameters import ParameterError
from capsule.progress import is_quiet, set_quiet

_QUIET_HELP = "no progress lines on stderr (results and errors are still printed)"


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


MAGNITUDE_LIMIT = 1e12
"""Largest magnitude of a number option. The options are dimensionless model values
(the largest in use is the smoothing steepness, ``--eta`` 1e4 by default) or motor
data in SI units; powers and products of a number far beyond them overflow double
precision inside the models (``1e300`` squared is infinite), so such a number is refused
when read, not found as an overflow after the work."""


def check_number(option: str, value: float) -> float:
    """Refuse a finite ``value`` that is subnormal or above :data:`MAGNITUDE_LIMIT`.

    Subnormal numbers (``0 < |x| < 2.2e-308``) pass ``x > 0`` but their reciprocals and
    squares overflow or vanish. Non-finite values are left to each option's own range
    check, which names its allowed range.
    """
    if not math.isfinite(value) or value == 0.0:
        return value
    if abs(value) < sys.float_info.min:
        raise ParameterError(
            f"{option} must be 0 or at least {sys.float_info.min:.4g} in magnitude "
            f"(a subnormal number), got {value!r}"
        )
    if abs(value) > MAGNITUDE_LIMIT:
        raise ParameterError(
            f"{option} must be at most {MAGNITUDE_LIMIT:g} in magnitude, got {value!r}"
        )
    return value


def check_number_options(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """:func:`check_number` on every number option of the parsed subcommand."""
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for action in commands.choices[args.command]._actions:
        value = getattr(args, action.dest, None)
        values = value if isinstance(value, list) else [value]
        for item in values:
            if isinstance(item, float):
                name = action.option_strings[0] if action.option_strings else action.dest
                check_number(name, item)


def to_json(data: Any) -> str:
    """JSON with NaN and infinities as ``null`` (strict JSON for scripts)."""

    def clean(value: Any) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [clean(v) for v in value]
        if hasattr(value, "item") and callable(value.item):  # numpy scalars
            return clean(value.item())
        return value

    return json.dumps(clean(data), allow_nan=False)


def _one_line(error: BaseException) -> str:
    """The message of ``error`` on one line (an OSError with its file name)."""
    if isinstance(error, OSError) and not isinstance(error, ValueError) and error.strerror:
        text = error.strerror if error.filename is None else f"{error.filename}: {error.strerror}"
    else:
        text = str(error)
    return " ".join(text.split()) or type(error).__name__


def _version() -> str:
    from capsule import __version__

    return f"capsule {__version__}"


# argparse reads "-0.2:0.5:0.1", "-inf" or "-1e-3" after an option as another option
# ("expected one argument"): values like these are values, checked by the range checks.
_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


def accept_negative_values(parser: argparse.ArgumentParser) -> None:
    """Let option values of ``parser`` start with '-' (numbers, ranges, -inf)."""
    # No public argparse hook: its own negative-number test is this attribute (3.11-3.13).
    parser._negative_number_matcher = _NEGATIVE_VALUE


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="capsule",
        description="Inertially driven capsule robot: derivation, simulation, maps, optimal control, report.",
    )
    parser.add_argument("--version", action="version", version=_version())
    parser.add_argument("--quiet", "-q", action="store_true", help=_QUIET_HELP)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    register_all(sub)
    for entry in sorted(entry_points(group="capsule.commands"), key=lambda e: e.name):
        # A broken optional layer (ocp, reports) must not take the other commands down.
        try:
            register_entry = entry.load()
        except Exception as error:
            print(f"capsule: command {entry.name!r} unavailable: {error}", file=sys.stderr)
            continue
        register_entry(sub)
    for command_parser in set(sub.choices.values()):
        accept_negative_values(command_parser)
        # SUPPRESS: a subcommand without the flag must not reset ``capsule --quiet``.
        try:
            command_parser.add_argument(
                "--quiet", action="store_true", default=argparse.SUPPRESS, help=_QUIET_HELP
            )
        except argparse.ArgumentError:
            pass  # the subcommand defines its own --quiet
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    was_quiet = is_quiet()
    if args.quiet:
        set_quiet(True)
    try:
        check_number_options(parser, args)
        with terminate_as_interrupt():
            return int(args.handler(args) or 0)
    except (ParameterError, CommandError, ValueError, OSError) as error:
        # OSError: a file that cannot be read or written (full disk, permissions, ...).
        print(f"capsule {args.command}: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as interrupt:
        what = "terminated" if isinstance(interrupt, Terminated) else "interrupted"
        print(f"capsule {args.command}: {what}", file=sys.stderr)
        return exit_status(interrupt)
    finally:
        set_quiet(was_quiet)
