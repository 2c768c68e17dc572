"""Benchmark of the optimal rotor-speed OCP (issue 5): gains, solve time, black-box peer.

Prints, for the basic problem (mu = 0.4, beta = 0.3, mean speed 1.7, Coulomb, exact
multi-phase formulation, 200 intervals; w_max and u_max from the command line):

* the optimum Xp, its verified value and the solve time (target: converged <= 10 s);
* the gain over constant speed at the same mean speed (Xp ratio);
* the gain over the best constant speed within the same bounds (mean velocity Vp
  ratio, since a different constant speed has a different period; speeds up to
  min(w_max, Omega_max) scanned with the exact simulator);
* a black-box peer: rotor speed as a few Fourier harmonics around the mean speed,
  optimised with scipy (Nelder-Mead, constraint penalties) on the exact simulator; the
  collocation optimum should be at least as good and much faster.

Run: ``python benchmarks/bench_ocp.py [--w-max 3] [--u-max 10] [--harmonics 3]
[--peer-evaluations 150] [--friction coulomb|stribeck]``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.optimize import minimize

from capsule.parameters import Parameters
from capsule.rotor import PiecewiseAcceleration
from capsule.simulate import simulate
from ocp.problem import RotorProblem
from ocp.solve import SolverOptions, best_constant_speed, solve
from ocp.verify import VERIFY_OPTIONS, dense_min_normal_reaction


class FourierPeer:
    """w(tau) = mean + sum_k a_k cos(k theta) + b_k sin(k theta), theta = 2 pi tau / T,
    replayed as piecewise-linear speed (piecewise-constant u) on ``intervals`` intervals,
    with the mean corrected so that one period is exactly one revolution."""

    def __init__(self, problem: RotorProblem, harmonics: int, intervals: int = 48) -> None:
        self.problem = problem
        self.harmonics = harmonics
        self.T = problem.T
        self.knots = np.linspace(0.0, self.T, intervals + 1)
        self.evaluations = 0

    def speeds(self, c: np.ndarray) -> np.ndarray:
        theta = 2 * np.pi * self.knots / self.T
        w = np.zeros_like(theta)
        for k in range(1, self.harmonics + 1):
            w += c[2 * k - 2] * np.cos(k * theta) + c[2 * k - 1] * np.sin(k * theta)
        h = np.diff(self.knots)
        turn = np.sum(0.5 * (w[1:] + w[:-1]) * h)
        return w + (2 * np.pi - turn) / self.T  # trapezoid mean = mean speed exactly

    def xp(self, c: np.ndarray) -> tuple[float, float]:
        """(Xp, constraint violation) of the profile with coefficients ``c``."""
        p = self.problem
        w = self.speeds(c)
        u = np.diff(w) / np.diff(self.knots)
        violation = max(0.0, np.max(w) - p.w_max, -np.min(w), np.max(np.abs(u)) - p.u_max)
        min_n = dense_min_normal_reaction(p.beta, self.knots, u, 0.0, float(w[0]))
        violation = max(violation, p.normal_reaction_margin - min_n)
        if violation > 0:
            return math.nan, violation
        self.evaluations += 1
        rotor = PiecewiseAcceleration(tuple(self.knots), tuple(u), alpha0=0.0, w0=float(w[0]))
        params = Parameters(
            mu=p.mu, beta=p.beta, omega=p.mean_speed, friction=p.friction, delta=p.friction_exponent
        )
        run = simulate(
            params,
            solver="exact",
            rotor=rotor,
            k=2,
            periods=3,
            record=False,
            exact_options=VERIFY_OPTIONS,
        )
        return (float(run.Xp) if run.success else math.nan), 0.0

    def objective(self, c: np.ndarray) -> float:
        xp, violation = self.xp(c)
        if violation > 0 or not math.isfinite(xp):
            return 10.0 + 100.0 * violation
        return -xp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--w-max", type=float, default=3.0)
    parser.add_argument("--u-max", type=float, default=10.0)
    parser.add_argument("--friction", default="coulomb", choices=("coulomb", "stribeck"))
    parser.add_argument("--intervals", type=int, default=200)
    parser.add_argument("--harmonics", type=int, default=3)
    parser.add_argument("--peer-evaluations", type=int, default=150)
    args = parser.parse_args()
    delta = 2.0 if args.friction == "stribeck" else 0.0
    problem = RotorProblem(w_max=args.w_max, u_max=args.u_max, friction=args.friction, delta=delta)

    start = time.perf_counter()
    result = solve(problem, SolverOptions(intervals=args.intervals))
    wall = time.perf_counter() - start
    s = result.summary()
    print(
        f"problem: {args.friction} mu=0.4 beta=0.3 mean speed 1.7 w_max={args.w_max} u_max={args.u_max}"
    )
    print(
        f"collocation: status={s['status']} Xp={s['Xp']:.5f} Xp_verified={s['Xp_verified']:.5f} "
        f"verification_error={s['verification_error']:.2e} modes={'-'.join(s['modes'])}"
    )
    print(
        f"  solve_time_s={s['solve_time_s']:.2f} (wall incl. verification {wall:.2f} s; target <= 10 s)"
    )
    print(
        f"constant speed 1.7: Xp={s['Xp_constant_speed']:.5f}; gain Xp/Xp_const = "
        f"{s['gain_over_constant_speed']:.3f}"
    )

    # Where the time goes: NLP build + IPOPT per stage (solve_time_s), verification apart.
    for stage in result.stages:
        print(
            f"  stage {stage.name:<55} {stage.iterations:4d} it {stage.wall_time_s:6.2f} s "
            f"{stage.return_status}"
        )
    speed, vp_best = best_constant_speed(problem)  # same definition as --free-period
    xp_best = vp_best * 2 * math.pi / speed
    print(
        f"best constant speed within bounds: Omega={speed:.4f} Vp={vp_best:.5f} (Xp={xp_best:.5f}); "
        f"gain Vp/Vp_best = {s['Vp'] / vp_best:.3f}"
    )

    peer = FourierPeer(problem, args.harmonics)
    start = time.perf_counter()
    c0 = np.zeros(2 * args.harmonics)
    opt = minimize(
        peer.objective,
        c0,
        method="Nelder-Mead",
        options={
            "maxfev": args.peer_evaluations,
            "initial_simplex": np.vstack([c0, c0 + 0.2 * np.eye(c0.size)]),
            "xatol": 1e-4,
            "fatol": 1e-6,
        },
    )
    peer_time = time.perf_counter() - start
    peer_xp = -opt.fun if opt.fun < 0 else math.nan
    print(
        f"black-box peer ({args.harmonics} harmonics, Nelder-Mead on the exact simulator, "
        f"{opt.nfev} evaluations, {peer.evaluations} simulations): Xp={peer_xp:.5f} in {peer_time:.1f} s"
    )
    print(
        f"collocation / peer: Xp ratio {s['Xp'] / peer_xp:.3f}, time ratio "
        f"{peer_time / max(s['solve_time_s'], 1e-9):.1f}x faster"
    )


if __name__ == "__main__":
    main()
