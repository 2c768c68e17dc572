"""The compiled forward model of ``capsule.identification``: the exact motion sampled at given times.

``sample_motion`` runs the simulator's own stick-slip kernel (``capsule.kernels.exact.advance``:
closed-form Coulomb arcs, DOP853 arcs with located events otherwise; paper Eqs. 4, 7, 9,
13, 15 with ``eta -> infinity``) from sample to sample in one compiled call, so a fit's
thousands of evaluations pay no per-sample interpreter cost. Importing this module loads
numba; ``capsule.identification`` imports it on first use.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from capsule.kernels import cache
from capsule.kernels import exact as kernel


@numba.njit(cache=cache.ENABLED)
def sample_motion(
    p: np.ndarray,
    times: np.ndarray,
    x0: float,
    v0: float,
    acc: np.ndarray,
    exits: np.ndarray,
    xs: np.ndarray,
    vs: np.ndarray,
) -> float:
    """``X, V`` at ``times`` into ``xs, vs`` from ``(x0, v0)`` at ``times[0]``; returns
    the time of the first stick exit (NaN if none). ``p``: ``kernel.make_parameters``;
    ``acc``: the kernel's accumulators (stick, slip times over its window, failure)."""
    t, x, v = times[0], x0, v0
    if v > 0.0:
        mode = 1
    elif v < 0.0:
        mode = -1
    else:
        mode = kernel.mode_at_rest(p, t)
    xs[0], vs[0] = x, v
    first_exit = math.nan
    for i in range(1, times.size):
        t, x, v, mode = kernel.advance(p, t, x, v, mode, times[i], acc, exits)
        xs[i], vs[i] = x, v
        if math.isnan(first_exit) and acc[kernel.A_NEXITS] > 0:
            first_exit = exits[0, 0]
    return first_exit
