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
from dataclasses import dataclass

import numpy as np

from ocp.guesses import Trajectory
from ocp.problem import RotorProblem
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


@dataclass(frozen=True)
class ConstantSpeedSteadyState:
    """Steady periodic motion at constant speed ``omega`` (exact simulator).

    Attributes:
        trajectory: the last simulated period (used as an initial guess even when the
            constant speed lifts off: the planar model past its validity still gives a
            useful starting motion).
        Xp: displacement per period; NaN when the constant speed lifts off
            (``regime == "lift_off"``, Omega above Omegamax, Eq. 12): the planar model
            does not hold there, so no number is reported.
        feasible: admissible in the OCP (``w <= w_max`` and ``N >= margin``).
        regime: the simulator's regime (``rest``, ``forward``, ..., ``lift_off``), or
            ``"unknown"`` when the simulation failed.
        omega: the constant rotor speed simulated (its period is ``2 pi / omega``).
    """

    trajectory: Trajectory
    Xp: float
    feasible: bool
    regime: str
    omega: float = math.nan


def constant_mean_speed(problem: RotorProblem) -> float:
    """The constant rotor speed the OCP's gains are over.

    Fixed period: ``2 pi / T``, the one constant speed that makes one revolution per
    period (``problem.omega`` unless ``period`` is given). Free period:
    ``problem.omega`` (the period is then chosen by the optimum).
    """
    if problem.free_period:
        return problem.omega
    return 2.0 * math.pi / problem.T


def constant_speed_steady_state(
    problem: RotorProblem, periods: int = 8, omega: float | None = None
) -> ConstantSpeedSteadyState:
    """Steady periodic motion at a constant rotor speed, exact simulator.

    The speed is ``omega`` when given (its period ``2 pi / omega``). Otherwise it is the
    problem's constant mean speed: for a fixed period ``T`` the rotor must make one
    revolution in ``T``, so the only constant speed is ``2 pi / T`` (``problem.omega``
    when ``period`` is not given); with a free period it is ``problem.omega``, the
    speed the ``Vp_constant_speed`` reference is documented at. The last of
    ``periods`` periods simulated from rest is the steady state.
    """
    from capsule.rotor import ConstantSpeed
    from capsule.simulation import simulate
    from ocp.verify import NORMAL_MARGIN_TOLERANCE, parameters_for

    w = constant_mean_speed(problem) if omega is None else float(omega)
    T = 2.0 * math.pi / w
    alpha0 = 0.0 if problem.alpha0 is None else problem.alpha0
    params = parameters_for(problem, alpha0, w, 0.0, 0.0)
    run = simulate(
        params,
        solver="exact",
        rotor=ConstantSpeed(w, alpha0),
        k=periods - 1,
        periods=periods,
        ignore_lift_off=True,  # a guess is still useful when constant speed lifts off
        liftoff_tolerance=NORMAL_MARGIN_TOLERANCE,
    )
    tau = np.asarray(run.tau, float) if run.success else np.zeros(0)
    # The simulated horizon is periods * T; rounding may leave the last period with a
    # single sample, which is no trajectory.
    last = tau >= (periods - 1) * T * (1.0 - 1e-12) - 1e-9
    if np.count_nonzero(last) < 2:
        t = np.linspace(0.0, T, 50)
        traj = Trajectory(
            t, 0 * t, 0 * t, alpha0 + w * t, np.full_like(t, w), np.array([0.0, T]), np.zeros(1), T
        )
        return ConstantSpeedSteadyState(traj, math.nan, False, "unknown", w)
    t = tau[last] - (periods - 1) * T
    X = np.asarray(run.X, float)[last]
    traj = Trajectory(
        t,
        X - X[0],
        np.asarray(run.V, float)[last],
        alpha0 + w * t,
        np.full_like(t, w),
        np.array([0.0, T]),
        np.array([0.0]),
        T,
    )
    lifts_off = run.min_normal_reaction < problem.normal_reaction_margin - NORMAL_MARGIN_TOLERANCE
    planar_lift_off = run.min_normal_reaction < -NORMAL_MARGIN_TOLERANCE
    # Past lift-off (N < 0) the planar model is invalid: no Xp. Above a positive margin
    # only, the motion is valid but not admissible: Xp is reported, feasible is False.
    Xp = math.nan if planar_lift_off else float(run.displacement_per_period)
    regime = "lift_off" if planar_lift_off else run.regime.value
    feasible = w <= problem.w_max and not lifts_off
    return ConstantSpeedSteadyState(traj, Xp, feasible, regime, w)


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


def constant_speed_reference(
    problem: RotorProblem, periods: int = 8
) -> tuple[Trajectory, float, bool]:
    """``(trajectory, Xp, feasible)`` of ``constant_speed_steady_state`` (Xp NaN at lift-off)."""
    ref = constant_speed_steady_state(problem, periods)
    return ref.trajectory, ref.Xp, ref.feasible
