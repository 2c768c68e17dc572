"""The report's section API: a section is a function ``build(ctx) -> Section``.

A section computes what it shows, saves its figures through ``ctx.figure(...)`` (vector
PDF files beside the report, deterministic, by ``capsule.figures.save_figure``), and
returns Typst markup plus the numbers of its tables (written to the JSON beside the PDF).
A section imports what it uses: a missing function is an ``ImportError``, and a section
that raises is marked failed in the PDF and fails the build's status, never a made-up
number.

A custom section (see ``examples/custom_report_section.py``)::

    from reports.sections import BuildContext, Section

    def my_section(ctx: BuildContext) -> Section:
        fig, ax = plt.subplots()
        ...
        markup = ctx.figure(fig, "my-figure", caption="What it shows, with parameters")
        return Section("mine", "My section", markup, numbers={"answer": 42})

    from reports.contents import default_sections

    build_report("report.pdf", sections=[*default_sections(), my_section])
"""

from __future__ import annotations

import contextlib
import multiprocessing
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.figure
import matplotlib.pyplot as plt

from reports import markup

# Deterministic vector figures: no dates, fixed SVG ids, a fixed embedded font (PDF
# Type 42 subset of matplotlib's bundled DejaVu Sans), no system fonts looked up.
FIGURE_RC = {
    "svg.hashsalt": "capsule-report",
    "pdf.fonttype": 42,
    "font.family": "DejaVu Sans",
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "figure.dpi": 100,
    "savefig.dpi": 100,
    "path.simplify": False,
}
matplotlib.rcParams.update(FIGURE_RC)


@dataclass(frozen=True)
class FigureFile:
    """A figure written beside the report."""

    name: str  # file stem, unique in the report
    path: Path  # relative to the files directory
    caption: str  # Typst markup
    label: str  # Typst label, "fig-<name>"
    paper_item: str | None = None  # e.g. "Fig. 3" if it regenerates a paper figure


@dataclass
class Section:
    """What a section returns: markup for the PDF, numbers for the JSON.

    Attributes:
        key: identifier (the JSON key and the Typst label ``sec-<key>``).
        title: the section heading.
        markup: Typst markup of the body (the heading is added by the build).
        numbers: JSON-able numbers of the section's tables (table values, settings).
        figures: files written by ``ctx.figure`` (filled in by the build if empty).
        missing: why the section failed, one line each (filled in by the build).
        paper_items: ``{"Table 1": "tab-table1", ...}`` paper items shown, by label.
        appendix: Typst markup for the appendix (how a result was computed: solver
            counts, searches), printed there under the section's title; empty for none.
    """

    key: str
    title: str
    markup: str
    numbers: dict[str, Any] = field(default_factory=dict)
    figures: list[FigureFile] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    paper_items: dict[str, str] = field(default_factory=dict)
    appendix: str = ""


@dataclass
class BuildContext:
    """What a section may use: output folder, build mode, earlier sections' results.

    Attributes:
        files_dir: folder beside the PDF for figures and data (absolute).
        quick: coarse grids and fewer stages (tests, ``--quick``).
        results: ``Section`` objects of the sections built so far, by key.
        shared: objects sections hand each other (e.g. the maps' dataset), by name.
        log: progress printer (stderr).
    """

    files_dir: Path
    quick: bool = False
    results: dict[str, Section] = field(default_factory=dict)
    shared: dict[str, Any] = field(default_factory=dict)
    log: Callable[[str], None] = print
    _executors: dict[str, Executor] = field(default_factory=dict)
    _jobs: dict[str, Future] = field(default_factory=dict)
    _lanes: dict[str, str] = field(default_factory=dict)
    _starter: Any = None
    _closing: bool = False
    _lane_jobs: dict[str, list[str]] = field(default_factory=dict)
    _finished: set[str] = field(default_factory=set)
    waiting_for: str | None = None  # the background job the build waits for now
    _executors_lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    job_times: dict[str, dict[str, Any]] = field(default_factory=dict)
    _figures: list[FigureFile] = field(default_factory=list)
    _paper_items: dict[str, str] = field(default_factory=dict)
    cache: Any = None  # a reports.cache.ResultCache: finished jobs of the same code, reused

    def submit(
        self,
        key: str,
        function: Callable[..., Any],
        *args: Any,
        lane: str = "default",
        reusable: bool = True,
        **kwargs: Any,
    ) -> None:
        """Start ``function(*args, **kwargs)`` in a background worker process.

        Sections start their heavy computations here from a ``prefetch(ctx)`` hook (the
        build calls every section's hook before building the first section), so they
        run on the other core while the sections build. Each ``lane`` is one worker
        process running its jobs in order (jobs sharing compiled kernels share a lane).
        ``function`` must be a module-level function and its result picklable (a
        matplotlib Figure is). Returns at once: the workers are started by a thread of
        this process (the first waits for the worker server to load ``reports.workers``),
        in the order the jobs were submitted. With a ``cache`` (``reports.cache``) the
        result of a ``reusable`` job is stored, and read back by a later build of the same
        code instead of computing it; a job that writes files (its result alone does not
        replay it) is ``reusable=False``.
        """
        if key in self._jobs:
            raise ValueError(f"background job {key!r} submitted twice")
        job: Future = Future()
        self._jobs[key] = job
        self._lanes[key] = lane
        self._lane_jobs.setdefault(lane, []).append(key)
        use_cache = self.cache is not None and reusable
        entry = self.cache.key(key, function, args, kwargs) if use_cache else None
        found, stored = self.cache.load(entry) if use_cache else (False, None)
        if found:
            self._finished.add(key)
            job.set_running_or_notify_cancel()
            job.set_result((stored, {"reused": True, "wall_s": 0.0, "cpu_s": 0.0}))
            self.log(f"[report]     background {key}: reused (a finished job of this code)")
            return
        if self._starter is None:
            from concurrent.futures import ThreadPoolExecutor

            _start_worker_server()
            self._starter = ThreadPoolExecutor(1, thread_name_prefix="report-jobs")
        self._starter.submit(self._start, job, key, lane, function, args, kwargs, entry)

    def running_jobs(self) -> list[str]:
        """The background jobs running now: the first unfinished job of each lane."""
        running = []
        for keys in list(self._lane_jobs.values()):
            first = next((key for key in keys if key not in self._finished), None)
            if first is not None:
                running.append(first)
        return running

    def _start(
        self,
        job: Future,
        key: str,
        lane: str,
        function: Callable[..., Any],
        args: tuple[Any, ...],
        kwargs: dict[str, Any],
        entry: str | None = None,
    ) -> None:
        """Hand ``job`` to its lane's worker (on the starter thread); ``job`` takes its
        result, which is stored in the cache under ``entry``."""
        if not job.set_running_or_notify_cancel():
            return  # cancelled by shutdown before it was started
        try:
            with self._executors_lock:
                if self._closing:  # the build stopped before this job's worker was started
                    raise RuntimeError("background job not started: the build stopped")
                if lane not in self._executors:
                    self._executors[lane] = ProcessPoolExecutor(
                        max_workers=1, mp_context=_worker_context(), initializer=_worker_start
                    )
                running = self._executors[lane].submit(_timed, function, *args, **kwargs)
        except BaseException as error:
            job.set_exception(error)
            return

        def forward(done: Future) -> None:
            self._finished.add(key)
            if done.cancelled():
                job.set_exception(RuntimeError("background job cancelled at shutdown"))
            elif done.exception() is not None:
                if not self._closing:
                    self.log(f"[report]     background {key}: failed")
                job.set_exception(done.exception())
            else:
                wall = done.result()[1]["wall_s"]
                self.log(f"[report]     background {key}: done ({wall:.1f} s in its worker)")
                if self.cache is not None and entry is not None:
                    self.cache.store(entry, done.result()[0])
                job.set_result(done.result())

        running.add_done_callback(forward)

    def result(
        self, key: str, function: Callable[..., Any] | None = None, *args: Any, **kwargs: Any
    ) -> Any:
        """The result of background job ``key``; runs ``function`` here if never submitted."""
        job = self._jobs.pop(key, None)
        if job is None:
            if function is None:
                raise KeyError(f"no background job {key!r}")
            return function(*args, **kwargs)
        self.waiting_for = None if job.done() else key
        try:
            result, times = job.result()
        finally:
            self.waiting_for = None
        self.job_times[key] = {"lane": self._lanes.get(key), **times}
        return result

    def shutdown(self, *, stop: bool = False) -> None:
        """Stop the background workers (cancelling jobs nobody collected).

        ``stop=False`` (a finished build): a job still running is waited for. ``stop=True``
        (an interrupted or failed build: Ctrl-C, SIGTERM, an error): no job is started any
        more and the running ones are ended; each worker gets SIGTERM (a
        ``capsule.lifecycle.Terminated`` in the job, so that a solver's own worker pool is
        stopped too) and ``WORKER_STOP_GRACE_S`` seconds, then SIGKILL.
        """
        with self._executors_lock:
            self._closing = stop or self._closing
        for job in self._jobs.values():
            job.cancel()
        self._jobs.clear()
        if self._starter is not None:
            # Jobs not handed to a worker yet are dropped; the one being handed over (it
            # may wait for the worker server to load) finishes, so every lane is known.
            self._starter.shutdown(wait=True, cancel_futures=stop)
            self._starter = None
        if stop:
            _stop_workers(self._executors.values())
        for executor in self._executors.values():
            executor.shutdown(wait=True, cancel_futures=True)
        self._executors.clear()

    def simulate(self, simulate: Callable[..., Any], params: Any, **kwargs: Any) -> Any:
        """``simulate(params, **kwargs)``, computed once per build for equal arguments.

        Sections ask for the same runs (Table 1's rows, their labelled speeds, the
        eta-convergence point at Omega = 1.3); the result objects are only read.
        """
        key = (getattr(simulate, "__module__", ""), getattr(simulate, "__qualname__", ""))
        key += (params, tuple(sorted(kwargs.items())))
        cache = self.shared.setdefault("simulations", {})
        if key not in cache:
            cache[key] = simulate(params, **kwargs)
        return cache[key]

    def measure(self, simulate: Callable[..., Any], params: Any, **kwargs: Any) -> Any:
        """``self.simulate(simulate, params, **kwargs)``, except that a run kept to its
        measures (``solver="smoothed"`` or ``"exact"``, ``record=False``, at most ``k``
        besides) is ``kernel_measures``: the sections' tables ask for dozens of those."""
        if (
            kwargs.get("solver") in ("smoothed", "exact")
            and kwargs.get("record", True) is False
            and set(kwargs) <= {"solver", "record", "k"}
        ):
            return self.kernel_measures(
                simulate, params, solver=kwargs["solver"], k=int(kwargs.get("k", 5))
            )
        return self.simulate(simulate, params, **kwargs)

    def kernel_measures(
        self, simulate: Callable[..., Any], params: Any, *, solver: str, k: int
    ) -> Any:
        """Per-period measures of the smoothed or the exact method, computed once per build.

        The compiled map kernel (``capsule.kernels``: Radau IIA of order 5 on Eqs. 14-15;
        exact stick-slip with closed-form Coulomb arcs and compiled DOP853 arcs otherwise)
        instead of the simulator (LSODA; SciPy-integrated slip arcs): much faster per run
        (both timed per point by ``benchmarks/bench_sweep.py``), and the same ``Xp``,
        ``Vp`` on the report's cases to about 1e-9 (smoothed) and 1e-11 (exact; tested),
        far below the printed digits. Anything else read from the result (a time history,
        the period boundaries) comes from ``simulate`` itself, run on first access. A
        point the kernel cannot measure (lift-off, failure) goes to the simulator, whose
        result says why.
        """
        key = (params, solver, k)
        cache = self.shared.setdefault("kernel_measures", {})
        if key not in cache:
            cache[key] = _kernel_measures(self, simulate, params, solver, k)
        return cache[key]

    def begin_section(self) -> None:
        self._figures, self._paper_items = [], {}

    def figure(
        self,
        fig: matplotlib.figure.Figure,
        name: str,
        caption: str | None = None,
        *,
        paper_item: str | None = None,
        width: str = "100%",
    ) -> str:
        """Save ``fig`` as ``figures/<name>.pdf`` (deterministic), close it, return markup.

        ``caption`` is Typst markup and should state the parameters that made the figure;
        ``None`` takes the caption the figure carries (``capsule.figures.caption_of``).
        ``paper_item`` ("Fig. 3") records that it regenerates a figure of the paper.
        """
        if caption is None:
            from capsule.outputs import caption_of

            caption = markup.caption_symbols(caption_of(fig))
        self._check_figure_name(name)
        save_figure(fig, self.files_dir / figure_path(name), quick=self.quick)
        return self.saved_figure(name, caption, paper_item=paper_item, width=width)

    def saved_figure(
        self, name: str, caption: str, *, paper_item: str | None = None, width: str = "100%"
    ) -> str:
        """``figure`` for ``figures/<name>.pdf`` already written by ``save_figure`` (in a
        background worker): records it and returns its markup."""
        self._check_figure_name(name)
        relative = figure_path(name)
        if not (self.files_dir / relative).is_file():
            raise FileNotFoundError(f"figure {name!r} was not written to {relative}")
        label = f"fig-{name}"
        self._figures.append(FigureFile(name, relative, caption, label, paper_item))
        if paper_item:
            self._paper_items[paper_item] = label
        return (
            f"#figure([#image({markup.string(relative.as_posix())}, width: {width})"
            f"{page_marker(label)}], caption: [{caption}]) <{label}>\n"
        )

    def figure_row(
        self,
        figures: Sequence[tuple[matplotlib.figure.Figure, str]],
        caption: str,
        *,
        width: str = "100%",
    ) -> str:
        """Related figures side by side in one numbered figure, panels (a), (b), ...

        Each ``(fig, name)`` is saved as ``figures/<name>.pdf`` like ``figure``; the
        caption (Typst markup) describes the panels by their letters. The figure's label
        is the first name's, ``fig-<name>``; every file is listed under it.
        """
        if not figures:
            raise ValueError("figure_row needs at least one figure")
        label = f"fig-{figures[0][1]}"
        cells = []
        for index, (fig, name) in enumerate(figures):
            self._check_figure_name(name)
            relative = figure_path(name)
            save_figure(fig, self.files_dir / relative, quick=self.quick)
            self._figures.append(FigureFile(name, relative, caption, label))
            letter = "abcdefghijklmnopqrstuvwxyz"[index]
            cells.append(
                f"[#image({markup.string(relative.as_posix())}, width: 100%)"
                f"{page_marker(label) if index == 0 else ''}"
                f" #v(-0.3em) #text(size: 0.9em)[({letter})]]"
            )
        grid = (
            f"block(width: {width}, grid(columns: {len(cells)}, column-gutter: 1em,"
            f" align: center + top, {', '.join(cells)}))"
        )
        return f"#figure({grid}, caption: [{caption}]) <{label}>\n"

    def _check_figure_name(self, name: str) -> None:
        if any(f.name == name for f in self._figures):
            raise ValueError(f"figure name {name!r} used twice")

    def paper_item(self, item: str, label: str) -> None:
        """Record that the element labelled ``label`` reproduces ``item`` of the paper."""
        self._paper_items[item] = label

    def collect(self, section: Section) -> Section:
        """Attach the figures and paper items recorded while building ``section``."""
        section.figures = section.figures or list(self._figures)
        section.paper_items = {**self._paper_items, **section.paper_items}
        return section


@dataclass(frozen=True)
class KernelMeasures:
    """What ``BuildContext.kernel_measures`` gives: the simulator result's measures; any
    other attribute is read from the simulator's result (``full``, run on first use)."""

    tau_p: float  # the period 2 pi / Omega
    Xp: float
    Vp: float
    regime: Any  # capsule.results.Regime
    status: int
    message: str
    full: Callable[[], Any] = field(repr=False, compare=False)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name == "full":
            raise AttributeError(name)
        return getattr(self.full(), name)


MAP_KERNELS_JOB = "kernels:map"
"""Background job that loads (or, on an installation's first run, compiles) the map
kernels; ``kernel_measures`` waits for it (when the kernels are not cached yet) rather than
compiling them a second time."""


def load_map_kernels() -> None:
    """Evaluate one point, so that numba loads the map kernels or compiles and caches them."""
    import numpy as np

    from capsule.kernels import KernelOptions, compute_points

    compute_points(0.4, 0.3, np.array([1.7]), KernelOptions())


def _kernels_cached() -> bool:
    """Whether numba has the map kernels on disk (then loading them here is quick)."""
    from capsule.kernels import points
    from capsule.kernels.cache import _cached_signatures

    return _cached_signatures(points._kernel) > 0


def _kernel_measures(
    ctx: BuildContext, simulate: Callable[..., Any], params: Any, solver: str, k: int
) -> Any:
    import functools
    import math

    import numpy as np

    from capsule.kernels import KernelOptions, compute_points
    from capsule.results import Regime

    if MAP_KERNELS_JOB in ctx._jobs and not _kernels_cached():
        ctx.result(MAP_KERNELS_JOB)  # a worker is compiling them: wait, do not compile twice

    full = functools.partial(ctx.simulate, simulate, params, solver=solver, k=k, record=False)
    options = KernelOptions(
        friction=params.friction, solver=solver, eta=params.eta, k=k, x0=params.x0, v0=params.v0
    )
    law = dict(params.model.friction_parameters)
    point = compute_points(
        law.pop("mu"), params.beta, np.array([params.omega]), options,
        alpha0=params.alpha0, **law,
    )  # fmt: skip
    code = int(point["regime"][0])  # capsule.results.REGIME_CODES: the index in Regime
    if point["failed"][0] or code < 0 or list(Regime)[code] is Regime.LIFT_OFF:
        return full()
    return KernelMeasures(
        tau_p=2.0 * math.pi / params.omega,
        Xp=float(point["Xp"][0]),
        Vp=float(point["Vp"][0]),
        regime=list(Regime)[code],
        status=0,
        message="success",
        full=full,
    )


def page_marker(label: str) -> str:
    """An invisible marker laid out with a floating figure's body, so that the figure's
    page can be found (``page-of`` in the template: a float's own location is where it
    was called, not the page it landed on)."""
    return f"#metadata(none) <{label}-page>"


def figure_path(name: str) -> Path:
    """Where figure ``name`` goes, relative to the files folder."""
    return Path("figures") / f"{name}.pdf"


def save_figure(fig: matplotlib.figure.Figure, target: Path, *, quick: bool) -> None:
    """Write ``fig`` to ``target`` as the report's figures are written, and close it.

    Deterministic vector PDF (no dates). Quick builds embed Type 3 glyph outlines: faster
    to write than the Type 42 subsets (fontTools) of the full build (both timed by
    ``benchmarks/bench_startup.py``), equally deterministic and vector. Background
    workers call this too (same bytes as the main process: the same settings).
    """
    from capsule.figures import save_figure as save_deterministic

    rc = {**FIGURE_RC, "pdf.fonttype": 3} if quick else FIGURE_RC
    with _font_timestamps_unread():
        save_deterministic(fig, target, rc=rc)  # the toolkit's one way to save a figure
    plt.close(fig)


@contextlib.contextmanager
def _font_timestamps_unread() -> Iterator[None]:
    """Without fontTools' "'created' timestamp seems very low" warnings while a figure is
    saved.

    matplotlib's mathtext draws a prime (``$w'$``) with its bundled Computer Modern
    symbol font, whose ``head`` table has zero timestamps; fontTools warns about them
    when it reads that font to embed a Type 42 subset. The timestamps are never written
    to the report (the figures carry no dates), so the warning says nothing about it.
    """
    import logging

    logger = logging.getLogger("fontTools.ttLib.tables._h_e_a_d")
    previous = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(previous)


def exact_simulation_defaults() -> contextlib.AbstractContextManager[None]:
    """The report's default exact-solver options, for the main process and every job.

    The report runs many Stribeck and rotor-program slip arcs with numba loaded anyway:
    their right-hand side is evaluated compiled (``capsule.kernels.slip_rhs``, the same
    expressions; the numbers are those of the Python evaluation). The same in every
    process, so a result does not depend on where it was computed.
    """
    from capsule.solvers import exact

    return exact.default_options(exact.ExactOptions(compiled_rhs=True))


def _timed(function: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, dict[str, float]]:
    """``function(*args, **kwargs)`` with its wall and CPU seconds in the worker (with the
    processes it forked), and the worker's CPU seconds since it started (for the build's
    JSON record: machine-dependent, never in the PDF)."""
    import resource
    import time

    def children() -> float:  # processes the job forked and waited for (a solver's pool)
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        return usage.ru_utime + usage.ru_stime

    wall, cpu, forked = time.perf_counter(), time.process_time(), children()
    with exact_simulation_defaults():
        result = function(*args, **kwargs)
    return result, {
        "wall_s": round(time.perf_counter() - wall, 3),
        "cpu_s": round(time.process_time() - cpu + children() - forked, 3),
        "worker_cpu_s": round(time.process_time() + children(), 3),
    }


WORKER_NICENESS = 5
"""How much lower the workers' scheduling priority is than the build's process: the main
process builds most sections itself and waits on the workers only at the end, so on two
cores it should not get a fifth of them while four workers run."""


WORKER_STOP_GRACE_S = 5.0
"""Seconds a worker of a stopped build has between SIGTERM and SIGKILL."""


def _worker_start() -> None:
    """Initializer of every background worker: it dies with the worker server (its
    parent, itself watching the build's process), a SIGTERM ends its job like Ctrl-C,
    and it runs at a lower priority."""
    import os
    import signal

    from capsule.lifecycle import watch_parent

    watch_parent()
    signal.signal(signal.SIGTERM, _terminate_job)
    try:
        os.nice(WORKER_NICENESS)
    except (AttributeError, OSError):  # not on this platform: the same results, later
        pass


def _terminate_job(signum: int, frame: object) -> None:
    from capsule.lifecycle import Terminated

    raise Terminated(f"terminated by signal {signum}")


def _stop_workers(executors: Iterable[Executor]) -> None:
    """SIGTERM to every worker process of ``executors``, SIGKILL to those still alive
    after ``WORKER_STOP_GRACE_S`` seconds."""
    import time

    executors = list(executors)
    processes = [
        process
        for executor in executors
        for process in list((getattr(executor, "_processes", None) or {}).values())
    ]
    for process in processes:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            process.terminate()
    for executor in executors:  # a worker whose job has ended is sent home, not waited for
        executor.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + WORKER_STOP_GRACE_S
    for process in processes:
        with contextlib.suppress(OSError, ValueError, AttributeError, AssertionError):
            process.join(max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
                process.join(1.0)


WORKER_PRELOAD = "reports.workers"
"""Module the worker server imports before forking the workers (``reports.workers``)."""


def _worker_context() -> multiprocessing.context.BaseContext:
    """``forkserver`` where there is one, else ``spawn``; never ``fork`` from this process.

    Forking a process that already runs an OpenMP thread pool (numba's parallel kernels,
    or a library linked against GNU OpenMP) kills the child with "fork() called from a
    process already using GNU OpenMP"; whether such a pool exists cannot be told reliably
    from here (it happened in the full test session although numba reported no OpenMP
    layer). The fork server is a fresh process that loads ``WORKER_PRELOAD`` (the jobs'
    libraries and serial kernels, no thread pool) and forks each worker from itself, so a
    worker neither inherits this process's state nor imports and loads it all again.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload([WORKER_PRELOAD])
    return context


def _start_worker_server() -> None:
    """Start the fork server (if it is not running) with this process's module path.

    The server imports ``WORKER_PRELOAD`` before this process hands it anything, and
    ``multiprocessing`` does not pass it ``sys.path`` (spawned workers get it): it gets
    the path as ``PYTHONPATH`` instead, so that it and its workers import the same code
    as this process (a source tree on ``sys.path`` rather than the installed package).
    """
    import os
    import sys
    from multiprocessing import forkserver

    context = _worker_context()
    if context.get_start_method() != "forkserver":
        return
    with _SERVER_LOCK:
        saved = {name: os.environ.get(name) for name in ("PYTHONPATH", WATCH_PARENT_ENV)}
        os.environ["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        os.environ[WATCH_PARENT_ENV] = str(os.getpid())
        try:
            forkserver.ensure_running()
        finally:
            for name, value in saved.items():
                if value is None:
                    os.environ.pop(name, None)
                else:
                    os.environ[name] = value


_SERVER_LOCK = threading.Lock()

WATCH_PARENT_ENV = "CAPSULE_REPORT_SERVER_PARENT"
"""Environment variable giving the worker server the id of the process it serves:
``reports.workers`` (loaded first in the server) then watches that process and the server
dies with it, even after a SIGKILL (``capsule.lifecycle.watch_parent``)."""


SectionBuilder = Callable[[BuildContext], Section]
"""A section: ``build(ctx) -> Section``. A section module may also define
``prefetch(ctx)``, called before any section is built, to start background jobs
(``ctx.submit``) whose results ``build`` collects with ``ctx.result``."""
