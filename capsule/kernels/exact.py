"""Exact stick-slip (Filippov) kernels at constant rotor speed, compiled with numba.

Law (paper, Eqs. 4, 7, 9, 13): in slip ``(1 + 2 beta) X'' = FX - T`` with the friction
law's kinetic force ``T`` (``s mu N / (1 + delta |V|)``, ``s = sgn V``, for Stribeck); in
stick ``V = 0`` while ``|FX|`` is within the law's static bound (``mu N`` for Coulomb).
The law comes as its code and parameter values (``model``); nothing here names them.

- Where the law has a closed form (kinetic force independent of ``V``), slip arcs use
  ``coulomb_arc`` from the derivation. Within one arc the acceleration is
  ``(FX -/+ kinetic bound) / (1 + 2 beta)``, whose zeros are the four kinetic exit
  angles (``model.exit_angles``); between consecutive zeros (and the ``FX`` extremes)
  ``V`` is monotone, so each piece holds at most one zero of ``V``, bracketed and found
  by safeguarded Newton. No sampling, no missed double crossings.
- Other slip arcs are integrated with the compiled DOP853 step (``dop853``); a
  zero of ``V`` in a step is detected from the end value or from an interior minimum of
  the cubic Hermite interpolant, then located by Newton on the sub-step length.
- Stick ends at the next stick-exit angle (a zero of ``FX -/+ static bound``), a closed
  set of two angles: the next exit
  is found from the angle alone, so a stick entered a hair past an exit angle by
  rounding ends at once rather than one period later (``model.exit_time``).

Periodicity: leaving stick happens at a fixed angle with ``V = 0``, so two stick exits
of the same kind a whole number ``m`` of periods apart close a cycle: the motion is
exactly ``m tau_p``-periodic from the first one on (``m = 1`` is the steady period).
Where the box never sticks (small ``mu``), the steady state is the fixed point of the
period map ``V(j tau_p) -> V((j + 1) tau_p)``, found by Steffensen iteration.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from capsule.kernels import cache, dop853
from capsule.kernels.model import (
    ALPHA_FX_MAX,
    ALPHA_FX_MIN,
    MARGIN_TOLERANCE,
    MAX_LAW_PARAMETERS,
    TWO_PI,
    coulomb_arc,
    exit_angles,
    exit_time,
    has_closed_form,
    margin,
    static_margin,
)

# Indices into the per-point parameter array.
P_OMEGA, P_LAW_CODE, P_BETA, P_ALPHA0 = 0, 1, 2, 4
P_FWD_UP, P_BWD_DOWN = 5, 7  # stick exits: zeros of FX -/+ static bound
# Where a slip's acceleration turns from braking to driving: zeros of FX -/+ kinetic bound
# (the stick exits for Coulomb friction, earlier ones where static friction is higher).
P_KINETIC_FWD_UP, P_KINETIC_BWD_DOWN = 6, 8
P_PERIOD, P_ARCS = 9, 10
# Sorted boundary angles in [0, 2 pi) of forward arcs (P_FWD_B0, count P_FWD_NB) and of
# backward arcs: the zeros of the slip acceleration and the FX extremes.
P_FWD_NB, P_FWD_B0 = 11, 12
P_BWD_NB, P_BWD_B0 = 16, 17
P_Q0 = 21  # the law's parameter values, P_Q0 ... P_Q0 + MAX_LAW_PARAMETERS - 1
N_PARAMS = P_Q0 + MAX_LAW_PARAMETERS
ARCS_CLOSED_FORM = 0.0
ARCS_INTEGRATED = 1.0

# Indices into the accumulator array (statistics of the measured window and run state).
A_W0, A_W1, A_STICK, A_FWD, A_BWD = 0, 1, 2, 3, 4
A_EVENTS, A_FAILED, A_STEP, A_NEXITS = 5, 6, 7, 8
A_CYCLE, A_CYCLE_T, A_CYCLE_M, A_CYCLE_XP, A_FOREVER = 9, 10, 11, 12, 13
N_ACC = 14
EXIT_CAPACITY = 64
MAX_EVENTS_PER_PERIOD = 64
STEADY_TOLERANCE = 1e-10
"""Period-boundary states equal to this (in ``V``) count as periodic: ``steady``."""


@numba.njit(cache=cache.ENABLED)
def make_parameters(
    omega: float, law: int, q: np.ndarray, beta: float, alpha0: float
) -> np.ndarray:
    p = np.full(N_PARAMS, np.nan)
    p[P_OMEGA], p[P_LAW_CODE], p[P_BETA], p[P_ALPHA0] = omega, law, beta, alpha0
    p[P_Q0 : P_Q0 + q.size] = q
    stick_up, _, stick_down, _ = exit_angles(omega, law, q, beta, False)
    fu, fd, bd, bu = exit_angles(omega, law, q, beta, True)
    p[P_FWD_UP], p[P_BWD_DOWN] = stick_up, stick_down
    p[P_KINETIC_FWD_UP], p[P_KINETIC_BWD_DOWN] = fu, bd
    p[P_PERIOD] = TWO_PI / omega
    p[P_ARCS] = ARCS_CLOSED_FORM if has_closed_form(law, q) else ARCS_INTEGRATED
    for count_at, first_at, zeros in (
        (P_FWD_NB, P_FWD_B0, (fu, fd)),
        (P_BWD_NB, P_BWD_B0, (bd, bu)),
    ):
        angles = np.empty(4)
        n = 0
        for a in (ALPHA_FX_MAX, ALPHA_FX_MIN, zeros[0], zeros[1]):
            if not math.isnan(a):
                angles[n] = a % TWO_PI
                n += 1
        angles[:n] = np.sort(angles[:n])
        p[count_at] = n
        p[first_at : first_at + n] = angles[:n]
    return p


@numba.njit(cache=cache.ENABLED)
def law_of(p: np.ndarray) -> tuple[int, np.ndarray]:
    """The law's code and parameter values stored in ``p``."""
    return int(p[P_LAW_CODE]), p[P_Q0:]


@numba.njit(cache=cache.ENABLED)
def mode_at_rest(p: np.ndarray, t: float) -> int:
    """Motion from ``V = 0`` at time ``t``: +1 forward slip, -1 backward slip, 0 stick."""
    angle = p[P_ALPHA0] + p[P_OMEGA] * t
    law, q = law_of(p)
    if static_margin(angle, p[P_OMEGA], law, q, p[P_BETA], 1.0) > MARGIN_TOLERANCE:
        return 1
    if static_margin(angle, p[P_OMEGA], law, q, p[P_BETA], -1.0) < -MARGIN_TOLERANCE:
        return -1
    return 0


@numba.njit(cache=cache.ENABLED)
def _overlap(a: float, b: float, acc: np.ndarray) -> float:
    return max(0.0, min(b, acc[A_W1]) - max(a, acc[A_W0]))


@numba.njit(cache=cache.ENABLED)
def _next_boundary(p: np.ndarray, t: float, slip: float) -> float:
    """Next time ``> t`` at which the slip acceleration may change sign (or FX peaks)."""
    omega, alpha0 = p[P_OMEGA], p[P_ALPHA0]
    count_at, first_at = (P_FWD_NB, P_FWD_B0) if slip > 0 else (P_BWD_NB, P_BWD_B0)
    n = int(p[count_at])
    phase = alpha0 + omega * t
    turns = math.floor(phase / TWO_PI)
    base = TWO_PI * turns
    for _ in range(3):
        for i in range(n):
            tb = (base + p[first_at + i] - alpha0) / omega
            if tb > t:
                return tb
        base += TWO_PI
    return np.inf


@numba.njit(cache=cache.ENABLED)
def _coulomb_zero(
    lo: float, hi: float, g_lo: float, g_hi: float, t0: float, x0: float, v0: float, s: float, p
) -> float:
    """Zero of ``s V`` on ``[lo, hi]`` (decreasing there) by Newton safeguarded by bisection."""
    omega, alpha0, beta = p[P_OMEGA], p[P_ALPHA0], p[P_BETA]
    law, q = law_of(p)
    t = lo + (hi - lo) * g_lo / (g_lo - g_hi)
    if not (lo < t < hi):
        t = 0.5 * (lo + hi)
    for _ in range(100):
        _, v, a = coulomb_arc(law, t, t0, x0, v0, s, omega, alpha0, beta, q)
        g = s * v
        if g > 0.0:
            lo = t
        elif g < 0.0:
            hi = t
        else:
            return t
        dg = s * a
        t_new = t - g / dg if dg != 0.0 else 0.5 * (lo + hi)
        if not (lo <= t_new <= hi):
            t_new = 0.5 * (lo + hi)
        if abs(t_new - t) <= 2e-16 * max(1.0, abs(t)) or hi - lo <= 4e-16 * max(1.0, abs(t)):
            return t_new
        t = t_new
    return t


@numba.njit(cache=cache.ENABLED)
def coulomb_slip(
    p: np.ndarray, t0: float, x0: float, v0: float, s: float, t_stop: float
) -> tuple[float, float, float, bool]:
    """Follow a closed-form slip arc from ``t0`` to ``V = 0`` or ``t_stop``: ``(t, X, V, stopped)``."""
    omega, alpha0, beta = p[P_OMEGA], p[P_ALPHA0], p[P_BETA]
    law, q = law_of(p)
    ta = t0
    g_a = s * v0
    while ta < t_stop:
        tb = min(_next_boundary(p, ta, s), t_stop)
        # Sign of the slip acceleration on the piece: that of FX - s (kinetic bound).
        a_mid = margin(alpha0 + omega * 0.5 * (ta + tb), omega, law, q, beta, s, True)
        _, v_b, _ = coulomb_arc(law, tb, t0, x0, v0, s, omega, alpha0, beta, q)
        g_b = s * v_b
        # An arc that starts at rest starts where the slip direction's margin is >= 0: its
        # first piece rises (a piece that seems to fall is rounding at an exit angle).
        first_from_rest = ta == t0 and g_a == 0.0
        if s * a_mid < 0.0 and g_b <= 0.0 and not first_from_rest:  # |V| falls to 0 here
            t_zero = tb if g_b == 0.0 else _coulomb_zero(ta, tb, g_a, g_b, t0, x0, v0, s, p)
            x_zero, _, _ = coulomb_arc(law, t_zero, t0, x0, v0, s, omega, alpha0, beta, q)
            return t_zero, x_zero, 0.0, True
        ta, g_a = tb, g_b
    x_end, v_end, _ = coulomb_arc(law, t_stop, t0, x0, v0, s, omega, alpha0, beta, q)
    return t_stop, x_end, v_end, False


@numba.njit(cache=cache.ENABLED)
def _hermite_dip(g0: float, g1: float, d0: float, d1: float, h: float) -> float:
    """Fraction in (0, 1) where the cubic Hermite interpolant of ``g`` is least, if negative there; else -1."""
    c1 = h * d0
    c2 = -3.0 * g0 - 2.0 * h * d0 + 3.0 * g1 - h * d1
    c3 = 2.0 * g0 + h * d0 - 2.0 * g1 + h * d1
    # p'(u) = c1 + 2 c2 u + 3 c3 u^2
    qa, qb, qc = 3.0 * c3, 2.0 * c2, c1
    best_u, best = -1.0, 0.0
    if abs(qa) < 1e-300:
        roots = (-qc / qb if qb != 0.0 else -1.0, -1.0)
    else:
        disc = qb * qb - 4.0 * qa * qc
        if disc < 0.0:
            return -1.0
        sq = math.sqrt(disc)
        roots = ((-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa))
    for u in roots:
        if 0.0 < u < 1.0:
            val = g0 + u * (c1 + u * (c2 + u * c3))
            if val < best:
                best, best_u = val, u
    return best_u


ZERO_SEARCH_ITERATIONS = 80
"""Bound on the safeguarded Newton steps locating a zero of ``V`` inside one DOP853 step."""


@numba.njit(cache=cache.ENABLED)
def step_to_velocity_zero(
    t: float,
    x: float,
    v: float,
    a: float,
    hi: float,
    g0: float,
    vh: float,
    s: float,
    omega: float,
    alpha0: float,
    law: int,
    q: np.ndarray,
    beta: float,
    kv: np.ndarray,
    kx: np.ndarray,
) -> tuple[float, float]:
    """The sub-step from ``(t, X, V, X'')`` at which slip ``s`` reaches ``V = 0``: ``(sub, X)``.

    ``s V = g0 > 0`` at the start and ``s vh <= 0`` after the sub-step ``hi``: Newton on
    the sub-step length (slope ``s X''``), kept inside the shrinking bracket by bisection.
    ``kv``, ``kx`` hold the stages of the returned step, so a caller integrating along
    the arc (the variational exponent of ``capsule.kernels.orbit``) reuses them.
    """
    lo = 0.0
    sub = hi * g0 / (g0 - s * vh) if g0 - s * vh > 0.0 else 0.5 * hi
    if sub <= 0.0:
        sub = 0.5 * hi
    for _ in range(ZERO_SEARCH_ITERATIONS):
        _, vs, as_, _ = dop853.step(t, x, v, a, sub, s, omega, alpha0, law, q, beta, kv, kx)
        gs = s * vs
        if gs > 0.0:
            lo = sub
        elif gs < 0.0:
            hi = sub
        else:
            break
        nxt = sub - gs / (s * as_) if as_ != 0.0 else 0.5 * (lo + hi)
        if not (lo <= nxt <= hi):
            nxt = 0.5 * (lo + hi)
        if abs(nxt - sub) <= 2e-16 * max(1.0, abs(t)) or hi - lo <= 4e-16 * max(1.0, abs(t)):
            sub = nxt
            break
        sub = nxt
    xs, _, _, _ = dop853.step(t, x, v, a, sub, s, omega, alpha0, law, q, beta, kv, kx)
    return sub, xs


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
def integrated_slip(
    p: np.ndarray,
    t0: float,
    x0: float,
    v0: float,
    s: float,
    t_stop: float,
    store: np.ndarray,
    i_step: int,
    i_failed: int,
    variational: bool,
) -> tuple[float, float, float, bool, float, float]:
    """Integrate a slip arc from ``t0`` to ``V = 0`` or ``t_stop`` (compiled DOP853).

    Returns ``(t, X, V, stopped, exponent, least)``. ``store[i_step]`` carries the step
    size from arc to arc; ``store[i_failed]`` is set to 1 on failure. With
    ``variational`` (the period map's ``P'``, ``capsule.kernels.orbit``) ``exponent`` is
    ``int da_s/dV dtau`` along the arc, integrated with the arc's own stages, and
    ``least`` the least ``s V`` at a step end where ``s V'`` turned from negative to
    positive (inf if none); without, both are left at 0 and inf.
    """
    omega, alpha0, beta = p[P_OMEGA], p[P_ALPHA0], p[P_BETA]
    law, q = law_of(p)
    kv = np.empty(dop853.N_STAGES + 1)
    kx = np.empty(dop853.N_STAGES + 1)
    t, x, v = t0, x0, v0
    a = dop853.slip_rhs(t, v, s, omega, alpha0, law, q, beta)
    h = store[i_step]
    exponent = 0.0
    least = np.inf
    for _ in range(1_000_000):
        if t >= t_stop:
            break
        h = min(h, t_stop - t)
        last = h == t_stop - t
        x1, v1, a1, err = dop853.step(t, x, v, a, h, s, omega, alpha0, law, q, beta, kv, kx)
        if err > 1.0:
            h *= max(dop853.MIN_FACTOR, dop853.SAFETY * err ** (-1.0 / 8.0))
            if h < 1e-14 * max(1.0, abs(t)):
                store[i_failed] = 1.0
                return t, x, v, False, exponent, least
            continue
        g0, g1 = s * v, s * v1
        u = -1.0
        if g1 <= 0.0:
            u = 1.0
        elif g0 >= 0.0:
            # From rest the slip direction was chosen with a margin >= 0: a negative
            # start slope is rounding at an exit angle, not a dip.
            d0 = max(s * a, 0.0) if g0 == 0.0 else s * a
            u = _hermite_dip(g0, g1, d0, s * a1, h)
        if u > 0.0:
            hi = h * u
            _, vh, _, _ = dop853.step(t, x, v, a, hi, s, omega, alpha0, law, q, beta, kv, kx)
            if s * vh <= 0.0:
                sub, xs = step_to_velocity_zero(
                    t, x, v, a, hi, g0, vh, s, omega, alpha0, law, q, beta, kv, kx
                )
                if variational:
                    exponent += _stage_exponent(t, sub, s, p, kx)
                store[i_step] = max(h, 1e-6)
                return t + sub, xs, 0.0, True, exponent, least
        if variational:
            exponent += _stage_exponent(t, h, s, p, kx)
            if s * a < 0.0 < s * a1:
                least = min(least, min(g0, g1))
        t, x, v, a = (t_stop if last else t + h), x1, v1, a1
        h *= dop853.step_factor(err)
    store[i_step] = h
    return t, x, v, False, exponent, least


@numba.njit(cache=cache.ENABLED)
def _record_exit(
    t: float, kind: int, x: float, p: np.ndarray, acc: np.ndarray, exits: np.ndarray
) -> None:
    """Store a stick exit and close the cycle when one of the same kind lies m periods back."""
    n = int(acc[A_NEXITS])
    if acc[A_CYCLE] == 0.0:
        period = p[P_PERIOD]
        for j in range(n - 1, -1, -1):
            if exits[j, 1] == kind:
                m = (t - exits[j, 0]) / period
                mr = round(m)
                if mr >= 1 and abs(m - mr) <= 1e-9 * max(1.0, m):
                    acc[A_CYCLE] = 1.0
                    acc[A_CYCLE_T] = exits[j, 0]
                    acc[A_CYCLE_M] = mr
                    acc[A_CYCLE_XP] = (x - exits[j, 2]) / mr
                    break
    if n < exits.shape[0]:
        exits[n, 0], exits[n, 1], exits[n, 2] = t, kind, x
        acc[A_NEXITS] = n + 1


@numba.njit(cache=cache.ENABLED)
def advance(
    p: np.ndarray,
    t: float,
    x: float,
    v: float,
    mode: int,
    t_stop: float,
    acc: np.ndarray,
    exits: np.ndarray,
) -> tuple[float, float, float, int]:
    """Run the stick-slip motion from ``(t, X, V, mode)`` to ``t_stop``; return the state there."""
    max_events = MAX_EVENTS_PER_PERIOD * (2.0 + (t_stop - t) / p[P_PERIOD])
    events = 0
    while t < t_stop and acc[A_FAILED] == 0.0:
        if mode == 0:
            t_exit = min(
                exit_time(p[P_FWD_UP], t, p[P_OMEGA], p[P_ALPHA0]),
                exit_time(p[P_BWD_DOWN], t, p[P_OMEGA], p[P_ALPHA0]),
            )
            if math.isinf(t_exit):
                acc[A_FOREVER] = 1.0  # static friction holds at every angle: rest for ever
                if acc[A_CYCLE] == 0.0:
                    acc[A_CYCLE], acc[A_CYCLE_T], acc[A_CYCLE_M], acc[A_CYCLE_XP] = 1.0, t, 1.0, 0.0
            if t_exit >= t_stop:
                acc[A_STICK] += _overlap(t, t_stop, acc)
                return t_stop, x, 0.0, 0
            acc[A_STICK] += _overlap(t, t_exit, acc)
            t = t_exit
            forward = t_exit == exit_time(p[P_FWD_UP], t, p[P_OMEGA], p[P_ALPHA0])
            mode = 1 if forward else -1
            _record_exit(t, mode, x, p, acc, exits)
            v = 0.0
        else:
            s = float(mode)
            if p[P_ARCS] == ARCS_CLOSED_FORM:
                t1, x1, v1, stopped = coulomb_slip(p, t, x, v, s, t_stop)
            else:
                t1, x1, v1, stopped, _, _ = integrated_slip(
                    p, t, x, v, s, t_stop, acc, A_STEP, A_FAILED, False
                )
            acc[A_FWD if mode > 0 else A_BWD] += _overlap(t, t1, acc)
            t, x, v = t1, x1, v1
            if stopped:
                v = 0.0
                mode = mode_at_rest(p, t)
                events += 1
                if events > max_events:
                    acc[A_FAILED] = 1.0
    return t, x, v, mode


@numba.njit(cache=cache.ENABLED)
def _initial_mode(p: np.ndarray, v0: float) -> int:
    if v0 > 0.0:
        return 1
    if v0 < 0.0:
        return -1
    return mode_at_rest(p, 0.0)


@numba.njit(cache=cache.ENABLED)
def _period_map(
    p: np.ndarray, v: float, acc: np.ndarray, exits: np.ndarray
) -> tuple[float, float, int]:
    """One period from phase 0 with velocity ``v``: ``(V after, displacement, mode after)``."""
    saved_w0, saved_w1 = acc[A_W0], acc[A_W1]
    acc[A_W0], acc[A_W1] = 0.0, 0.0  # statistics off
    mode = _initial_mode(p, v)
    _, x1, v1, mode1 = advance(p, 0.0, 0.0, v, mode, p[P_PERIOD], acc, exits)
    acc[A_W0], acc[A_W1] = saved_w0, saved_w1
    return v1, x1, mode1


@numba.njit(cache=cache.ENABLED)
def steady_state_no_stick(p: np.ndarray, v: float, acc: np.ndarray) -> tuple[float, bool]:
    """Fixed point of the period map by Steffensen iteration: ``(Xp, converged)``."""
    exits = np.empty((EXIT_CAPACITY, 3))
    acc2 = acc.copy()
    acc2[A_NEXITS] = 0.0
    acc2[A_CYCLE] = 0.0
    for _ in range(40):
        v1, x1, _ = _period_map(p, v, acc2, exits)
        if abs(v1 - v) <= 1e-13 * max(1.0, abs(v)):
            return x1, acc2[A_FAILED] == 0.0
        v2, _, _ = _period_map(p, v1, acc2, exits)
        denom = v2 - 2.0 * v1 + v
        if denom == 0.0 or not math.isfinite(denom):
            v = v2
        else:
            v = v - (v1 - v) ** 2 / denom
        if acc2[A_FAILED] != 0.0 or not math.isfinite(v):
            return np.nan, False
    v1, x1, _ = _period_map(p, v, acc2, exits)
    return x1, abs(v1 - v) <= 1e-10 * max(1.0, abs(v))


@numba.njit(cache=cache.ENABLED)
def exact_point(
    omega: float,
    law: int,
    q: np.ndarray,
    beta: float,
    alpha0: float,
    x0: float,
    v0: float,
    k: int,
    want_steady: bool,
    max_steady_periods: int,
    out: np.ndarray,
) -> None:
    """One parameter point; writes ``out = [Xp, Vp, stick_fraction, steady, failed, Xp_steady, had_fwd, had_bwd]``.

    ``Xp = X((k + 1) tau_p) - X(k tau_p)`` (Eq. 16). Lift-off is decided by the caller.
    """
    p = make_parameters(omega, law, q, beta, alpha0)
    period = p[P_PERIOD]
    acc = np.zeros(N_ACC)
    acc[A_STEP] = 0.05 * period
    exits = np.empty((EXIT_CAPACITY, 3))
    mode = _initial_mode(p, v0)
    t, x, v = 0.0, x0, v0
    x_prev = np.nan  # X at the start of the period before the measured one
    # Period by period up to the measured one. Once a stick-exit cycle of one period has
    # closed, every later period repeats it exactly: measure the next one and stop.
    cycle_before = False
    j = 0
    while j < k:
        if acc[A_CYCLE] != 0.0 and acc[A_CYCLE_M] == 1.0:
            cycle_before = True
            break
        x_prev = x
        t, x, v, mode = advance(p, t, x, v, mode, (j + 1) * period, acc, exits)
        j += 1
    if not cycle_before and acc[A_CYCLE] != 0.0 and acc[A_CYCLE_M] == 1.0:
        cycle_before = True  # closed during period k - 1: period k repeats it
    t_k = j * period
    t_k1 = (j + 1) * period
    acc[A_W0], acc[A_W1] = t_k, t_k1
    x_k, v_k, mode_k = x, v, mode
    t, x, v, mode = advance(p, t_k, x, v, mode, t_k1, acc, exits)
    xp = x - x_k
    failed = acc[A_FAILED] != 0.0
    # As the simulator: the last two periods agree in Xp and the boundary velocity.
    same_state = (
        k >= 1
        and mode == mode_k
        and abs(v - v_k) <= STEADY_TOLERANCE
        and abs(xp - (x_k - x_prev)) <= STEADY_TOLERANCE
    )
    steady = cycle_before or same_state
    xp_steady = np.nan
    if want_steady and not failed:
        if steady:
            xp_steady = xp
        else:
            # Run on until a stick-exit cycle closes; if no stick ever happens, solve
            # for the fixed point of the period map instead.
            for j in range(max_steady_periods):
                if acc[A_CYCLE] != 0.0 or acc[A_FAILED] != 0.0:
                    break
                t_next = (k + 2 + j) * period
                acc[A_W0], acc[A_W1] = 0.0, 0.0
                t, x, v, mode = advance(p, t, x, v, mode, t_next, acc, exits)
                if acc[A_NEXITS] == 0.0 and j >= 2:
                    break
            if acc[A_CYCLE] != 0.0 and acc[A_FAILED] == 0.0:
                xp_steady = acc[A_CYCLE_XP]
            elif acc[A_NEXITS] == 0.0 and acc[A_FAILED] == 0.0:
                value, converged = steady_state_no_stick(p, v, acc)
                if converged:
                    xp_steady = value
    out[0] = np.nan if failed else xp
    out[1] = np.nan if failed else xp / period
    out[2] = np.nan if failed else acc[A_STICK] / period
    out[3] = 1.0 if (steady and not failed) else 0.0
    out[4] = 1.0 if failed else 0.0
    out[5] = xp_steady
    out[6] = 1.0 if acc[A_FWD] > 0.0 else 0.0
    out[7] = 1.0 if acc[A_BWD] > 0.0 else 0.0
