"""Benchmark of the optimal rotor-speed OCP: search cost, reference table, Fourier peer.

Prints, in one process:

1. the basic problem (mu 0.4, beta 0.3, mean speed 1.7, Coulomb, w_max 3, u_max 10 by
   default): the full ``solve`` (search over every mode sequence up to five phases,
   refinement, switch alignment and verification) against one single-sequence exact
   multi-phase solve (the answer's sequence, or ``--baseline-modes``; from the constant
   speed, the same mesh and verification, no align stage), wall and CPU times (this
   process and its workers; the medians of ``--repeat`` alternate runs of both) and
   their ratios, the time by stage of both, the floor of the full search (its candidate
   NLPs shared perfectly over the workers, plus the baseline's work outside its own
   candidate NLPs, which the full search does too) and the load average;
2. with ``--table``: the reference rows (independent exact multi-phase collocation,
   several sequences and starts, re-simulated from rest) against ``solve``: value, gap,
   mode sequence, candidate count, time;
3. a strong black-box peer: the rotor speed as a Fourier series of ``--harmonics``
   harmonics about the mean (piecewise-linear between 96 knots), SLSQP on the compiled
   exact simulator (Xp of the orbit reached from rest), constraints ``0 <= w <= w_max``,
   ``|u| <= u_max``, ``N >= 0`` at 4 points per knot interval, ``--starts`` starts
   (constant speed and seeded random ones);
4. two settings the solver's code relies on, each against its alternative: CasADi's
   SX expansion (time per IPOPT iteration by stage, build included, of the whole search
   run in this process, with and without) and the re-simulation tolerance of
   ``ocp.verify.replay`` (``VERIFY_OPTIONS`` against the simulator's default
   ``ExactOptions()``, on the single-sequence optimum: wall time and the change of Xp).

Run: ``nice python benchmarks/bench_ocp.py [--w-max 3] [--u-max 10] [--table]
[--harmonics 6 12] [--starts 4] [--repeat 3]`` (``--harmonics`` alone: no peer).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import time

import numpy as np
from scipy.optimize import minimize
from timing import best_of

from derivation.model import numpy_functions
from ocp.problem import RotorProblem
from ocp.solver import SolverOptions, solve
from ocp.verify import rotor_states, run_kernel

# Independent references (exact multi-phase collocation, six mode sequences x three
# starts, re-simulated from rest): (friction, delta, w_max, u_max) -> (Xp, modes).
REFERENCES = {
    ("coulomb", 0.0, 2.0, 1.0): (1.0672, "+0"),
    ("coulomb", 0.0, 2.0, 3.0): (1.0959, "+-0+-"),
    ("coulomb", 0.0, 2.0, 10.0): (1.1823, "+-0+-"),
    ("coulomb", 0.0, 3.0, 1.0): (1.3010, "+0-0"),
    ("coulomb", 0.0, 3.0, 3.0): (1.4735, "+0-"),
    ("coulomb", 0.0, 3.0, 10.0): (1.4780, "+0-0"),
    ("stribeck", 2.0, 2.0, 1.0): (1.3141, "+-0+0"),
    ("stribeck", 2.0, 2.0, 3.0): (1.3290, "+-0+0"),
    ("stribeck", 2.0, 2.0, 10.0): (1.4099, "+-0+-"),
    ("stribeck", 2.0, 3.0, 1.0): (1.6925, "+-0+0"),
}
LETTER = {"forward": "+", "stick": "0", "backward": "-"}


def cpu_seconds() -> float:
    """CPU time of this process and of its finished children (the search's workers)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def timed_solve(problem: RotorProblem, options: SolverOptions):
    start, cpu = time.perf_counter(), cpu_seconds()
    result = solve(problem, options)
    return result, time.perf_counter() - start, cpu_seconds() - cpu


def code(result) -> str:
    return "".join(LETTER[m.value] for m in result.modes)


class FourierPeer:
    """w = mean + sum_k a_k cos(k theta) + b_k sin(k theta) at 96 knots, linear between."""

    def __init__(self, problem: RotorProblem, harmonics: int, knots: int = 96) -> None:
        self.problem = problem
        self.harmonics = harmonics
        self.knots = np.linspace(0.0, problem.T, knots + 1)
        theta = 2 * np.pi * self.knots / problem.T
        k = np.arange(1, harmonics + 1)[:, None]
        self.basis = np.vstack([np.cos(k * theta), np.sin(k * theta)])  # 2H x (n + 1)
        self.forces = numpy_functions()["forces"]
        self.evaluations = 0

    def program(self, c: np.ndarray):
        w = self.problem.omega + c @ self.basis
        u = np.diff(w) / np.diff(self.knots)
        return w, u

    def constraints(self, c: np.ndarray) -> np.ndarray:
        p = self.problem
        w, u = self.program(c)
        s = np.linspace(0.0, 1.0, 4, endpoint=False)
        tau = (self.knots[:-1, None] + np.diff(self.knots)[:, None] * s).ravel()
        alpha, speed, acc, _ = rotor_states(self.knots, u, 0.0, float(w[0]), tau)
        normal = self.forces(alpha, speed, acc, p.beta)[1]
        return np.concatenate(
            [w, p.w_max - w, p.u_max - np.abs(u), normal - p.normal_reaction_margin]
        )

    def xp(self, c: np.ndarray) -> float:
        """Xp of the orbit the box reaches from rest (compiled exact simulator)."""
        self.evaluations += 1
        w, u = self.program(c)
        _, record, _ = run_kernel(self.problem, self.knots, u, 0.0, float(w[0]), 0.0, 60, 1e-9)
        return float(record[-1, 0])

    def optimise(self, starts: int, seed: int = 0) -> tuple[float, np.ndarray]:
        rng = np.random.default_rng(seed)
        n = 2 * self.harmonics
        best = (-math.inf, np.zeros(n))
        for i in range(starts):
            c0 = (
                np.zeros(n)
                if i == 0
                else 0.15 * rng.standard_normal(n) / np.repeat(np.arange(1, self.harmonics + 1), 2)
            )
            found = minimize(
                lambda c: -self.xp(c),
                c0,
                method="SLSQP",
                constraints=[{"type": "ineq", "fun": self.constraints}],
                options={"maxiter": 60, "ftol": 1e-7, "eps": 1e-6},
            )
            if np.min(self.constraints(found.x)) >= -1e-6:
                value = self.xp(found.x)
                if value > best[0]:
                    best = (value, found.x)
        return best


def settings_against_alternatives(problem: RotorProblem, result) -> None:
    """SX expansion per IPOPT iteration by stage; the replay's DOP853 tolerance."""
    import dataclasses

    import ocp.verify as verify_module
    from capsule.solvers.exact import ExactOptions
    from ocp.settings import SETTINGS

    # The whole default search, in this process (its mix of coarse NLPs: every sequence
    # and start), with the coarse stages expanded as set and not: time (build included)
    # per IPOPT iteration by stage kind.
    per_iteration: dict[bool, dict[str, float]] = {}
    for expand in (True, False):
        screen = dataclasses.replace(SETTINGS.screen, expand=expand)
        options = SolverOptions(workers=1, settings=dataclasses.replace(SETTINGS, screen=screen))
        stages: dict[str, list[float]] = {}
        for stage in solve(problem, options).stages:
            kind = stage.name.split(" ")[0]
            total = stages.setdefault(kind, [0.0, 0])
            total[0] += stage.wall_time_s
            total[1] += stage.iterations
        per_iteration[expand] = {k: w / max(n, 1) for k, (w, n) in stages.items()}
    expanded = {"screen", "grow"} if SETTINGS.screen.expand else set()
    print(f"SX expansion (stages expanded in the solver: {', '.join(sorted(expanded))}):")
    for kind, on in per_iteration[True].items():
        off = per_iteration[False].get(kind, math.nan)
        print(
            f"  {kind}: {1e3 * on:.1f} ms per IPOPT iteration with the solver's setting "
            f"({'expanded' if kind in expanded else 'not expanded'}), {1e3 * off:.1f} ms "
            f"unexpanded (unexpanded / setting {off / on:.2f})"
        )
    knots, u = result.knots, result.u_intervals
    alpha0, w0 = float(result.alpha[0]), float(result.w[0])
    saved, walls, xps = verify_module.VERIFY_OPTIONS, {}, {}
    try:
        for label, exact_options in (("replay", saved), ("default", ExactOptions())):
            verify_module.VERIFY_OPTIONS = exact_options
            walls[label], run = best_of(
                lambda: verify_module.replay(problem, knots, u, alpha0, w0, x0=0.0, v0=0.0,
                                             periods=5)
            )  # fmt: skip
            xps[label] = float(run.displacement_per_period)
    finally:
        verify_module.VERIFY_OPTIONS = saved
    print(
        f"replay of 5 periods from rest: rtol {saved.rtol:g} {walls['replay']:.3f} s, the "
        f"simulator's default rtol {ExactOptions().rtol:g} {walls['default']:.3f} s "
        f"(default / replay {walls['default'] / walls['replay']:.2f}); |Xp difference| "
        f"{abs(xps['replay'] - xps['default']):.1e}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--w-max", type=float, default=3.0)
    parser.add_argument("--u-max", type=float, default=10.0)
    parser.add_argument("--friction", default="coulomb", choices=("coulomb", "stribeck"))
    parser.add_argument(
        "--baseline-modes", default=None, help="baseline sequence (default: the answer's)"
    )
    parser.add_argument("--table", action="store_true", help="also run the reference rows")
    parser.add_argument("--harmonics", type=int, nargs="*", default=[6, 12])
    parser.add_argument("--starts", type=int, default=4)
    parser.add_argument(
        "--repeat", type=int, default=3, help="runs of the full search and of the baseline"
    )
    args = parser.parse_args()
    delta = 2.0 if args.friction == "stribeck" else 0.0
    problem = RotorProblem(w_max=args.w_max, u_max=args.u_max, friction=args.friction, delta=delta)
    print(
        f"problem: {args.friction} mu 0.4 beta 0.3 mean speed 1.7 "
        f"w_max {args.w_max:g} u_max {args.u_max:g}"
    )

    # Warm-up (imports, compiled kernel cache) outside the timings.
    solve(problem, SolverOptions(intervals=40, mode_sequences=("+0",), refine=1, grow=0))

    # The baseline: the answer's own sequence alone, from the constant speed, on the same
    # mesh, verified the same way, without the align stage (one exact multi-phase solve).
    # Both are run ``--repeat`` times, alternately, so that a slow spell of the machine
    # falls on both: the ratio is that of the median times.
    def baseline_options(full) -> SolverOptions:
        return SolverOptions(
            mode_sequences=(args.baseline_modes or code(full),),
            grow=0,
            refine=1,
            pumped_start=False,
            align_switches=False,
        )

    runs: dict[str, list[tuple[float, float, float]]] = {"full": [], "single": []}
    for _ in range(max(1, args.repeat)):  # (wall s, CPU s, Xp) of each run
        full, wall, cpu = timed_solve(problem, SolverOptions())
        runs["full"].append((wall, cpu, full.Xp))
        single, wall, cpu = timed_solve(problem, baseline_options(full))
        runs["single"].append((wall, cpu, single.Xp))
    median = {k: np.median(np.array(v)[:, :2], axis=0) for k, v in runs.items()}
    (t_full, cpu_full), (t_single, cpu_single) = median["full"], median["single"]
    for name, result, key in (("single sequence", single, "single"), ("full search", full, "full")):
        v = result.verification
        walls = ", ".join(f"{run[0]:.2f}" for run in runs[key])
        same = len({run[2] for run in runs[key]}) == 1
        print(
            f"{name:>16}: {result.status.value} Xp {result.Xp:.5f} "
            f"(from rest {v.Xp_from_rest if v else math.nan:.5f}) modes {code(result)} "
            f"candidates {len(result.candidates)}; median wall {median[key][0]:.2f} s "
            f"(runs {walls}), CPU {median[key][1]:.2f} s; "
            f"{'the same Xp in every run' if same else 'Xp DIFFERS between runs'}"
        )
    ratios = ", ".join(
        f"{f[0] / s[0]:.2f}" for f, s in zip(runs["full"], runs["single"], strict=True)
    )
    print(
        f"full / single: wall-time ratio {t_full / t_single:.2f} (of the medians; run by run "
        f"{ratios}), CPU-time ratio {cpu_full / cpu_single:.2f} (target: wall within 3)"
    )
    by_kind = {}
    for name, result in (("single", single), ("full", full)):
        stages = by_kind[name] = {}
        for stage in result.stages:
            kind = stage.name.split(" ")[0]
            stages[kind] = stages.get(kind, 0.0) + stage.wall_time_s
        print(
            f"  {name}: time by stage kind (sum over workers): "
            + ", ".join(f"{k} {v:.2f} s" for k, v in stages.items())
        )
    # What the full search cannot beat with its workers always busy: its candidate NLPs
    # shared over the workers, plus the work it shares with the baseline outside the
    # baseline's own candidate NLPs (rotor feasibility, verification, polish, energy
    # figures), done once the answer is known.
    searched = ("screen", "grow", "refine", "align")
    workers = SolverOptions().workers
    search_work = sum(by_kind["full"].get(k, 0.0) for k in searched)
    last_single = runs["single"][-1][0]
    common = last_single - sum(by_kind["single"].get(k, 0.0) for k in searched)
    floor = search_work / workers + common
    print(
        f"  floor of the full search (last runs): its candidate NLPs {search_work:.2f} s / "
        f"{workers} workers + the baseline's work outside its candidate NLPs {common:.2f} s "
        f"= {floor:.2f} s, {floor / last_single:.2f} x the single-sequence solve"
    )
    print("  load average (1, 5, 15 min): " + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    settings_against_alternatives(problem, single)

    if args.table:
        print("\nfriction | w_max | u_max | ocp Xp | best known | gap | modes | candidates | s")
        for (friction, d, w_max, u_max), (reference, ref_modes) in REFERENCES.items():
            row = RotorProblem(w_max=w_max, u_max=u_max, friction=friction, delta=d)
            result, wall, _ = timed_solve(row, SolverOptions())
            xp = result.Xp if result.converged else math.nan
            print(
                f"{friction} {d:g} | {w_max:g} | {u_max:g} | {xp:.4f} | {reference:.4f} "
                f"({ref_modes}) | {100 * (xp / reference - 1):+.2f}% | {code(result)} | "
                f"{len(result.candidates)} | {wall:.1f}",
                flush=True,
            )

    for harmonics in args.harmonics:
        peer = FourierPeer(problem, harmonics)
        start = time.perf_counter()
        value, _ = peer.optimise(args.starts)
        wall = time.perf_counter() - start
        print(
            f"Fourier peer, {harmonics} harmonics, SLSQP, {args.starts} starts: Xp {value:.5f} "
            f"({peer.evaluations} simulations, {wall:.1f} s); collocation search "
            f"{full.Xp:.5f} in {t_full:.1f} s ({100 * (full.Xp / value - 1):+.2f}%)",
            flush=True,
        )


if __name__ == "__main__":
    main()
