"""The compiled sweep kernel: every point of a map, in parallel (numba ``prange``).

Imported by ``capsule.kernels.compute_points`` on first use, so that importing
``capsule.kernels`` (options, field names) does not import numba. Compiled once per
installation and kept on disk (``capsule.kernels.cache``).
"""

from __future__ import annotations

import numba
import numpy as np

from capsule.kernels import OUTPUT_FIELDS, STEADY_PERIODS, cache, exact, smoothed
from capsule.kernels.cache import call_compiled
from capsule.kernels.model import LIFT_OFF_TOLERANCE, minimum_normal_reaction
from capsule.results import REGIME_CODES, Regime

_N_OUT = len(OUTPUT_FIELDS)
_REST = REGIME_CODES[Regime.REST]
_FORWARD = REGIME_CODES[Regime.FORWARD]
_FORWARD_BACKWARD = REGIME_CODES[Regime.FORWARD_BACKWARD]
_BACKWARD = REGIME_CODES[Regime.BACKWARD]
_LIFT_OFF = REGIME_CODES[Regime.LIFT_OFF]


@numba.njit(cache=cache.ENABLED)
def _regime(had_forward: float, had_backward: float) -> int:
    if had_forward > 0.0 and had_backward > 0.0:
        return _FORWARD_BACKWARD
    if had_forward > 0.0:
        return _FORWARD
    if had_backward > 0.0:
        return _BACKWARD
    return _REST


# Named columns of the result rows (OUTPUT_FIELDS order) and of a point's output
# (``exact.exact_point`` / ``smoothed.smoothed_point``: POINT_FIELDS order).
(_XP, _VP, _STICK, _STEADY, _FAILED, _XP_STEADY, _REGIME, _MIN_N, _VP_STEADY) = range(_N_OUT)
POINT_FIELDS = (
    "Xp", "Vp", "stick_fraction", "steady", "failed", "Xp_steady", "had_forward", "had_backward",
)  # fmt: skip
(_P_XP, _P_VP, _P_STICK, _P_STEADY, _P_FAILED, _P_XP_STEADY, _P_FWD, _P_BWD) = range(
    len(POINT_FIELDS)
)
_SOLVER_EXACT, _SOLVER_SMOOTHED = 0, 1


@numba.njit(parallel=True, cache=cache.ENABLED)
def _kernel(solver, omega, law, q, beta, alpha0, x0, v0, k, eta, want_steady, out):
    """Every point: lift-off check, then the exact or smoothed point solver, into ``out``."""
    for i in numba.prange(omega.size):
        row = out[i]
        min_normal = minimum_normal_reaction(omega[i], beta[i])
        if min_normal < -LIFT_OFF_TOLERANCE:
            row[:] = np.nan
            row[_STEADY] = 0.0
            row[_FAILED] = 0.0
            row[_REGIME] = _LIFT_OFF
            row[_MIN_N] = min_normal
            continue
        res = np.empty(len(POINT_FIELDS))
        if solver == _SOLVER_EXACT:
            exact.exact_point(
                omega[i], law, q[i], beta[i], alpha0[i], x0, v0, k, want_steady,
                STEADY_PERIODS, res,
            )  # fmt: skip
        else:
            smoothed.smoothed_point(
                omega[i], law, q[i], beta[i], alpha0[i], x0, v0, k, eta, want_steady,
                STEADY_PERIODS, res,
            )  # fmt: skip
        period = 2.0 * np.pi / omega[i]
        row[_XP] = res[_P_XP]
        row[_VP] = res[_P_VP]
        row[_STICK] = res[_P_STICK]
        row[_STEADY] = res[_P_STEADY]
        row[_FAILED] = res[_P_FAILED]
        row[_XP_STEADY] = res[_P_XP_STEADY]
        row[_REGIME] = _regime(res[_P_FWD], res[_P_BWD]) if res[_P_FAILED] == 0.0 else -1
        row[_MIN_N] = min_normal
        row[_VP_STEADY] = res[_P_XP_STEADY] / period


def evaluate(solver, omega, law, q, beta, alpha0, x0, v0, k, eta, want_steady, out):
    """Fill ``out`` (``(n, len(OUTPUT_FIELDS))``) for the 1-D float64 point arrays.

    ``solver``: ``"exact"`` or ``"smoothed"``; ``law``: the friction law's code;
    ``q``: its parameter values, one row per point (``(n, parameters)``).
    """
    solver_code = _SOLVER_EXACT if solver == "exact" else _SOLVER_SMOOTHED
    call_compiled(
        _kernel, "the map kernels for the exact and smoothed solvers",
        solver_code, omega, int(law), q, beta, alpha0, float(x0), float(v0), int(k),
        float(eta), bool(want_steady), out,
    )  # fmt: skip
