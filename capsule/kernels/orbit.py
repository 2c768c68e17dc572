"""One rotor period of the exact stick-slip motion with its velocity derivative, compiled.

The once-per-period velocity map ``P: V(tau0) -> V(tau0 + tau_p)`` (constant speed) and
its derivative ``P'(V)``, the Floquet multiplier at a fixed point, from the exact
solution (paper, Eqs. 7, 9, 13, 15 with ``eta -> infinity``):

* along a slip arc ``V' = a_s(tau, V)``, the variation obeys ``dV' = (da_s/dV) dV``:
  the arc multiplies ``P'`` by ``exp(int da_s/dV dtau)``. Where the law's kinetic
  friction does not depend on ``V`` (Coulomb), an arc (closed form ``coulomb_arc``)
  multiplies by 1; another arc (Stribeck; DOP853, ``capsule.kernels.dop853``) integrates the exponent with the
  same stages as the arc itself (the augmented system ``q' = da_s/dV``), with
  ``da_s/dV`` a central difference of the generated ``slip_acceleration`` on its branch;
* a direct reversal (``V`` through 0 from slip ``s`` into slip ``-s`` at ``tau*``)
  multiplies by the saltation factor ``a_{-s}(tau*, 0) / a_s(tau*, 0)``;
* a stick phase of positive length forgets the velocity: ``P' = 0``.

The arcs of the period are recorded (mode, start, end, least ``s V`` inside the arc
at an interior minimum of ``|V|``) for the mode sequence and the grazing margins.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from capsule.kernels import cache, dop853
from capsule.kernels.exact import (
    ARCS_CLOSED_FORM,
    P_ALPHA0,
    P_ARCS,
    P_BETA,
    P_BWD_DOWN,
    P_FWD_UP,
    P_KINETIC_BWD_DOWN,
    P_KINETIC_FWD_UP,
    P_OMEGA,
    P_PERIOD,
    _hermite_dip,
    coulomb_slip,
    law_of,
    mode_at_rest,
    step_to_velocity_zero,
)
from capsule.kernels.model import coulomb_arc, exit_time

ARC_CAPACITY = 64
# Columns of the arc record.
R_MODE, R_START, R_STOP, R_LEAST = 0, 1, 2, 3
N_ARC = 4
DV_STEP = 1e-6
"""Velocity step of the central difference ``da_s/dV`` (its error ~1e-12 relative)."""


@numba.njit(cache=cache.ENABLED)
def slip_rhs_dv(t: float, v: float, s: float, p: np.ndarray) -> float:
    """``d a_s / dV`` on the slip branch ``s`` (``s V >= 0``), by a central difference."""
    om, a0, beta = p[P_OMEGA], p[P_ALPHA0], p[P_BETA]
    law, q = law_of(p)
    w = max(s * v, DV_STEP)
    up = dop853.slip_rhs(t, s * (w + DV_STEP), s, om, a0, law, q, beta)
    down = dop853.slip_rhs(t, s * (w - DV_STEP), s, om, a0, law, q, beta)
    return s * (up - down) / (2.0 * DV_STEP)


@numba.njit(cache=cache.ENABLED)
def _stage_exponent(t: float, h: float, s: float, p: np.ndarray, kx: np.ndarray) -> float:
    """``h sum_i b_i da_s/dV(t + c_i h, V_i)``: the DOP853 step of ``q' = da_s/dV``."""
    total = 0.0
    for i in range(dop853.N_STAGES):
        total += dop853.B[i] * slip_rhs_dv(t + dop853.C[i] * h, kx[i], s, p)
    return h * total


@numba.njit(cache=cache.ENABLED)
def stribeck_slip(p: np.ndarray, t0: float, x0: float, v0: float, s: float, t_stop: float, work):
    """Integrated slip arc with its variational exponent.

    Returns ``(t, X, V, stopped, exponent, least)``: ``least`` is the least ``s V`` at a
    step end where ``s V'`` turned from negative to positive (inf if none), ``work[0]``
    carries the step size from arc to arc, ``work[1]`` is set to 1 on failure.
    """
    om, a0, beta = p[P_OMEGA], p[P_ALPHA0], p[P_BETA]
    law, q = law_of(p)
    kv = np.empty(dop853.N_STAGES + 1)
    kx = np.empty(dop853.N_STAGES + 1)
    t, x, v = t0, x0, v0
    a = dop853.slip_rhs(t, v, s, om, a0, law, q, beta)
    h = work[0]
    exponent = 0.0
    least = np.inf
    for _ in range(1_000_000):
        if t >= t_stop:
            break
        h = min(h, t_stop - t)
        last = h == t_stop - t
        x1, v1, a1, err = dop853.step(t, x, v, a, h, s, om, a0, law, q, beta, kv, kx)
        if err > 1.0:
            h *= max(dop853.MIN_FACTOR, dop853.SAFETY * err ** (-1.0 / 8.0))
            if h < 1e-14 * max(1.0, abs(t)):
                work[1] = 1.0
                return t, x, v, False, exponent, least
            continue
        g0, g1 = s * v, s * v1
        u = -1.0
        if g1 <= 0.0:
            u = 1.0
        elif g0 >= 0.0:
            d0 = max(s * a, 0.0) if g0 == 0.0 else s * a
            u = _hermite_dip(g0, g1, d0, s * a1, h)
        if u > 0.0:
            hi = h * u
            _, vh, _, _ = dop853.step(t, x, v, a, hi, s, om, a0, law, q, beta, kv, kx)
            if s * vh <= 0.0:
                sub, xs = step_to_velocity_zero(
                    t, x, v, a, hi, g0, vh, s, om, a0, law, q, beta, kv, kx
                )
                exponent += _stage_exponent(t, sub, s, p, kx)
                work[0] = max(h, 1e-6)
                return t + sub, xs, 0.0, True, exponent, least
        exponent += _stage_exponent(t, h, s, p, kx)
        if s * a < 0.0 < s * a1:
            least = min(least, min(g0, g1))
        t, x, v, a = (t_stop if last else t + h), x1, v1, a1
        h *= dop853.step_factor(err)
    work[0] = h
    return t, x, v, False, exponent, least


@numba.njit(cache=cache.ENABLED)
def _coulomb_least(p, t_start, t_stop, x0, v0, s) -> float:
    """Least ``s V`` at the interior minima of ``|V|`` of a Coulomb arc (inf if none).

    ``s V`` is least where ``s V'`` rises through 0: where ``FX - kinetic bound`` rises
    through 0 in forward slip, where ``FX + kinetic bound`` falls through 0 in backward
    slip (the stick-exit angles for Coulomb friction).
    """
    om, a0, beta = p[P_OMEGA], p[P_ALPHA0], p[P_BETA]
    law, q = law_of(p)
    angle = p[P_KINETIC_FWD_UP] if s > 0 else p[P_KINETIC_BWD_DOWN]
    least = np.inf
    if math.isnan(angle):
        return least
    guard = 1e-9 * p[P_PERIOD]
    tm = exit_time(angle, t_start + guard, om, a0)
    while tm < t_stop - guard:
        _, vm, _ = coulomb_arc(law, tm, t_start, x0, v0, s, om, a0, beta, q)
        least = min(least, s * vm)
        tm += p[P_PERIOD]
    return least


@numba.njit(cache=cache.ENABLED)
def period_orbit(p: np.ndarray, t0: float, v0: float, arcs: np.ndarray):
    """One period from ``(tau0, V0)`` (``X = 0``): ``(V, X, P', arcs used, failed)`` at its end."""
    om, a0, beta = p[P_OMEGA], p[P_ALPHA0], p[P_BETA]
    law, q = law_of(p)
    t_stop = t0 + p[P_PERIOD]
    work = np.empty(2)
    work[0] = 0.05 * p[P_PERIOD]
    work[1] = 0.0
    t, x, v = t0, 0.0, v0
    if v > 0.0:
        mode = 1
    elif v < 0.0:
        mode = -1
    else:
        mode = mode_at_rest(p, t)
    derivative = 1.0
    n = 0
    while t < t_stop:
        if n >= arcs.shape[0]:
            return v, x, derivative, n, True
        if mode == 0:
            t_exit = min(exit_time(p[P_FWD_UP], t, om, a0), exit_time(p[P_BWD_DOWN], t, om, a0))
            t_end = min(t_exit, t_stop)
            if t_end > t:
                derivative = 0.0
                arcs[n, R_MODE], arcs[n, R_START], arcs[n, R_STOP] = 0.0, t, t_end
                arcs[n, R_LEAST] = np.inf
                n += 1
            if t_exit >= t_stop:
                return 0.0, x, derivative, n, False
            forward = t_exit == exit_time(p[P_FWD_UP], t_exit, om, a0)
            t, v, mode = t_exit, 0.0, (1 if forward else -1)
            continue
        s = float(mode)
        if p[P_ARCS] == ARCS_CLOSED_FORM:
            t1, x1, v1, stopped = coulomb_slip(p, t, x, v, s, t_stop)
            exponent = 0.0
            least = _coulomb_least(p, t, t1, x, v, s)
        else:
            t1, x1, v1, stopped, exponent, least = stribeck_slip(p, t, x, v, s, t_stop, work)
            if work[1] != 0.0:
                return v, x, derivative, n, True
        if t1 > t:
            arcs[n, R_MODE], arcs[n, R_START], arcs[n, R_STOP] = s, t, t1
            arcs[n, R_LEAST] = least
            n += 1
        derivative *= math.exp(exponent)
        t, x, v = t1, x1, v1
        if stopped:
            v = 0.0
            following = mode_at_rest(p, t)
            if following == -mode:
                before = dop853.slip_rhs(t, 0.0, s, om, a0, law, q, beta)
                after = dop853.slip_rhs(t, 0.0, -s, om, a0, law, q, beta)
                derivative *= after / before if before != 0.0 else np.inf
            elif following == mode:
                # V touched 0 with the force still driving it on: no stick, no reversal.
                pass
            mode = following
    return v, x, derivative, n, False
