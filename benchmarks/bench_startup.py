"""Benchmark: whole-process times of the command line, as ratios to ``python -c "import numpy"``.

Each command runs as a new process (``python -m capsule ...``), all sharing one fresh
temporary ``NUMBA_CACHE_DIR``: the first run of the first command that computes a map
(the 275-point sweep) compiles the kernels and writes the cache ("first s" column); every
later run loads it. After its first run each command runs ``--repeat`` more times (warm);
the median of the warm runs is compared with the median of ``python -c "import numpy"``
measured in the same run, and with the targets:

* ``capsule --help``                        <= 3 x import numpy
* ``capsule simulate --json``               <= 6 x import numpy
* ``capsule sweep`` of 275 points           <= 15 x import numpy
* ``capsule sweep`` of the Table 2 cube     <= 4 x the in-process compute time of the cube
  (``compute_points`` on its 121,770 points, warm, best of ``--repeat``, in this process)
* ``capsule report --quick``                <= 15 s wall time, warm (also shown as its
  ratio to the target and to ``import numpy``)

The report's CPU seconds over all its processes (main and workers) are printed too: a
loaded machine stretches wall times far more than CPU times, and on two cores the build
needs at least half of them as wall time.

The stored derivation the report reads (``derivation.artifacts.stored_derivation``) is
timed against deriving the same results afresh with SymPy (each in a new process, median
of ``--repeat``; ``--skip-figures`` skips it with the figure timings). Two in-process
figure settings are timed against their alternatives on a report-like
figure (best of ``--repeat``): freezing the constrained layout by running the layout
engine once (``capsule.figures``) against a whole ``draw_without_rendering``, and the
quick build's Type 3 glyphs against the full build's Type 42 font subsets
(``reports.sections.save_figure``).

Each target is printed with its ratio and ``pass`` or ``FAIL``; the exit status is 0
when every target measured passes, 1 otherwise. Everything the runs write (outputs, the
kernel cache, matplotlib's cache) lives in one temporary folder, removed at the end.

    python benchmarks/bench_startup.py [--repeat 3] [--skip-cube] [--skip-report] [--skip-figures]

``--cold-compile REF`` measures only the cold compilation of every kernel the report uses
(the map kernels of both solvers, the period map of the steady-state atlas, the rotor
program of the OCP verification, the compiled slip accelerations), each stage in a new
process on an empty ``NUMBA_CACHE_DIR``, for this tree and for ``git archive REF`` (the
baseline, in the same run, alternating ``--repeat`` times), with the ratio of the medians
against the target (at most half of the baseline); ``--workers 2`` starts two processes
together on one empty cache, as a build's workers: one warms the exact map kernel, the
other the rest (each kernel is compiled once; a process needing one being compiled
waits for it).

Timings on a shared machine vary with its load; the load averages at start and end are
printed (``os.getloadavg``) beside the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(argv: list[str], env: dict[str, str], cwd: Path) -> tuple[float, str, str]:
    start = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd, check=False)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return elapsed, done.stdout, done.stderr


def _cold_and_warm(
    make_argv, env: dict[str, str], work: Path, repeat: int
) -> tuple[float, list[float], str]:
    """Times of the first run and of ``repeat`` further runs; ``make_argv(i)`` per run.

    The CPU seconds of the warm runs (user + system, the process and every process it
    waited for, as its worker processes) are kept in ``WARM_CPU_S[make_argv]``: a load
    on the machine stretches wall times far more than CPU times.
    """
    cold, _, cold_err = _run(make_argv(0), env, work)
    warm, cpu = [], []
    for i in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        warm.append(_run(make_argv(i + 1), env, work)[0])
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    WARM_CPU_S[make_argv] = cpu
    return cold, warm, cold_err


WARM_CPU_S: dict = {}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3, help="warm runs per command")
    parser.add_argument("--skip-cube", action="store_true", help="no Table 2 cube sweep")
    parser.add_argument("--skip-report", action="store_true", help="no report --quick")
    parser.add_argument("--skip-figures", action="store_true", help="no figure-saving timings")
    parser.add_argument(
        "--cold-compile",
        metavar="REF",
        help="only the cold compile of the report's kernels, against git revision REF",
    )
    parser.add_argument(
        "--workers", type=int, default=1, help="--cold-compile: processes started together"
    )
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="capsule-bench-startup-") as folder:
        if args.cold_compile:
            failed = _cold_compile(args, Path(folder))
        else:
            failed = _measure(args, Path(folder))
    raise SystemExit(1 if failed else 0)


# Every kernel the report uses, one stage at a time (the stages named on the command
# line; seconds printed as JSON).
REPORT_KERNELS = """
import json, sys, time
import numpy as np
from capsule.parameters import BASIC_DATASET
times = {}

def map_kernel(solver):
    from capsule.kernels import KernelOptions, compute_points
    compute_points(0.4, 0.3, np.array([1.7]), KernelOptions(solver=solver))

def period_map():
    from capsule.steady_state import steady_orbit
    steady_orbit(BASIC_DATASET.model, 1.7)

def rotor_program():
    from capsule.kernels import slip_rhs
    from ocp.problem import RotorProblem
    from ocp.verify import run_kernel
    for physics in (BASIC_DATASET, BASIC_DATASET.replace(friction="stribeck", delta=2.0)):
        problem = RotorProblem.from_parameters(physics)
        run_kernel(problem, np.array([0.0, problem.T]), np.array([0.0]), 0.0, 1.7, 0.0, 2)
        q = np.asarray(problem.model.friction, dtype=float)
        law, beta = problem.model.law.code, float(problem.model.beta)
        slip_rhs.constant_speed(0.0, 0.0, 1, 1.7, 0.0, law, q, beta, 1.0)
        knots, zero = np.array([0.0, problem.T]), np.zeros(1)
        slip_rhs.program(0.0, 0.0, 1, knots, zero, zero, zero + 1.7, 6.28, law, q, beta, 1.0)

stages = {"exact": lambda: map_kernel("exact"), "smoothed": lambda: map_kernel("smoothed"),
          "period": period_map, "rotor": rotor_program}
for name in sys.argv[1:]:
    start = time.perf_counter()
    stages[name]()
    times[name] = time.perf_counter() - start
print(json.dumps(times))
"""
STAGES = ("exact", "smoothed", "period", "rotor")


def _shares(workers: int) -> list[list[str]]:
    """The stages of each of ``workers`` processes: one alone does all of them; two split
    them as a build's workers would (one the exact map, the other the rest)."""
    if workers <= 1:
        return [list(STAGES)]
    return [["exact"], ["smoothed", "period", "rotor"], *[list(STAGES)] * (workers - 2)]


def _cold_compile(args: argparse.Namespace, work: Path) -> int:
    """Cold compile of the report's kernels here and at ``args.cold_compile``; 1 if over target."""
    baseline = work / "baseline"
    baseline.mkdir()
    archive = subprocess.run(
        ["git", "archive", args.cold_compile], cwd=ROOT, capture_output=True, check=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(baseline)], input=archive, check=True)
    print(f"load average at start: {_load()} on {os.cpu_count()} cpus")
    totals: dict[str, list[float]] = {"baseline": [], "this tree": []}
    for i in range(max(1, args.repeat)):
        for label, tree in (("baseline", baseline), ("this tree", ROOT)):
            cache = work / f"cache-{label.replace(' ', '-')}-{i}"
            cache.mkdir()
            env = {k: v for k, v in os.environ.items() if k not in ("CAPSULE_QUIET",)}
            env.update(NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(tree))
            start = time.perf_counter()
            started = [
                subprocess.Popen(
                    [sys.executable, "-c", REPORT_KERNELS, *share],
                    cwd=tree,
                    env=env,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    text=True,
                )
                for share in _shares(args.workers)
            ]
            outputs = [process.communicate() for process in started]
            wall = time.perf_counter() - start
            for process, (_, err) in zip(started, outputs, strict=True):
                if process.returncode != 0:
                    raise SystemExit(f"{label}: the kernels failed to compile:\n{err[-2000:]}")
            details = []
            for out, _ in outputs:
                stages = json.loads(out)
                details.append(", ".join(f"{name} {t:.1f}" for name, t in stages.items()))
            compiles = sum(err.count("capsule: compiling") for _, err in outputs)
            totals[label].append(wall)
            print(
                f"{label:>9} run {i + 1}: {wall:6.1f} s wall for {len(started)} process(es) "
                f"({compiles} compile announcements); seconds: {' | '.join(details)}",
                flush=True,
            )
    base, here = (statistics.median(totals[k]) for k in ("baseline", "this tree"))
    ok = here <= 0.5 * base
    print(
        f"cold compile of the report's kernels: this tree {here:.1f} s, baseline "
        f"({args.cold_compile}) {base:.1f} s, ratio {here / base:.2f} (target <= 0.50): "
        f"{'pass' if ok else 'FAIL'}; load average at end: {_load()}"
    )
    return 0 if ok else 1


def _measure(args: argparse.Namespace, work: Path) -> int:
    """Run every measurement in ``work``; print the table; return the number of failures."""
    cache = work / "numba-cache"
    env = {k: v for k, v in os.environ.items() if k != "CAPSULE_QUIET"}
    env.update(
        NUMBA_CACHE_DIR=str(cache),
        MPLCONFIGDIR=str(work / "mpl"),
        PYTHONPATH=str(ROOT) + os.pathsep + env.get("PYTHONPATH", ""),
    )
    os.environ["NUMBA_CACHE_DIR"] = str(cache)  # this process loads the same cache
    os.environ["MPLCONFIGDIR"] = str(work / "mpl")
    python = [sys.executable]
    capsule = [*python, "-m", "capsule"]
    print(f"load average at start: {_load()} on {os.cpu_count()} cpus")
    print(f"numba cache: {cache} (fresh; the first map computation compiles the kernels)\n")

    numpy_runs = [_run([*python, "-c", "import numpy"], env, work)[0] for _ in range(5)]
    base = statistics.median(numpy_runs)
    print(f"python -c 'import numpy': median {base:.3f} s of 5 runs\n")

    rows = []

    def ratio_row(name, make_argv, target):
        cold, warm, cold_err = _cold_and_warm(make_argv, env, work, args.repeat)
        for line in cold_err.splitlines():
            if line.startswith("capsule: compil"):
                print(f"first run of {name}: {line}")
        median = statistics.median(warm)
        rows.append(
            (
                name,
                cold,
                median,
                f"{median / base:.1f} x numpy",
                f"<= {target} x",
                median / base <= target,
            )
        )

    ratio_row("capsule --help", lambda i: [*capsule, "--help"], 3)
    ratio_row("capsule simulate --json", lambda i: [*capsule, "simulate", "--json"], 6)
    sweep_275 = ["--mu", "0.2:0.6:0.04", "--beta", "0.3", "--omega", "0.5:1.7:0.05", "--json"]

    def sweep_argv(i):
        return [*capsule, "sweep", *sweep_275, "--out", str(work / f"s275-{i}.nc")]

    ratio_row("capsule sweep, 275 points", sweep_argv, 15)
    points = json.loads(_run(sweep_argv(99), env, work)[1])["points"]
    assert points == 275, points

    if not args.skip_cube:
        import numpy as np

        from capsule.kernels import KernelOptions, compute_points
        from capsule.sweep import TABLE2_GRID, grid_from_strings

        spec = grid_from_strings(**TABLE2_GRID)
        axes = np.meshgrid(*(spec.axes[n] for n in ("mu", "beta", "omega")), indexing="ij")
        mu, beta, omega = (a.ravel() for a in axes)
        compute_points(mu[:8], beta[:8], omega[:8], KernelOptions())  # load the kernels
        in_process = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            compute_points(mu, beta, omega, KernelOptions())
            in_process.append(time.perf_counter() - start)
        compute = min(in_process)
        cold, warm, _ = _cold_and_warm(
            lambda i: [*capsule, "sweep", "--json", "--out", str(work / f"cube-{i}.nc")],
            env,
            work,
            args.repeat,
        )
        median = statistics.median(warm)
        rows.append(
            (
                f"capsule sweep, Table 2 cube ({mu.size:,} points)",
                cold,
                median,
                f"{median / compute:.1f} x compute ({compute:.2f} s)",
                "<= 4 x",
                median / compute <= 4,
            )
        )

    if not args.skip_report:

        def report_argv(i):
            return [*capsule, "report", "--quick", "--out", str(work / f"r{i}" / "report.pdf")]

        cold, warm, _ = _cold_and_warm(report_argv, env, work, max(1, min(args.repeat, 2)))
        median = statistics.median(warm)
        cpu = statistics.median(WARM_CPU_S[report_argv])
        print(
            f"capsule report --quick, warm: {cpu:.1f} CPU s over all its processes (main and "
            f"workers; on {os.cpu_count()} cores at least {cpu / (os.cpu_count() or 1):.1f} s of wall time)"
        )
        rows.append(
            (
                "capsule report --quick",
                cold,
                median,
                f"{median:.1f} s = {median / 15:.2f} x target, {median / base:.0f} x numpy",
                "<= 15 s",
                median <= 15,
            )
        )

    if not args.skip_figures:
        _stored_derivation(python, env, work, args.repeat)
        _figure_settings(work, args.repeat)

    print(f"{'command':<46} {'first s':>8} {'warm s':>8}  {'warm ratio':<38} {'target':<8} result")
    for name, cold, warm, ratio, target, ok in rows:
        print(
            f"{name:<46} {cold:8.2f} {warm:8.2f}  {ratio:<38} {target:<8} "
            f"{'pass' if ok else 'FAIL'}"
        )
    failures = sum(not ok for *_, ok in rows)
    print(f"\n{len(rows) - failures} of {len(rows)} targets pass; load average at end: {_load()}")
    return failures


# Each prints the seconds of its work after ``import sympy`` (which both need).
TIMED = "import time, sympy; start = time.perf_counter(); {}; print(time.perf_counter() - start)"
STORED = "from derivation.artifacts import stored_derivation; stored_derivation()"
FRESH = (
    "from derivation.artifacts import equations; from derivation.checks import run_checks; "
    "from derivation.limits import limit_expressions, constant_speed_forces; "
    "equations(); limit_expressions(); constant_speed_forces(); run_checks()"
)


def _stored_derivation(python: list[str], env: dict[str, str], work: Path, repeat: int) -> None:
    """The stored derivation against a fresh one, each in a new process (printed, no target)."""
    times = {}
    for label, code in (("stored", STORED), ("fresh", FRESH)):
        runs = [
            float(_run([*python, "-c", TIMED.format(code)], env, work)[1])
            for _ in range(max(1, repeat))
        ]
        times[label] = statistics.median(runs)
    print(
        f"derivation for documents (after import sympy, median of new processes): stored "
        f"{times['stored']:.2f} s, derived afresh {times['fresh']:.2f} s "
        f"(fresh / stored {times['fresh'] / times['stored']:.1f})"
    )


def _report_like_figure():
    """Two panels of a few curves with labels and a legend, constrained layout."""
    import numpy as np
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.6, 3.8), layout="constrained")
    x = np.linspace(0.0, 2.0 * np.pi, 721)
    for ax in fig.subplots(1, 2):
        for k in range(1, 5):
            ax.plot(x, np.sin(k * x) / k, label=f"k = {k}")
        ax.set_xlabel("α [rad]")
        ax.set_ylabel("F_X / (M g)")
        ax.legend(fontsize=6, loc="upper right")
    return fig


def _figure_settings(work: Path, repeat: int) -> None:
    """Layout once against a whole draw; Type 3 against Type 42 fonts (printed, no target)."""
    from reports.sections import save_figure

    def best(function) -> float:
        times = []
        for _ in range(max(1, repeat)):
            fig = _report_like_figure()
            start = time.perf_counter()
            function(fig)
            times.append(time.perf_counter() - start)
        return min(times)

    layout = best(lambda fig: fig.get_layout_engine().execute(fig))
    draw = best(lambda fig: fig.draw_without_rendering())
    print(
        f"figure layout: engine once {1e3 * layout:.1f} ms, draw_without_rendering "
        f"{1e3 * draw:.1f} ms (draw / layout {draw / layout:.2f})"
    )

    def frozen_save(fig, quick):
        # As the report saves: the layout frozen first, so the save times the writing.
        fig.get_layout_engine().execute(fig)
        fig.set_layout_engine("none")
        start = time.perf_counter()
        save_figure(fig, work / f"figure-{quick}.pdf", quick=quick)
        return time.perf_counter() - start

    saves = {
        quick: min(frozen_save(_report_like_figure(), quick) for _ in range(max(1, repeat)))
        for quick in (True, False)
    }
    print(
        f"figure PDF: Type 3 glyphs (quick build) {1e3 * saves[True]:.1f} ms, Type 42 subsets "
        f"(full build) {1e3 * saves[False]:.1f} ms (Type 42 / Type 3 {saves[False] / saves[True]:.2f})\n"
    )


def _load() -> str:
    """The 1, 5 and 15 minute load averages (as ``uptime`` prints them)."""
    return ", ".join(f"{value:.2f}" for value in os.getloadavg())


if __name__ == "__main__":
    main()
