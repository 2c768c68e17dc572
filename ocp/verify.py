"""Verification of an optimal rotor profile by exact stick-slip re-simulation.

The optimum's control is piecewise constant on the collocation intervals, so
``capsule.rotor.PiecewiseAcceleration(knots, u, alpha0, w0)`` replays exactly the
rotor profile the OCP used. ``capsule.simulate`` (exact event-driven stick-slip) then
runs it for several periods from the OCP's initial state and from rest. Reported: the
re-simulated Xp (last period), its relative mismatch with the OCP's Xp, the
periodicity residual and the minimum normal reaction on a dense grid (20 points per
control interval, evaluated from the generated ``forces`` function, independently of
the collocation points). A mismatch above 1 % or a lift-off fails the verification.
"""

from __future__ import annotations

import math

import numpy as np

from capsule.results import Regime
from capsule.solvers.exact import ExactOptions
from derivation.model import numpy_functions
from ocp.problem import RotorProblem
from ocp.result import OcpResult, Verification

TOLERANCE = 0.01
MAX_PERIODS = 12  # periods from rest when the first ones have not settled
# DOP853 tolerances of the re-simulation: 1e-9 is far below the 1 % test and 2.5x
# faster than the simulator's default 1e-12 (it integrates every control interval).
VERIFY_OPTIONS = ExactOptions(rtol=1e-9, atol=1e-11, max_step_fraction=0.5)
# Lift-off is ``N < margin - LIFT_OFF_TOLERANCE`` (N in units of M g): touching the margin
# (as N = 0 at Omega = Omegamax) is not lift-off. Same sign convention as the simulator's
# ``liftoff_tolerance`` (``min N < -liftoff_tolerance`` is lift-off).
LIFT_OFF_TOLERANCE = 1e-6


def parameters_for(problem: RotorProblem, alpha0: float, w0: float, x0: float, v0: float):
    """``capsule.parameters.Parameters`` of ``problem`` for the simulator.

    ``w0`` becomes ``omega`` (the mean speed when ``w0 <= 0``); ``alpha0, x0, v0`` the
    initial rotor angle, position and velocity.
    """
    from capsule.parameters import Parameters

    return Parameters(
        mu=problem.mu,
        beta=problem.beta,
        omega=w0 if w0 > 0 else problem.mean_speed,
        alpha0=alpha0,
        x0=x0,
        v0=v0,
        friction=problem.friction,
        delta=problem.friction_exponent,
        eta=problem.eta,
    )


def clean_knots(knots, u) -> tuple[np.ndarray, np.ndarray]:
    """Drop zero-width intervals (vanished phases) so the knots increase strictly."""
    knots = np.asarray(knots, float)
    u = np.asarray(u, float)
    widths = np.diff(knots)
    keep = widths > 1e-12 * max(1.0, abs(knots[-1]))
    new_knots = np.concatenate([[knots[0]], knots[1:][keep]])
    new_knots[-1] = knots[-1]
    return new_knots, u[keep]


def replay(
    problem: RotorProblem,
    knots: np.ndarray,
    u: np.ndarray,
    alpha0: float,
    w0: float,
    *,
    x0: float,
    v0: float,
    periods: int,
):
    """Exact simulation of the box under the periodic piecewise-acceleration rotor.

    Returns the ``capsule.simulate.SimulationResult`` (``boundary_X``, ``boundary_V`` at
    the period boundaries, ``tau, X, V`` histories, ``regime``, ``min_normal_reaction``).
    """
    from capsule.rotor import PiecewiseAcceleration
    from capsule.simulate import simulate

    knots, u = clean_knots(knots, u)
    rotor = PiecewiseAcceleration(
        tuple(knots - knots[0]), tuple(u), alpha0=alpha0, w0=w0, speed_tolerance=1e-6
    )
    params = parameters_for(problem, alpha0, w0, x0, v0)
    return simulate(
        params,
        solver="exact",
        rotor=rotor,
        k=periods - 1,
        periods=periods,
        liftoff_tolerance=LIFT_OFF_TOLERANCE,
        record=False,
        exact_options=VERIFY_OPTIONS,
    )


def dense_min_normal_reaction(
    beta: float, knots, u, alpha0: float, w0: float, points: int = 20
) -> float:
    """Minimum of ``N`` over the replayed rotor profile, ``points`` per interval (both ends)."""
    forces = numpy_functions()["forces"]
    knots = np.asarray(knots, float)
    u = np.asarray(u, float)
    s = np.linspace(0.0, 1.0, points)
    a, w = alpha0, w0
    minimum = math.inf
    for i, ui in enumerate(u):
        h = knots[i + 1] - knots[i]
        t = s * h
        alpha = a + w * t + 0.5 * ui * t * t
        speed = w + ui * t
        normal = forces(alpha, speed, ui * np.ones_like(t), beta)[1]
        minimum = min(minimum, float(np.min(normal)))
        a, w = a + w * h + 0.5 * ui * h * h, w + ui * h
    return minimum


def verify(result: OcpResult, periods: int = 3) -> Verification:
    """Re-simulate ``result``'s rotor profile exactly; see the module docstring.

    Two periods from the OCP's initial state (the first gives the mismatch, the pair the
    periodicity residual) and ``periods`` from rest (its last period is ``Xp_from_rest``;
    ``MAX_PERIODS`` when the last two differ by more than 1e-4 relative).
    """
    problem = result.problem
    alpha0, w0 = float(result.alpha[0]), float(result.w[0])
    knots, u = result.knots, result.u_intervals
    min_normal = dense_min_normal_reaction(problem.beta, knots, u, alpha0, w0)
    Xp = float(result.Xp)
    try:
        run = replay(problem, knots, u, alpha0, w0, x0=0.0, v0=float(result.V[0]), periods=2)
        rest = replay(problem, knots, u, alpha0, w0, x0=0.0, v0=0.0, periods=periods)
        settled = np.diff(rest.boundary_X)[-2:] if rest.success else np.zeros(2)
        if rest.success and abs(settled[1] - settled[0]) > 1e-4 * max(abs(Xp), 1e-12):
            # Without stick phases (and with Stribeck's weaker damping) the approach to
            # the periodic orbit is slow: simulate longer before comparing.
            rest = replay(
                problem, knots, u, alpha0, w0, x0=0.0, v0=0.0, periods=max(periods, MAX_PERIODS)
            )
        if not (run.success and rest.success) or run.regime is Regime.LIFT_OFF:
            raise RuntimeError(run.message if not run.success else rest.message)
        steps = np.diff(run.boundary_X)
        steps_rest = np.diff(rest.boundary_X)
        v_end = float(run.boundary_V[1])
    except Exception as error:  # the simulator's failure is a failed verification, reported
        return Verification(
            False,
            Xp,
            math.nan,
            math.nan,
            math.inf,
            math.inf,
            math.nan,
            min_normal,
            periods,
            "lift_off"
            if min_normal < problem.normal_reaction_margin - LIFT_OFF_TOLERANCE
            else "unknown",
            f"simulation failed: {type(error).__name__}: {error}",
        )
    from_state, from_rest = float(steps[0]), float(steps_rest[-1])
    scale = max(abs(Xp), 1e-12)
    mismatch_state = abs(from_state - Xp) / scale
    mismatch_rest = abs(from_rest - Xp) / scale
    periodicity = max(abs(v_end - float(result.V[0])), abs(float(steps[1]) - from_state))
    lift_off = min_normal < problem.normal_reaction_margin - LIFT_OFF_TOLERANCE
    regime = run.regime.value
    problems = []
    if mismatch_state > TOLERANCE:
        problems.append(f"Xp mismatch from the OCP state {100 * mismatch_state:.2f}% > 1%")
    if mismatch_rest > TOLERANCE:
        problems.append(f"Xp mismatch from rest {100 * mismatch_rest:.2f}% > 1%")
    if lift_off:
        problems.append(
            f"normal reaction {min_normal:.3g} below margin {problem.normal_reaction_margin}"
        )
    return Verification(
        passed=not problems,
        Xp_ocp=Xp,
        Xp_from_ocp_state=from_state,
        Xp_from_rest=from_rest,
        mismatch_from_ocp_state=mismatch_state,
        mismatch_from_rest=mismatch_rest,
        periodicity_residual=periodicity,
        min_normal_reaction=min_normal,
        periods=len(rest.boundary_X) - 1,
        regime=regime,
        message="; ".join(problems) if problems else "passed",
    )
