"""Pure functions of a solution's profiles, below every solver module of ``ocp``.

What an ``OcpResult`` computes about itself (its rotor program, the simulator's
parameters, the chattering measures of its control, the motor limits its energy figures
exceed) lives here, so that ``ocp.result`` imports no solver, verifier or figure
module; ``ocp.verify`` and ``ocp.energy`` re-export these names.
Imports numpy and ``capsule`` only.
"""

from __future__ import annotations

import numpy as np

from ocp.problem import RotorProblem
from ocp.settings import SETTINGS

# A verified optimum breaks its normal-reaction bound when ``N < margin -
# NORMAL_MARGIN_TOLERANCE`` (N in units of M g): the NLP holds N on its bound only to its
# own tolerance, so touching the margin (as N = 0 at Omega = Omegamax) is not lift-off.
# Looser than the simulator's lift-off test (``capsule.solvers.drive.LIFT_OFF_TOLERANCE``,
# a rounding guard for the planar model), whose sign convention it shares.
NORMAL_MARGIN_TOLERANCE = 1e-6


def parameters_for(problem: RotorProblem, alpha0: float, w0: float, x0: float, v0: float):
    """``capsule.parameters.Parameters`` of ``problem`` for the simulator.

    ``w0`` becomes ``omega`` (the mean speed when ``w0 <= 0``); ``alpha0, x0, v0`` the
    initial rotor angle, position and velocity.
    """
    from capsule.parameters import Parameters

    return Parameters(
        beta=problem.beta,
        omega=w0 if w0 > 0 else problem.omega,
        alpha0=alpha0,
        x0=x0,
        v0=v0,
        eta=problem.eta,
        **problem.model.attributes(),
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


REVERSAL_THRESHOLD = SETTINGS.control.reversal_threshold  # ocp.settings.ControlSettings


def live_controls(knots, u) -> np.ndarray:
    """The controls of the intervals of positive width, in time order."""
    knots, u = np.asarray(knots, float), np.asarray(u, float)
    if u.size == 0:
        return u
    widths = np.diff(knots)
    return u[widths > 1e-12 * max(1.0, float(knots[-1] - knots[0]))]


def total_variation(u, u_max: float) -> float:
    """``sum |u_(k+1) - u_k| / (2 u_max)``, cyclic (the period's last back to its first)."""
    u = np.asarray(u, float)
    if u.size < 2:
        return 0.0
    return float(np.sum(np.abs(np.diff(np.append(u, u[0])))) / (2.0 * u_max))


def reversals(u, u_max: float, threshold: float = REVERSAL_THRESHOLD) -> int:
    """Local extrema of the cyclic sequence ``u`` with a swing above ``threshold * 2 u_max``.

    A zigzag filter: starting at the global maximum, a reversal is counted when ``u``
    moves back from its running extreme by more than the threshold.
    """
    u = np.asarray(u, float)
    if u.size < 2:
        return 0
    level = threshold * 2.0 * u_max
    start = int(np.argmax(u))
    cycle = np.append(np.roll(u, -start), u[start])
    falling, extreme, found = True, cycle[0], 0
    for value in cycle[1:]:
        if falling:
            if value < extreme:
                extreme = value
            elif value - extreme > level:
                found, falling, extreme = found + 1, False, value
        elif value > extreme:
            extreme = value
        elif extreme - value > level:
            found, falling, extreme = found + 1, True, value
    # The walk ends back at the global maximum: the extrema found, plus that maximum.
    return found + 1 if found else 0


def control_measures(knots, u, u_max: float) -> dict[str, float | int]:
    """``control_total_variation`` and ``control_switches`` of a piecewise-constant control."""
    live = live_controls(knots, u)
    return {
        "control_total_variation": total_variation(live, u_max),
        "control_switches": reversals(live, u_max),
    }


def limit_violations(figures, motor, tolerance: float = 1e-6) -> list[str]:
    """The motor limits the re-simulated orbit exceeds (relative ``tolerance``)."""
    if figures is None or motor is None:
        return []
    problems = []
    if figures.peak_voltage > motor.voltage_limit * (1.0 + tolerance):
        problems.append(f"voltage {figures.peak_voltage:.4g} > limit {motor.voltage_limit:.4g}")
    if figures.peak_current > motor.current_limit * (1.0 + tolerance):
        problems.append(f"current {figures.peak_current:.4g} > limit {motor.current_limit:.4g}")
    return problems
