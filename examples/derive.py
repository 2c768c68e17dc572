"""Derive the capsule model with SymPy and print it as text, LaTeX and Typst.

The equations come from ``derivation`` (Lagrange's equations with a time-varying rotor
angle, paper Eqs. 1-12); nothing is retyped. The script prints the propelling force,
the normal reaction and the characteristic speeds, evaluates the speeds for the basic
dataset (mu = 0.4, beta = 0.3; paper: 1.04, 1.59, 1.94) and checks the generated numpy
function against the symbolic expression at one point.

Run: ``python examples/derive.py``
"""

from __future__ import annotations

import sympy as sp

from derivation.artifacts import equations
from derivation.limits import limit_expressions
from derivation.mechanics import Omega, alpha, alpha_d, alpha_dd, beta, mu
from derivation.model import numpy_functions
from derivation.typst import typst_math


def main() -> None:
    eqs = equations()
    for name in ("propelling_force", "normal_reaction", "friction_smoothed_stribeck"):
        print(f"{name}:\n  sympy: {eqs[name]}\n  latex: {sp.latex(eqs[name])}")
        print(f"  typst: {typst_math(eqs[name])}")

    limits = limit_expressions()
    basic = {mu: sp.Rational(2, 5), beta: sp.Rational(3, 10), Omega: sp.Rational(17, 10)}
    for name in ("omega1", "omega2", "omega_max", "beta2", "beta_max"):
        expr = getattr(limits, name)
        print(f"{name} = {typst_math(expr)}  ->  {float(expr.subs(basic)):.4f}")

    # The generated numeric function and the symbolic expression agree.
    point = {alpha: 0.7, alpha_d: 1.7, alpha_dd: 0.3, beta: 0.3}
    fx, _normal = numpy_functions()["forces"](0.7, 1.7, 0.3, 0.3)
    fx_symbolic = float(eqs["propelling_force"].subs(point))
    print(f"F_X at {point}: generated {fx:.12f}, symbolic {fx_symbolic:.12f}")
    assert abs(fx - fx_symbolic) < 1e-12, "generated function disagrees with the derivation"


if __name__ == "__main__":
    main()
