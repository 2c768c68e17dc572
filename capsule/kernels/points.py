"""The compiled sweep kernel: every point of a map, in parallel (numba ``prange``).

Imported by ``capsule.kernels.compute_points`` on first use, so that importing
``capsule.kernels`` (options, field names) does not import numba. Compiled once per
installation and kept on disk (``capsule.kernels.cache``).
"""

from __future__ import annotations

import numba
import numpy as np

from capsule.kernels import cache, exact, smoothed
from capsule.kernels.cache import call_compiled
from capsule.kernels.fields import OUTPUT_FIELDS, STEADY_PERIODS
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


@numba.njit(cache=cache.ENABLED)
def _lifts_off(row, omega: float, beta: float) -> bool:
    """Fill ``row`` for a lift-off point and return True, or return False (integrate it)."""
    min_normal = minimum_normal_reaction(omega, beta)
    row[_MIN_N] = min_normal
    if min_normal >= -LIFT_OFF_TOLERANCE:
        return False
    row[:] = np.nan
    row[_STEADY] = 0.0
    row[_FAILED] = 0.0
    row[_REGIME] = _LIFT_OFF
    row[_MIN_N] = min_normal
    return True


@numba.njit(cache=cache.ENABLED)
def _fill_row(row, res, omega: float) -> None:
    """``row`` (OUTPUT_FIELDS order, ``_MIN_N`` already set) from a point's ``res``."""
    period = 2.0 * np.pi / omega
    row[_XP] = res[_P_XP]
    row[_VP] = res[_P_VP]
    row[_STICK] = res[_P_STICK]
    row[_STEADY] = res[_P_STEADY]
    row[_FAILED] = res[_P_FAILED]
    row[_XP_STEADY] = res[_P_XP_STEADY]
    row[_REGIME] = _regime(res[_P_FWD], res[_P_BWD]) if res[_P_FAILED] == 0.0 else -1
    row[_VP_STEADY] = res[_P_XP_STEADY] / period


# One kernel per solver: a command compiles (on an installation's first run) only the
# solver it uses.
@numba.njit(parallel=True, cache=cache.ENABLED)
def _exact_kernel(omega, law, q, beta, alpha0, x0, v0, k, want_steady, out):
    """Every point by the exact stick-slip solver (``exact.exact_point``), into ``out``."""
    for i in numba.prange(omega.size):
        row = out[i]
        if _lifts_off(row, omega[i], beta[i]):
            continue
        res = np.empty(len(POINT_FIELDS))
        exact.exact_point(
            omega[i], law, q[i], beta[i], alpha0[i], x0, v0, k, want_steady, STEADY_PERIODS, res
        )
        _fill_row(row, res, omega[i])


@numba.njit(parallel=True, cache=cache.ENABLED)
def _smoothed_kernel(omega, law, q, beta, alpha0, x0, v0, k, eta, want_steady, out):
    """Every point by the smoothed solver (``smoothed.smoothed_point``), into ``out``."""
    for i in numba.prange(omega.size):
        row = out[i]
        if _lifts_off(row, omega[i], beta[i]):
            continue
        res = np.empty(len(POINT_FIELDS))
        smoothed.smoothed_point(
            omega[i], law, q[i], beta[i], alpha0[i], x0, v0, k, eta, want_steady,
            STEADY_PERIODS, res,
        )  # fmt: skip
        _fill_row(row, res, omega[i])


_kernel = _exact_kernel
"""The kernel of the default options (``KernelOptions()``: exact): what a caller that
warms "the map kernels" with one default point compiles or loads."""


def evaluate(solver, omega, law, q, beta, alpha0, x0, v0, k, eta, want_steady, out):
    """Fill ``out`` (``(n, len(OUTPUT_FIELDS))``) for the 1-D float64 point arrays.

    ``solver``: ``"exact"`` or ``"smoothed"``; ``law``: the friction law's code;
    ``q``: its parameter values, one row per point (``(n, parameters)``).
    """
    common = (omega, int(law), q, beta, alpha0, float(x0), float(v0), int(k))
    if solver == "exact":
        call_compiled(
            _exact_kernel, "the map kernel of the exact solver", *common, bool(want_steady), out
        )
    else:
        call_compiled(
            _smoothed_kernel, "the map kernel of the smoothed solver",
            *common, float(eta), bool(want_steady), out,
        )  # fmt: skip
