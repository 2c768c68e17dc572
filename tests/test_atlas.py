"""Steady-state atlas: boundary curves against the paper's limits, uniqueness, stability map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from capsule.atlas import (
    boundary_curves,
    coexistence_map,
    coexisting_motions,
    compare_with_paper,
    stability_map,
)
from capsule.limits import characteristic_limits
from capsule.parameters import Parameters
from capsule.steady_state import steady_orbit


@pytest.fixture(scope="module")
def beta_curves():
    return boundary_curves(Parameters(), "omega,beta", other_range=(0.1, 1.0), samples=10, seeds=2)


@pytest.mark.slow
def test_boundary_curves_follow_omega1_omega2_omegamax(beta_curves):
    by_modes = {(c.modes_before, c.modes_after): c for c in beta_curves}
    for modes, name in ((("0", "+0"), "omega1"), (("+0", "+0-0"), "omega2")):
        curve = by_modes[modes]
        assert len(curve.omega) >= 8  # continued along the curve, not only the seeds
        assert max(curve.other_values) - min(curve.other_values) > 0.5
        for omega, beta in zip(curve.omega, curve.other_values, strict=True):
            assert abs(omega - characteristic_limits(0.4, beta)[name]) < 1e-8
    (lift,) = [c for c in beta_curves if c.kind == "lift_off"]
    for omega, beta in zip(lift.omega, lift.other_values, strict=True):
        assert abs(omega - characteristic_limits(0.4, beta)["omega_max"]) < 1e-12
    rows = compare_with_paper(beta_curves, Parameters())
    assert {r["paper"] for r in rows} == {"omega1", "omega2", "omega_max"}
    assert all(r["max_gap"] < 1e-8 for r in rows)


@pytest.mark.slow
def test_boundary_curve_points_separate_their_modes(beta_curves):
    # Off the curve along omega, the steady state from rest has the modes on each side.
    curve = next(c for c in beta_curves if c.kind == "stick_vanishes")
    for omega, beta in list(zip(curve.omega, curve.other_values, strict=True))[::3]:
        assert steady_orbit(Parameters(beta=beta), omega - 1e-7).modes == curve.modes_before
        assert steady_orbit(Parameters(beta=beta), omega + 1e-7).modes == curve.modes_after


@pytest.mark.parametrize(("mu", "omega"), [(0.05, 1.3), (0.4, 1.7), (0.2, 1.9), (0.4, 1.0)])
def test_coulomb_steady_state_is_unique_from_every_start(mu, omega):
    params = Parameters(mu=mu, beta=0.3)
    motions = coexisting_motions(params, omega, velocities=7, phases=3, velocity_span=1.5)
    assert len(motions) == 1
    (motion,) = motions
    assert motion.share == 1.0 and motion.from_rest
    assert motion.Xp == pytest.approx(steady_orbit(params, omega).Xp, abs=1e-9)


def test_coexistence_and_stability_maps():
    omegas = np.array([0.8, 1.3, 1.7, 2.2])
    mus = np.array([0.05, 0.4])
    count = coexistence_map(Parameters(), omegas, mus, "mu", velocities=3, phases=2)
    assert count.tolist() == [[1, 1, 1, 0], [1, 1, 1, 0]]  # 0: lift-off at Omega = 2.2
    result = stability_map(Parameters(), omegas, mus, "mu")
    multiplier, sticks = result["multiplier"], result["sticks"]
    assert math.isnan(multiplier[0, 3]) and math.isnan(multiplier[1, 3])
    assert np.all(multiplier[sticks == 1.0] == 0.0)
    assert 0.0 < multiplier[0, 2] < 1.0  # mu = 0.05 slips without sticking


def test_a_sweep_dataset_carries_the_multiplier():
    import xarray as xr

    from capsule.atlas import with_floquet_multiplier

    omegas, mus = np.array([1.3, 1.8, 2.2]), np.array([0.1, 0.4])
    cube = xr.Dataset(coords={"mu": mus, "beta": [0.3], "omega": omegas},
                      attrs={"friction": "coulomb", "delta": 0.0})  # fmt: skip
    values = with_floquet_multiplier(cube)["floquet_multiplier"]
    assert values.dims == ("mu", "beta", "omega")
    for i, mu in enumerate(mus):
        for j, omega in enumerate(omegas):
            expected = (
                steady_orbit(Parameters(mu=mu), omega).multiplier if omega < 2.0 else math.nan
            )
            assert values.values[i, 0, j] == pytest.approx(expected, nan_ok=True, abs=1e-14)
