"""``capsule report``: build the PDF report (contributed through the ``capsule.commands`` entry point)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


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
        "STEM_files/ holding the report's marker file (.capsule-report) and a STEM.json "
        "written by a report are ever replaced",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="the same sections on coarse grids with fewer stages (for tests and a first look)",
    )
    parser.add_argument(
        "--recompute",
        action="store_true",
        help="compute every background job (OCP searches, robust solve, Pareto front, exact "
        "cubes) again instead of reusing the results an earlier build of the same code "
        "stored in ~/.cache/capsule/report (or $XDG_CACHE_HOME/capsule/report)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print a JSON summary of the build on stdout"
    )
    parser.set_defaults(handler=run)


REPORT_JSON_KEYS = ("report", "files_dir", "sections", "paper_index")
"""Keys every ``STEM.json`` of ``reports.build`` holds: how a build knows its own JSON."""


def check_report_paths(out: str) -> Path:
    """Refuse, before the build, an ``--out`` whose derived files cannot be written.

    ``STEM.json`` beside the PDF must not be a directory, and an existing one must be a
    report's own JSON (all of ``REPORT_JSON_KEYS``): a user's file of that name is never
    replaced. ``STEM_files/`` is checked by ``reports.build`` before it computes.
    Returns the PDF's path (``~`` expanded, absolute).
    """
    from capsule.outputs import OutputPathError, check_output_path, derived_path

    pdf = check_output_path(out, "--out", suffixes=(".pdf",)).resolve()
    json_path = derived_path(pdf, ".json", "--out")
    if not (json_path.exists() or json_path.is_symlink()):
        return pdf
    try:
        record = json.loads(json_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        record = None
    if not (isinstance(record, dict) and all(key in record for key in REPORT_JSON_KEYS)):
        raise OutputPathError(
            f"--out {out}: {json_path} exists and was not written by capsule report "
            "(not a report JSON); move it or choose another --out"
        )
    return pdf


def run(args: argparse.Namespace) -> int:
    from capsule.cli import to_json
    from reports.build import build_report

    pdf = check_report_paths(args.out)  # before STEM_files/ is touched or anything computed
    from reports.cache import ResultCache, default_folder

    folder = default_folder()
    cache = ResultCache(folder, read=not args.recompute) if folder is not None else None
    result = build_report(pdf, quick=args.quick, cache=cache)
    if args.json:
        print(to_json(json_summary(result)))
    if result.failed:
        print(
            f"capsule report: {len(result.failed)} section(s) failed: {', '.join(result.failed)}"
            " (see the messages above; the PDF marks them)",
            file=sys.stderr,
        )
        return 1
    return 0


def json_summary(result) -> dict[str, object]:
    """The ``--json`` summary of a build (a ``reports.build.BuildResult``).

    The toolkit's status convention: ``status`` 0 when every section was built, -1 when
    some failed (``section_status`` gives ``ok`` or ``failed`` by section); ``success``
    is ``status == 0``; ``message`` names the failed sections; ``merit_valid``: every
    number of the report comes from a section that was built.
    """
    record = json.loads(result.json_path.read_text())
    failed = result.failed
    status = -1 if failed else 0
    return {
        "success": status == 0,
        "status": status,
        "message": f"sections failed: {', '.join(failed)}" if failed else "success",
        "merit_valid": status == 0,
        "pdf": str(result.pdf),
        "json": str(result.json_path),
        "files_dir": str(result.files_dir),
        "pages": result.pages,
        "section_status": result.status,
        "missing": {k: v["missing"] for k, v in record["sections"].items() if v["missing"]},
        "run_times_s": result.run_times_s,
    }
