"""The ``capsule`` command line: ``capsule SUBCOMMAND ...`` or ``python -m capsule``.

Subcommands of this package live in ``capsule.commands``; packages above ``capsule`` in the
import direction (``ocp``, ``reports``) contribute theirs through the
``capsule.commands`` entry-point group, so ``capsule`` never imports them.
Every subcommand that computes something has ``--json``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points
from typing import Any

from capsule.commands import register_all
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="capsule",
        description="Inertially driven capsule robot: derivation, simulation, maps, optimal control, report.",
    )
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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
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
