"""``simulate(params, rotor=program, allow_lift_off=True)``: hopping under a rotor program
through the public call, against the independent ``solve_ivp`` reference with events
(``capsule.hopping.reference_hopping``), and its energy balance closed with the impacts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from capsule import Parameters, simulate
from capsule.hopping import reference_hopping
from capsule.rotor import PiecewiseAcceleration

PERIOD = 2.0 * math.pi / 2.2


@pytest.mark.parametrize(
    ("u", "w0", "restitution"),
    [((1.5, -1.5, -1.0, 1.0), 2.1, 0.0), ((1.5, -1.5, -1.0, 1.0), 2.1, 0.5)],
)
def test_simulate_hops_under_a_rotor_program(u, w0, restitution) -> None:
    rotor = PiecewiseAcceleration(tuple(np.linspace(0.0, PERIOD, 5)), u, alpha0=0.3, w0=w0)
    result = simulate(Parameters(), rotor=rotor, allow_lift_off=True, restitution=restitution, k=4)
    assert result.regime.value == "hopping" and result.status == 0, result.message
    reference = reference_hopping(beta=0.3, mu=0.4, periods=5, restitution=restitution, rotor=rotor)
    # The measured period [4T, 5T] of the run from rest.
    expected = reference.boundary_X[5] - reference.boundary_X[4]
    assert result.displacement_per_period == pytest.approx(expected, abs=1e-7)
    summary = result.summary()
    assert 0.0 < summary["flight_fraction"] < 1.0 and summary["max_hop_height"] > 0.0
    # Work of the drive = friction dissipation + impact losses + change of energy, with
    # the quadrature split at the program's knots (where the torque jumps).
    assert summary["energy_balance_residual"] < 1e-8
