"""The derivation against the paper, one test per equation (symbolic where possible)."""

from __future__ import annotations

import pytest
import sympy as sp

from derivation import friction, paper
from derivation.checks import is_zero, numeric_checks
from derivation.limits import constant_speed_forces, limit_expressions
from derivation.mechanics import (
    M,
    Omega,
    V,
    alpha,
    alpha0,
    alpha_d,
    alpha_dd,
    beta,
    constant_speed,
    dimensional_equations,
    dimensionless_equations,
    eta,
    friction_force,
    g,
    m,
    mu,
    r,
    t,
)
from derivation.model import derive_sources, model_sources


def _at_constant_speed(expr: sp.Expr) -> sp.Expr:
    eqs = dimensional_equations()
    a = eqs.rotor_angle
    return expr.subs({a.diff(t, 2): 0, a.diff(t): paper.omega}).subs(a, paper.omega * t)


def test_eq2_inertial_forces_equal_components() -> None:
    eqs = dimensional_equations()
    assert is_zero(_at_constant_speed(eqs.horizontal_inertial_force) - paper.eq2_force)
    assert is_zero(_at_constant_speed(eqs.vertical_inertial_force) - paper.eq2_force)


def test_eq5_dimensional_equation_of_motion() -> None:
    eqs = dimensional_equations()
    coulomb = mu * eqs.normal_reaction * sp.sign(paper.xdot)
    derived = _at_constant_speed(eqs.acceleration.subs(friction_force, coulomb)) * (M + 2 * m)
    assert is_zero(derived - paper.eq5_rhs)


def test_eq7_dimensionless_equation_of_motion() -> None:
    eqs = dimensionless_equations()
    coulomb = mu * eqs.normal_reaction * sp.sign(V)
    derived = constant_speed(eqs.acceleration.subs(friction_force, coulomb)).subs(alpha0, 0)
    assert is_zero(derived - paper.eq7_rhs)


def test_eq9a_propelling_force() -> None:
    fx, _ = constant_speed_forces()
    assert is_zero(fx - paper.eq9a_propelling_force)


def test_eq9b_normal_reaction() -> None:
    _, normal = constant_speed_forces()
    assert is_zero(normal - paper.eq9b_normal_reaction)


def test_normal_reaction_sign_is_upward_weight() -> None:
    """With the rotors at rest N is the full weight (M + 2m) g, positive; a particle
    whirling overhead lifts the box (N falls), one underneath presses it down."""
    eqs = dimensional_equations()
    a = eqs.rotor_angle
    at_rest = eqs.normal_reaction.subs({a.diff(t, 2): 0, a.diff(t): 0})
    assert sp.simplify(at_rest - (M + 2 * m) * g) == 0
    spinning = _at_constant_speed(eqs.normal_reaction).subs(paper.omega * t, sp.pi / 4)
    assert sp.simplify(spinning - ((M + 2 * m) * g - sp.sqrt(2) * m * r * paper.omega**2)) == 0


def test_time_varying_rotor_adds_angular_acceleration_terms() -> None:
    """The alpha'' terms: FX = beta (alpha'^2 (sin + cos) + alpha'' (sin - cos)) and N = 1 + 2 beta - FX."""
    eqs = dimensionless_equations()
    expected_fx = beta * (
        alpha_d**2 * (sp.sin(alpha) + sp.cos(alpha)) + alpha_dd * (sp.sin(alpha) - sp.cos(alpha))
    )
    assert is_zero(eqs.propelling_force - expected_fx)
    assert is_zero(eqs.normal_reaction - (1 + 2 * beta - eqs.propelling_force))
    assert eqs.propelling_force.diff(alpha_dd) != 0
    expected_acc = (eqs.propelling_force - friction_force) / (1 + 2 * beta)
    assert is_zero(eqs.acceleration - expected_acc)


def test_eq11_omega1() -> None:
    assert is_zero(limit_expressions().omega1 - paper.eq11_omega1)


def test_eq11_omega2() -> None:
    assert is_zero(limit_expressions().omega2 - paper.eq11_omega2)


def test_eq12_omega_max() -> None:
    assert is_zero(limit_expressions().omega_max - paper.eq12_omega_max)


def test_omega2_meets_omega_max_at_half_friction_for_every_beta() -> None:
    lim = limit_expressions()
    assert sp.simplify(lim.omega2.subs(mu, sp.Rational(1, 2)) - lim.omega_max) == 0
    crossing = sp.solve(sp.Eq(lim.omega2**2, lim.omega_max**2), mu)
    assert crossing == [sp.Rational(1, 2)]


def test_extremes_of_propelling_force() -> None:
    """pi/4 is the maximum and 5 pi/4 the minimum: FX' = 0 there and FX'' has the right sign."""
    fx, _ = constant_speed_forces()
    lim = limit_expressions()
    assert (lim.alpha_max, lim.alpha_min) == (sp.pi / 4, 5 * sp.pi / 4)
    for angle, sign in ((sp.pi / 4, -1), (5 * sp.pi / 4, 1)):
        assert sp.simplify(fx.diff(alpha).subs(alpha, angle)) == 0
        curvature = sp.simplify(fx.diff(alpha, 2).subs(alpha, angle))
        assert sp.sign(curvature) == sign


@pytest.mark.slow
def test_beta_limits_invert_speed_limits() -> None:
    """beta1, beta2, betamax solve the same conditions as Omega1, Omega2, Omegamax."""
    lim = limit_expressions()
    for beta_limit, omega_limit in (
        (lim.beta1, lim.omega1),
        (lim.beta2, lim.omega2),
        (lim.beta_max, lim.omega_max),
    ):
        point = {mu: sp.Rational(2, 5), Omega: sp.Rational(17, 10)}
        beta_value = beta_limit.subs(point)
        assert sp.simplify(omega_limit.subs({mu: point[mu], beta: beta_value}) - point[Omega]) == 0


def test_characteristic_values_match_paper_digits() -> None:
    """Omega1 ~ 1.04, Omega2 ~ 1.59, Omegamax ~ 1.94; beta2 ~ 0.24, betamax ~ 0.48 at Omega = 1.7."""
    checks = numeric_checks()
    assert len(checks) == 5
    assert all(c.passed for c in checks), [c for c in checks if not c.passed]


@pytest.mark.slow
def test_friction_laws() -> None:
    """Every registry law: its smoothed form tends to its kinetic law as eta -> oo
    (for V != 0), vanishes at V = 0 (the drawback the paper names), and the static
    bound is at least the kinetic force at the onset of slip."""
    normal = friction.normal
    assert friction.COULOMB.kinetic == mu * normal * sp.sign(V)
    ratio = sp.simplify(friction.STRIBECK.smoothed / friction.COULOMB.smoothed)
    assert sp.simplify(ratio - 1 / (1 + sp.Symbol("delta", nonnegative=True) * sp.Abs(V))) == 0
    speed = sp.Symbol("speed", positive=True)
    for law in friction.FRICTION_LAWS.values():
        for velocity in (speed, -speed):
            limit = sp.limit(law.smoothed.subs(V, velocity), eta, sp.oo)
            assert sp.simplify(limit - law.kinetic.subs(V, velocity)) == 0, law.name
        assert law.smoothed.subs(V, 0) == 0
        onset = law.kinetic.subs(sp.sign(V), 1).subs(V, 0)
        excess = sp.simplify(law.static_bound - onset)
        relations = {e: 0 for e, _ in law.relations}  # the least the relations allow
        assert excess == 0 or sp.simplify(excess - sum(relations) * normal) == 0, law.name
    # Static above kinetic with equal coefficients is the Stribeck law, smoothed form too.
    equal = {friction.mu_static: mu}
    assert sp.simplify((friction.STATIC.smoothed - friction.STRIBECK.smoothed).subs(equal)) == 0
    assert sp.simplify((friction.STATIC.kinetic - friction.STRIBECK.kinetic).subs(equal)) == 0


@pytest.mark.slow
def test_stored_derivation_is_fresh() -> None:
    """``derivation/generated_expressions.py`` (what the report reads) equals a fresh
    derivation, and rebuilds expressions equal to the derived ones (run derivation.generate)."""
    from derivation.artifacts import (
        STORED_MODULE,
        equations,
        render_stored_module,
        stored_derivation,
    )
    from derivation.checks import run_checks
    from derivation.limits import constant_speed_forces, limit_expressions

    assert STORED_MODULE.read_text() == render_stored_module()
    stored = stored_derivation()
    assert stored.equations == equations()
    assert stored.limits == limit_expressions()
    assert stored.constant_speed_forces == constant_speed_forces()
    assert stored.checks == run_checks()
    # Assumptions survive: the rotor angle alpha(t) is real in the stored expressions too.
    applied = stored.equations["dimensional_acceleration"].atoms(sp.core.function.AppliedUndef)
    assert applied and all(f.is_real for f in applied)


def test_generated_sources_are_fresh() -> None:
    """``derivation/generated_sources.py`` equals a fresh derivation (run derivation.generate)."""
    assert model_sources() == derive_sources()
