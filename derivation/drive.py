"""The rotor as a generalised coordinate: drive torque, mechanical energy and power.

``derivation.mechanics`` prescribes the rotor angle ``alpha(t)`` (a rheonomic
constraint), which is all the box's motion needs. What the drive costs needs the rotor's
own equation: here ``alpha`` is a second generalised coordinate, acted on by the drive
torque ``Q`` (the gearbox output torque on the rotor shaft), with the rotor's moment of
inertia ``J`` (disks, shafts, and the motor armature reflected through the gear,
``J_rotor + n^2 J_motor``) besides the two particles.

Lagrangian (``y = 0`` held by the floor; the normal reaction does no work)::

    L = (M + 2m) x'^2 / 2 + (m r^2 + J / 2) a'^2 + m r x' a' (cos a - sin a)
        - m g r (cos a + sin a)

with generalised forces ``Q_x = -T`` (friction) and ``Q_alpha = Q``. The ``x`` equation
is the prescribed-angle one (paper, Eq. 3a with the ``a''`` terms), whatever ``J`` and
``Q``: the prescribed-angle model is this model driven by the torque of the inverse
dynamics, which the ``alpha`` equation gives::

    Q = (2 m r^2 + J) a'' + m r (cos a - sin a) (x'' + g)

Energy: ``E = T_kin + V_pot`` obeys ``dE/dt = Q a' - T x'`` along every motion, so over a
period of a periodic motion the drive's work equals the friction dissipation.

Dimensionless form (paper's scaling, Eq. 6: ``tau = omega0 t``, ``X = x / r``,
``A(tau) = alpha``; primes ``d/dtau``), energies and torques in units of
``(M + 2m) g r``, with the paper's group ``c = beta / (1 + 2 beta)`` and the rotor
inertia ratio ``iota = J / ((M + 2m) r^2)``::

    Q / ((M + 2m) g r) = (2 c + iota) A'' + c (cos A - sin A) (X'' + 1)
    E / ((M + 2m) g r) = V^2 / 2 + (c + iota / 2) A'^2 + c V A' (cos A - sin A)
                         + c (cos A + sin A)
    drive power    = Q A',      friction power = T V / (1 + 2 beta)

(``T`` is the friction force in units of ``M g``, as in Eq. 13.) The work of the drive
per period is ``int Q A' dtau`` in the same units, since ``dt = dtau / omega0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from derivation.mechanics import (
    M,
    V,
    alpha,
    alpha_d,
    alpha_dd,
    beta,
    dimensional_equations,
    friction_force,
    g,
    m,
    particle_positions,
    r,
    t,
)

J = sp.Symbol("J", nonnegative=True)  # rotor moment of inertia [kg m^2]
drive_torque_symbol = sp.Symbol("Q", real=True)  # torque on the rotor shaft [N m]
iota = sp.Symbol("iota", nonnegative=True)  # J / ((M + 2m) r^2)
Xdd = sp.Symbol("Xdd", real=True)  # box acceleration X''
c_group = beta / (1 + 2 * beta)  # the paper's c (MODEL.md, Eq. 7)


@dataclass(frozen=True)
class RotorCoordinateEquations:
    """SI equations with ``alpha`` as a generalised coordinate (functions of ``t``)."""

    lagrangian: sp.Expr
    box_equation: sp.Expr  # Euler-Lagrange(x) + T = 0
    rotor_equation: sp.Expr  # Euler-Lagrange(alpha) - Q = 0
    drive_torque: sp.Expr  # Q solved from the rotor equation, in x'' and a(t)
    energy: sp.Expr  # kinetic + potential [J]
    box_x: sp.Function
    rotor_angle: sp.Function


@dataclass(frozen=True)
class DimensionlessDrive:
    """Torque, energy and powers in units of ``(M + 2m) g r`` (see the module docstring).

    Expressions in ``alpha, alpha_d, alpha_dd`` (rotor angle and its ``tau``
    derivatives), ``V``, ``Xdd`` (box acceleration), ``T`` (friction / (M g)), ``beta``
    and ``iota``.
    """

    drive_torque: sp.Expr
    mechanical_energy: sp.Expr
    drive_power: sp.Expr
    friction_power: sp.Expr


@cache
def rotor_coordinate_equations() -> RotorCoordinateEquations:
    """Lagrange's equations with ``x`` and ``alpha`` as coordinates, SI units."""
    x = sp.Function("x", real=True)(t)
    a = sp.Function("alpha", real=True)(t)
    p1, p2 = particle_positions(x, sp.Integer(0), a)
    v1, v2 = p1.diff(t), p2.diff(t)
    kinetic = (
        sp.Rational(1, 2) * M * x.diff(t) ** 2
        + sp.Rational(1, 2) * m * (v1.dot(v1) + v2.dot(v2))
        + sp.Rational(1, 2) * J * a.diff(t) ** 2
    )
    potential = g * m * (p1[1] + p2[1])
    lagrangian = kinetic - potential

    def euler_lagrange(q: sp.Expr) -> sp.Expr:
        return sp.diff(lagrangian.diff(q.diff(t)), t) - lagrangian.diff(q)

    box = sp.expand(euler_lagrange(x) + friction_force)
    rotor = sp.expand(euler_lagrange(a) - drive_torque_symbol)
    torque = sp.solve(rotor, drive_torque_symbol)[0]
    return RotorCoordinateEquations(
        lagrangian=lagrangian,
        box_equation=box,
        rotor_equation=rotor,
        drive_torque=sp.simplify(torque),
        energy=sp.simplify(kinetic + potential),
        box_x=x,
        rotor_angle=a,
    )


def prescribed_angle_acceleration() -> sp.Expr:
    """``x''`` of the prescribed-angle model (``derivation.mechanics``), for comparison."""
    return dimensional_equations().acceleration


@cache
def dimensionless_drive() -> DimensionlessDrive:
    """The drive torque, energy and powers in units of ``(M + 2m) g r`` (Eq. 6 scaling)."""
    eqs = rotor_coordinate_equations()
    x, a = eqs.box_x, eqs.rotor_angle
    omega0 = sp.sqrt(g / r)
    derivatives = {
        x.diff(t, 2): r * omega0**2 * Xdd,
        x.diff(t): r * omega0 * V,
        a.diff(t, 2): omega0**2 * alpha_dd,
        a.diff(t): omega0 * alpha_d,
    }
    scale = (M + 2 * m) * g * r
    inertia = {J: iota * (M + 2 * m) * r**2}

    def to_dimensionless(expr: sp.Expr) -> sp.Expr:
        expr = expr.subs(derivatives).subs(a, alpha).subs(inertia).subs(m, beta * M)
        return sp.simplify(expr / scale.subs(m, beta * M))

    def tidy(expr: sp.Expr) -> sp.Expr:
        # simplify() folds sin + cos into sqrt(2) sin(a + pi/4); expand back to the
        # paper's sin + cos form.
        return sp.collect(sp.expand(sp.expand_trig(expr)), [alpha_dd, alpha_d, Xdd, V], sp.factor)

    torque = tidy(to_dimensionless(eqs.drive_torque))
    energy = tidy(to_dimensionless(eqs.energy))
    return DimensionlessDrive(
        drive_torque=torque,
        mechanical_energy=energy,
        drive_power=torque * alpha_d,
        friction_power=friction_force * V / (1 + 2 * beta),
    )


def paper_form_torque() -> sp.Expr:
    """``(2 c + iota) A'' + c (cos A - sin A) (X'' + 1)``, ``c = beta / (1 + 2 beta)``."""
    return (2 * c_group + iota) * alpha_dd + c_group * (sp.cos(alpha) - sp.sin(alpha)) * (Xdd + 1)


def paper_form_energy() -> sp.Expr:
    """The mechanical energy in the paper's groups (module docstring)."""
    c = c_group
    return (
        V**2 / 2
        + (c + iota / 2) * alpha_d**2
        + c * V * alpha_d * (sp.cos(alpha) - sp.sin(alpha))
        + c * (sp.cos(alpha) + sp.sin(alpha))
    )
