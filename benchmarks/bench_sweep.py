"""Benchmark: the Table 2 cube (99 mu x 30 beta x 41 Omega = 121,770 points, k = 5, zero ICs).

Prints wall time and points per second of the compiled kernels (after compilation, which
is timed separately) for exact Coulomb, exact Stribeck (delta = 2) and smoothed Coulomb
(eta = 1e4), against the targets 0.5 s, 20 s and 120 s, and the ratio to scipy
``solve_ivp`` (LSODA, the smoothed law, rtol 1e-10, atol 1e-12 as the simulator) on a
random sample of the same points, in the same run.

    python benchmarks/bench_sweep.py [--sample 24] [--skip-smoothed] [--repeat 3]

Timings on a shared machine vary with its load (printed); the best of ``--repeat`` runs
is reported for the fast kernels.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np
from scipy.integrate import solve_ivp
from timing import best_of

from capsule.kernels import KernelOptions, compute_points
from capsule.sweep import TABLE2_GRID, grid_from_strings
from derivation.model import numpy_functions

TARGETS = {"exact coulomb": 0.5, "exact stribeck delta=2": 20.0, "smoothed eta=1e4": 120.0}


def cube() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    spec = grid_from_strings(**TABLE2_GRID)
    mu, beta, omega = np.meshgrid(*(spec.axes[n] for n in ("mu", "beta", "omega")), indexing="ij")
    return mu.ravel(), beta.ravel(), omega.ravel()


def lsoda_point(mu: float, beta: float, omega: float, k: int = 5, eta: float = 1e4) -> float:
    """Xp by scipy LSODA on the smoothed law (generated ``smoothed_acceleration``)."""
    accel = numpy_functions()["coulomb__smoothed_acceleration"]
    period = 2.0 * math.pi / omega

    def rhs(t, y):
        return [y[1], float(accel(y[1], omega * t, omega, 0.0, beta, eta, mu)[0])]

    sol = solve_ivp(
        rhs, (0.0, (k + 1) * period), [0.0, 0.0], method="LSODA", rtol=1e-10, atol=1e-12,
        t_eval=[k * period, (k + 1) * period], first_step=1e-6 * period,
    )  # fmt: skip
    return float(sol.y[0, -1] - sol.y[0, 0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sample", type=int, default=24, help="points for the LSODA baseline")
    parser.add_argument("--repeat", type=int, default=3, help="runs of the fast kernels (best)")
    parser.add_argument("--skip-smoothed", action="store_true")
    args = parser.parse_args()

    mu, beta, omega = cube()
    n = mu.size
    print(f"Table 2 cube: {n} points (99 x 30 x 41), k = 5, zero initial conditions")
    print(f"machine: {os.cpu_count()} cores, load average at start {os.getloadavg()[0]:.2f}")
    import numba

    print(f"numba {numba.__version__}, threading layer {numba.config.THREADING_LAYER}, "
          f"{numba.get_num_threads()} threads")  # fmt: skip
    cases = [
        ("exact coulomb", KernelOptions(), 0.0, args.repeat),
        ("exact stribeck delta=2", KernelOptions(friction="stribeck"), 2.0, 1),
    ]
    if not args.skip_smoothed:
        cases.append(("smoothed eta=1e4", KernelOptions(solver="smoothed", eta=1e4), 0.0, 1))
    results: dict[str, dict] = {}
    walls: dict[str, float] = {}
    for name, options, delta, repeat in cases:
        start = time.perf_counter()
        compute_points(0.4, 0.3, np.array([1.7]), options, delta=delta)
        compile_s = time.perf_counter() - start
        wall, out = best_of(
            lambda o=options, d=delta: compute_points(mu, beta, omega, o, delta=d), repeat
        )
        results[name], walls[name] = out, wall
        lift = int(np.sum(out["regime"] == 4))
        status = "meets" if wall <= TARGETS[name] else "MISSES"
        print(f"{name:>24}: {wall:8.3f} s  {n / wall:11.0f} points/s  "
              f"(target {TARGETS[name]:g} s: {status}; compile {compile_s:.1f} s; "
              f"{lift} lift-off points skipped, {int(out['failed'].sum())} failed)")  # fmt: skip

    # LSODA baseline on a random sample of the integrated (non-lift-off) points.
    rng = np.random.default_rng(0)
    reference = results.get("smoothed eta=1e4", results["exact coulomb"])
    candidates = np.flatnonzero(reference["regime"] != 4)
    pick = rng.choice(candidates, size=min(args.sample, candidates.size), replace=False)
    start = time.perf_counter()
    lsoda = np.array([lsoda_point(mu[i], beta[i], omega[i]) for i in pick])
    lsoda_s = time.perf_counter() - start
    per_point = lsoda_s / pick.size
    print(f"{'scipy LSODA (smoothed)':>24}: {lsoda_s:8.3f} s for {pick.size} sampled points = "
          f"{1 / per_point:9.1f} points/s; the cube would take {per_point * candidates.size:.0f} s "
          f"({candidates.size} non-lift-off points)")  # fmt: skip
    if "smoothed eta=1e4" in results:
        kernel_options = KernelOptions(solver="smoothed")
        wall_sample, sample_out = best_of(
            lambda: compute_points(mu[pick], beta[pick], omega[pick], kernel_options), 3
        )
        diff = np.max(np.abs(sample_out["Xp"] - lsoda))
        cube_rate = candidates.size / walls["smoothed eta=1e4"]
        print(f"{'ratio (smoothed)':>24}: kernel {wall_sample * 1e3:.1f} ms on the same sample = "
              f"{lsoda_s / wall_sample:.0f}x faster than LSODA; over the cube "
              f"{cube_rate * per_point:.0f}x (integrated points/s); max |Xp kernel - LSODA| "
              f"= {diff:.1e}")  # fmt: skip
    for name in ("exact coulomb", "exact stribeck delta=2"):
        print(f"{'ratio (' + name + ')':>24}: {per_point * candidates.size / walls[name]:.0f}x "
              "the LSODA cube estimate")  # fmt: skip


if __name__ == "__main__":
    main()
