"""One rotor period of the exact stick-slip motion with its velocity derivative, compiled.

The once-per-period velocity map ``P: V(tau0) -> V(tau0 + tau_p)`` (constant speed) and
its derivative ``P'(V)``, the Floquet multiplier at a fixed point, from the exact
solution (paper, Eqs. 7, 9, 13, 15 with ``eta -> infinity``):

* along a slip arc ``V' = a_s(tau, V)``, the variation obeys ``dV' = (da_s/dV) dV``:
  the arc multiplies ``P'`` by ``exp(int da_s/dV dtau)``. Where the law's kinetic
  friction does not depend on ``V`` (Coulomb), an arc (closed form ``coulomb_arc``)
  multiplies by 1; another arc (Stribeck) is integrated by the exact solver's DOP853
  arc (``capsule.kernels.exact.integrated_slip`` with ``variational``), which integrates
  the exponent with the same stages as the arc itself (the augmented system
  ``q' = da_s/dV``), ``da_s/dV`` a central difference of the generated
  ``slip_acceleration`` on its branch;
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
    coulomb_slip,
    integrated_slip,
    law_of,
    mode_at_rest,
)
from capsule.kernels.model import coulomb_arc, exit_time

ARC_CAPACITY = 64
# Columns of the arc record.
R_MODE, R_START, R_STOP, R_LEAST = 0, 1, 2, 3
N_ARC = 4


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
            t1, x1, v1, stopped, exponent, least = integrated_slip(
                p, t, x, v, s, t_stop, work, 0, 1, True
            )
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
