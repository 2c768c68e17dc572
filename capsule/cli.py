"""The ``capsule`` command line: ``capsule SUBCOMMAND ...`` or ``python -m capsule``.

Subcommands of this package are registered here; packages above ``capsule`` in the
import direction (``ocp``, ``reports``) contribute theirs through the
``capsule.commands`` entry-point group, so ``capsule`` never imports them.
Every subcommand that computes something has ``--json``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from capsule.parameters import ParameterError


class CommandError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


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


def _derive(args: argparse.Namespace) -> int:
    from derivation.artifacts import write_artifacts
    from derivation.checks import format_table

    checks = write_artifacts(Path(args.out))
    if args.json:
        print(to_json({"out": str(args.out), "checks": [c.__dict__ for c in checks]}))
    else:
        print(format_table(checks))
        print(f"wrote {Path(args.out) / 'equations.tex'} and {Path(args.out) / 'derivation.json'}")
    return 0 if all(c.passed for c in checks) else 1


def _limits(args: argparse.Namespace) -> int:
    from capsule.limits import characteristic_limits

    result = characteristic_limits(args.mu, args.beta, args.omega)
    if args.json:
        print(to_json(result))
    else:
        for name, value in result.items():
            print(f"{name:>16}: {value}")
    return 0


def _add_builtin_commands(sub: argparse._SubParsersAction) -> None:
    derive = sub.add_parser("derive", help="regenerate the derivation artifacts and check them")
    derive.add_argument("--out", default="derivation-out", help="output folder")
    derive.add_argument("--json", action="store_true", help="print the checks as JSON")
    derive.set_defaults(handler=_derive)

    limits = sub.add_parser(
        "limits", help="characteristic speeds Omega1, Omega2, Omegamax (Eqs. 11-12)"
    )
    limits.add_argument("--mu", type=float, required=True, help="friction coefficient, >= 0")
    limits.add_argument("--beta", type=float, required=True, help="mass ratio m/M, > 0")
    limits.add_argument(
        "--omega", type=float, help="rotor speed Omega > 0: adds beta1, beta2, beta_max"
    )
    limits.add_argument("--json", action="store_true", help="print one JSON object")
    limits.set_defaults(handler=_limits)


Registrar = Callable[[argparse._SubParsersAction], None]
_REGISTRARS: list[Registrar] = [_add_builtin_commands]


def register(registrar: Registrar) -> Registrar:
    """Add a function that adds subcommands (used by modules of this package)."""
    _REGISTRARS.append(registrar)
    return registrar


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="capsule",
        description="Inertially driven capsule robot: derivation, simulation, maps, optimal control, report.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for registrar in _REGISTRARS:
        registrar(sub)
    for entry in sorted(entry_points(group="capsule.commands"), key=lambda e: e.name):
        entry.load()(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    # Importing the command modules registers their subcommands.
    import capsule.commands  # noqa: F401

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except (ParameterError, CommandError, ValueError, FileNotFoundError) as error:
        print(f"capsule {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"capsule {args.command}: interrupted", file=sys.stderr)
        return 130
