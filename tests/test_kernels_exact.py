"""Compiled exact (stick-slip) kernels against the simulator ``capsule.simulation.simulate``.

References: the simulator's exact solver (closed-form Coulomb arcs / scipy DOP853 arcs with
brentq event location), run point by point; tolerance 1e-10 on Xp and Vp.
"""

from __future__ import annotations

import numpy as np
import pytest

from capsule.kernels import KernelOptions, compute_points
from capsule.kernels.model import exit_angles, margin
from capsule.limits import characteristic_limits
from capsule.model import friction_laws
from capsule.parameters import Parameters
from capsule.results import REGIME_CODES, Regime
from capsule.simulation import simulate
from capsule.solvers.exact import ExactOptions
from derivation.generated_numpy import forces

RNG_SEED = 20250517
TOLERANCE = 1e-10
REFERENCE = ExactOptions(rtol=1e-13, atol=1e-15)


def _random_points(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points of the Table 2 box, drawn where the model holds (no lift-off) and a few beyond."""
    rng = np.random.default_rng(seed)
    mu = rng.uniform(0.02, 1.0, n)
    beta = rng.uniform(0.05, 1.5, n)
    omega = rng.uniform(0.5, 2.5, n)
    return mu, beta, omega


def _compare(friction: str, delta: float, n: int, seed: int) -> None:
    mu, beta, omega = _random_points(n, seed)
    got = compute_points(mu, beta, omega, KernelOptions(friction=friction), delta=delta)
    computed = 0
    for i in range(n):
        params = Parameters(mu=mu[i], beta=beta[i], omega=omega[i], friction=friction, delta=delta)
        # Integrated (Stribeck) arcs: the simulator at tolerances where Xp is converged
        # to ~1e-13, so the 1e-10 budget is the kernel's alone.
        ref = simulate(params, solver="exact", record=False, exact_options=REFERENCE)
        assert got["regime"][i] == REGIME_CODES[ref.regime], (i, params, ref.regime)
        assert got["min_normal_reaction"][i] == pytest.approx(ref.min_normal_reaction, abs=1e-9)
        if ref.regime is Regime.LIFT_OFF:
            assert np.isnan(got["Xp"][i]) and np.isnan(got["Vp"][i])
            continue
        computed += 1
        assert not got["failed"][i]
        assert abs(got["Xp"][i] - ref.Xp) <= TOLERANCE, (i, params, got["Xp"][i], ref.Xp)
        assert abs(got["Vp"][i] - ref.Vp) <= TOLERANCE
        assert abs(got["stick_fraction"][i] - ref.stick_fraction) <= 1e-9
        assert bool(got["steady"][i]) == bool(ref.steady), (i, params)
    assert computed >= n // 3  # the sample really exercises the solver


def test_coulomb_kernel_matches_simulator_at_random_points() -> None:
    _compare("coulomb", 0.0, 40, RNG_SEED)


@pytest.mark.slow
def test_stribeck_kernel_matches_simulator_at_random_points() -> None:
    _compare("stribeck", 2.0, 16, RNG_SEED + 1)


def test_integrated_arcs_match_closed_form_coulomb() -> None:
    """The DOP853 path (Stribeck law with delta = 0) against the closed-form arcs: 1e-10."""
    mu, beta, omega = _random_points(200, RNG_SEED + 2)
    closed = compute_points(mu, beta, omega, KernelOptions(friction="coulomb"))
    integrated = compute_points(mu, beta, omega, KernelOptions(friction="stribeck"), delta=0.0)
    np.testing.assert_array_equal(closed["regime"], integrated["regime"])
    np.testing.assert_allclose(integrated["Xp"], closed["Xp"], rtol=0, atol=TOLERANCE)


def test_table1_and_paper_limits() -> None:
    """Below Omega1 from rest Xp = 0 exactly; at the speeds of Table 1 the exact Coulomb
    values lie within 2% of the paper's smoothed ones (0.242, 0.629, 0.756, 0.979)."""
    limits = characteristic_limits(0.4, 0.3)
    omegas = np.array([1.0, 1.3, limits["omega2"], 1.7, limits["omega_max"]])
    got = compute_points(0.4, 0.3, omegas, KernelOptions())
    assert got["Xp"][0] == 0.0 and got["regime"][0] == REGIME_CODES[Regime.REST]
    np.testing.assert_allclose(got["Xp"][1:], [0.242, 0.629, 0.756, 0.979], rtol=0.02)
    assert list(got["regime"][1:]) == [
        REGIME_CODES[Regime.FORWARD],
        REGIME_CODES[Regime.FORWARD],  # Omega2 exactly: backward margin only touches zero
        REGIME_CODES[Regime.FORWARD_BACKWARD],
        REGIME_CODES[Regime.FORWARD_BACKWARD],
    ]


def test_lift_off_points_are_nan_with_regime() -> None:
    got = compute_points(0.4, 0.3, np.array([1.95, 2.5]), KernelOptions())
    assert np.all(np.isnan(got["Xp"])) and np.all(np.isnan(got["stick_fraction"]))
    assert np.all(got["regime"] == REGIME_CODES[Regime.LIFT_OFF])
    assert np.all(got["min_normal_reaction"] < 0)


@pytest.mark.slow
def test_exit_angles_are_zeros_of_the_generated_margin() -> None:
    """Static exits are zeros of FX -/+ mu_static N, kinetic ones of FX -/+ mu N."""
    static = friction_laws()["static"]
    for omega, mu, beta in ((1.7, 0.4, 0.3), (2.2, 0.1, 0.2), (1.2, 0.05, 0.9)):
        q = np.array([mu, 1.2 * mu, 0.0])
        for kinetic, coefficient in ((False, 1.2 * mu), (True, mu)):
            angles = exit_angles(omega, static.code, q, beta, kinetic)
            for angle, side in zip(angles, (1.0, 1.0, -1.0, -1.0), strict=True):
                if np.isnan(angle):  # absent only where FX never crosses the bound
                    extreme = 0.25 * np.pi if side > 0 else 1.25 * np.pi
                    fx, normal = forces(extreme, omega, 0.0, beta)
                    assert side * (fx - side * coefficient * normal) <= 0.0
                    continue
                fx, normal = forces(angle, omega, 0.0, beta)
                assert abs(fx - side * coefficient * normal) <= 1e-14
                assert abs(margin(angle, omega, static.code, q, beta, side, kinetic)) <= 1e-14


def test_steady_values_for_small_mu() -> None:
    """Small mu, no stick: k = 5 is not steady; the steady value is a fixed point of the
    period map, equal to the simulator's (its secant solve) to 1e-9."""
    params = Parameters(mu=0.05, beta=0.3, omega=1.5)
    got = compute_points(
        params.mu, params.beta, np.array([params.omega]), KernelOptions(steady_values=True)
    )
    ref = simulate(params, solver="exact", record=False, steady_state=True)
    assert not got["steady"][0] and not ref.steady
    assert abs(got["Xp_steady"][0] - ref.steady_displacement_per_period) <= 1e-9
    assert abs(got["Xp"][0] - got["Xp_steady"][0]) > 1e-3  # k = 5 is far from it
