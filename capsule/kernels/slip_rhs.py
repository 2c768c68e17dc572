"""The slip acceleration of the exact simulator's integrated arcs, compiled.

``capsule.solvers.exact`` integrates slip arcs that have no closed form (non-Coulomb
laws, prescribed rotor programs) with scipy's DOP853, whose right-hand side is
``Drive.slip_acceleration``: the rotor kinematics followed by the law's generated
``slip_acceleration`` (Eqs. 7, 13, 15). Evaluated from Python it costs tens of
microseconds a call, most of an arc's integration. These functions evaluate the same
expressions (the generated code, jitted as it is; the rotor's formulas of
``capsule.rotor`` in the same order of operations) in one compiled call, for the two
rotor profiles: constant speed and a periodic piecewise-constant acceleration program.
The mirror-image robot enters as ``sign`` (``Drive.slip_acceleration``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from capsule.kernels import cache  # first: registers the on-disk cache
from capsule.kernels.model import slip_acceleration


@numba.njit(cache=cache.ENABLED)
def constant_speed(
    tau: float,
    velocity: float,
    slip: int,
    omega: float,
    alpha0: float,
    law: int,
    q: np.ndarray,
    beta: float,
    sign: float,
) -> float:
    """``X''`` in slip ``slip`` at ``tau`` under ``A = alpha0 + omega tau`` (``ConstantSpeed``)."""
    angle = alpha0 + omega * tau
    return (
        sign * slip_acceleration(law, sign * velocity, angle, omega, 0.0, beta, sign * slip, q)[0]
    )


@numba.njit(cache=cache.ENABLED)
def program(
    tau: float,
    velocity: float,
    slip: int,
    knots: np.ndarray,
    u: np.ndarray,
    angles: np.ndarray,
    speeds: np.ndarray,
    angle_per_period: float,
    law: int,
    q: np.ndarray,
    beta: float,
    sign: float,
) -> float:
    """``X''`` in slip ``slip`` at ``tau`` under a ``PiecewiseAcceleration`` program.

    ``knots`` (the program's ``tau_knots``), ``u``, and the angle and speed at each knot
    (``_angles``, ``_speeds``); the interval is located as ``PiecewiseAcceleration._scalar``.
    """
    period = knots[-1] - knots[0]
    n_period = math.floor((tau - knots[0]) / period)
    local = tau - n_period * period
    i = min(max(np.searchsorted(knots, local, side="right") - 1, 0), u.size - 1)
    s = local - knots[i]
    angle = angles[i] + speeds[i] * s + 0.5 * u[i] * s * s + n_period * angle_per_period
    speed = speeds[i] + u[i] * s
    return (
        sign * slip_acceleration(law, sign * velocity, angle, speed, u[i], beta, sign * slip, q)[0]
    )
