"""An upper bound on the optimum of the rotor OCP, in closed form (a relaxation).

The bound holds for every admissible rotor program (``0 <= w <= w_max``,
``|u| <= u_max``, ``N >= margin``, one revolution per period) and every friction law
of the toolkit (Coulomb, Stribeck ``delta >= 0``), whatever the mode sequence. It drops
the rotor kinematics except for four consequences of them, so no mode sequence or
start is involved and nothing is solved numerically.

Notation (dimensionless, paper's scaling, Eq. 9): ``m = 1 + 2 beta``,
``phi = alpha + pi / 4`` and the horizontal rotor variable ``y = w cos phi``. Then

    FX = beta (w^2 (sin a + cos a) + u (sin a - cos a)) = -sqrt(2) beta y',
    N = m - FX = m + sqrt(2) beta y'.

Facts used (each a consequence of the constraints, hence a relaxation):

1. ``|y| <= w_max``;  ``y' >= v_lo = -(m - margin) / (sqrt 2 beta)`` (``N >= margin``);
   ``y' <= v_hi = sqrt(u_max^2 + w_max^4)``.
2. ``int_0^T max(-y, 0) dtau = 2`` exactly: with ``dphi = w dtau`` (``w >= 0``, one
   revolution) it is ``int |cos phi| dphi`` over the half turn where ``cos phi < 0``.
3. Forward slip (``V > 0``): ``m V' = FX - mu_e N`` with ``mu_e`` in
   ``[mu_lo, mu]``, ``mu_lo = mu / (1 + delta V_bar)``, ``V_bar = 2 sqrt 2 beta w_max / m``
   (Stribeck; ``mu_lo = mu`` for Coulomb). Since ``N >= 0``, on a forward interval
   started at ``V = 0``, with ``c = (1 + mu_lo) sqrt 2 beta / m``::

       V(s) <= c (y(0) - y(s)) - mu_lo s <= c min(w_max, -v_lo s) - mu_lo s + c y^-(s)
       V(s) <= a s,  a = 1 - (1 + mu_lo) margin / m     (V' <= a: at most g, N = 0)
       V(s) <= b (L - s),  b = mu + (1 + mu) sqrt 2 beta v_hi / m   (V(L) = 0)

4. Where ``V <= 0`` (backward slip or stick, a.e. ``V' = 0`` there), static or
   kinetic friction is at most ``mu N``, which gives ``(1 - mu) sqrt 2 beta y'
   <= mu m - m V'``. Over the set ``C`` where ``V <= 0`` ``int V' = 0`` (V vanishes at
   both ends of every forward interval), so y rises there by at most
   ``r |C|``, ``r = mu m / ((1 - mu) sqrt 2 beta)`` (``mu < 1``). Each forward interval
   of length ``L`` needs a net fall of y of at least ``mu_lo L / c`` (it ends at ``V = 0``),
   and y is periodic: the forward time is at most
   ``S = r T / (r + mu_lo / c)`` (``T`` for ``mu >= 1``). A forward interval exists
   and starts at ``V = 0`` because ``V > 0`` throughout is impossible for ``mu > 0``:
   the total momentum ``m V + sqrt 2 beta y`` would fall by ``int mu_e N > 0`` per
   period. With ``mu = 0`` the problem is unbounded (any drift is periodic): the
   bound is infinite.

With ``G(L) = int_0^L min(a s, b (L - s), (c min(w_max, -v_lo s) - mu_lo s)^+) ds``
(piecewise linear integrand, integrated exactly), since ``min(h, k^+ + c y^-) <=
min(h, k^+) + c y^-`` and ``y^-`` integrates to 2 over the period::

    Xp = int V <= sum over forward intervals <= S * max_{L <= S} G(L) / L + 2 c.

A second bound without fact 2 (``c w_max`` replaced by ``2 c w_max``, no ``2 c``
term) is also valid; the smaller one is reported. With a free period the bound is on
``Vp = Xp / T``: ``S / T`` does not depend on ``T``, and ``2 c / T <= 2 c / period_min``.

The bound ignores how fast the rotor can sweep ``phi`` (mean speed fixed by the
period) and the coupling of ``y`` with the vertical force, so it is loose by tens of
percent (the benchmark prints the gaps); it is a certificate, not an estimate.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from ocp.problem import RotorProblem

SQRT2 = math.sqrt(2.0)
# Grid of interval lengths for max G(L) / L; G is nondecreasing in L, so on
# [L_k, L_k+1] G(L) / L <= G(L_k+1) / L_k: the maximum is bounded from above, not sampled.
LENGTH_GRID = 400


@dataclass(frozen=True)
class UpperBound:
    """An upper bound on the objective (``Xp``, or ``Vp`` with a free period).

    ``value``: the bound; ``measure``: ``"Xp"`` or ``"Vp"``; ``forward_time``: the bound
    ``S`` on the time per period with ``V > 0``; ``without_area``: the (looser or equal)
    bound that does not use ``int y^- = 2``.
    """

    value: float
    measure: str
    forward_time: float
    without_area: float
    method: str = "closed-form relaxation (rotor reduced to y = w cos(alpha + pi/4))"

    def gap(self, objective: float) -> float:
        """``(bound - objective) / bound``: the fraction of the bound not reached."""
        if not (math.isfinite(objective) and self.value > 0):
            return math.nan
        return (self.value - objective) / self.value

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _forward_integral(length: float, a: float, b: float, c_k: float, mu: float, rise: float):
    """``int_0^L min(a s, b (L - s), (min(c_k, rise s) - mu s)^+) ds``, exactly.

    Every piece is linear in ``s``: the minimum is linear between the pairwise
    intersections, so the trapezoid rule between sorted breakpoints is exact.
    """
    if math.isfinite(b):
        # A b so large that b (L - s) cuts the integrand only on a sliver narrower than one
        # ulp of L: its breakpoints round to L and the trapezoid would lose the area up to
        # the sliver (the "bound" would fall below the integral). Dropping the cut there
        # only enlarges the integral, so the result stays an upper bound.
        end = min(a * length, max(min(c_k, rise * length) - mu * length, 0.0))
        if end > 0.0 and end / b <= math.ulp(length):
            b = math.inf
    # An infinite b (u_max or w_max beyond float range, or the cut above) or c_k drops its
    # line; inf * 0 would otherwise turn the minimum into NaN at s = L.
    lines = [(a, 0.0), (-b, b * length), (rise - mu, 0.0), (-mu, c_k), (0.0, math.inf)]
    points = {0.0, length}
    finite = [(p, q) for p, q in lines if math.isfinite(q)]
    for i, (p1, q1) in enumerate(finite):
        for p2, q2 in finite[i + 1 :]:
            if p1 != p2:
                s = (q2 - q1) / (p1 - p2)
                if 0.0 < s < length:
                    points.add(s)
        if p1 != 0.0:  # zero crossings (the positive part)
            s = -q1 / p1
            if 0.0 < s < length:
                points.add(s)

    def height(s: float) -> float:
        fall = b * (length - s) if math.isfinite(b) else math.inf
        h = min(a * s, fall, max(min(c_k, rise * s) - mu * s, 0.0))
        return max(h, 0.0)

    grid = sorted(points)
    return sum(0.5 * (height(s0) + height(s1)) * (s1 - s0) for s0, s1 in itertools.pairwise(grid))


def _best_mean(limit: float, integral, slope: float) -> float:
    """An upper bound on ``max_{0 < L <= limit} integral(L) / L`` (integral nondecreasing)."""
    if limit <= 0.0:
        return 0.0
    lengths = [limit * (k + 1) / LENGTH_GRID for k in range(LENGTH_GRID)]
    values = [integral(L) for L in lengths]
    # below the first grid point: integral(L) <= a L^2 / 2 (V <= a s), so the mean is
    # at most a L_0 / 2, itself below the next bracket's value in practice.
    best = 0.5 * slope * lengths[0]
    for k in range(len(lengths) - 1):
        best = max(best, values[k + 1] / lengths[k])
    return best


def upper_bound(problem: RotorProblem) -> UpperBound:
    """The closed-form upper bound (module docstring) on ``problem``'s objective."""
    p = problem
    measure = "Vp" if p.free_period else "Xp"
    period = p.period_max if p.free_period else p.T
    law = getattr(p.friction, "value", str(p.friction))
    static = getattr(p, "mu_static", None)
    if (
        law not in ("coulomb", "stribeck")
        or (static is not None and static != p.mu)
        or getattr(p, "objective", "displacement") != "displacement"
    ):
        # The facts above are proved for Coulomb and Stribeck with static = kinetic mu
        # and for the displacement objective only: no finite bound is claimed otherwise.
        return UpperBound(math.inf, measure, period, math.inf, "none for this law or objective")
    delta = p.delta if law == "stribeck" else 0.0
    if p.mu <= 0.0:
        # Without friction the box keeps any drift velocity: the OCP is unbounded.
        measure = "Vp" if p.free_period else "Xp"
        return UpperBound(math.inf, measure, p.period_max if p.free_period else p.T, math.inf)
    m = 1.0 + 2.0 * p.beta
    margin = p.normal_reaction_margin
    k = SQRT2 * p.beta
    v_lo = -(m - margin) / k
    # sqrt(u_max^2 + w_max^4) without squaring: u_max^2 overflows (OverflowError) for
    # u_max above 1e154, and an infinite v_hi only drops the b-bound (_forward_integral).
    v_hi = math.hypot(p.u_max, p.w_max * p.w_max)
    v_bar = 2.0 * k * p.w_max / m
    # Coulomb (delta = 0): mu_lo = mu even when v_bar is infinite (0 * inf is NaN).
    mu_lo = p.mu / (1.0 + delta * v_bar) if delta > 0.0 else p.mu
    c = (1.0 + mu_lo) * k / m
    a = 1.0 - (1.0 + mu_lo) * margin / m
    b = p.mu + (1.0 + p.mu) * k * v_hi / m
    period = p.period_max if p.free_period else p.T
    if 0.0 < p.mu < 1.0:
        r = p.mu * m / ((1.0 - p.mu) * k)
        share = r / (r + mu_lo / c)
    else:
        share = 1.0
    forward_time = share * period
    rise = -v_lo * c  # c min(w_max, -v_lo s): the fall of y is at most -v_lo s

    def with_area(L):
        return _forward_integral(L, a, b, c * p.w_max, mu_lo, rise)

    def without(L):
        return _forward_integral(L, a, b, 2.0 * c * p.w_max, mu_lo, rise)

    area_term = 2.0 * c
    if p.free_period:
        # Vp: S(T) / T = share for every T; the longest forward interval grows with T.
        first = share * _best_mean(forward_time, with_area, a) + area_term / p.period_min
        second = share * _best_mean(forward_time, without, a)
        measure = "Vp"
    else:
        first = forward_time * _best_mean(forward_time, with_area, a) + area_term
        second = forward_time * _best_mean(forward_time, without, a)
        measure = "Xp"
    return UpperBound(min(first, second), measure, forward_time, second)
