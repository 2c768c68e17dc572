"""Benchmark: one continued branch of the steady state and one plane's mode atlas.

Prints wall times against the targets (a 200-point branch in 5 s, one plane's atlas in
60 s, warm kernel cache) and, as the baseline run in the same process, the time of the
same branch's points computed one by one with the SciPy-based simulator's steady state
(``capsule.simulate(..., steady_state=True)``), with the ratio.

    python benchmarks/bench_atlas.py [--repeat 3] [--baseline-points 20]

Timings on a shared machine vary with its load (printed); the best of ``--repeat`` runs
is reported.
"""

from __future__ import annotations

import argparse
import os
import time

from timing import best_of

from capsule.atlas import boundary_curves
from capsule.continuation import continue_steady_state
from capsule.parameters import Parameters
from capsule.simulation import simulate

TARGETS = {"branch of 200 points": 5.0, "atlas (omega,beta)": 60.0, "atlas (omega,mu)": 60.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--baseline-points", type=int, default=20)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    continue_steady_state(Parameters(), "omega", 0.5, 1.0)  # warm: load the compiled kernels
    # mu = 0.1 never sticks above Omega ~ 0.9: a branch with positive multipliers.
    coulomb = Parameters(mu=0.1)
    stribeck = coulomb.replace(friction="stribeck", delta=2.0)

    def branch(physics=coulomb):
        return continue_steady_state(physics, "omega", 0.5, 2.5, max_step=2.0 / 300)

    for label, physics in (("Coulomb", coulomb), ("Stribeck delta=2", stribeck)):
        seconds, result = best_of(lambda physics=physics: branch(physics), args.repeat)
        per_point = seconds / len(result)
        print(f"branch in omega, {label} (mu 0.1, beta 0.3): {len(result)} points, "
              f"{len(result.boundaries)} boundaries, {seconds:.3f} s; per 200 points "
              f"{200 * per_point:.3f} s (target {TARGETS['branch of 200 points']} s)")  # fmt: skip
    seconds, result = best_of(branch, 1)
    per_point = seconds / len(result)
    step = max(1, len(result) // args.baseline_points)
    picks = result.values[::step][: args.baseline_points]
    start = time.perf_counter()
    for omega in picks:
        simulate(coulomb.replace(omega=omega), steady_state=True, record=False)
    baseline = (time.perf_counter() - start) / len(picks)
    print(f"baseline: simulator steady state, {baseline * 1e3:.1f} ms per point; "
          f"continuation {per_point * 1e3:.3f} ms per point; ratio {baseline / per_point:.0f}x")  # fmt: skip
    for plane in ("omega,beta", "omega,mu"):
        seconds, curves = best_of(
            lambda plane=plane: boundary_curves(Parameters(), plane), args.repeat
        )
        points = sum(len(c.omega) for c in curves)
        print(f"atlas ({plane}): {len(curves)} curves, {points} boundary points, "
              f"{seconds:.2f} s (target {TARGETS[f'atlas ({plane})']} s)")  # fmt: skip


if __name__ == "__main__":
    main()
