"""The derivation checked against the paper: one check per equation or printed value.

``run_checks()`` returns rows used by ``capsule derive`` (its check table) and by the
tests. Symbolic checks pass when ``simplify(derived - paper) == 0``; numeric checks
when the derived value rounds to the paper's printed digits.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derivation import paper
from derivation.limits import constant_speed_forces, limit_expressions
from derivation.mechanics import (
    V,
    alpha0,
    constant_speed,
    dimensional_equations,
    dimensionless_equations,
    friction_force,
    mu,
    t,
)


@dataclass(frozen=True)
class Check:
    name: str  # what is checked, with the paper's equation number
    derived: str  # derived value or expression (as text)
    paper: str  # the paper's value or expression
    passed: bool
    statement: str = ""  # the same as ``name``, in Typst markup (math typeset), for the report


def is_zero(expr: sp.Expr) -> bool:
    return sp.simplify(sp.expand_trig(expr)) == 0


def _printed(value: float, printed: float) -> bool:
    decimals = len(repr(printed).split(".")[1])
    return round(value, decimals) == printed


def symbolic_checks() -> list[Check]:
    eqs = dimensionless_equations()
    dim = dimensional_equations()
    fx, normal = constant_speed_forces()
    lim = limit_expressions()
    a = dim.rotor_angle
    constant = {a.diff(t, 2): 0, a.diff(t): paper.omega}
    eq2_x = dim.horizontal_inertial_force.subs(constant).subs(a, paper.omega * t)
    eq2_y = dim.vertical_inertial_force.subs(constant).subs(a, paper.omega * t)
    xdot = paper.xdot
    coulomb_dim = mu * dim.normal_reaction * sp.sign(xdot)
    eq5 = dim.acceleration.subs(friction_force, coulomb_dim).subs(constant).subs(a, paper.omega * t)
    coulomb = mu * eqs.normal_reaction * sp.sign(V)
    eq7 = constant_speed(eqs.acceleration.subs(friction_force, coulomb)).subs(alpha0, 0)
    rows = [
        (
            "Eq. (2): Fx = m r w^2 (sin a + cos a)",
            "Eq. (2): $F_x = m r omega^2 (sin alpha + cos alpha)$",
            eq2_x,
            paper.eq2_force,
        ),
        ("Eq. (2): Fy = Fx", "Eq. (2): $F_y = F_x$", eq2_y, paper.eq2_force),
        (
            "Eq. (5): (M + 2m) x'' with Coulomb friction",
            "Eq. (5): $(M + 2 m) dot.double(x)$ with Coulomb friction",
            eq5 * (paper.M + 2 * paper.m),
            paper.eq5_rhs,
        ),
        (
            "Eq. (7): dimensionless equation of motion",
            "Eq. (7): the dimensionless equation of motion",
            eq7,
            paper.eq7_rhs,
        ),
        (
            "Eq. (9a): propelling force FX",
            "Eq. (9a): the propelling force $F_X$",
            fx,
            paper.eq9a_propelling_force,
        ),
        (
            "Eq. (9b): normal reaction N",
            "Eq. (9b): the normal reaction $N$",
            normal,
            paper.eq9b_normal_reaction,
        ),
        ("Eq. (11): Omega1", "Eq. (11): $Omega_1$", lim.omega1, paper.eq11_omega1),
        ("Eq. (11): Omega2", "Eq. (11): $Omega_2$", lim.omega2, paper.eq11_omega2),
        ("Eq. (12): Omegamax", 'Eq. (12): $Omega_"max"$', lim.omega_max, paper.eq12_omega_max),
        (
            "Sec. 3: Omega2 = Omegamax at mu = 1/2, any beta",
            'Sec. 3: $Omega_2 = Omega_"max"$ at $mu = 1 slash 2$, for every $beta$',
            lim.omega2.subs(mu, sp.Rational(1, 2)),
            lim.omega_max,
        ),
    ]
    checks = [
        Check(name, str(d), str(p), is_zero(d - p), statement) for name, statement, d, p in rows
    ]
    extremes_ok = (lim.alpha_max, lim.alpha_min) == (sp.pi / 4, 5 * sp.pi / 4)
    checks.append(
        Check(
            "Sec. 3: FX extremes at pi/4 (max), 5 pi/4 (min)",
            f"{lim.alpha_max}, {lim.alpha_min}",
            "pi/4, 5*pi/4",
            extremes_ok,
            "Sec. 3: $F_X$ is largest at $alpha = pi slash 4$ and least at $5 pi slash 4$",
        )
    )
    return checks


def numeric_checks() -> list[Check]:
    """Characteristic values for the basic dataset against the paper's printed digits."""
    lim = limit_expressions().as_dict()
    values = {name: float(lim[name].subs(paper.BASIC)) for name in paper.PRINTED_LIMITS}
    labels = {
        "omega1": ("Sec. 3: Omega1 (basic dataset)", "Sec. 3: $Omega_1$ (basic dataset)"),
        "omega2": ("Sec. 3: Omega2 (basic dataset)", "Sec. 3: $Omega_2$ (basic dataset)"),
        "omega_max": (
            "Sec. 3: Omegamax (basic dataset)",
            'Sec. 3: $Omega_"max"$ (basic dataset)',
        ),
        "beta2": ("Sec. 4: beta2 at Omega = 1.7", "Sec. 4: $beta_2$ at $Omega = 1.7$"),
        "beta_max": (
            "Sec. 4: betamax at Omega = 1.7",
            'Sec. 4: $beta_"max"$ at $Omega = 1.7$',
        ),
    }
    return [
        Check(
            labels[name][0],
            f"{values[name]:.6f}",
            str(printed),
            _printed(values[name], printed),
            labels[name][1],
        )
        for name, printed in paper.PRINTED_LIMITS.items()
    ]


def run_checks() -> list[Check]:
    """Every check of the derivation against the paper: symbolic equations, printed values."""
    return symbolic_checks() + numeric_checks()


def format_table(checks: list[Check]) -> str:
    """The checks as a plain-text table: name, derived value, the paper's, pass or FAIL."""
    width = max(len(c.name) for c in checks)
    lines = [f"{'check'.ljust(width)}  {'derived':>12}  {'paper':>8}  result"]
    for c in checks:
        derived = c.derived if len(c.derived) <= 12 else "symbolic"
        paper_value = c.paper if len(c.paper) <= 8 else "symbolic"
        lines.append(
            f"{c.name.ljust(width)}  {derived:>12}  {paper_value:>8}  {'pass' if c.passed else 'FAIL'}"
        )
    return "\n".join(lines)
