"""Friction laws as symbolic expressions (paper, Eqs. 4, 13-15).

Each law gives the friction force divided by ``M g`` as a function of the sliding
velocity ``V`` and the normal reaction ``N`` (also divided by ``M g``).
"""

from __future__ import annotations

import sympy as sp

from derivation.mechanics import V, delta, eta, mu

normal = sp.Symbol("N", real=True)


def coulomb(velocity: sp.Expr = V, normal_reaction: sp.Expr = normal) -> sp.Expr:
    """Kinetic Coulomb friction ``mu N sgn(V)`` (Eqs. 4, 13); valid in slip only."""
    return mu * normal_reaction * sp.sign(velocity)


def smoothed_coulomb(velocity: sp.Expr = V, normal_reaction: sp.Expr = normal) -> sp.Expr:
    """Arctan-smoothed Coulomb friction ``(2/pi) mu N arctan(eta V)`` (Eq. 14)."""
    return 2 / sp.pi * mu * normal_reaction * sp.atan(eta * velocity)


def stribeck(velocity: sp.Expr = V, normal_reaction: sp.Expr = normal) -> sp.Expr:
    """Kinetic Stribeck friction ``mu N sgn(V) / (1 + delta |V|)``: the ``eta -> oo`` limit of Eq. 15."""
    return mu * normal_reaction * sp.sign(velocity) / (1 + delta * sp.Abs(velocity))


def smoothed_stribeck(velocity: sp.Expr = V, normal_reaction: sp.Expr = normal) -> sp.Expr:
    """Arctan-smoothed Stribeck friction ``(2/pi) mu N arctan(eta V) / (1 + delta |V|)`` (Eq. 15)."""
    return smoothed_coulomb(velocity, normal_reaction) / (1 + delta * sp.Abs(velocity))


LAWS = {
    "coulomb": coulomb,
    "smoothed_coulomb": smoothed_coulomb,
    "stribeck": stribeck,
    "smoothed_stribeck": smoothed_stribeck,
}
