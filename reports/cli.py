"""``capsule report``: build the PDF report (contributed through the ``capsule.commands`` entry point)."""

from __future__ import annotations

import argparse
import json
import sys


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``capsule report`` to the ``capsule`` parser."""
    parser = sub.add_parser(
        "report",
        help="build the PDF report (reproduction of the paper and new results)",
        description=(
            "Build the PDF report. Beside OUT it writes OUT_files/ (figures as vector PDF, "
            "the maps' NetCDF, the Typst source) and OUT.json (every table number, run "
            "times). Progress goes to stderr."
        ),
    )
    parser.add_argument(
        "--out",
        default="report.pdf",
        help="the PDF to write (default report.pdf), with STEM.json and STEM_files/ beside it; "
        "the build happens in a new folder that replaces STEM_files/ at the end, and only a "
        "STEM_files/ holding the report's marker file (.capsule-report) is ever replaced",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="the same sections on coarse grids with fewer stages (for tests and a first look)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print a JSON summary of the build on stdout"
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from capsule.cli import to_json
    from reports.build import build_report

    result = build_report(args.out, quick=args.quick)
    if args.json:
        record = json.loads(result.json_path.read_text())
        summary = {
            "pdf": str(result.pdf),
            "json": str(result.json_path),
            "files_dir": str(result.files_dir),
            "pages": result.pages,
            "status": result.status,
            "missing": {k: v["missing"] for k, v in record["sections"].items() if v["missing"]},
            "run_times_s": result.run_times_s,
        }
        print(to_json(summary))
    if result.failed:
        print(
            f"capsule report: {len(result.failed)} section(s) failed: {', '.join(result.failed)}"
            " (see the messages above; the PDF marks them)",
            file=sys.stderr,
        )
        return 1
    return 0
