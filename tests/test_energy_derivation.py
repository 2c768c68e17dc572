"""The rotor as a generalised coordinate (derivation.drive): symbolic identities.

References are the prescribed-angle equations of ``derivation.mechanics`` and exact
symbolic calculus (differentiation, integration over a period); every comparison is an
exact simplification to zero.
"""

from __future__ import annotations

import pytest
import sympy as sp

from derivation.drive import (
    J,
    Xdd,
    dimensionless_drive,
    drive_torque_symbol,
    iota,
    paper_form_energy,
    paper_form_torque,
    prescribed_angle_acceleration,
    rotor_coordinate_equations,
)
from derivation.mechanics import (
    M,
    V,
    alpha,
    alpha_d,
    alpha_dd,
    beta,
    dimensionless_equations,
    friction_force,
    g,
    m,
    r,
    t,
)

omega = sp.Symbol("omega", positive=True)


def _box_acceleration():
    eqs = rotor_coordinate_equations()
    x = eqs.box_x
    xdd = sp.Symbol("xdd")
    return sp.solve(eqs.box_equation.subs(x.diff(t, 2), xdd), xdd)[0]


def test_box_equation_is_the_prescribed_angle_model() -> None:
    assert sp.simplify(_box_acceleration() - prescribed_angle_acceleration()) == 0


@pytest.mark.slow
def test_prescribed_angle_is_the_motion_under_the_inverse_dynamics_torque() -> None:
    # Forward dynamics: at a given torque Q both equations are linear in (x'', a''), with
    # a nonsingular mass matrix. With Q the inverse-dynamics torque for a wanted a'' = u,
    # (x'' of the prescribed-angle model, u) solves them: the rotor follows u.
    eqs = rotor_coordinate_equations()
    x, a = eqs.box_x, eqs.rotor_angle
    xdd, add, u = sp.symbols("xdd add u")
    to_symbols = {x.diff(t, 2): xdd, a.diff(t, 2): add}
    box = eqs.box_equation.subs(to_symbols)
    rotor = eqs.rotor_equation.subs(to_symbols)
    mass = sp.Matrix([[box.diff(xdd), box.diff(add)], [rotor.diff(xdd), rotor.diff(add)]])
    assert sp.simplify(mass.det()) != 0
    xdd_u = _box_acceleration().subs(a.diff(t, 2), u)
    wanted = eqs.drive_torque.subs(to_symbols).subs({add: u, xdd: xdd_u})
    at_motion = {xdd: xdd_u, add: u, drive_torque_symbol: wanted}
    assert sp.simplify(box.subs(at_motion)) == 0
    assert sp.simplify(rotor.subs(at_motion)) == 0
    # The rotor inertia changes the torque needed, never the box's motion.
    assert J not in _box_acceleration().free_symbols
    assert J in eqs.drive_torque.free_symbols


@pytest.mark.slow
def test_energy_rate_is_drive_power_minus_friction_power() -> None:
    eqs = rotor_coordinate_equations()
    x, a = eqs.box_x, eqs.rotor_angle
    rate = eqs.energy.diff(t)
    balance = rate - (eqs.drive_torque * a.diff(t) - friction_force * x.diff(t))
    balance = balance.subs(x.diff(t, 2), _box_acceleration())
    assert sp.simplify(balance) == 0


@pytest.mark.slow
def test_constant_speed_period_mean_of_torque_times_speed_is_friction_dissipation() -> None:
    # At a = omega t: Q omega - T x' = dE/dt identically, and E is 2 pi periodic in the
    # angle, so over a period on which x' returns the drive's work is the dissipation.
    eqs = rotor_coordinate_equations()
    x, a = eqs.box_x, eqs.rotor_angle
    at_speed = {a.diff(t, 2): 0, a.diff(t): omega, a: omega * t}
    torque = eqs.drive_torque.subs(x.diff(t, 2), _box_acceleration()).subs(at_speed)
    energy = eqs.energy.subs(at_speed)
    rate = energy.diff(t).subs(x.diff(t, 2), _box_acceleration().subs(at_speed))
    assert sp.simplify(torque * omega - friction_force * x.diff(t) - rate) == 0
    period = 2 * sp.pi / omega
    vx = sp.Symbol("vx")
    energy_of = energy.subs(x.diff(t), vx)
    assert sp.simplify(energy_of.subs(t, t + period) - energy_of) == 0
    # Frictionless (mu = 0, T = 0), box at rest on average: the period mean of Q omega
    # is zero by direct integration.
    frictionless = torque.subs(friction_force, 0)
    assert sp.simplify(sp.integrate(frictionless * omega, (t, 0, period))) == 0


@pytest.mark.slow
def test_dimensionless_forms_in_the_paper_groups() -> None:
    drive = dimensionless_drive()
    assert sp.simplify(drive.drive_torque - paper_form_torque()) == 0
    assert sp.simplify(drive.mechanical_energy - paper_form_energy()) == 0
    # The dimensionless torque uses the box acceleration of Eq. (7): with Xdd from the
    # prescribed-angle model and T = 0 it is the SI torque divided by (M + 2m) g r.
    eqs = rotor_coordinate_equations()
    x, a = eqs.box_x, eqs.rotor_angle
    si = eqs.drive_torque.subs(x.diff(t, 2), _box_acceleration()).subs(friction_force, 0)
    omega0 = sp.sqrt(g / r)
    si = si.subs({a.diff(t, 2): omega0**2 * alpha_dd, a.diff(t): omega0 * alpha_d}).subs(a, alpha)
    si = si.subs(J, iota * (M + 2 * m) * r**2).subs(m, beta * M) / ((M + 2 * beta * M) * g * r)
    xdd = dimensionless_equations().acceleration.subs(friction_force, 0)
    assert sp.simplify(drive.drive_torque.subs(Xdd, xdd) - si) == 0
    assert drive.friction_power == friction_force * V / (1 + 2 * beta)
