"""Build the PDF report: run the sections, write figures and data beside it, compile Typst.

``build_report("report.pdf")`` writes

* ``report.pdf`` — the report (deterministic: identical inputs give identical bytes);
* ``report_files/`` — the figures (vector PDF), the maps' NetCDF, the Typst source, and
  the marker file ``.capsule-report``: the folder is built aside (``.report_files.*``)
  and moved into place at the end, replacing only a folder that holds the marker, so an
  interrupted build leaves the previous report as it was and a folder of the user's is
  never deleted;
* ``report.json`` — every table number by section, the figure list, the paper-item
  index, and the machine-dependent facts kept out of the PDF (run times per section).

Sections are built in the order the PDF prints them. Progress goes to stderr: a line as
each section starts and ends and as each background job ends (by its name), and, after
``HEARTBEAT_S`` seconds without one, a line naming what the build is doing and waiting for.

Ctrl-C or SIGTERM stops the build: the background workers are ended and the staging
folder removed (the command line exits 130 or 143). The worker server and its workers die
with the build's process even after a SIGKILL, and a later build of the same report
removes the staging folders such a build left (their names hold its process id).
"""

from __future__ import annotations

import glob
import io
import json
import math
import os
import re
import shutil
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import typst

from capsule.outputs import atomic_output, check_output_path
from reports import document, markup
from reports.cache import ResultCache
from reports.contents import default_sections
from reports.sections import (
    BuildContext,
    Section,
    SectionBuilder,
    exact_simulation_defaults,
)
from reports.sections import provenance as provenance_section

TITLE = "Inertial forces and friction in propulsion of a rigid body"
SUBTITLE = (
    "A reproduction of Starosta & Fritzkowski, Appl. Sci. 2025, 15, 517, with exact "
    "stick-slip, full parameter maps and optimal rotor-speed profiles"
)

# The paper's figures and tables, in order, for the index at the end of the report
# (descriptions are Typst markup).
PAPER_ITEMS = (
    ("Fig. 1", "the box with two internal masses (schematic)"),
    ("Fig. 2", "configurations of the internal masses (schematic)"),
    ("Fig. 3", "propelling force and maximum friction against $alpha$"),
    ("Fig. 4", "characteristic speeds against $mu$: the working region"),
    ("Fig. 5", 'forces at $Omega_1$, $Omega_2$, $Omega_"max"$ and $Omega = 1.3$'),
    ("Fig. 6", "friction characteristics, smoothed"),
    ("Fig. 7", "time histories of $X$ and $V$ for several $Omega$ (Coulomb)"),
    ("Fig. 8", "phase portraits of the cases of the paper's Table 1"),
    ("Fig. 9", "maps of $X_p$ and $V_p$, Coulomb"),
    ("Fig. 10", "time histories for modified $Omega$ or $beta$ (Coulomb)"),
    ("Fig. 11", "maps of $X_p$ and $V_p$, Stribeck $delta = 2$"),
    ("Fig. 12", "time histories, Stribeck"),
    ("Fig. 13", "$X_p$ and $V_p$ against $Omega$ for $delta = 0, 1, 2, 3$"),
    ("Table 1", "$X_p$ and $V_p$ at four speeds (Coulomb)"),
    ("Table 2", "parameter ranges of the maps"),
)


@dataclass
class BuildResult:
    """What a build wrote, and how each section fared."""

    pdf: Path
    files_dir: Path
    json_path: Path
    pages: int
    sections: dict[str, Section]
    status: dict[str, str]  # section key -> ok | failed
    run_times_s: dict[str, float] = field(default_factory=dict)

    @property
    def failed(self) -> list[str]:
        return [key for key, status in self.status.items() if status == "failed"]


def _stderr(message: str) -> None:
    from capsule.progress import is_quiet  # ``capsule --quiet`` / CAPSULE_QUIET silence it

    if not is_quiet():
        print(message, file=sys.stderr, flush=True)


def _section_identity(builder: SectionBuilder) -> tuple[str, str]:
    """Key and title: a section module's ``KEY``/``TITLE``, or the function's name."""
    module = sys.modules.get(getattr(builder, "__module__", ""))
    if getattr(builder, "__name__", "") == "build" and module is not None:
        key = getattr(module, "KEY", module.__name__.rsplit(".", 1)[-1])
        return key, getattr(module, "TITLE", key.replace("_", " ").capitalize())
    name = getattr(builder, "__name__", type(builder).__name__)
    return name, name.replace("_", " ").capitalize()


def _run_section(builder: SectionBuilder, ctx: BuildContext) -> tuple[Section, str]:
    key, title = _section_identity(builder)
    ctx.begin_section()
    try:
        section = builder(ctx)
    except Exception as error:  # a bug: show it in the PDF and fail the build's status
        traceback.print_exc(file=sys.stderr)
        message = f"{type(error).__name__}: {error}"
        body = f"#failed[this section raised an error][{markup.text(message)}]\n"
        section = Section(key, title, body, missing=[f"section failed: {message}"])
        return ctx.collect(section), "failed"
    section = ctx.collect(section)
    return section, ("partial" if section.missing else "ok")


def _index_markup(sections: Sequence[Section]) -> str:
    """The paper's figures and tables with where each appears (label and page)."""
    located: dict[str, str] = {}
    for section in sections:
        for item, label in section.paper_items.items():
            located.setdefault(item, label)
    rows = []
    for item, description in PAPER_ITEMS:
        label = located.get(item)
        if label is None:
            where = "not in this build"
            page = "–"
        else:
            where = f"@{label}"
            page = f"#page-of(<{label}>)"
        rows.append([item, description, where, page])
    extra = sorted(set(located) - {item for item, _ in PAPER_ITEMS})
    for item in extra:
        label = located[item]
        rows.append(
            [
                markup.text(item),
                "",
                f"@{label}",
                f"#page-of(<{label}>)",
            ]
        )
    return markup.table(
        ["paper", "content", "in this report", "page"], rows, align="(left, left, left, right)"
    )


def _json_ready(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if hasattr(value, "item") and callable(value.item):
        return _json_ready(value.item())
    if isinstance(value, Path):
        return value.as_posix()
    return value


def _count_pages(pdf: bytes) -> int:
    """Pages of a PDF: pypdf's page tree when pypdf is installed (the ``test`` extra).

    pypdf is not a run-time dependency; without it the page objects are counted in the
    bytes, which holds for Typst's output (its page dictionaries are not compressed into
    object streams) and is checked against pypdf by the tests.
    """
    try:
        import pypdf
    except ImportError:
        return _count_page_objects(pdf)
    return len(pypdf.PdfReader(io.BytesIO(pdf)).pages)


def _count_page_objects(pdf: bytes) -> int:
    """Dependency-free fallback of ``_count_pages``: ``/Type /Page`` dictionaries."""
    return len(re.findall(rb"/Type\s*/Page(?![a-zA-Z])", pdf))


def build_report(
    out: str | Path = "report.pdf",
    *,
    quick: bool = False,
    sections: Sequence[SectionBuilder] | None = None,
    log: Callable[[str], None] = _stderr,
    provenance: dict[str, Any] | None = None,
    cache: ResultCache | None = None,
) -> BuildResult:
    """Build the report at ``out`` (and ``<stem>_files/``, ``<stem>.json`` beside it).

    ``provenance`` (version, commit, libraries; default: collected now) is printed in the
    PDF; pass the same record to two builds to compare them across a commit in between.
    ``cache`` (``reports.cache.ResultCache``; default none: everything computed) keeps the
    background jobs' results for a later build of the same code, and reads them back.
    """
    start = time.perf_counter()
    out = Path(out).resolve()
    if out.suffix.lower() != ".pdf":
        raise ValueError(f"the report is a PDF: --out must end in .pdf, got {out.name}")
    check_output_path(out, "--out")
    files_dir = out.with_name(out.stem + "_files")
    _check_files_dir(files_dir)
    # Read before anything of this build exists: the checkout's state is the code's, not
    # that of the folders this build writes into it (a report built in a clean clone's
    # top folder is from a clean checkout).
    provenance = provenance or provenance_section.collect(own_paths=_own_paths(out, files_dir))
    _remove_stale_staging(files_dir, log)
    # Everything is built in a fresh folder beside the target and moved into place at the
    # end: an interrupted or failed build leaves the previous report as it was.
    staging = Path(
        tempfile.mkdtemp(
            prefix=_staging_prefix(files_dir, os.getpid()), suffix=".building", dir=out.parent
        )
    )
    umask = os.umask(0)
    os.umask(umask)
    staging.chmod(0o777 & ~umask)  # mkdtemp makes it private; the report folder is not
    try:
        (staging / FILES_MARKER).write_text(_marker_text(out), encoding="utf-8")
        builders = document_order(list(default_sections() if sections is None else sections))
        ctx = BuildContext(files_dir=staging, quick=quick, log=log, cache=cache)
        ctx.shared["provenance"] = provenance
        mode = "quick build (coarse grids)" if quick else "full build"
        log(f"[report] {mode}: {len(builders)} sections -> {out}")

        run_times: dict[str, float] = {}
        status: dict[str, str] = {}
        built: list[Section] = []
        finished = False
        heartbeat = _Heartbeat(log, ctx)
        ctx.log = heartbeat.log
        with heartbeat:
            try:
                _prefetch(builders, ctx)
                with exact_simulation_defaults():  # as in the background jobs
                    built = _build_sections(builders, ctx, run_times, status, heartbeat)
                finished = True
            except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (capsule.lifecycle.Terminated)
                ctx.log("[report] stopping: ending the background jobs, removing the staging")
                raise
            finally:
                ctx.shutdown(stop=not finished)
            heartbeat.now_building("compiling Typst")
            return _write_outputs(
                out, files_dir, staging, ctx, built, run_times, status, mode, start
            )
    finally:
        shutil.rmtree(staging, ignore_errors=True)  # gone already after a successful move


FILES_MARKER = ".capsule-report"
"""File in ``<stem>_files/`` saying the report made the folder (so a rebuild may replace it)."""


def _marker_text(out: Path) -> str:
    return (
        f"This folder was written by `capsule report --out {out.name}`; the next build of "
        "that report replaces it as a whole.\n"
    )


def _check_files_dir(files_dir: Path) -> None:
    """Refuse to replace a ``<stem>_files`` that an earlier report build did not make."""
    if not files_dir.exists() and not files_dir.is_symlink():
        return
    if files_dir.is_symlink() or not files_dir.is_dir() or not (files_dir / FILES_MARKER).is_file():
        raise ValueError(
            f"--out: {files_dir} exists and was not made by capsule report (no {FILES_MARKER} "
            "in it); the report replaces that folder, so move it away or choose another --out"
        )


def _own_paths(out: Path, files_dir: Path) -> tuple[Path, ...]:
    """What a build of ``out`` writes: the PDF, the JSON, the files folder and the hidden
    folders and files it makes beside them while it runs."""
    return (
        out,
        out.with_suffix(".json"),
        files_dir,
        out.parent / f".{files_dir.name}.*",
        out.parent / f".{out.name}.*",
        out.parent / f".{out.with_suffix('.json').name}.*",
    )


def _staging_prefix(files_dir: Path, pid: int) -> str:
    """Name prefix of the hidden folders a build makes beside ``files_dir``: the building
    process's id in it, so that a later build can tell a dead build's folder."""
    return f".{files_dir.name}.{pid}."


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # it exists (another user's process)
        return True
    return True


def _remove_stale_staging(files_dir: Path, log: Callable[[str], None]) -> None:
    """Remove the staging (``.building``) and replaced (``.old``) folders of ``files_dir``
    left by a build whose process is gone (SIGKILL, a power cut).

    Only folders named by ``_staging_prefix`` whose process no longer exists, and that are
    empty or hold the report's marker file, are removed: those of a running build stay.
    """
    prefix = f".{files_dir.name}."
    try:
        candidates = list(files_dir.parent.glob(f"{glob.escape(prefix)}*"))
    except OSError:
        return
    for folder in candidates:
        rest = folder.name[len(prefix) :]
        pid, _, tail = rest.partition(".")
        if not (pid.isdigit() and tail.endswith((".building", ".old"))):
            continue
        if _process_alive(int(pid)) or folder.is_symlink() or not folder.is_dir():
            continue
        try:
            owned = (folder / FILES_MARKER).is_file() or not any(folder.iterdir())
        except OSError:
            continue
        if owned:
            shutil.rmtree(folder, ignore_errors=True)
            log(f"[report] removed {folder.name}, left by a build that was killed")


def _move_into_place(staging: Path, files_dir: Path) -> None:
    """Put the built folder at ``files_dir``, replacing an earlier build's folder."""
    _check_files_dir(files_dir)  # again: the folder may have changed during the build
    if not files_dir.exists():
        os.rename(staging, files_dir)
        return
    previous = Path(
        tempfile.mkdtemp(
            prefix=_staging_prefix(files_dir, os.getpid()), suffix=".old", dir=files_dir.parent
        )
    )
    os.rename(files_dir, previous)  # onto the empty temporary folder
    os.rename(staging, files_dir)
    shutil.rmtree(previous, ignore_errors=True)


def _prefetch(builders: Sequence[SectionBuilder], ctx: BuildContext) -> None:
    """Let sections start their background jobs before the first section is built."""
    for builder in builders:
        module = sys.modules.get(getattr(builder, "__module__", ""))
        hook = getattr(module, "prefetch", None) if builder.__name__ == "build" else None
        if callable(hook):
            try:
                hook(ctx)
            except Exception:  # the section fails again, and is marked, when it is built
                traceback.print_exc(file=sys.stderr)


def _build_sections(
    builders: Sequence[SectionBuilder],
    ctx: BuildContext,
    run_times: dict[str, float],
    status: dict[str, str],
    heartbeat: _Heartbeat,
) -> list[Section]:
    """Build the sections one after the other in the order they are printed in the PDF
    (``document_order``), logging each as it starts and ends."""
    log = ctx.log
    built: list[Section] = []
    for number, builder in enumerate(builders, 1):
        key, _ = _section_identity(builder)
        heartbeat.now_building(f"{number}/{len(builders)} {key}")
        log(f"[report] {number}/{len(builders)} {key} ...")
        section_start, cpu_start = time.perf_counter(), time.process_time()
        section, state = _run_section(builder, ctx)
        if section.key in ctx.results:
            raise ValueError(f"two sections have the key {section.key!r}")
        ctx.results[section.key] = section
        built.append(section)
        run_times[section.key] = round(time.perf_counter() - section_start, 3)
        ctx.shared.setdefault("cpu_times", {})[section.key] = round(
            time.process_time() - cpu_start, 3
        )
        status[section.key] = state
        gaps = f", {len(section.missing)} missing" if section.missing else ""
        log(
            f"[report] {number}/{len(builders)} {section.key}: {state}{gaps} "
            f"({run_times[section.key]:.1f} s)"
        )
        for gap in section.missing:
            log(f"[report]     missing: {gap}")
    return built


def document_order(builders: Sequence[SectionBuilder]) -> list[SectionBuilder]:
    """``builders`` in the order their sections appear in the PDF: by part (model,
    reproduction, new results, appendix; ``reports.document.PARTS``), and within a part
    in the given order. The default sections are in that order already."""
    ranks = {part: rank for rank, (part, _, _) in enumerate(document.PARTS)}
    ranks["appendix"] = len(ranks)

    def rank(index: int) -> tuple[int, int]:
        key, _ = _section_identity(builders[index])
        return ranks.get(document.part_of(key), ranks["new"]), index

    return [builders[i] for i in sorted(range(len(builders)), key=rank)]


HEARTBEAT_S = 8.0
"""Longest stretch without a progress line: after it the build says what it is doing."""


class _Heartbeat:
    """A progress line whenever the build has printed nothing for ``HEARTBEAT_S`` seconds:
    the section being built, the background job it waits for and the jobs still running,
    each by its own name."""

    def __init__(self, log: Callable[[str], None], ctx: BuildContext) -> None:
        self._log, self._ctx = log, ctx
        self._last = time.monotonic()
        self._what = "starting"
        self._since = self._last
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def log(self, message: str) -> None:
        with self._lock:
            self._last = time.monotonic()
        self._log(message)

    def now_building(self, what: str) -> None:
        with self._lock:
            self._what, self._since = what, time.monotonic()

    def __enter__(self) -> _Heartbeat:
        self._thread = threading.Thread(target=self._run, name="report-heartbeat", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()

    def _run(self) -> None:
        while not self._stop.wait(0.5):
            with self._lock:
                now = time.monotonic()
                if now - self._last < HEARTBEAT_S:
                    continue
                what, since = self._what, self._since
            self.log(self._line(what, now - since))

    def _line(self, what: str, elapsed: float) -> str:
        waiting = self._ctx.waiting_for
        running = [key for key in self._ctx.running_jobs() if key != waiting]
        line = f"[report] {what}: " + (f"waiting for {waiting}" if waiting else "working")
        line += f" ({elapsed:.0f} s)"
        if running:
            line += "; running: " + ", ".join(running)
        return line


def _write_outputs(
    out: Path,
    files_dir: Path,
    staging: Path,
    ctx: BuildContext,
    built: list[Section],
    run_times: dict[str, float],
    status: dict[str, str],
    mode: str,
    start: float,
) -> BuildResult:
    log = ctx.log
    quick = ctx.quick
    provenance = ctx.shared.get("provenance", {})
    source = document.document_markup(
        built,
        provenance,
        title=TITLE,
        subtitle=SUBTITLE,
        mode=mode,
        paper_index=_index_markup(built),
    )

    (staging / "report.typ").write_text(source, encoding="utf-8")
    template = resources.files("reports").joinpath("template.typ").read_text(encoding="utf-8")
    (staging / "template.typ").write_text(template, encoding="utf-8")
    (staging / document.BIBLIOGRAPHY_FILE).write_text(document.BIBLIOGRAPHY, encoding="utf-8")
    log("[report] compiling Typst ...")
    compile_start = time.perf_counter()
    pdf, warnings = typst.compile_with_warnings(
        str(staging / "report.typ"), root=str(staging), ignore_system_fonts=True
    )
    for warning in warnings:
        log(f"[report]     typst warning: {warning}")
    run_times["typst_compile"] = round(time.perf_counter() - compile_start, 3)
    pages = _count_pages(pdf)
    run_times["total"] = round(time.perf_counter() - start, 3)
    ctx.shared.setdefault("cpu_times", {})["main_process"] = round(time.process_time(), 3)

    json_path = out.with_suffix(".json")
    record = {
        "report": out.name,
        "files_dir": files_dir.name,
        "mode": "quick" if quick else "full",
        "pages": pages,
        "provenance": provenance,
        "status": status,
        "sections": {
            s.key: {
                "title": s.title,
                "status": status[s.key],
                "numbers": s.numbers,
                "figures": [
                    {"file": f.path.as_posix(), "label": f.label, "paper_item": f.paper_item}
                    for f in s.figures
                ],
                "missing": s.missing,
                "paper_items": s.paper_items,
            }
            for s in built
        },
        "paper_index": {
            item: next((s.paper_items[item] for s in built if item in s.paper_items), None)
            for item, _ in PAPER_ITEMS
        },
        "typst_warnings": [str(w) for w in warnings],
        "run_times_s": run_times,
        "cpu_times_s": ctx.shared.get("cpu_times", {}),
        "background_jobs_s": ctx.job_times,
        "machine": provenance_section.machine(),
    }
    text = json.dumps(_json_ready(record), indent=2, allow_nan=False) + "\n"
    with atomic_output(out) as pdf_file, atomic_output(json_path) as json_file:
        pdf_file.write_bytes(pdf)
        json_file.write_text(text, encoding="utf-8")
        _move_into_place(staging, files_dir)
    log(
        f"[report] wrote {out} ({pages} pages), {json_path.name}, {files_dir.name}/ "
        f"in {run_times['total']:.1f} s"
    )
    return BuildResult(out, files_dir, json_path, pages, ctx.results, status, run_times)
