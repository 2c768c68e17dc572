"""The paper's smoothed dynamics (Eqs. 14, 15) by a compiled adaptive Radau IIA (order 5).

State ``(X, V)``: ``X' = V``, ``V' = a(tau, V)`` with the arctan-smoothed friction, stiff
in ``V`` near ``V = 0`` (``da/dV ~ mu N eta``). The right-hand side does not depend on
``X``, so the implicit stage equations are three scalar equations in the ``V`` stage
values, solved by full Newton on the 3x3 system with the exact derivative
``d_acceleration_dV`` from the SymPy derivation (``smoothed_jacobian``); ``X`` follows
by quadrature with the same collocation weights.

Method (Hairer & Wanner, Solving ODEs II, Sec. IV.8; as scipy's ``Radau``): 3-stage
Radau IIA collocation, stiffly accurate and L-stable; error estimate from the embedded
formula ``(gamma0/h - J)^-1 (f_n + sum e_i Z_i / h)`` with scipy's weights ``e_i``; a
rejected step re-filters its estimate once; Newton starts from the previous step's
collocation polynomial. Steps land exactly on period boundaries.

Stick, forward and backward fractions use the simulator's rule, the same function
``capsule.solvers.creep.motion_mode`` jitted: stick (creep) when ``|FX|`` is within the law's
static bound (``mu N`` for Coulomb) and ``|V|``
is within a multiple of the quasi-static creep speed ``tan(pi |FX| / (2 mu N)) / eta``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from capsule.kernels import cache  # first: registers the on-disk cache
from capsule.kernels.model import forces, smoothed_jacobian, static_bound
from capsule.solvers import creep

SQRT6 = math.sqrt(6.0)
C = np.array([(4.0 - SQRT6) / 10.0, (4.0 + SQRT6) / 10.0, 1.0])
E = np.array([-13.0 - 7.0 * SQRT6, -13.0 + 7.0 * SQRT6, -1.0]) / 3.0  # scipy radau.py
MU_REAL = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)  # real eigenvalue of A^-1


def _collocation_matrix(nodes: np.ndarray) -> np.ndarray:
    """``A_ij = int_0^{c_i} l_j(s) ds`` for the Lagrange basis on ``nodes``."""
    n = nodes.size
    a = np.empty((n, n))
    for j in range(n):
        others = np.delete(nodes, j)
        basis = np.poly1d(np.poly(others) / np.prod(nodes[j] - others))
        integral = basis.integ()
        for i in range(n):
            a[i, j] = integral(nodes[i]) - integral(0.0)
    return a


A = _collocation_matrix(C)
# Nodes of the extrapolating polynomial through the previous step's stages, with 0.
_NODES = np.array([0.0, C[0], C[1], C[2]])

RTOL = 1e-8
ATOL = 1e-10
NEWTON_MAXITER = 8
MAX_FACTOR = 8.0
MIN_FACTOR = 0.2
motion_mode = numba.njit(cache=cache.ENABLED)(creep.motion_mode)
CLASSIFY_SAMPLES_PER_PERIOD = 2000
"""Mode samples per period in the measured window, as ``SmoothedOptions.samples_per_period``."""
STEADY_TOLERANCE = 1e-7  # as the simulator's smoothed default


@numba.njit(cache=cache.ENABLED)
def _accel(t, v, omega, alpha0, law, q, beta, eta):
    return smoothed_jacobian(law, v, alpha0 + omega * t, omega, 0.0, beta, eta, q)


@numba.njit(cache=cache.ENABLED)
def _solve3(m: np.ndarray, r: np.ndarray) -> bool:
    """Solve ``m x = r`` in place (``r`` becomes ``x``), Gaussian elimination with pivoting."""
    for col in range(3):
        piv = col
        for row in range(col + 1, 3):
            if abs(m[row, col]) > abs(m[piv, col]):
                piv = row
        if m[piv, col] == 0.0:
            return False
        if piv != col:
            for j in range(3):
                m[col, j], m[piv, j] = m[piv, j], m[col, j]
            r[col], r[piv] = r[piv], r[col]
        for row in range(col + 1, 3):
            factor = m[row, col] / m[col, col]
            for j in range(col, 3):
                m[row, j] -= factor * m[col, j]
            r[row] -= factor * r[col]
    for col in range(2, -1, -1):
        acc = r[col]
        for j in range(col + 1, 3):
            acc -= m[col, j] * r[j]
        r[col] = acc / m[col, col]
    return True


@numba.njit(cache=cache.ENABLED)
def _extrapolate(zv_prev: np.ndarray, ratio: float, z0: np.ndarray) -> None:
    """Stage guesses from the previous collocation polynomial (``ratio = h / h_prev``)."""
    vals = np.array([0.0, zv_prev[0], zv_prev[1], zv_prev[2]])
    for i in range(3):
        s = 1.0 + C[i] * ratio
        p = 0.0
        for j in range(4):
            lj = 1.0
            for m in range(4):
                if m != j:
                    lj *= (s - _NODES[m]) / (_NODES[j] - _NODES[m])
            p += lj * vals[j]
        z0[i] = p - zv_prev[2]


@numba.njit(cache=cache.ENABLED)
def integrate(
    t: float,
    x: float,
    v: float,
    t_end: float,
    h: float,
    omega: float,
    alpha0: float,
    law: int,
    q: np.ndarray,
    beta: float,
    eta: float,
    stats: np.ndarray,
) -> tuple[float, float, float, bool]:
    """Integrate from ``t`` to ``t_end``: ``(X, V, next step, ok)``.

    ``stats`` accumulates over ``[stats[0], stats[1]]``: ``stats[2]`` stick time,
    ``stats[3]`` forward time, ``stats[4]`` backward time (``creep.motion_mode``).
    """
    zv = np.zeros(3)
    zv_prev = np.zeros(3)
    vs = np.empty(3)
    fs = np.empty(3)
    js = np.empty(3)
    m = np.empty((3, 3))
    r = np.empty(3)
    have_prev = False
    h_prev = h
    max_step = (2.0 * math.pi / omega) / 8.0
    f_n, j_n = _accel(t, v, omega, alpha0, law, q, beta, eta)
    rejected = False
    for _ in range(10_000_000):
        if t >= t_end:
            return x, v, h, True
        h = min(h, max_step)
        last = h >= t_end - t
        if last:
            h = t_end - t
        # Newton on the V stages.
        if have_prev:
            _extrapolate(zv_prev, h / h_prev, zv)
        else:
            zv[:] = 0.0
        converged = False
        n_iter = 0
        for it in range(NEWTON_MAXITER):
            n_iter = it + 1
            for i in range(3):
                vs[i] = v + zv[i]
                fs[i], js[i] = _accel(t + C[i] * h, vs[i], omega, alpha0, law, q, beta, eta)
            for i in range(3):
                acc = zv[i]
                for jj in range(3):
                    acc -= h * A[i, jj] * fs[jj]
                    m[i, jj] = -h * A[i, jj] * js[jj]
                m[i, i] += 1.0
                r[i] = -acc
            if not _solve3(m, r):
                break
            dz = 0.0
            for i in range(3):
                zv[i] += r[i]
                dz = max(dz, abs(r[i]) / (ATOL + RTOL * max(abs(v), abs(v + zv[i]))))
            if dz < 1e-2:
                converged = True
                break
            if not math.isfinite(dz):
                break
        if not converged:
            h *= 0.5
            have_prev = False
            rejected = True
            if h < 1e-15 * max(1.0, abs(t)):
                return x, v, h, False
            continue
        for i in range(3):
            vs[i] = v + zv[i]
        # X stages by quadrature with the collocation weights.
        zx0 = h * (A[0, 0] * vs[0] + A[0, 1] * vs[1] + A[0, 2] * vs[2])
        zx1 = h * (A[1, 0] * vs[0] + A[1, 1] * vs[1] + A[1, 2] * vs[2])
        zx2 = h * (A[2, 0] * vs[0] + A[2, 1] * vs[1] + A[2, 2] * vs[2])
        x_new = x + zx2
        v_new = vs[2]
        # Embedded error estimate, filtered by (gamma0/h - J)^-1 with J = [[0, 1], [0, j_n]].
        gamma = MU_REAL / h
        rx = v + (E[0] * zx0 + E[1] * zx1 + E[2] * zx2) / h
        rv = f_n + (E[0] * zv[0] + E[1] * zv[1] + E[2] * zv[2]) / h
        ev = rv / (gamma - j_n)
        ex = (rx + ev) / gamma
        sx = ATOL + RTOL * max(abs(x), abs(x_new))
        sv = ATOL + RTOL * max(abs(v), abs(v_new))
        err = math.sqrt(0.5 * ((ex / sx) ** 2 + (ev / sv) ** 2))
        if rejected and err > 1.0:
            f_e, _ = _accel(t, v + ev, omega, alpha0, law, q, beta, eta)
            rv2 = f_e + (E[0] * zv[0] + E[1] * zv[1] + E[2] * zv[2]) / h
            rx2 = (v + ev) + (E[0] * zx0 + E[1] * zx1 + E[2] * zx2) / h
            ev = rv2 / (gamma - j_n)
            ex = (rx2 + ev) / gamma
            err = math.sqrt(0.5 * ((ex / sx) ** 2 + (ev / sv) ** 2))
        safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
        if err > 1.0:
            h *= max(MIN_FACTOR, safety * err**-0.25)
            rejected = True
            have_prev = False
            continue
        # Accepted: statistics of the measured window.
        t_new = t_end if last else t + h
        w0, w1 = stats[0], stats[1]
        a, b = max(t, w0), min(t_new, w1)
        if b > a:
            _classify(t, t_new, v, v_new, a, b, omega, alpha0, law, q, beta, eta, stats)
        t, x, v = t_new, x_new, v_new
        f_n, j_n = fs[2], js[2]
        zv_prev[:] = zv
        h_prev = h
        have_prev = True
        factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, safety * err**-0.25)
        if not rejected:
            h *= factor
        else:
            h *= min(1.0, factor)
        rejected = False
    return x, v, h, False


@numba.njit(cache=cache.ENABLED)
def _classify(t0, t1, v0, v1, a, b, omega, alpha0, law, q, beta, eta, stats):
    """Add ``[a, b]`` of a step to the stick / forward / backward times of ``stats``.

    The piece is cut into sub-intervals of at most ``tau_p / CLASSIFY_SAMPLES_PER_PERIOD``,
    each classified at its midpoint by ``motion_mode`` (``V`` linear over the step).
    """
    period = 2.0 * math.pi / omega
    n = max(1, math.ceil((b - a) * CLASSIFY_SAMPLES_PER_PERIOD / period))
    length = (b - a) / n
    dv = v1 - v0
    for i in range(n):
        mid = a + (i + 0.5) * length
        vm = v0 + (mid - t0) / (t1 - t0) * dv
        fx, normal = forces(alpha0 + omega * mid, omega, 0.0, beta)
        mode = motion_mode(vm, fx, static_bound(law, normal, q)[0], eta)
        if mode == creep.FORWARD:
            stats[3] += length
        elif mode == creep.BACKWARD:
            stats[4] += length
        else:
            stats[2] += length


@numba.njit(cache=cache.ENABLED)
def _period_map(v, h, omega, alpha0, law, q, beta, eta):
    stats = np.zeros(5)
    x1, v1, h1, ok = integrate(
        0.0, 0.0, v, 2.0 * math.pi / omega, h, omega, alpha0, law, q, beta, eta, stats
    )
    return v1, x1, h1, ok


@numba.njit(cache=cache.ENABLED)
def smoothed_point(
    omega: float,
    law: int,
    q: np.ndarray,
    beta: float,
    alpha0: float,
    x0: float,
    v0: float,
    k: int,
    eta: float,
    want_steady: bool,
    max_steady_periods: int,
    out: np.ndarray,
) -> None:
    """One point; ``out = [Xp, Vp, stick_fraction, steady, failed, Xp_steady, had_fwd, had_bwd]``."""
    period = 2.0 * math.pi / omega
    stats = np.zeros(5)
    stats[0], stats[1] = k * period, (k + 1) * period
    h = 1e-6 * period
    x, v = x0, v0
    xs = np.empty(k + 2)
    vb = np.empty(k + 2)
    xs[0], vb[0] = x, v
    ok = True
    for j in range(k + 1):
        x, v, h, ok = integrate(
            j * period, x, v, (j + 1) * period, h, omega, alpha0, law, q, beta, eta, stats
        )
        if not ok:
            break
        xs[j + 1], vb[j + 1] = x, v
    if not ok:
        out[:] = np.nan
        out[3] = 0.0
        out[4] = 1.0
        return
    xp = xs[k + 1] - xs[k]
    steady = (
        k >= 1
        and abs(xp - (xs[k] - xs[k - 1])) <= STEADY_TOLERANCE
        and abs(vb[k + 1] - vb[k]) <= STEADY_TOLERANCE
    )
    xp_steady = np.nan
    if want_steady:
        # Fixed point of the period map: plain iteration, accelerated by Steffensen.
        vv = v
        for _ in range(max_steady_periods):
            v1, x1, h, ok1 = _period_map(vv, h, omega, alpha0, law, q, beta, eta)
            if not ok1:
                break
            if abs(v1 - vv) <= 1e-10 * (1.0 + abs(vv)):
                xp_steady = x1
                break
            v2, _, h, ok2 = _period_map(v1, h, omega, alpha0, law, q, beta, eta)
            if not ok2:
                break
            denom = v2 - 2.0 * v1 + vv
            vv = v2 if denom == 0.0 else vv - (v1 - vv) ** 2 / denom
        if math.isfinite(xp_steady):
            steady = steady and abs(xp - xp_steady) <= STEADY_TOLERANCE
    out[0] = xp
    out[1] = xp / period
    out[2] = stats[2] / period
    out[3] = 1.0 if steady else 0.0
    out[4] = 0.0
    out[5] = xp_steady
    out[6] = 1.0 if stats[3] > 0.0 else 0.0
    out[7] = 1.0 if stats[4] > 0.0 else 0.0
