"""The constant-speed steady state: the reference every gain is over, and a first guess.

The exact simulator's periodic motion at the problem's constant mean speed (or a given
speed). Below the result and figure modules (``ocp.plots`` draws it beside an optimum);
``ocp.baselines`` re-exports these names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ocp.problem import RotorProblem
from ocp.profiles import NORMAL_MARGIN_TOLERANCE, parameters_for
from ocp.trajectory import Trajectory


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


def constant_speed_reference(
    problem: RotorProblem, periods: int = 8
) -> tuple[Trajectory, float, bool]:
    """``(trajectory, Xp, feasible)`` of ``constant_speed_steady_state`` (Xp NaN at lift-off)."""
    ref = constant_speed_steady_state(problem, periods)
    return ref.trajectory, ref.Xp, ref.feasible
