"""Baselines of the rotor OCP: rotor feasibility, and the constant-speed motion.

``decide_rotor_feasibility`` decides whether any admissible periodic rotor profile
exists (the box does not enter N, w or u); ``constant_speed_steady_state`` is the
exact simulator's steady state at constant speed (the reference the gains are over, and
a first guess); ``best_constant_speed`` the admissible constant speed of largest mean
velocity (free period).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ocp.problem import RotorProblem
from ocp.reference import (  # noqa: F401  (re-exported: the baselines' public names)
    ConstantSpeedSteadyState,
    constant_mean_speed,
    constant_speed_reference,
    constant_speed_steady_state,
)
from ocp.result import StageStats
from ocp.transcription import rotor_feasibility_nlp

SUCCESS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}


def _ipopt_status(stats: dict) -> str:
    return str(stats.get("return_status", "unknown"))


def rotor_feasibility(
    problem: RotorProblem, intervals: int = 60, degree: int = 3
) -> tuple[bool, str, StageStats]:
    """Is there a periodic rotor profile meeting N >= margin, 0 <= w <= w_max, |u| <= u_max?

    The box's motion does not enter these constraints, so this decides feasibility of the
    whole OCP (up to IPOPT's local infeasibility detection). See ``rotor_feasibility_nlp``.
    """
    solver, bounds, x0 = rotor_feasibility_nlp(problem, intervals, degree)
    start = time.perf_counter()
    solver(x0=x0, **bounds)
    stats = solver.stats()
    status = _ipopt_status(stats)
    stage = StageStats(
        f"rotor_feasibility ({intervals} intervals, degree {degree})",
        int(stats.get("iter_count", 0)),
        time.perf_counter() - start,
        status,
    )
    return status in SUCCESS, status, stage


COARSE_FEASIBILITY_MESH = (60, 3)  # intervals, degree of the first (cheap) feasibility check


def decide_rotor_feasibility(
    problem: RotorProblem, intervals: int, degree: int
) -> tuple[bool, str, list[StageStats]]:
    """``rotor_feasibility`` on the coarse mesh, retried on the problem's own mesh.

    IPOPT's infeasibility detection is local and mesh dependent: a failure on the coarse
    60-interval mesh is confirmed on ``intervals`` / ``degree`` (the mesh of the OCP)
    before the problem is declared infeasible. Returns (feasible, IPOPT statuses joined
    by "; ", stages).
    """
    feasible, status, stage = rotor_feasibility(problem, *COARSE_FEASIBILITY_MESH)
    stages = [stage]
    statuses = [f"{status} at {COARSE_FEASIBILITY_MESH[0]} intervals"]
    if not feasible and (int(intervals), int(degree)) != COARSE_FEASIBILITY_MESH:
        feasible, status, stage = rotor_feasibility(problem, int(intervals), int(degree))
        stages.append(stage)
        statuses.append(f"{status} at {intervals} intervals, degree {degree}")
    return feasible, "; ".join(statuses), stages


def best_constant_speed(
    problem: RotorProblem, samples: int = 120, periods: int = 8
) -> tuple[float, float]:
    """The admissible constant speed of largest mean velocity Vp, and that Vp (simulator).

    Admissible: ``Omega <= min(w_max, Omegamax)`` (Eq. 12; lift-off above it), the
    period ``2 pi / Omega`` within ``[period_min, period_max]`` and ``N >= margin``.
    Vp = Xp(Omega) * Omega / (2 pi) from the exact steady state on ``samples`` speeds
    (the upper end included, where Vp is typically largest), refined by a bounded
    scalar search between the best sample's neighbours. ``(nan, nan)`` if none is
    admissible.
    """
    from scipy.optimize import minimize_scalar

    from capsule.limits import characteristic_limits

    omega_max = characteristic_limits(problem.model.holding_coefficient, problem.beta).get(
        "omega_max"
    )
    upper = problem.w_max if omega_max is None else min(problem.w_max, float(omega_max))
    upper = min(upper, 2.0 * math.pi / problem.period_min)
    lower = 2.0 * math.pi / problem.period_max
    if not upper > lower:
        return math.nan, math.nan

    def vp(omega: float) -> float:
        ref = constant_speed_steady_state(problem, periods, omega=omega)
        if not ref.feasible or not math.isfinite(ref.Xp):
            return -math.inf
        return ref.Xp * omega / (2.0 * math.pi)

    speeds = np.linspace(lower, upper, samples)
    values = np.array([vp(float(w)) for w in speeds])
    i = int(np.argmax(values))
    if not np.isfinite(values[i]):
        return math.nan, math.nan
    best_speed, best_vp = float(speeds[i]), float(values[i])
    a, b = speeds[max(i - 1, 0)], speeds[min(i + 1, samples - 1)]
    if b > a:
        found = minimize_scalar(
            lambda w: -vp(w), bounds=(a, b), method="bounded", options={"xatol": 1e-6}
        )
        if found.success and -found.fun > best_vp:
            best_speed, best_vp = float(found.x), float(-found.fun)
    return best_speed, best_vp
