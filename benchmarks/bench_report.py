"""Benchmark: ``capsule report`` per section, against its targets (warm kernel cache).

Runs ``python -m capsule report --quick`` (and with ``--full`` the full build) as a new
process in a temporary folder, with the user's kernel cache (the targets are for a warm
cache: a run that announces a compilation is repeated once, and marked ``cold`` if it
compiles again). Prints, from the build's JSON record:

* each section's wall and CPU seconds in the main process (in the PDF's order, which is
  the build's);
* each background job's wall and CPU seconds in its worker process, by lane;
* the whole process's wall time and CPU seconds (main process and every worker), and
  ``CPU / 2``: on this two-core machine no schedule finishes in less wall time;
* the targets: ``report --quick`` <= 15 s wall and the full build <= 60 s wall, each
  with its ratio to the target, and the wall time as a ratio to ``python -c "import
  numpy"`` measured in the same run (the baseline: a loaded machine stretches both).

    python benchmarks/bench_report.py [--full] [--repeat 1] [--against DIR]

``--against DIR`` builds the same report from another source tree too (for instance
``git archive main | tar -x -C DIR``), alternating with this tree's builds in the same
run, and prints this tree's wall and CPU seconds as ratios to that baseline's (its
kernel cache is its own, a temporary ``NUMBA_CACHE_DIR``: a first build there compiles
and is repeated).

The load averages at start and end are printed (``os.getloadavg``): on a shared machine
wall times vary with its load far more than CPU seconds. Exit status 0 when every target
measured passes, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS_S = {"quick": 15.0, "full": 60.0}


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _adopt_orphans() -> bool:
    """Become the Linux "child subreaper" of the builds' processes.

    The report's workers are forked by a server process that the build does not wait for
    (it exits after the build), so their CPU seconds would escape the build's own
    ``RUSAGE_CHILDREN``; adopted here and reaped by ``_reap_orphans``, they count.
    """
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(36, 1, 0, 0, 0) == 0  # PR_SET_CHILD_SUBREAPER
    except (OSError, AttributeError):
        return False


def _reap_orphans(timeout_s: float = 30.0) -> None:
    """Wait for the adopted processes of a finished build (the worker server exits when
    the build's process has gone)."""
    deadline = time.perf_counter() + timeout_s
    while time.perf_counter() < deadline:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return  # none left
        if pid == 0:
            time.sleep(0.02)


def _run(argv: list[str], env: dict[str, str], cwd: Path) -> tuple[float, float, str]:
    cpu = _children_cpu()
    start = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd, check=False)
    wall = time.perf_counter() - start
    _reap_orphans()
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return wall, _children_cpu() - cpu, done.stderr


def _import_numpy(env: dict[str, str], cwd: Path, repeat: int = 5) -> float:
    return statistics.median(
        _run([sys.executable, "-c", "import numpy"], env, cwd)[0] for _ in range(repeat)
    )


def _build(mode: str, env: dict[str, str], work: Path, run: int, tag: str = "") -> dict:
    out = work / f"{tag}{mode}-{run}" / "report.pdf"
    out.parent.mkdir()
    argv = [sys.executable, "-m", "capsule", "report", "--out", str(out)]
    if mode == "quick":
        argv.append("--quick")
    wall, cpu, stderr = _run(argv, env, work)
    record = json.loads(out.with_suffix(".json").read_text())
    return {
        "wall": wall,
        "cpu": cpu,
        "compiled": "capsule: compiling" in stderr,
        "record": record,
    }


def _print_build(mode: str, build: dict, baseline: float) -> bool:
    record = build["record"]
    times = record["run_times_s"]
    cpu_times = record.get("cpu_times_s", {})
    jobs = record.get("background_jobs_s", {})
    print(f"\n== report {'--quick' if mode == 'quick' else '(full)'}: {record['pages']} pages")
    print(f"  {'main process':<34}{'wall s':>9}{'CPU s':>9}")
    sections = [key for key in times if key not in ("typst_compile", "total")]
    main_process = cpu_times.pop("main_process", float("nan"))
    for key in sections:
        print(f"  {key:<34}{times[key]:>9.2f}{cpu_times.get(key, float('nan')):>9.2f}")
    print(f"  {'typst_compile':<34}{times.get('typst_compile', float('nan')):>9.2f}")
    if jobs:
        print(f"  {'background job (lane)':<34}{'wall s':>9}{'CPU s':>9}")
        for key, job in jobs.items():
            name = f"{key} ({job['lane']})"
            print(f"  {name:<34}{job['wall_s']:>9.2f}{job['cpu_s']:>9.2f}")
        lanes: dict[str, float] = {}
        for job in jobs.values():  # a worker's CPU since its start, at its last job's end
            lanes[job["lane"]] = max(lanes.get(job["lane"], 0.0), job.get("worker_cpu_s", 0.0))
        print("  CPU s per worker: " + ", ".join(f"{k} {v:.1f}" for k, v in lanes.items()))
    print(
        f"  CPU s of the main process: {main_process:.1f} "
        f"({sum(cpu_times.values()):.1f} in its sections)"
    )
    target = TARGETS_S[mode]
    passed = build["wall"] <= target and not build["compiled"]
    cache = "cold (compiled)" if build["compiled"] else "warm"
    print(
        f"  whole process: wall {build['wall']:.1f} s, CPU {build['cpu']:.1f} s "
        f"(CPU / 2 = {build['cpu'] / 2:.1f} s), kernel cache {cache}"
    )
    print(
        f"  target wall <= {target:g} s: {build['wall'] / target:.2f} x target, "
        f"{build['wall'] / baseline:.0f} x import numpy -> {'pass' if passed else 'FAIL'}"
    )
    return passed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--full", action="store_true", help="also time the full build")
    parser.add_argument("--repeat", type=int, default=1, help="builds per mode (median)")
    parser.add_argument("--against", type=Path, help="source tree of a baseline to compare")
    args = parser.parse_args()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    trees = {"": env}
    if args.against is not None:
        # A kernel cache of its own: the two trees' kernels differ in their freshness stamps
        # and would overwrite each other's entries in one folder, compiling in every build.
        baseline_cache = Path(tempfile.mkdtemp(prefix="bench-report-baseline-cache-"))
        trees["baseline-"] = {
            **env,
            "PYTHONPATH": str(args.against.resolve()),
            "NUMBA_CACHE_DIR": str(baseline_cache),
        }
    if not _adopt_orphans():
        print("(not a Linux subreaper: the worker server's CPU seconds are not counted)")
    load_start = os.getloadavg()
    print(f"load average at start: {' '.join(f'{v:.2f}' for v in load_start)}")
    passed = True
    with tempfile.TemporaryDirectory(prefix="bench-report-") as tmp:
        work = Path(tmp)
        baseline = _import_numpy(env, work)
        print(f"baseline python -c 'import numpy': {baseline:.3f} s (median of 5)")
        for mode in ("quick", "full") if args.full else ("quick",):
            builds: dict[str, list[dict]] = {tag: [] for tag in trees}
            for run in range(args.repeat):
                for tag, tree_env in trees.items():  # alternating: the same load for both
                    build = _build(mode, tree_env, work, run, tag)
                    if build["compiled"] and not builds[tag]:  # warm the cache, then measure
                        print(f"  ({tag}{mode}: the kernel cache was cold; building again)")
                        build = _build(mode, tree_env, work, run + 1000, tag)
                    builds[tag].append(build)
            medians = {}
            for tag, runs in builds.items():
                runs.sort(key=lambda b: b["wall"])
                medians[tag] = runs[len(runs) // 2]
            if args.against is not None:
                print(f"\n#### baseline {args.against}")
                _print_build(mode, medians["baseline-"], baseline)
                print("\n#### this tree")
            passed &= _print_build(mode, medians[""], baseline)
            if args.against is not None:
                cpu = [statistics.median(b["cpu"] for b in builds[t]) for t in ("", "baseline-")]
                wall = [statistics.median(b["wall"] for b in builds[t]) for t in ("", "baseline-")]
                print(
                    f"  against the baseline ({args.repeat} alternating builds each, medians): "
                    f"wall {wall[0]:.1f} / {wall[1]:.1f} s = {wall[0] / wall[1]:.2f}, "
                    f"CPU {cpu[0]:.1f} / {cpu[1]:.1f} s = {cpu[0] / cpu[1]:.2f}"
                )
        baseline_end = _import_numpy(env, work)
        print(f"\nbaseline at the end: {baseline_end:.3f} s")
    if args.against is not None:
        shutil.rmtree(baseline_cache, ignore_errors=True)
    load_end = os.getloadavg()
    print(f"load average at end: {' '.join(f'{v:.2f}' for v in load_end)}")
    sys.exit(0 if passed else 1)


if __name__ == "__main__":
    main()
