"""Benchmark of the rotor OCP on problems no default was tuned for: gaps to a best known.

A deterministic sample (``--seed``) of problems with mu in [0.2, 0.8], beta in
[0.15, 0.45], mean speed in [1.0, 1.9], w_max in [2, 4], u_max in [1, 10] (log-uniform),
Coulomb and Stribeck (delta in [1, 3]) alternately. For each problem it prints:

* ``capsule ocp``'s answer (``solve`` with the default options): status, Xp, sequence,
  candidate count, wall time;
* a best known value from an independent, much heavier search: the same transcription
  with 1.5x the full mesh, a 2x finer screening mesh with 4x the iteration limit,
  grown from the best four screened sequences and the best six refined (many starts
  and sequences), verified the same way; with ``--peer``, also the Fourier + SLSQP
  peer of ``bench_ocp.py`` (6 harmonics, 3 starts) on the exact simulator;
* the gap of the default to the best known (negative: below it), and both values
  against the closed-form upper bound (``ocp.bound``).

Run: ``nice python benchmarks/bench_ocp_untuned.py [--count 8] [--seed 0] [--peer]
[--only 1 3]`` (``--only``: those indices of the sample).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from ocp.problem import RotorProblem
from ocp.solver import SolverOptions, solve

HEAVY = SolverOptions(
    intervals=300, screen_intervals=48, screen_max_iter=400, grow=4, refine=6, max_iter=3000
)
LETTER = {"forward": "+", "stick": "0", "backward": "-"}


def sample_problems(count: int, seed: int) -> list[RotorProblem]:
    rng = np.random.default_rng(seed)
    problems = []
    for index in range(count):
        mu = float(np.round(rng.uniform(0.2, 0.8), 3))
        beta = float(np.round(rng.uniform(0.15, 0.45), 3))
        omega = float(np.round(rng.uniform(1.0, 1.9), 3))
        w_max = float(np.round(rng.uniform(2.0, 4.0), 2))
        u_max = float(np.round(10 ** rng.uniform(0.0, 1.0), 2))
        stribeck = index % 2 == 1  # alternate the laws: both are covered in any sample
        delta = float(np.round(rng.uniform(1.0, 3.0), 2)) if stribeck else 0.0
        problems.append(
            RotorProblem(
                mu=mu,
                beta=beta,
                omega=omega,
                w_max=w_max,
                u_max=u_max,
                friction="stribeck" if stribeck else "coulomb",
                delta=delta,
            )
        )
    return problems


def value(result) -> float:
    """The verified Xp reached from rest, NaN unless converged."""
    if not result.converged or result.verification is None:
        return math.nan
    return float(result.verification.Xp_from_rest)


def code(result) -> str:
    return "".join(LETTER[m.value] for m in result.modes) or "-"


def describe(p: RotorProblem) -> str:
    law = "coulomb" if p.friction.value == "coulomb" else f"{p.friction.value} {p.delta:g}"
    return (
        f"mu {p.mu:.3f} beta {p.beta:.3f} mean {p.omega:.3f} w_max {p.w_max:.2f} "
        f"u_max {p.u_max:.2f} {law}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--peer", action="store_true", help="also run the Fourier peer")
    parser.add_argument(
        "--only", type=int, nargs="*", default=None, help="indices of the sample to run"
    )
    args = parser.parse_args()
    gaps, bound_gaps = [], []
    print("# | problem | default Xp (modes, candidates, s) | heavy Xp (modes, s) | gap | bound")
    for index, problem in enumerate(sample_problems(args.count, args.seed)):
        if args.only is not None and index not in args.only:
            continue
        start = time.perf_counter()
        default = solve(problem)
        t_default = time.perf_counter() - start
        start = time.perf_counter()
        heavy = solve(problem, HEAVY)
        t_heavy = time.perf_counter() - start
        best = np.nanmax([value(default), value(heavy), -math.inf])
        peer_text = ""
        if args.peer:
            from bench_ocp import FourierPeer

            peer_value, _ = FourierPeer(problem, 6).optimise(3)
            best = max(best, peer_value)
            peer_text = f" | peer {peer_value:.4f}"
        gap = value(default) / best - 1 if best > 0 else math.nan
        bound = default.upper_bound.value
        if math.isfinite(gap):
            gaps.append(gap)
            bound_gaps.append((bound - best) / bound)
        print(
            f"{index} | {describe(problem)} | {default.status.value} {value(default):.4f} "
            f"({code(default)}, {len(default.candidates)}, {t_default:.1f}) | "
            f"{heavy.status.value} {value(heavy):.4f} ({code(heavy)}, {t_heavy:.1f}) | "
            f"{100 * gap:+.2f}% | {bound:.4f} (gap {100 * (bound - best) / bound:.1f}%)"
            f"{peer_text}",
            flush=True,
        )
    if gaps:
        print(
            f"default vs best known: worst {100 * min(gaps):+.2f}%, "
            f"{sum(g < -0.003 for g in gaps)} of {len(gaps)} more than 0.3% below; "
            f"bound gap {100 * min(bound_gaps):.1f}% to {100 * max(bound_gaps):.1f}%"
        )


if __name__ == "__main__":
    main()
