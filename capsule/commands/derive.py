"""``capsule derive``: regenerate the derivation artifacts and print the check table."""

from __future__ import annotations

import argparse
from pathlib import Path

from capsule.cli import to_json


def register(sub: argparse._SubParsersAction) -> None:
    derive = sub.add_parser("derive", help="regenerate the derivation artifacts and check them")
    derive.add_argument("--out", default="derivation-out", help="output folder")
    derive.add_argument("--json", action="store_true", help="print the checks as JSON")
    derive.set_defaults(handler=_derive)


def _derive(args: argparse.Namespace) -> int:
    from capsule.provenance import provenance
    from derivation.artifacts import write_artifacts
    from derivation.checks import format_table

    checks = write_artifacts(Path(args.out), provenance())
    if args.json:
        print(to_json({"out": str(args.out), "checks": [c.__dict__ for c in checks]}))
    else:
        print(format_table(checks))
        print(f"wrote {Path(args.out) / 'equations.tex'} and {Path(args.out) / 'derivation.json'}")
    return 0 if all(c.passed for c in checks) else 1
