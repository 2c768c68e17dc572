"""A compiled Dormand-Prince 8(5,3) step for the slip arcs of the exact Stribeck solver.

The Butcher tableau and error weights are scipy's (``scipy.integrate._ivp.
dop853_coefficients``, Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.10), read at
import and frozen into the compiled code as constants. That file holds only numpy arrays;
it is read on its own, without importing ``scipy.integrate`` (whose package import costs
a third of a second of every start-up, when the kernels themselves come from the cache). The state is ``(X, V)`` with
``X' = V`` and ``V' = a(tau, V)``: the right-hand side does not depend on ``X``, so the
``X`` stages are the ``V`` stage values.

Event location uses the step itself: ``one step of length s`` from the start of an
accepted step is an 8th-order solution at ``t + s`` for every ``s <= h``, so the zero of
``V`` inside a step is found by safeguarded Newton on ``s`` (derivative: the acceleration
at the end of the sub-step), with no interpolant error.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType

import numba
import numpy as np

from capsule.kernels import cache  # first: registers the on-disk cache
from capsule.kernels.model import slip_acceleration

_SCIPY_COEFFICIENTS = "scipy.integrate._ivp.dop853_coefficients"


def _scipy_coefficients() -> ModuleType:
    """scipy's DOP853 coefficient module, loaded from its file if scipy.integrate is not
    imported yet (the module imports nothing but numpy)."""
    if _SCIPY_COEFFICIENTS in sys.modules:
        return sys.modules[_SCIPY_COEFFICIENTS]
    scipy_spec = importlib.util.find_spec("scipy")
    if scipy_spec is not None and scipy_spec.origin:
        path = Path(scipy_spec.origin).parent / "integrate" / "_ivp" / "dop853_coefficients.py"
        spec = importlib.util.spec_from_file_location("_capsule_dop853_coefficients", path)
        if path.is_file() and spec is not None and spec.loader is not None:
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            return module
    return importlib.import_module(_SCIPY_COEFFICIENTS)


_coefficients = _scipy_coefficients()
N_STAGES = _coefficients.N_STAGES  # 12
A = np.ascontiguousarray(_coefficients.A[:N_STAGES, :N_STAGES])
B = np.ascontiguousarray(_coefficients.B)
C = np.ascontiguousarray(_coefficients.C[:N_STAGES])
E3 = np.ascontiguousarray(_coefficients.E3)
E5 = np.ascontiguousarray(_coefficients.E5)

RTOL = 1e-13
ATOL = 1e-15
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0


@numba.njit(cache=cache.ENABLED)
def slip_rhs(
    tau: float,
    v: float,
    slip: float,
    omega: float,
    alpha0: float,
    law: int,
    q: np.ndarray,
    beta: float,
) -> float:
    """``X''`` in slip with the law's kinetic friction (generated ``slip_acceleration``)."""
    return slip_acceleration(law, v, alpha0 + omega * tau, omega, 0.0, beta, slip, q)[0]


@numba.njit(cache=cache.ENABLED)
def step(
    t: float,
    x: float,
    v: float,
    a0: float,
    h: float,
    slip: float,
    omega: float,
    alpha0: float,
    law: int,
    q: np.ndarray,
    beta: float,
    kv: np.ndarray,
    kx: np.ndarray,
) -> tuple[float, float, float, float]:
    """One DOP853 step of length ``h``; returns ``(X, V, a, error_norm)`` at ``t + h``.

    ``a0`` is the acceleration at ``t`` (first-same-as-last); ``kv``, ``kx`` are
    work arrays of length 13 for the stages.
    """
    kv[0] = a0
    kx[0] = v
    for i in range(1, N_STAGES):
        dv = 0.0
        for j in range(i):
            dv += A[i, j] * kv[j]
        vi = v + h * dv
        kx[i] = vi
        kv[i] = slip_rhs(t + C[i] * h, vi, slip, omega, alpha0, law, q, beta)
    sx = 0.0
    sv = 0.0
    for i in range(N_STAGES):
        sx += B[i] * kx[i]
        sv += B[i] * kv[i]
    x_new = x + h * sx
    v_new = v + h * sv
    a_new = slip_rhs(t + h, v_new, slip, omega, alpha0, law, q, beta)
    kv[N_STAGES] = a_new
    kx[N_STAGES] = v_new
    e5x = 0.0
    e5v = 0.0
    e3x = 0.0
    e3v = 0.0
    for i in range(N_STAGES + 1):
        e5x += E5[i] * kx[i]
        e5v += E5[i] * kv[i]
        e3x += E3[i] * kx[i]
        e3v += E3[i] * kv[i]
    scale_x = ATOL + max(abs(x), abs(x_new)) * RTOL
    scale_v = ATOL + max(abs(v), abs(v_new)) * RTOL
    err5 = (e5x / scale_x) ** 2 + (e5v / scale_v) ** 2
    err3 = (e3x / scale_x) ** 2 + (e3v / scale_v) ** 2
    if err5 == 0.0 and err3 == 0.0:
        return x_new, v_new, a_new, 0.0
    error_norm = abs(h) * err5 / math.sqrt((err5 + 0.01 * err3) * 2.0)
    return x_new, v_new, a_new, error_norm


@numba.njit(cache=cache.ENABLED)
def step_factor(error_norm: float) -> float:
    if error_norm == 0.0:
        return MAX_FACTOR
    return min(MAX_FACTOR, max(MIN_FACTOR, SAFETY * error_norm ** (-1.0 / 8.0)))
