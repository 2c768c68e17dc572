"""Lagrangian mechanics of the box with two counter-rotating particles.

Everything numerical in the toolkit comes from the expressions built here.

Model (paper, Sec. 2): a box of mass ``M`` slides along ``x`` on a rough
floor; two particles of mass ``m`` revolve on circles of radius ``r`` about axes fixed
to the box with a common angle ``alpha(t)``. Relative to its axis particle 1 sits at
``r (sin a, cos a)`` and particle 2 at ``r (cos a, sin a)``. The rotor angle is a
prescribed (rheonomic) function of time, so the only degrees of freedom of the box are
``x`` and ``y``; ``y = 0`` is held by the floor and its multiplier is the normal
reaction ``N``.

Lagrange's equations with generalised forces ``Q_x = -T`` (friction) and ``Q_y = N``
give, for any ``alpha(t)``::

    (M + 2m) x'' = m r (a'^2 (sin a + cos a) + a'' (sin a - cos a)) - T
    N            = (M + 2m) g - m r (a'^2 (sin a + cos a) + a'' (sin a - cos a))

At constant speed ``a = w t`` these are the paper's Eqs. (3a)-(3b) with Eq. (2); the
``a''`` terms are what a time-varying rotor speed adds.

Dimensionless form (paper, Eq. 6): ``tau = omega0 t``, ``omega0 = sqrt(g / r)``,
``X = x / r``, ``beta = m / M``; primes are then derivatives in ``tau`` and forces are
divided by ``M g``::

    (1 + 2 beta) X'' = FX - T,   N = 1 + 2 beta - FX,
    FX = beta (A'^2 (sin A + cos A) + A'' (sin A - cos A))

with ``A(tau)`` the rotor angle and ``A' = Omega`` at constant speed (Eqs. 9a, 9b).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

# Dimensional symbols (SI): time, masses, radius, gravity, friction coefficient.
t = sp.Symbol("t", real=True)
M, m, r, g = sp.symbols("M m r g", positive=True)
mu = sp.Symbol("mu", nonnegative=True)

# Dimensionless symbols: time, mass ratio, speed ratio, initial angle, friction
# smoothing (eta) and Stribeck decay (delta).
tau = sp.Symbol("tau", real=True)
beta, Omega, eta = sp.symbols("beta Omega eta", positive=True)
alpha0 = sp.Symbol("alpha0", real=True)
delta = sp.Symbol("delta", nonnegative=True)

# Dimensionless state and rotor kinematics as plain symbols, so the derived
# expressions can be evaluated pointwise: X, V = X', rotor angle A, A', A''.
X, V = sp.symbols("X V", real=True)
alpha, alpha_d, alpha_dd = sp.symbols("alpha alpha_d alpha_dd", real=True)
friction_force = sp.Symbol("T", real=True)  # friction force / (M g), Eq. (13)


@dataclass(frozen=True)
class DimensionalEquations:
    """Lagrange's equations in SI form, solved for ``x''`` and ``N`` (paper, Eqs. 3a-3b)."""

    lagrangian: sp.Expr
    acceleration: sp.Expr  # x'' [m/s^2], in terms of x', a(t), a'(t), a''(t), T
    normal_reaction: sp.Expr  # N [N]
    horizontal_inertial_force: sp.Expr  # Fx [N], Eq. (2) at constant speed
    vertical_inertial_force: sp.Expr  # Fy [N], Eq. (2) at constant speed
    rotor_angle: sp.Function  # a(t)
    box_x: sp.Function  # x(t)


@dataclass(frozen=True)
class DimensionlessEquations:
    """The dimensionless model for a general rotor angle ``A(tau)`` (paper, Eqs. 6-9).

    Expressions are in the plain symbols ``alpha, alpha_d, alpha_dd`` (the rotor angle
    and its first two ``tau`` derivatives), ``V`` and ``T`` (friction / (M g)).
    """

    propelling_force: sp.Expr  # FX = F_x / (M g), Eq. (9a) generalised
    normal_reaction: sp.Expr  # N / (M g), Eq. (9b) generalised
    acceleration: sp.Expr  # X'' = (FX - T) / (1 + 2 beta), Eq. (7) generalised


def particle_positions(x: sp.Expr, y: sp.Expr, a: sp.Expr) -> tuple[sp.Matrix, sp.Matrix]:
    """Positions of particles 1 and 2 for box position ``(x, y)`` and rotor angle ``a``."""
    p1 = sp.Matrix([x + r * sp.sin(a), y + r * sp.cos(a)])
    p2 = sp.Matrix([x + r * sp.cos(a), y + r * sp.sin(a)])
    return p1, p2


@cache
def dimensional_equations() -> DimensionalEquations:
    """Derive Lagrange's equations of the box in SI units, ``y = 0`` imposed after."""
    x = sp.Function("x", real=True)(t)
    y = sp.Function("y", real=True)(t)
    a = sp.Function("alpha", real=True)(t)
    p1, p2 = particle_positions(x, y, a)
    v1, v2 = p1.diff(t), p2.diff(t)
    kinetic = (
        sp.Rational(1, 2) * M * (x.diff(t) ** 2 + y.diff(t) ** 2)
        + sp.Rational(1, 2) * m * v1.dot(v1)
        + sp.Rational(1, 2) * m * v2.dot(v2)
    )
    potential = g * (M * y + m * p1[1] + m * p2[1])
    lagrangian = kinetic - potential

    def euler_lagrange(q: sp.Expr) -> sp.Expr:
        return sp.diff(lagrangian.diff(q.diff(t)), t) - lagrangian.diff(q)

    normal = sp.Symbol("N", real=True)
    # Generalised forces: friction opposes x, the floor's reaction pushes y up.
    eq_x = sp.Eq(euler_lagrange(x), -friction_force)
    eq_y = sp.Eq(euler_lagrange(y), normal)
    on_floor = {y.diff(t, 2): 0, y.diff(t): 0, y: 0}
    eq_x, eq_y = eq_x.subs(on_floor), eq_y.subs(on_floor)
    xdd = sp.Symbol("xdd")
    sol = sp.solve([eq_x.subs(x.diff(t, 2), xdd), eq_y], [xdd, normal], dict=True)[0]
    acceleration = sp.simplify(sol[xdd])
    normal_reaction = sp.simplify(sol[normal])
    # The inertial forces are what the particles exert on the box when T = 0 and the
    # box is held: minus the particles' mass times their acceleration relative to it.
    rel_acc = (p1 + p2).subs({x: 0, y: 0}).diff(t, 2)
    return DimensionalEquations(
        lagrangian=lagrangian,
        acceleration=acceleration,
        normal_reaction=normal_reaction,
        horizontal_inertial_force=sp.simplify(-m * rel_acc[0]),
        vertical_inertial_force=sp.simplify(-m * rel_acc[1]),
        rotor_angle=a,
        box_x=x,
    )


@cache
def dimensionless_equations() -> DimensionlessEquations:
    """Non-dimensionalise the SI equations symbolically (paper, Eq. 6).

    ``t = tau / omega0``, ``x = r X``, ``a(t) = A(tau)``, ``omega0^2 = g / r``,
    ``m = beta M``; forces are divided by ``M g``.
    """
    eqs = dimensional_equations()
    a = eqs.rotor_angle
    x = eqs.box_x
    omega0 = sp.sqrt(g / r)
    # Chain rule: d/dt = omega0 d/dtau.
    derivatives = {
        x.diff(t, 2): r * omega0**2 * sp.Symbol("Xdd"),
        x.diff(t): r * omega0 * V,
        a.diff(t, 2): omega0**2 * alpha_dd,
        a.diff(t): omega0 * alpha_d,
    }
    scale = {m: beta * M, friction_force: friction_force * M * g}

    def to_dimensionless(expr: sp.Expr) -> sp.Expr:
        return expr.subs(derivatives).subs(a, alpha).subs(scale)

    def tidy(expr: sp.Expr) -> sp.Expr:
        # simplify() folds sin + cos into sqrt(2) sin(a + pi/4); expand back to the
        # paper's sin + cos form.
        return sp.expand(sp.expand_trig(sp.simplify(expr)))

    acceleration = sp.simplify(to_dimensionless(eqs.acceleration) / (r * omega0**2))
    return DimensionlessEquations(
        propelling_force=tidy(to_dimensionless(eqs.horizontal_inertial_force) / (M * g)),
        normal_reaction=tidy(to_dimensionless(eqs.normal_reaction) / (M * g)),
        acceleration=sp.collect(tidy(acceleration * (1 + 2 * beta)), friction_force)
        / (1 + 2 * beta),
    )


def constant_speed(expr: sp.Expr) -> sp.Expr:
    """Specialise an expression to ``A = alpha0 + Omega tau`` (the paper's case)."""
    return expr.subs({alpha_dd: 0, alpha_d: Omega}).subs(alpha, alpha0 + Omega * tau)
