"""Steady state: is the measured period (k = 5) the periodic steady state?"""

from __future__ import annotations

import pytest

from capsule.parameters import Parameters
from capsule.simulation import simulate


def test_sticking_box_is_steady_after_one_period():
    result = simulate(Parameters(), k=5, steady_state=True)
    assert result.steady
    assert result.steady_displacement_per_period == pytest.approx(
        result.displacement_per_period, abs=1e-12
    )


@pytest.mark.slow
@pytest.mark.parametrize("omega", [1.3, 1.7])
def test_small_mu_k5_is_a_transient_and_the_fixed_point_is_the_long_run(omega):
    p = Parameters(mu=0.05, omega=omega)
    result = simulate(p, k=5, steady_state=True)
    assert result.stick_fraction == 0.0  # never sticks: the transient decays slowly
    assert not result.steady
    long_run = simulate(p, k=150, record=False)
    # Independent reference: brute-force integration over 150 periods.
    assert result.steady_displacement_per_period == pytest.approx(
        long_run.displacement_per_period, abs=1e-9
    )
    assert abs(result.displacement_per_period - result.steady_displacement_per_period) > 0.05
    assert result.steady_periods < 40  # the fixed point costs a few dozen period maps


@pytest.mark.slow
def test_smoothed_steady_state_matches_exact_one_at_small_mu():
    p = Parameters(mu=0.05, omega=1.3)
    exact = simulate(p, steady_state=True, record=False)
    smoothed = simulate(p, solver="smoothed", steady_state=True, record=False)
    assert smoothed.steady_displacement_per_period == pytest.approx(
        exact.steady_displacement_per_period, abs=1e-3
    )


def test_previous_period_flag_without_fixed_point():
    sticking = simulate(Parameters(omega=1.3), k=5)
    assert sticking.steady  # Xp of periods 4 and 5 agree
    creeping = simulate(Parameters(mu=0.05, omega=1.3), k=5)
    assert not creeping.steady
