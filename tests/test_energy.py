"""Energy figures of simulations (capsule.energy): balance, limits, a closed form.

References: the energy identity of the rotor-coordinate Lagrangian (derivation.drive),
an independent integrator (closed-form Coulomb arcs versus DOP853 arcs under the same
constant speed written as a piecewise profile), and the frictionless closed form
(mu = 0: the box's acceleration is c Omega^2 (sin + cos), the torque an explicit
trigonometric polynomial whose period integrals are exact).
"""

from __future__ import annotations

import math

import pytest

from capsule.energy import BALANCE_TOLERANCE, JSON_KEYS, simulation_energy
from capsule.motor import DCMotor, MotorGroups
from capsule.parameters import Parameters
from capsule.rotor import PiecewiseAcceleration
from capsule.simulation import simulate
from capsule.solvers.drive import Drive

MOTOR = DCMotor().groups(total_mass_kg=1.6, r=0.2)


@pytest.mark.parametrize("omega", [1.3, 1.7])
def test_balance_closes_and_is_reported(omega: float) -> None:
    result = simulate(Parameters(omega=omega), k=3, motor=MOTOR)
    figures = result.energy
    assert figures.energy_balance_residual <= BALANCE_TOLERANCE
    assert figures.balance_closed
    data = result.as_dict()
    assert all(data[key] is not None for key in JSON_KEYS)
    assert data["energy"]["energy_balance_closed"] is True
    # The battery pays for the rotor's work and every loss; friction takes the work.
    assert figures.electrical_energy_per_period > figures.mechanical_work_per_period > 0
    assert figures.copper_loss_per_period > 0 and figures.gear_loss_per_period > 0
    assert math.isclose(figures.cost_of_transport, figures.electrical_energy_per_period / result.Xp)


def test_balance_check_fails_on_a_motion_that_violates_the_equations() -> None:
    # The arcs of a run at mu = 0.4 evaluated as if friction were mu = 0.3: the motion
    # no longer satisfies the box's equation, and the residual says so.
    params = Parameters(omega=1.7)
    arcs = simulate(params, k=3).arcs
    wrong = Drive(params.replace(mu=0.3).model, simulate(params, k=0).rotor)
    assert simulation_energy(wrong, arcs, 3).energy_balance_residual > 1e-3


def test_constant_speed_limit_two_integrators_agree() -> None:
    # Same drive, two solvers: closed-form arcs (ConstantSpeed) and DOP853 arcs under a
    # piecewise profile with u = 0. At the steady state the drive's work is the friction
    # dissipation (energy returns over the period).
    params = Parameters(omega=1.7)
    closed = simulate(params, k=4).energy
    profile = PiecewiseAcceleration.from_constant_speed(1.7, intervals=8)
    integrated = simulate(params, k=4, rotor=profile).energy
    assert abs(closed.mechanical_energy_change) < 1e-9
    assert closed.mechanical_work_per_period == pytest.approx(
        closed.friction_dissipation_per_period, rel=1e-9
    )
    for name in ("mechanical_work_per_period", "friction_dissipation_per_period"):
        assert getattr(integrated, name) == pytest.approx(getattr(closed, name), rel=1e-7)
    assert integrated.energy_balance_residual <= BALANCE_TOLERANCE


@pytest.mark.slow
def test_smoothed_solver_balance() -> None:
    result = simulate(Parameters(omega=1.7), solver="smoothed", k=1)
    assert result.energy.energy_balance_residual <= BALANCE_TOLERANCE
    exact = simulate(Parameters(omega=1.7), k=1).energy
    assert result.energy.mechanical_work_per_period == pytest.approx(
        exact.mechanical_work_per_period, rel=0.05
    )


@pytest.mark.parametrize("omega", [1.2, 1.8])
def test_frictionless_closed_form(omega: float) -> None:
    # mu = 0: X'' = c W^2 (sin A + cos A) whatever V, so the torque is
    # q = c (cos A - sin A) (1 + c W^2 (sin A + cos A)) and over a period
    # int q W = 0 (no dissipation) and int q^2 = (2 pi / W) c^2 (1 + c^2 W^4 / 2).
    beta = 0.3
    c = beta / (1 + 2 * beta)
    groups = MotorGroups(copper=0.7, gear_efficiency=1.0, regeneration=True)
    figures = simulate(Parameters(mu=0.0, beta=beta, omega=omega), k=2, motor=groups).energy
    period = 2 * math.pi / omega
    square = period * c**2 * (1 + c**2 * omega**4 / 2)
    assert abs(figures.mechanical_work_per_period) < 1e-10
    assert abs(figures.friction_dissipation_per_period) < 1e-12
    assert figures.copper_loss_per_period == pytest.approx(0.7 * square, rel=1e-10)
    assert figures.electrical_energy_per_period == pytest.approx(0.7 * square, rel=1e-9)
    # Without regeneration the braking half of the back-EMF power is lost: more energy.
    no_regen = MotorGroups(copper=0.7, regeneration=False)
    braked = simulate(Parameters(mu=0.0, beta=beta, omega=omega), k=2, motor=no_regen).energy
    assert braked.electrical_energy_per_period > figures.electrical_energy_per_period
    assert braked.energy_balance_residual <= BALANCE_TOLERANCE


def test_lift_off_has_no_energy_figures() -> None:
    data = simulate(Parameters(omega=2.5)).as_dict()
    assert all(data[key] is None for key in JSON_KEYS)
