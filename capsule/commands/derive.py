"""``capsule derive``: regenerate the derivation artifacts and print the check table."""

from __future__ import annotations

import argparse

from capsule.cli import to_json


def register(sub: argparse._SubParsersAction) -> None:
    derive = sub.add_parser("derive", help="regenerate the derivation artifacts and check them")
    derive.add_argument("--out", default="derivation-out", help="output folder")
    derive.add_argument("--json", action="store_true", help="print the checks as JSON")
    derive.set_defaults(handler=_derive)


ARTIFACTS = ("equations.tex", "derivation.json")
"""The files ``derivation.artifacts.write_artifacts`` writes in the folder."""


def _derive(args: argparse.Namespace) -> int:
    from capsule.outputs import check_output_folder, check_output_path
    from capsule.provenance import provenance
    from derivation.artifacts import write_artifacts
    from derivation.checks import format_table

    # Before the derivation: a file in place of the folder, an immutable or read-only
    # folder, or a folder in place of one of the files is one line, not a traceback.
    folder = check_output_folder(args.out, "--out")
    for name in ARTIFACTS:
        check_output_path(folder / name, "--out")
    checks = write_artifacts(folder, provenance())
    if args.json:
        print(to_json({"out": str(folder), "checks": [c.__dict__ for c in checks]}))
    else:
        print(format_table([_six_digits(c) for c in checks]))
        print(f"wrote {folder / 'equations.tex'} and {folder / 'derivation.json'}")
    return 0 if all(c.passed for c in checks) else 1


def _six_digits(check):
    """A check whose derived value, when a number, shows 6 significant digits (text output;
    ``--json`` and the files keep every digit)."""
    from dataclasses import replace

    from capsule.results import number

    try:
        value = float(check.derived)
    except ValueError:
        return check
    return replace(check, derived=number(value))
