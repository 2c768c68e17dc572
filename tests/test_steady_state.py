"""Stability of the periodic steady state: the Floquet multiplier of the period map."""

from __future__ import annotations

import json

import numpy as np
import pytest

from capsule.cli import main
from capsule.parameters import Parameters
from capsule.results import SimulationStatus
from capsule.rotor import ConstantSpeed
from capsule.solvers.drive import Drive
from capsule.solvers.exact import ExactSolver
from capsule.steady_state import (
    Orbit,
    PeriodMap,
    floquet_multiplier_of,
    period_map_derivative_fd,
    steady_orbit,
)


def _python_map_fd(params: Parameters, v: float, step: float = 1e-6) -> float:
    """Central difference of the SciPy-based exact solver's period map (a second solver)."""
    engine = ExactSolver(Drive(params.model, ConstantSpeed(params.omega, 0.0)))
    up = engine.period_map(v + step)[0]
    down = engine.period_map(v - step)[0]
    return (up - down) / (2.0 * step)


@pytest.mark.parametrize(
    ("mu", "omega", "friction", "delta"),
    [(0.1, 1.8, "coulomb", 0.0), (0.05, 1.3, "coulomb", 0.0), (0.1, 1.8, "stribeck", 2.0)],
)
def test_multiplier_of_a_slipping_orbit_matches_finite_differences(mu, omega, friction, delta):
    params = Parameters(mu=mu, beta=0.3, omega=omega, friction=friction, delta=delta)
    orbit = steady_orbit(params, omega)
    assert orbit.merit_valid and "0" not in orbit.modes  # reversals only: 0 < multiplier < 1
    assert 0.0 < orbit.multiplier < 1.0
    reference = _python_map_fd(params, orbit.velocity)
    assert orbit.multiplier == pytest.approx(reference, rel=1e-5)
    own = period_map_derivative_fd(PeriodMap(params.model, omega), orbit.velocity)
    assert orbit.multiplier == pytest.approx(own, rel=1e-7)


def test_coulomb_multiplier_is_the_product_of_saltation_factors():
    # Closed form: no V-dependence along Coulomb slip, one factor (FX + s mu N)/(FX - s mu N)
    # per reversal at V = 0.
    from derivation.generated_numpy import numpy_functions

    mu, beta, omega = 0.1, 0.3, 1.8
    orbit = steady_orbit(Parameters(mu=mu, beta=beta), omega)
    forces = numpy_functions()["forces"]
    product = 1.0
    for mode, _start, stop, _ in orbit.arcs[:-1]:
        fx, n = forces(omega * stop, omega, 0.0, beta)
        product *= (fx + mode * mu * n) / (fx - mode * mu * n)
    assert orbit.multiplier == pytest.approx(product, rel=1e-12)


@pytest.mark.parametrize(
    ("omega", "friction", "delta"),
    [(1.7, "coulomb", 0.0), (1.3, "coulomb", 0.0), (1.7, "stribeck", 2.0)],
)
def test_orbit_with_a_stick_phase_has_multiplier_exactly_zero(omega, friction, delta):
    params = Parameters(mu=0.4, beta=0.3, omega=omega, friction=friction, delta=delta)
    orbit = steady_orbit(params, omega)
    assert "0" in orbit.modes
    assert orbit.multiplier == 0.0
    assert abs(_python_map_fd(params, orbit.velocity)) < 1e-8


def test_steady_orbit_agrees_with_the_simulator_fixed_point():
    from capsule.simulation import simulate

    for mu, omega in ((0.4, 1.7), (0.05, 1.3)):
        params = Parameters(mu=mu, omega=omega)
        result = simulate(params, steady_state=True, record=False)
        orbit = steady_orbit(params, omega)
        assert orbit.Xp == pytest.approx(result.steady_displacement_per_period, abs=1e-10)
        assert orbit.velocity == pytest.approx(result.steady_velocity, abs=1e-10)
        assert floquet_multiplier_of(result) == pytest.approx(orbit.multiplier, abs=1e-12)


def test_coulomb_period_map_is_a_contraction_with_one_fixed_point():
    # P(V) - V nonincreasing (P' <= 1), one sign change: the steady state is unique.
    for mu, omega in ((0.05, 1.3), (0.4, 1.7), (0.2, 1.9)):
        pmap = PeriodMap(Parameters(mu=mu), omega)
        velocities = np.linspace(-2.0, 2.0, 801) + 1e-3
        gap = np.array([pmap(v)[0] - v for v in velocities])
        assert np.all(np.diff(gap) <= 1e-12)
        assert np.count_nonzero(np.diff(np.sign(gap))) == 1
        slopes = np.array([pmap(v)[2] for v in velocities])
        assert np.all((slopes >= 0.0) & (slopes <= 1.0))


def test_lift_off_has_no_orbit():
    # Omegamax = 1.94 at mu 0.4, beta 0.3 (Eq. 12): 2.2 lifts off.
    orbit = steady_orbit(Parameters(), 2.2)
    assert orbit.status == SimulationStatus.LIFT_OFF == 1 and str(orbit.status) == "lift_off"
    assert orbit.success and not orbit.merit_valid and orbit.stable is None
    assert orbit.message.startswith("lift-off")
    data = orbit.as_dict()
    assert data["status"] == 1 and data["status_name"] == "lift_off"
    assert data["success"] is True and data["merit_valid"] is False


def test_orbit_status_follows_the_simulator_convention():
    orbit = steady_orbit(Parameters(), 1.7)
    assert orbit.status == SimulationStatus.SUCCESS == 0 and orbit.success and orbit.merit_valid
    assert orbit.message == "success" and orbit.as_dict()["status"] == 0
    failed = Orbit(orbit.model, 1.7, "failed")  # a name or a code is accepted
    assert failed.status == Orbit(orbit.model, 1.7, -1).status == -1
    assert not failed.success and not failed.merit_valid and "no fixed point" in failed.message
    with pytest.raises(ValueError):
        Orbit(orbit.model, 1.7, "ok")


def test_simulate_steady_state_json_reports_the_multiplier(capsys):
    assert (
        main(["--quiet", "simulate", "--mu", "0.1", "--omega", "1.8", "--steady-state", "--json"])
        == 0
    )
    data = json.loads(capsys.readouterr().out)
    params = Parameters(mu=0.1, omega=1.8)
    assert data["floquet_multiplier"] == pytest.approx(
        _python_map_fd(params, steady_orbit(params, 1.8).velocity), rel=1e-5
    )
    assert main(["--quiet", "simulate", "--steady-state", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["floquet_multiplier"] == 0.0
    assert main(["--quiet", "simulate", "--json"]) == 0
    assert "floquet_multiplier" not in json.loads(capsys.readouterr().out)
