"""The steady-state atlas past Omegamax: the hopping period map's fixed point, the
stability map continued with flight fraction and hop height, take-off as a boundary."""

from __future__ import annotations

import math

import numpy as np
import pytest

from capsule.atlas import (
    HoppingPeriodMap,
    boundary_curves,
    coexisting_motions,
    hopping_orbit,
    stability_map,
)
from capsule.hopping import reference_hopping
from capsule.limits import characteristic_limits
from capsule.parameters import ParameterError, Parameters
from capsule.simulation import simulate
from capsule.steady_state import steady_orbit

BASIC = Parameters()  # Coulomb, mu 0.4, beta 0.3 (Eq. 8): Omegamax = 1.9420
OMEGA_MAX = characteristic_limits(BASIC.mu, BASIC.beta)["omega_max"]


@pytest.mark.parametrize(
    ("omega", "restitution"), [(2.0, 0.0), (2.3, 0.0), (2.6, 0.0), (3.0, 0.0), (2.6, 0.2)]
)
def test_hopping_fixed_point_is_the_long_run_s_last_period(omega, restitution):
    """From rest the run settles on the orbit: its 40th period has the orbit's Xp, flight
    fraction, hop height and section state (V, Y, W) to 1e-9."""
    orbit = hopping_orbit(BASIC.replace(omega=omega), restitution=restitution)
    assert orbit.merit_valid and orbit.multiple == 1 and orbit.hops, orbit.message
    run = simulate(
        BASIC.replace(omega=omega), k=39, allow_lift_off=True, restitution=restitution,
        record=False, energy=False,
    )  # fmt: skip
    assert run.regime == "hopping"
    assert orbit.Xp == pytest.approx(run.Xp, abs=1e-9)
    assert orbit.flight_fraction == pytest.approx(run.hopping.flight_fraction, abs=1e-9)
    assert orbit.max_hop_height == pytest.approx(run.hopping.max_hop_height, abs=1e-9)
    last = (run.boundary_V[-1], run.hopping.boundary_Y[-1], run.hopping.boundary_W[-1])
    assert orbit.state == pytest.approx(last, abs=1e-9)
    # A fixed point of the one-period map, to the stated tolerance.
    after, xp = HoppingPeriodMap(BASIC, omega, restitution=restitution)(orbit.state)
    assert after == pytest.approx(orbit.state, abs=1e-11)
    assert xp == pytest.approx(orbit.Xp, abs=1e-11)
    assert 0.0 <= orbit.multiplier < 1.0  # it attracts: the run from rest found it


def test_hopping_orbit_agrees_with_the_independent_ode_scheme():
    """solve_ivp with event functions (capsule.hopping.reference_hopping) from rest, twelve
    periods at Omega = 2.6 (an orbit in flight at the section): same figures to 1e-7."""
    orbit = hopping_orbit(BASIC.replace(omega=2.6))
    ref = reference_hopping(beta=0.3, mu=0.4, omega=2.6, periods=12, rtol=1e-11, atol=1e-12)
    assert orbit.state[1] > 0.0  # the section catches the box in the air
    assert orbit.Xp == pytest.approx(ref.boundary_X[-1] - ref.boundary_X[-2], abs=1e-7)
    assert orbit.flight_fraction == pytest.approx(ref.flight_fraction, abs=1e-7)
    assert orbit.max_hop_height == pytest.approx(ref.max_hop_height, abs=1e-7)
    section = (ref.boundary_V[-1], ref.boundary_Y[-1], ref.boundary_W[-1])
    assert orbit.state == pytest.approx(section, abs=1e-7)


def test_a_motion_of_two_periods_is_found_with_its_mean_displacement():
    """At Omega = 3.9 (2 Omegamax) with e = 0 the box alternates two different periods:
    the orbit has m = 2 and Xp the mean of the run's last two periods."""
    orbit = hopping_orbit(BASIC.replace(omega=3.9))
    assert orbit.merit_valid and orbit.multiple == 2
    run = simulate(BASIC.replace(omega=3.9), k=39, allow_lift_off=True, record=False)
    steps = np.diff(run.boundary_X)
    assert abs(steps[-1] - steps[-2]) > 0.1  # two different periods
    assert orbit.Xp == pytest.approx(0.5 * (steps[-1] + steps[-2]), abs=1e-9)


def test_below_omega_max_the_hopping_orbit_is_the_planar_steady_state():
    for omega in (1.3, 1.7, 1.9):
        orbit = hopping_orbit(BASIC.replace(omega=omega), restitution=0.5)
        planar = steady_orbit(BASIC.replace(omega=omega))
        assert orbit.flight_fraction == 0.0 and orbit.max_hop_height == 0.0
        assert orbit.Xp == pytest.approx(planar.Xp, abs=1e-12)
        assert orbit.state[0] == pytest.approx(planar.velocity, abs=1e-12)


def test_stability_map_continues_past_omega_max_and_keeps_the_planar_points():
    omegas = np.array([1.3, 1.7, 2.3, 2.6])
    mus = np.array([0.2, 0.4])
    planar = stability_map(BASIC, omegas, mus, "mu")
    hopping = stability_map(BASIC, omegas, mus, "mu", allow_lift_off=True)
    below = omegas < OMEGA_MAX
    for name in ("multiplier", "Vp", "sticks"):
        assert np.array_equal(hopping[name][:, below], planar[name][:, below])
    assert np.all(np.isnan(planar["multiplier"][:, ~below]))
    assert np.all(hopping["flight_fraction"][:, below] == 0.0)
    assert np.all(hopping["hopping"][:, ~below] == 1.0)
    for i, mu in enumerate(mus):
        for j, omega in enumerate(omegas):
            params = BASIC.replace(mu=float(mu), omega=float(omega))
            if omega < OMEGA_MAX:
                assert hopping["Xp"][i, j] == pytest.approx(steady_orbit(params).Xp, abs=1e-12)
                continue
            run = simulate(params, k=39, allow_lift_off=True, record=False, energy=False)
            assert hopping["Xp"][i, j] == pytest.approx(run.Xp, abs=1e-9)
            assert hopping["flight_fraction"][i, j] == pytest.approx(
                run.hopping.flight_fraction, abs=1e-9
            )
            assert hopping["max_hop_height"][i, j] == pytest.approx(
                run.hopping.max_hop_height, abs=1e-9
            )


def test_take_off_is_a_boundary_of_the_atlas_at_omega_max():
    """With lift-off allowed the curve min N = 0 is the take-off boundary (Eq. 12 to
    1e-12); the mode boundaries below it are the same curves, point for point."""
    kwargs = {"omega_range": (1.2, 2.5), "other_range": (0.1, 0.5), "samples": 6, "seeds": 1}
    planar = boundary_curves(BASIC, "omega,beta", **kwargs)
    hopping = boundary_curves(BASIC, "omega,beta", allow_lift_off=True, **kwargs)
    assert [c.kind for c in planar][-1] == "lift_off"
    take_off = hopping[-1]
    assert (take_off.kind, take_off.modes_after) == ("take_off", "hopping")
    assert len(take_off.omega) >= 4
    for omega, beta in zip(take_off.omega, take_off.other_values, strict=True):
        assert omega == pytest.approx(characteristic_limits(0.4, beta)["omega_max"], abs=1e-12)
    for a, b in zip(planar[:-1], hopping[:-1], strict=True):
        assert a.as_dict() == b.as_dict()
    rows = {r["kind"]: r for r in hopping.compare_with_paper()}
    assert rows["take_off"]["paper"] == "omega_max" and rows["take_off"]["max_gap"] < 1e-12


def test_restitution_out_of_range_is_refused_by_name():
    with pytest.raises(ParameterError, match="restitution"):
        hopping_orbit(BASIC.replace(omega=2.3), restitution=1.5)
    with pytest.raises(ParameterError, match="restitution"):
        stability_map(BASIC, np.array([2.3]), np.array([0.4]), "mu", allow_lift_off=True,
                      restitution=-0.1)  # fmt: skip


def test_an_irregular_bouncing_motion_is_reported_as_no_orbit():
    """With e = 0.5 at Omega = 3.0 the bounces do not settle on a motion of up to four
    periods: status failed, NaN figures, a message saying so."""
    orbit = hopping_orbit(BASIC.replace(omega=3.0), restitution=0.5, max_periods=120)
    assert not orbit.merit_valid and math.isnan(orbit.Xp)
    assert "no periodic motion" in orbit.message


def test_newton_on_the_period_map_finds_the_orbit_in_flight():
    """At Omega = 2.6 the section catches the box in the air (the map acts on V, Y, W)
    and the map contracts by about 0.2 per period: Newton's method from a start 1e-4 off
    in each component lands on the orbit, where the iteration would need ~15 periods."""
    orbit = hopping_orbit(BASIC.replace(omega=2.6))
    assert 0.1 < orbit.multiplier < 0.5 and orbit.state[1] > 0.0
    pmap = HoppingPeriodMap(BASIC, 2.6)
    start = np.asarray(orbit.state) + 1e-4
    state, residual, jacobian = pmap.newton(start, 1)
    assert np.max(np.abs(residual)) < 1e-11
    assert state == pytest.approx(orbit.state, abs=1e-10)
    assert jacobian.shape == (3, 3)
    assert np.max(np.abs(np.linalg.eigvals(jacobian))) == pytest.approx(orbit.multiplier, abs=1e-4)


@pytest.mark.parametrize(("omega", "restitution"), [(2.6, 0.0), (3.0, 0.0), (2.3, 0.5)])
def test_one_hopping_motion_attracts_every_start(omega, restitution):
    """From rest and from V0 in [-1, 1] at three phases the hopping period map reaches
    one motion (plastic landings, and bounces that die out within the period), the one
    hopping_orbit finds from rest; without lift-off allowed there is none."""
    params = BASIC.replace(omega=omega)
    assert coexisting_motions(params, velocities=5, phases=3) == []
    motions = coexisting_motions(
        params, velocities=5, phases=3, allow_lift_off=True, restitution=restitution
    )
    assert len(motions) == 1
    (motion,) = motions
    assert motion.share == 1.0 and motion.from_rest and motion.modes == "hopping"
    orbit = hopping_orbit(params, restitution=restitution)
    assert motion.Xp == pytest.approx(orbit.Xp, abs=1e-9)


def test_below_omega_max_coexisting_motions_are_unchanged_by_allow_lift_off():
    params = BASIC.replace(omega=1.7)
    planar = coexisting_motions(params, velocities=3, phases=2)
    assert coexisting_motions(params, velocities=3, phases=2, allow_lift_off=True) == planar


def test_a_start_below_the_floor_is_refused():
    with pytest.raises(ParameterError, match="start"):
        hopping_orbit(BASIC.replace(omega=2.6), start=(0.0, -0.1, 0.0))


def test_stribeck_hopping_orbit_is_the_long_run_s_limit():
    """Stribeck friction (delta = 2) at Omega = 2.6: the map contracts by only ~0.6 per
    period (plain iteration would reach 1e-9 after ~40 periods), the orbit still equals a
    100-period run's last period to 1e-9."""
    params = BASIC.replace(omega=2.6, friction="stribeck", delta=2.0)
    orbit = hopping_orbit(params)
    assert orbit.merit_valid and 0.3 < orbit.multiplier < 1.0
    run = simulate(params, k=99, allow_lift_off=True, record=False, energy=False)
    assert orbit.Xp == pytest.approx(run.Xp, abs=1e-9)
    assert orbit.flight_fraction == pytest.approx(run.hopping.flight_fraction, abs=1e-9)
