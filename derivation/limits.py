"""Conditions for motion and the working region, solved by SymPy (paper, Eqs. 10-12).

The extremes of the propelling force at constant speed are found by differentiation
(``alpha1 = pi/4``, the maximum; ``alpha2 = 5 pi/4``, the minimum). The limits follow
from three boundary equations, each solved for ``Omega`` and for ``beta``:

* start of motion, ``FX(alpha1) = mu N(alpha1)`` -> ``Omega1``, ``beta1`` (Eq. 11);
* start of backward slip, ``-FX(alpha2) = mu N(alpha2)`` -> ``Omega2``, ``beta2`` (Eq. 11);
* lift-off, ``N(alpha1) = 0`` -> ``Omegamax``, ``betamax`` (Eq. 12).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from derivation.mechanics import Omega, alpha, alpha_d, alpha_dd, beta, dimensionless_equations, mu


@dataclass(frozen=True)
class CharacteristicLimits:
    """Symbolic limits; each is a SymPy expression in ``mu``, ``beta`` and ``Omega``."""

    alpha_max: sp.Expr  # angle of the maximum propelling force
    alpha_min: sp.Expr  # angle of the minimum propelling force
    omega1: sp.Expr  # onset of motion, Eq. (11)
    omega2: sp.Expr  # onset of backward slip, Eq. (11)
    omega_max: sp.Expr  # onset of lift-off, Eq. (12)
    beta1: sp.Expr
    beta2: sp.Expr
    beta_max: sp.Expr

    def as_dict(self) -> dict[str, sp.Expr]:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


def constant_speed_forces() -> tuple[sp.Expr, sp.Expr]:
    """``FX(alpha)`` and ``N(alpha)`` at constant speed ``Omega`` (Eqs. 9a, 9b)."""
    eqs = dimensionless_equations()
    at_constant_speed = {alpha_dd: 0, alpha_d: Omega}
    return (
        eqs.propelling_force.subs(at_constant_speed),
        eqs.normal_reaction.subs(at_constant_speed),
    )


def propelling_force_extremes() -> tuple[sp.Expr, sp.Expr]:
    """Angles in ``[0, 2 pi)`` of the maximum and the minimum of ``FX(alpha)``."""
    fx, _ = constant_speed_forces()
    stationary = sp.solveset(fx.diff(alpha), alpha, sp.Interval.Ropen(0, 2 * sp.pi))
    points = sorted(stationary, key=lambda a: float(fx.subs(alpha, a).subs({beta: 1, Omega: 1})))
    return points[-1], points[0]


def _positive_root(equation: sp.Expr, symbol: sp.Symbol) -> sp.Expr:
    """The one positive solution of a boundary equation, as a simplified expression."""
    roots = sp.solve(equation, symbol)
    positive = [
        root for root in roots if root.subs({mu: sp.Rational(1, 3), beta: 1, Omega: 3}).is_positive
    ]
    if len(positive) != 1:
        raise RuntimeError(f"expected one positive root for {symbol}, got {roots}")
    return sp.simplify(positive[0])


@cache
def limit_expressions() -> CharacteristicLimits:
    """The characteristic speeds and mass ratios as SymPy expressions (Eqs. 10-12).

    Solves the three boundary conditions (start of motion, start of backward slip,
    lift-off) for ``Omega`` and for ``beta``; ``capsule.characteristic_limits`` evaluates
    the generated numeric form of these expressions at given ``mu``, ``beta``, ``Omega``.
    """
    fx, normal = constant_speed_forces()
    alpha_max, alpha_min = propelling_force_extremes()
    onset = fx.subs(alpha, alpha_max) - mu * normal.subs(alpha, alpha_max)
    backward = -fx.subs(alpha, alpha_min) - mu * normal.subs(alpha, alpha_min)
    lift_off = normal.subs(alpha, alpha_max)
    return CharacteristicLimits(
        alpha_max=alpha_max,
        alpha_min=alpha_min,
        omega1=_positive_root(onset, Omega),
        omega2=_positive_root(backward, Omega),
        omega_max=_positive_root(lift_off, Omega),
        beta1=_positive_root(onset, beta),
        beta2=_positive_root(backward, beta),
        beta_max=_positive_root(lift_off, beta),
    )
