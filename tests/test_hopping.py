"""Hopping above Omegamax: the event-driven engine against closed forms and an independent
solve_ivp scheme, the energy balance with impacts, the planar limit, input checks."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from capsule import Parameters, simulate
from capsule.hopping import reference_hopping
from capsule.model import Model
from capsule.parameters import ParameterError
from capsule.results import Regime
from capsule.rotor import ConstantSpeed
from capsule.solvers.drive import Drive
from capsule.solvers.hopping import FLIGHT, HoppingOptions, HoppingSolver
from derivation import generated_hopping
from derivation.generated_numpy import numpy_functions

BETA, MU = 0.3, 0.4
OMEGA_MAX = 1.94  # the paper's Omegamax for beta = 0.3 (Sec. 3, Eq. 12), to two decimals


def solver(omega: float, e: float = 0.0, **law) -> HoppingSolver:
    law = law or {"friction": "coulomb", "mu": MU}
    model = Model.create(beta=BETA, **law)
    return HoppingSolver(Drive(model, ConstantSpeed(omega, 0.0)), HoppingOptions(restitution=e))


def test_omega_max_is_the_papers_take_off_speed() -> None:
    """The engine stays on the floor just below Omegamax and leaves just above it."""
    omega_max = math.sqrt((1 + 2 * BETA) / (math.sqrt(2) * BETA))
    assert omega_max == pytest.approx(OMEGA_MAX, abs=5e-3)
    below = simulate(Parameters(omega=omega_max - 1e-3), allow_lift_off=True)
    above = simulate(Parameters(omega=omega_max + 1e-3), allow_lift_off=True)
    assert below.regime is Regime.FORWARD_BACKWARD and below.hopping.flight_fraction == 0.0
    assert above.regime is Regime.HOPPING and above.hopping.flight_fraction > 0.0


def test_below_omega_max_lift_off_allowed_is_todays_result_exactly() -> None:
    today = simulate(Parameters(omega=1.7))
    allowed = simulate(Parameters(omega=1.7), allow_lift_off=True, restitution=0.5)
    assert allowed.Xp == today.Xp and allowed.regime is today.regime
    assert np.array_equal(allowed.X, today.X) and np.array_equal(allowed.tau, today.tau)
    planar = {k: v for k, v in allowed.as_dict().items() if k in today.as_dict()}
    assert planar == today.as_dict()
    extra = allowed.as_dict()
    assert extra["flight_fraction"] == 0.0 and extra["max_hop_height"] == 0.0
    assert extra["landing_loss_per_period"] == 0.0


def test_take_off_where_sin_alpha_plus_quarter_pi_is_omega_ratio_squared() -> None:
    """Each take-off from the floor sits at sin(alpha + pi/4) = (Omegamax/Omega)^2 (Eq. 12)."""
    omega = 2.3
    engine = solver(omega)
    arcs, *_ = engine.run(0.0, 0.0, 0.0, 3)
    starts = [a.start for a in arcs if a.mode == FLIGHT and a.y_start == 0.0 and a.w_start == 0.0]
    assert len(starts) >= 3
    ratio = (1 + 2 * BETA) / (math.sqrt(2) * BETA) / omega**2
    for start in starts:
        phase = omega * start + math.pi / 4
        assert math.sin(phase) == pytest.approx(ratio, abs=1e-12)
        assert math.cos(phase) > 0.0  # N falling through zero, not rising


def test_flight_arc_matches_the_flight_accelerations() -> None:
    """Closed-form flight: finite differences of V and W give X'' = FX / (1 + 2 beta) and
    Y'' = FY / (1 + 2 beta) - 1 of the generated forces."""
    omega, alpha0, h = 2.4, 0.3, 1e-5
    tau = np.linspace(0.1, 3.0, 7)
    arc = generated_hopping.flight_arc
    state = [arc(t, 0.05, 0.1, 0.2, 0.0, 0.7, omega, alpha0, BETA) for t in (tau - h, tau + h)]
    fx, fy, _ = generated_hopping.hopping_forces(alpha0 + omega * tau, omega, 0.0, BETA)
    fx_planar, normal = numpy_functions()["forces"](alpha0 + omega * tau, omega, 0.0, BETA)
    assert np.allclose(fx, fx_planar, atol=1e-15) and np.allclose(fy, fx_planar, atol=1e-15)
    assert np.allclose((state[1][1] - state[0][1]) / (2 * h), fx / (1 + 2 * BETA), atol=1e-8)
    assert np.allclose((state[1][3] - state[0][3]) / (2 * h), fy / (1 + 2 * BETA) - 1, atol=1e-8)
    assert np.allclose(normal, 1 + 2 * BETA - fy, atol=1e-15)


def test_coulomb_landing_rule() -> None:
    """V+ = sgn(V) max(|V| - mu (1 + e)|W-|, 0), W+ = -e W-; loss = kinetic energy lost."""
    for e in (0.0, 0.6):
        engine = solver(2.2, e)
        for v, w in ((0.9, -0.4), (-0.3, -0.5), (0.1, -0.5)):
            hit = engine.impact(1.0, v, w)
            expected = math.copysign(max(abs(v) - MU * (1 + e) * abs(w), 0.0), v)
            assert hit.v_plus == pytest.approx(expected, abs=1e-15)
            assert hit.w_plus == pytest.approx(-e * w, abs=1e-15)
            assert hit.loss == pytest.approx(0.5 * (v * v - expected**2 + (1 - e * e) * w * w))


def test_frictionless_landing_keeps_the_sliding_velocity() -> None:
    engine = solver(2.2, 0.5, friction="coulomb", mu=0.0)
    hit = engine.impact(1.0, 0.7, -0.4)
    assert hit.v_plus == 0.7 and hit.loss == pytest.approx(0.5 * (1 - 0.25) * 0.16)


def test_stribeck_landing_follows_the_kinetic_ratio_along_the_impulse() -> None:
    """dV/dp = -mu / (1 + delta V) integrated by solve_ivp, against the engine's inversion."""
    from scipy.integrate import solve_ivp

    delta = 2.0
    engine = solver(2.2, 0.0, friction="stribeck", mu=MU, delta=delta)
    v, w = 0.8, -0.6
    sol = solve_ivp(lambda p, y: [-MU / (1 + delta * y[0])], (0, -w), [v], rtol=1e-12, atol=1e-14)
    assert engine.impact(0.5, v, w).v_plus == pytest.approx(sol.y[0, -1], abs=1e-10)


@pytest.mark.parametrize(
    ("omega", "e", "delta"), [(2.2, 0.5, 0.0), (2.6, 0.0, 0.0), (2.4, 0.3, 1.0)]
)
def test_event_driven_against_independent_solve_ivp_scheme(omega: float, e: float, delta) -> None:
    """Boundary states, flight fraction, hop height and landing loss agree to 1e-5
    (Coulomb, and Stribeck with delta = 1)."""
    periods = 4
    law = {"friction": "stribeck", "delta": delta} if delta else {}
    params = Parameters(omega=omega, **law)
    result = simulate(params, allow_lift_off=True, restitution=e, k=periods - 1)
    ref = reference_hopping(
        beta=BETA, mu=MU, omega=omega, periods=periods, restitution=e, delta=delta
    )
    hop = result.hopping
    assert np.allclose(result.boundary_X, ref.boundary_X, atol=1e-5, rtol=0)
    assert np.allclose(result.boundary_V, ref.boundary_V, atol=1e-5, rtol=0)
    assert np.allclose(hop.boundary_Y, ref.boundary_Y, atol=1e-5, rtol=0)
    assert np.allclose(hop.boundary_W, ref.boundary_W, atol=1e-5, rtol=0)
    assert hop.flight_fraction == pytest.approx(ref.flight_fraction, abs=1e-5)
    assert hop.max_hop_height == pytest.approx(ref.max_hop_height, abs=1e-5)
    assert hop.landing_loss_per_period == pytest.approx(ref.landing_loss, abs=1e-5)
    assert hop.landings_per_period == ref.landings


@pytest.mark.parametrize(
    ("omega", "e", "law"),
    [
        (2.2, 0.0, {}),
        (2.2, 0.5, {}),
        (3.0, 0.3, {}),
        (2.4, 0.2, {"friction": "stribeck", "delta": 1.0}),
    ],
)
def test_energy_balance_closes_with_the_impact_losses(omega: float, e: float, law) -> None:
    """W (drive, with its work during impacts) = D (friction) + L (impacts) + dE, to 1e-8."""
    result = simulate(Parameters(omega=omega, **law), allow_lift_off=True, restitution=e, k=3)
    energy = result.energy
    assert result.regime is Regime.HOPPING
    assert energy.energy_balance_residual < 1e-8
    loss = result.hopping.landing_loss_per_period
    assert loss > 0.0 or result.hopping.landings_per_period == 0
    # Without the impact losses the balance would be off by L (relative to the gross work).
    unbalanced = energy.mechanical_work_per_period - energy.friction_dissipation_per_period
    unbalanced -= energy.mechanical_energy_change
    assert unbalanced == pytest.approx(loss, abs=1e-8 * energy.gross_work_per_period)


def test_chattering_ends_below_the_rest_speed() -> None:
    """e > 0 on a pressing floor: bounces shrink by e each; the first landing slower than
    rest_speed is plastic and the box is back in contact."""
    engine = solver(2.2, 0.5)
    _, impacts, *_ = engine.run(0.0, 0.0, 0.0, 2)
    plastic = [h for h in impacts if h.restitution == 0.0]
    assert plastic and all(abs(h.w_minus) < engine.options.rest_speed for h in plastic)
    bouncing = [h for h in impacts if h.restitution > 0.0]
    assert all(abs(h.w_minus) >= engine.options.rest_speed for h in bouncing)
    # Successive bounces of a sequence: |W-| shrinks (roughly by e, the floor pressing).
    ratios = [b.w_minus / a.w_minus for a, b in itertools.pairwise(bouncing)]
    assert min(ratios) < 1.0


def test_mirror_image_hops_backwards() -> None:
    original = simulate(Parameters(omega=2.4), allow_lift_off=True, restitution=0.2)
    mirrored = simulate(Parameters(omega=2.4), allow_lift_off=True, restitution=0.2, mirror=True)
    assert mirrored.Xp == pytest.approx(-original.Xp, abs=1e-12)
    assert mirrored.hopping.max_hop_height == pytest.approx(original.hopping.max_hop_height)


def test_hopping_result_keys_and_regime() -> None:
    result = simulate(Parameters(omega=2.5), allow_lift_off=True)
    data = result.as_dict()
    assert data["regime"] == "hopping" and result.merit_valid and data["Xp"] > 0
    assert 0.0 < data["flight_fraction"] < 1.0
    assert data["max_hop_height"] > 0.0 and data["landing_loss_per_period"] > 0.0
    assert result.Y.shape == result.tau.shape and result.Y.min() >= -1e-12
    assert result.Y.max() == pytest.approx(data["max_hop_height"], rel=1e-2)
    history = result.to_xarray()
    assert np.allclose(history["Y"].values, result.Y, atol=1e-12)
    assert history["Y"].attrs["units"] == "r"
    tau = result.tau[::37]
    sampled = result.sample(tau)
    assert np.allclose(sampled["Y"].values, result.Y[::37], atol=1e-12)
    assert np.allclose(sampled["X"].values, result.X[::37], atol=1e-12)


def test_bad_restitution_and_combinations_are_one_line_errors() -> None:
    with pytest.raises(ParameterError, match=r"restitution must satisfy 0.0 <= restitution <= 1"):
        simulate(Parameters(omega=2.2), allow_lift_off=True, restitution=1.2)
    with pytest.raises(ParameterError, match="solver='exact'"):
        simulate(Parameters(omega=2.2), allow_lift_off=True, solver="smoothed")
    with pytest.raises(ParameterError, match="exclude each other"):
        simulate(Parameters(omega=2.2), allow_lift_off=True, ignore_lift_off=True)


def test_cli_allow_lift_off_and_restitution() -> None:
    command = [sys.executable, "-m", "capsule", "simulate", "--omega", "2.3", "--json"]
    done = subprocess.run(
        [*command, "--allow-lift-off", "--restitution", "0.3", "--k", "2"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["regime"] == "hopping" and data["restitution"] == 0.3
    assert data["flight_fraction"] > 0 and data["max_hop_height"] > 0
    bad = subprocess.run(
        [*command, "--allow-lift-off", "--restitution", "-1"], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "restitution" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_periodic_hopping_steady_state() -> None:
    """The period map's fixed point on (V, Y, W): the run from rest approaches it."""
    params = Parameters(omega=2.6)
    found = simulate(params, allow_lift_off=True, steady_state=True, max_steady_periods=200)
    assert found.message == "success" and found.steady_periods < 200
    late = simulate(params, allow_lift_off=True, k=14)
    assert late.Xp == pytest.approx(found.steady_displacement_per_period, abs=1e-9)
    assert late.steady


def test_a_long_hopping_run_passes_a_take_off_where_the_box_cannot_rise() -> None:
    """At Omega = 3.5 the normal reaction touches zero and returns once in a while: a
    take-off there is a flight of zero length, and a long run goes on (it used to repeat
    that flight until the phase limit). The motion is periodic from the third period, so
    period 60 measures what period 5 does."""
    from capsule import Parameters, simulate

    early, late = (simulate(Parameters(omega=3.5), k=k, allow_lift_off=True) for k in (5, 60))
    assert late.status == 0 and late.regime.value == "hopping", late.message
    assert late.Xp == pytest.approx(early.Xp, rel=1e-12)
