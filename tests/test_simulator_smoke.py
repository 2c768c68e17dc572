"""Smoke tests of the public simulate() contract (shape of the result)."""

import math

from capsule.parameters import Parameters
from capsule.results import Regime
from capsule.simulation import simulate


def test_basic_dataset_exact_result_contract():
    result = simulate(Parameters())
    assert result.status == 0 and result.success
    assert result.regime is Regime.FORWARD_BACKWARD  # Omega = 1.7 > Omega2 = 1.586
    assert math.isclose(result.period, 2 * math.pi / 1.7)
    assert math.isclose(result.mean_velocity, result.displacement_per_period / result.period)
    assert math.isclose(
        result.stick_fraction + result.forward_fraction + result.backward_fraction, 1.0
    )
    data = result.as_dict()
    for key in ("Xp", "Vp", "tau_p", "regime", "steady", "min_normal_reaction"):
        assert key in data
    assert result.tau.size == result.X.size == result.V.size > 100


def test_lift_off_is_a_regime_without_displacement():
    result = simulate(Parameters(omega=2.2))  # Omegamax = 1.942 for beta = 0.3
    assert result.regime is Regime.LIFT_OFF
    assert math.isnan(result.displacement_per_period)
    assert result.as_dict()["Xp"] is None
    assert result.min_normal_reaction < 0
