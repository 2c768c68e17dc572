"""Exact stick-slip motion of the box under a periodic piecewise-constant-acceleration rotor.

The rotor program is ``u_i`` on ``[knot_i, knot_{i+1})`` of one period ``T = knot_n``,
repeated: on each interval ``alpha(t) = a_i + w_i t + u_i t^2 / 2`` and
``w(t) = w_i + u_i t`` exactly, so ``FX`` and ``N`` (generated ``forces``, Eq. 9 with
the ``alpha''`` terms) are known functions of time. The box follows the Filippov law
(Eqs. 4, 7, 13): in slip ``(1 + 2 beta) V' = FX - T`` with the law's kinetic friction
``T`` (generated ``slip_acceleration``), in stick ``V = 0`` while ``|FX|`` is within the
law's static bound (``mu N`` for Coulomb); the law comes as its code and values ``q``.

Numerics: classical Runge-Kutta steps inside each control interval (the steps never
straddle a knot, where ``u`` and hence ``FX``, ``N`` jump); a zero of ``V`` in a step
and a stick exit (``FX - mu N`` or ``FX + mu N`` changing sign) are located by
bisection to ``1e-14`` of the step, and the mode is then chosen from the static
friction test at that instant (stick, or slip in the direction of the force).
The planar model is assumed (no lift-off test here: the caller checks ``N`` densely).
"""

from __future__ import annotations

import numba
import numpy as np

from capsule.kernels.model import forces, slip_acceleration, static_bound

# Columns of the per-period record.
R_XP, R_V_END, R_STICK, R_FRICTION_IMPULSE, R_FX_IMPULSE, R_DV = 0, 1, 2, 3, 4, 5
N_RECORD = 6
BISECTIONS = 60
MAX_EVENTS_PER_STEP = 16


@numba.njit(cache=True)
def _acc(v, a, w, u, t, law, q, beta, slip):
    tt = t
    return slip_acceleration(law, v, a + w * tt + 0.5 * u * tt * tt, w + u * tt, u, beta, slip, q)[
        0
    ]


@numba.njit(cache=True)
def _margins(a, w, u, t, law, q, beta):
    fx, normal = forces(a + w * t + 0.5 * u * t * t, w + u * t, u, beta)
    bound = static_bound(law, normal, q)[0]
    return fx - bound, fx + bound


@numba.njit(cache=True)
def _fx(a, w, u, t, beta):
    return forces(a + w * t + 0.5 * u * t * t, w + u * t, u, beta)[0]


@numba.njit(cache=True)
def _rk4(x, v, a, w, u, t, h, law, q, beta, slip):
    """One RK4 step of ``X' = V, V' = acc``; also the step's friction impulse.

    The friction force is ``FX - (1 + 2 beta) V'`` at each stage, integrated with the
    step's own weights.
    """
    weight = 1.0 + 2.0 * beta
    k1 = _acc(v, a, w, u, t, law, q, beta, slip)
    k2 = _acc(v + 0.5 * h * k1, a, w, u, t + 0.5 * h, law, q, beta, slip)
    k3 = _acc(v + 0.5 * h * k2, a, w, u, t + 0.5 * h, law, q, beta, slip)
    k4 = _acc(v + h * k3, a, w, u, t + h, law, q, beta, slip)
    x_new = x + h * (v + h * (k1 + k2 + k3) / 6.0)
    v_new = v + h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
    f0 = _fx(a, w, u, t, beta)
    fm = _fx(a, w, u, t + 0.5 * h, beta)
    f1 = _fx(a, w, u, t + h, beta)
    friction = h * (f0 + 4.0 * fm + f1 - weight * (k1 + 2.0 * k2 + 2.0 * k3 + k4)) / 6.0
    return x_new, v_new, friction


@numba.njit(cache=True)
def _mode_at_rest(a, w, u, t, law, q, beta, tol):
    """Contact mode with ``V = 0`` at time ``t`` of an interval: 0 stick, +1 / -1 slip."""
    fwd, bwd = _margins(a, w, u, t, law, q, beta)
    if fwd > tol:
        return 1
    if bwd < -tol:
        return -1
    return 0


@numba.njit(cache=True)
def _fx_integral(a, w, u, t0, t1, beta):
    """Simpson's rule for the FX impulse over ``[t0, t1]`` (smooth inside an interval)."""
    h = t1 - t0
    f0 = forces(a + w * t0 + 0.5 * u * t0 * t0, w + u * t0, u, beta)[0]
    tm = 0.5 * (t0 + t1)
    fm = forces(a + w * tm + 0.5 * u * tm * tm, w + u * tm, u, beta)[0]
    f1 = forces(a + w * t1 + 0.5 * u * t1 * t1, w + u * t1, u, beta)[0]
    return h * (f0 + 4.0 * fm + f1) / 6.0


@numba.njit(cache=True)
def run_program(
    knots: np.ndarray,
    u: np.ndarray,
    alpha0: float,
    w0: float,
    v0: float,
    law: int,
    q: np.ndarray,
    beta: float,
    max_periods: int,
    steps_per_period: int,
    settle_tolerance: float,
    static_tolerance: float,
    record: np.ndarray,
    trace: np.ndarray,
) -> int:
    """Simulate up to ``max_periods`` periods from ``X = 0, V = v0`` (rotor ``alpha0, w0``).

    Fills ``record[k]`` (``N_RECORD`` columns: Xp of period ``k``, V at its end, stick
    time, friction impulse, FX impulse, V(end) - V(start)) and returns the number of periods run: it stops
    early once two consecutive periods agree in Xp and end velocity to
    ``settle_tolerance`` (absolute; 0 disables the early stop). Static friction
    holds while ``FX - bound <= static_tolerance`` and ``FX + bound >= -static_tolerance``
    (units of ``M g``, static bound of the law): an optimum that holds FX on the static limit
    (to the NLP's tolerance) sticks there, as it does in the exact law. ``trace`` (rows
    ``tau, X, V``; zero rows for none) receives the last period run, sampled at every
    step end and at its start (``tau`` from 0, ``X`` from 0): ``steps + 1`` rows, see
    ``trace_rows``.
    """
    tracing = trace.shape[0] > 0
    n = u.shape[0]
    period = knots[n] - knots[0]
    dt = period / steps_per_period
    v = v0
    x = 0.0
    mode = 0
    if v > 0.0:
        mode = 1
    elif v < 0.0:
        mode = -1
    else:
        mode = _mode_at_rest(alpha0, w0, u[0], 0.0, law, q, beta, static_tolerance)
    for k in range(max_periods):
        a = alpha0
        w = w0
        x_start = x
        stick_time = 0.0
        fx_impulse = 0.0
        friction = 0.0
        v_start = v
        row = 0
        if tracing:
            trace[0, 0] = 0.0
            trace[0, 1] = 0.0
            trace[0, 2] = v
            row = 1
        for i in range(n):
            h_i = knots[i + 1] - knots[i]
            ui = u[i]
            if h_i <= 0.0:
                continue
            if mode == 0:  # u jumps at a knot: the static test changes with it
                mode = _mode_at_rest(a, w, ui, 0.0, law, q, beta, static_tolerance)
            m = int(np.ceil(h_i / dt))
            s = h_i / m
            for j in range(m):
                t0 = j * s
                t1 = t0 + s
                fx_impulse += _fx_integral(a, w, ui, t0, t1, beta)
                t = t0
                guard = 0
                while t < t1 - 1e-15 * period:
                    guard += 1
                    if guard > MAX_EVENTS_PER_STEP:
                        # Grazing the static limit (FX - mu N or FX + mu N within the
                        # tolerance of 0 over the step): stick and slip give the same
                        # motion there; finish the step at rest.
                        stick_time += t1 - t
                        friction += _fx_integral(a, w, ui, t, t1, beta)
                        v = 0.0
                        mode = 0
                        t = t1
                        break
                    if mode == 0:
                        fwd, bwd = _margins(a, w, ui, t1, law, q, beta)
                        if fwd <= static_tolerance and bwd >= -static_tolerance:
                            stick_time += t1 - t
                            friction += _fx_integral(a, w, ui, t, t1, beta)
                            t = t1
                            break
                        lo = t
                        hi = t1
                        for _ in range(BISECTIONS):
                            mid = 0.5 * (lo + hi)
                            f_m, b_m = _margins(a, w, ui, mid, law, q, beta)
                            if f_m <= static_tolerance and b_m >= -static_tolerance:
                                lo = mid
                            else:
                                hi = mid
                        stick_time += hi - t
                        friction += _fx_integral(a, w, ui, t, hi, beta)
                        t = hi
                        mode = 1 if fwd > static_tolerance else -1
                        continue
                    slip = float(mode)
                    h = t1 - t
                    x1, v1, f1 = _rk4(x, v, a, w, ui, t, h, law, q, beta, slip)
                    if slip * v1 > 0.0:
                        x, v, t = x1, v1, t1
                        friction += f1
                        break
                    lo = 0.0
                    hi = h
                    for _ in range(BISECTIONS):
                        mid = 0.5 * (lo + hi)
                        _, v_m, _ = _rk4(x, v, a, w, ui, t, mid, law, q, beta, slip)
                        if slip * v_m > 0.0:
                            lo = mid
                        else:
                            hi = mid
                    x, _, f1 = _rk4(x, v, a, w, ui, t, hi, law, q, beta, slip)
                    friction += f1
                    v = 0.0
                    t = t + hi
                    mode = _mode_at_rest(a, w, ui, t, law, q, beta, static_tolerance)
                    if mode == int(slip):  # grazing: V returned to 0 against the force
                        mode = 0
                if tracing and row < trace.shape[0]:
                    trace[row, 0] = knots[i] - knots[0] + t1
                    trace[row, 1] = x - x_start
                    trace[row, 2] = v
                    row += 1
            a = a + w * h_i + 0.5 * ui * h_i * h_i
            w = w + ui * h_i
        record[k, R_XP] = x - x_start
        record[k, R_V_END] = v
        record[k, R_STICK] = stick_time
        record[k, R_FX_IMPULSE] = fx_impulse
        record[k, R_FRICTION_IMPULSE] = friction
        record[k, R_DV] = v - v_start
        if settle_tolerance > 0.0 and k >= 1:
            if (
                abs(record[k, R_XP] - record[k - 1, R_XP]) <= settle_tolerance
                and abs(record[k, R_V_END] - record[k - 1, R_V_END]) <= settle_tolerance
            ):
                return k + 1
    return max_periods


def trace_rows(knots: np.ndarray, steps_per_period: int) -> int:
    """Rows of ``run_program``'s ``trace`` for one period (its steps plus the start)."""
    period = knots[-1] - knots[0]
    dt = period / steps_per_period
    widths = np.diff(knots)
    return int(sum(int(np.ceil(h / dt)) for h in widths if h > 0.0)) + 1
