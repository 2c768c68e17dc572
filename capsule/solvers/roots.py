"""Brent's bracketed root finder, without SciPy.

SciPy's ``optimize`` package costs a command-line process more to import than a
constant-speed simulation with closed-form slip arcs takes to run, and the exact
stick-slip solver only needs one bracketed root finder from it: the end of a slip arc
(``V = 0``), the end of a stick (``|FX|`` reaching the static bound) and the zeros of
the slip acceleration that split an arc into monotone pieces.

``brentq`` is the classic zeroin of Brent (1973), "Algorithms for Minimization without
Derivatives", Ch. 4 -- bisection safeguarding secant and inverse quadratic
interpolation steps -- in the form of ``scipy.optimize.brentq``, with the same
``xtol``/``rtol``/``maxiter`` semantics, so the roots agree with SciPy's to rounding.
It is deterministic: it stops on the tolerance or on the iteration count, never on time.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable

XTOL = 2e-12
RTOL = 4.0 * sys.float_info.epsilon  # the smallest rtol accepted (as SciPy)
MAXITER = 100


def brentq(
    f: Callable[[float], float],
    a: float,
    b: float,
    *,
    xtol: float = XTOL,
    rtol: float = RTOL,
    maxiter: int = MAXITER,
) -> float:
    """A root of ``f`` in the bracket ``[a, b]`` (Brent 1973, Ch. 4; as SciPy's ``brentq``).

    f: a continuous scalar function with ``f(a)`` and ``f(b)`` of opposite signs (or
        one of them zero, which is then returned).
    a, b: the bracket ends, in the units of ``f``'s argument (for the simulator, the
        dimensionless time ``tau``).
    xtol, rtol: the returned ``x`` is within ``xtol + rtol * |x|`` of a sign change of
        ``f`` (absolute in ``x``'s units, and relative); ``xtol > 0``, ``rtol >= 4 eps``.
    maxiter: at most this many iterations (one evaluation of ``f`` each).

    Raises ``ValueError`` if ``f(a)`` and ``f(b)`` have the same sign (naming the
    bracket), if ``f`` returns NaN or a tolerance is out of range, and ``RuntimeError``
    if the bracket has not shrunk to the tolerance after ``maxiter`` iterations.
    """
    if xtol <= 0.0:
        raise ValueError(f"xtol must be > 0, got {xtol!r}")
    if rtol < RTOL:
        raise ValueError(f"rtol must be >= {RTOL!r} (4 machine epsilons), got {rtol!r}")
    if maxiter < 0:
        raise ValueError(f"maxiter must be >= 0, got {maxiter!r}")

    def value(x: float) -> float:
        fx = float(f(x))
        if math.isnan(fx):
            raise ValueError(f"f({x!r}) is NaN; the root cannot be bracketed")
        return fx

    # x_cur: best estimate; x_pre: previous one; x_blk: the other end of the bracket
    # (f(x_blk) has the sign opposite to f(x_cur)). s_cur, s_pre: last two steps.
    x_pre, x_cur = float(a), float(b)
    f_pre, f_cur = value(x_pre), value(x_cur)
    if f_pre == 0.0:
        return x_pre
    if f_cur == 0.0:
        return x_cur
    if math.copysign(1.0, f_pre) == math.copysign(1.0, f_cur):
        raise ValueError(
            f"f(a) and f(b) must have opposite signs on the bracket [a, b] = [{a!r}, {b!r}]: "
            f"f(a) = {f_pre!r}, f(b) = {f_cur!r}"
        )
    x_blk = f_blk = s_pre = s_cur = 0.0
    for _ in range(maxiter):
        if f_pre != 0.0 and f_cur != 0.0 and math.copysign(1.0, f_pre) != math.copysign(1.0, f_cur):
            # The root lies between x_pre and x_cur: x_pre becomes the far end.
            x_blk, f_blk = x_pre, f_pre
            s_pre = s_cur = x_cur - x_pre
        if abs(f_blk) < abs(f_cur):
            # Keep the end with the smaller |f| as the estimate.
            x_pre, x_cur, x_blk = x_cur, x_blk, x_cur
            f_pre, f_cur, f_blk = f_cur, f_blk, f_cur

        delta = 0.5 * (xtol + rtol * abs(x_cur))
        s_bis = 0.5 * (x_blk - x_cur)
        if f_cur == 0.0 or abs(s_bis) < delta:
            return x_cur

        step_ok = False
        if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
            if x_pre == x_blk:  # secant (linear interpolation) through two points
                s_try = -f_cur * (x_cur - x_pre) / (f_cur - f_pre)
            else:  # inverse quadratic interpolation through three points
                d_pre = (f_pre - f_cur) / (x_pre - x_cur)
                d_blk = (f_blk - f_cur) / (x_blk - x_cur)
                s_try = -f_cur * (f_blk * d_blk - f_pre * d_pre) / (d_blk * d_pre * (f_blk - f_pre))
            # Accept the interpolated step only if it is short (it then converges fast);
            # otherwise bisect, which at least halves the bracket.
            step_ok = 2.0 * abs(s_try) < min(abs(s_pre), 3.0 * abs(s_bis) - delta)
        if step_ok:
            s_pre, s_cur = s_cur, s_try
        else:
            s_pre = s_cur = s_bis

        x_pre, f_pre = x_cur, f_cur
        # Never step by less than the tolerance: a step of delta towards x_blk.
        x_cur += s_cur if abs(s_cur) > delta else math.copysign(delta, s_bis)
        f_cur = value(x_cur)
    raise RuntimeError(
        f"brentq did not converge on [{a!r}, {b!r}] after {maxiter} iterations (estimate {x_cur!r})"
    )
