"""Benchmark of the speed-energy Pareto front (``ocp.pareto.pareto_front``).

Prints, in one process:

1. the front of the default drive (``capsule.motor.DCMotor`` on the 1 kg / 0.3 kg / 0.2 m
   robot, mu 0.4, mean rotor speed 1.7, w_max 3, u_max 10): wall time of the whole
   ``--points``-point front (speed optimum, continuation, exact verification of every
   point, constant-speed curve) against the 120 s target, and how many points verified;
2. the baseline, in the same process: the same energy NLPs each started cold from the
   speed optimum instead of from the neighbouring point (no continuation): iterations,
   wall time, converged count, and the ratio to the continuation;
3. the same cold starts without CasADi's SX expansion (the front expands its NLP):
   time per IPOPT iteration with and without, and the transcription's build time.

Run: ``nice python benchmarks/bench_pareto.py [--points 20]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from capsule.motor import DCMotor
from ocp.pareto import LOW_FRACTION, TOP_FRACTION, pareto_front
from ocp.problem import Formulation, RotorProblem
from ocp.search import SUCCESS
from ocp.solver import QUICK
from ocp.transcription import Transcription

TARGET_S = 120.0


def cold_starts(problem, fastest, targets, *, expand: bool) -> tuple[float, int, int, float]:
    """The front's energy NLPs each started from the speed optimum.

    Returns the solves' wall time [s], their IPOPT iterations, how many converged, and
    the transcription's build time [s].
    """
    start = time.perf_counter()
    transcription = Transcription(
        problem.replace(objective="energy", target_mean_velocity=float(targets[0])),
        fastest.modes,
        fastest.raw["counts"],
        QUICK.degree,
        Formulation.EXACT,
        ipopt_options=QUICK.ipopt() | {"expand": expand},
    )
    built = time.perf_counter() - start
    iterations = converged = 0
    start = time.perf_counter()
    for target in targets:
        transcription.set_mean_velocity(float(target))
        sol = transcription.solve(fastest.raw["x"], fastest.raw["lam_x"])
        iterations += int(sol["stats"].get("iter_count", 0))
        converged += str(sol["stats"].get("return_status")) in SUCCESS
    return time.perf_counter() - start, iterations, converged, built


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--points", type=int, default=20)
    args = parser.parse_args()
    groups = DCMotor().groups(total_mass_kg=1.6, r=0.2)
    problem = RotorProblem(motor=groups)

    start = time.perf_counter()
    front = pareto_front(problem, points=args.points)
    front_s = time.perf_counter() - start
    summary = front.summary()
    print(f"front: {args.points} points in {front_s:.1f} s (target {TARGET_S:.0f} s)")
    print(
        f"  verified {summary['verified_points']}, pareto-optimal {summary['pareto_points']}, "
        f"monotone {summary['monotone']}, max balance residual "
        f"{summary['max_energy_balance_residual']:.2e}"
    )
    print(
        f"  speed optimum Vp {front.speed_optimum_mean_velocity:.4f} CoT "
        f"{front.speed_optimum_cost_of_transport:.4f}; cheapest CoT "
        f"{summary['min_cost_of_transport']:.4f}; best admissible constant speed CoT "
        f"{summary['constant_speed_best_cost_of_transport']:.4f}"
    )
    for p in front.points:
        print(
            f"  Vp {p.mean_velocity:.4f}  CoT {p.cost_of_transport:.4f}  "
            f"verified {p.verified}  {p.message}"
        )

    fastest = front.speed_optimum
    targets = np.linspace(TOP_FRACTION * fastest.Vp, LOW_FRACTION * fastest.Vp, args.points)
    cold_s, iterations, converged, built = cold_starts(problem, fastest, targets, expand=True)
    warm_iterations = sum(p.iterations for p in front.points)
    print(
        f"baseline (cold starts from the speed optimum, NLP solves only): {cold_s:.1f} s, "
        f"{iterations} IPOPT iterations, {converged}/{args.points} converged"
    )
    print(
        f"continuation: {warm_iterations} IPOPT iterations; iterations cold / warm: "
        f"{iterations / max(warm_iterations, 1):.2f}; whole front / baseline NLP time: "
        f"{front_s / cold_s:.2f}"
    )
    plain_s, plain_iterations, _, plain_built = cold_starts(problem, fastest, targets, expand=False)
    expanded_ms = 1e3 * cold_s / max(iterations, 1)
    plain_ms = 1e3 * plain_s / max(plain_iterations, 1)
    print(
        f"SX expansion (as the front solves): {expanded_ms:.1f} ms per IPOPT iteration "
        f"expanded, {plain_ms:.1f} ms unexpanded (unexpanded / expanded "
        f"{plain_ms / expanded_ms:.2f}); transcription build {built:.2f} s expanded, "
        f"{plain_built:.2f} s unexpanded"
    )


if __name__ == "__main__":
    main()
