"""The SymPy -> Typst printer: exact strings for the notation, and every derived expression compiles."""

from __future__ import annotations

import pytest
import sympy as sp
import typst

from derivation.artifacts import equations
from derivation.mechanics import V, alpha, alpha0, alpha_d, alpha_dd, beta, delta, eta, mu
from derivation.typst import symbol_to_typst, typst_math


@pytest.mark.parametrize(
    ("expr", "expected"),
    [
        (sp.sign(V), 'op("sgn")(V)'),
        (sp.Abs(V), "abs(V)"),
        (sp.atan(eta * V), "arctan(V eta)"),
        (alpha_d**2, "alpha'^2"),
        (alpha_dd * sp.sin(alpha), "alpha'' sin(alpha)"),
        (alpha0, "alpha_0"),
        (sp.Symbol("omega_max"), 'omega_"max"'),
        (sp.Symbol("Omega1"), "Omega_1"),
        (sp.Symbol("lamda"), "lambda"),
        (sp.Symbol("Xdd"), 'italic("Xdd")'),
        (sp.sqrt(2 * beta + 1), "sqrt(2 beta + 1)"),
        (sp.Integer(2) ** sp.Rational(3, 4), "2^(3/4)"),
        (sp.sin(alpha) ** 2, "sin^2(alpha)"),
        (1 / (1 + delta * sp.Abs(V)), "1/(delta abs(V) + 1)"),
        (-mu / 2, "-mu/2"),
        (sp.pi / 4, "pi/4"),
        (2 * sp.sqrt(2), "2 sqrt(2)"),
        (sp.exp(-V), "e^(-V)"),
        (sp.Eq(V, 0), "V = 0"),
    ],
)
def test_exact_strings(expr: sp.Expr, expected: str) -> None:
    assert typst_math(expr) == expected


@pytest.mark.slow
def test_friction_laws_read_as_in_the_paper() -> None:
    eqs = equations()
    assert typst_math(eqs["friction_coulomb"]) == 'N mu op("sgn")(V)'
    assert typst_math(eqs["friction_smoothed_stribeck"]) == (
        "(2 N mu arctan(V eta))/(pi (delta abs(V) + 1))"
    )


def test_time_derivatives_of_the_rotor_angle_are_dots() -> None:
    t = sp.Symbol("t")
    a = sp.Function("alpha")(t)
    assert typst_math(a.diff(t), function_arguments=False) == "dot(alpha)"
    assert typst_math(a.diff(t, 2), function_arguments=False) == "dot.double(alpha)"
    assert typst_math(a, function_arguments=True) == "alpha(t)"


def test_symbol_names_can_be_overridden() -> None:
    assert typst_math(mu * V, symbol_names={"V": "X'"}) == "X' mu"
    assert symbol_to_typst("beta_max") == 'beta_"max"'


def _compile(markup: str) -> bytes:
    return typst.compile(markup.encode(), ignore_system_fonts=True)


def test_every_derived_expression_compiles() -> None:
    """All derived equations in one document: Typst rejects unknown names or bad syntax."""
    lines = ["#set document(date: none)"]
    for name, expr in equations().items():
        lines.append(
            f"/ {name.replace('_', ' ')}: $ {typst_math(expr, function_arguments=False)} $"
        )
        lines.append(f"$ {typst_math(expr, function_arguments=True)} $")
    pdf = _compile("\n".join(lines))
    assert pdf.startswith(b"%PDF")


def test_invalid_markup_is_rejected_by_typst() -> None:
    """The compile check above can fail: an undefined name is an error."""
    with pytest.raises(typst.TypstError):
        _compile("$ sgn(V) $")
