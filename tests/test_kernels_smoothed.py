"""Compiled smoothed-friction kernel (Radau IIA) against the simulator's smoothed solver.

Reference: ``capsule.simulation.simulate(..., solver="smoothed")`` (scipy LSODA at rtol 1e-10,
the paper's method), point by point at random points; tolerance 1e-6 on Xp.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from capsule.kernels import KernelOptions, compute_points
from capsule.parameters import Parameters
from capsule.results import REGIME_CODES, Regime
from capsule.simulation import simulate

RNG_SEED = 4
TOLERANCE = 1e-6


@pytest.mark.slow
def test_smoothed_kernel_matches_simulator_at_random_points() -> None:
    rng = np.random.default_rng(RNG_SEED)
    n = 10
    mu = rng.uniform(0.02, 1.0, n)
    beta = rng.uniform(0.05, 0.8, n)
    omega = rng.uniform(0.8, 2.0, n)
    friction = np.where(np.arange(n) % 2 == 0, "coulomb", "stribeck")
    for law in ("coulomb", "stribeck"):
        pick = friction == law
        delta = 0.0 if law == "coulomb" else 2.0
        got = compute_points(
            mu[pick], beta[pick], omega[pick], KernelOptions(friction=law, solver="smoothed"),
            delta=delta,
        )  # fmt: skip
        for j, i in enumerate(np.flatnonzero(pick)):
            params = Parameters(mu=mu[i], beta=beta[i], omega=omega[i], friction=law, delta=delta)
            ref = simulate(params, solver="smoothed", record=False)
            if ref.regime is Regime.LIFT_OFF:
                assert got["regime"][j] == REGIME_CODES[Regime.LIFT_OFF]
                assert np.isnan(got["Xp"][j])
                continue
            assert abs(got["Xp"][j] - ref.Xp) <= TOLERANCE, (params, got["Xp"][j], ref.Xp)
            assert abs(got["Vp"][j] - ref.Vp) <= TOLERANCE
            assert got["regime"][j] == REGIME_CODES[ref.regime], params


def test_smoothed_tends_to_exact_as_eta_grows() -> None:
    """The exact solver is the eta -> infinity limit: the gap at Omega = 1.3 shrinks
    steadily from eta = 1e2 to 1e5 (the simulator's convergence, through the kernels)."""
    omegas = np.array([1.3])
    exact = compute_points(0.4, 0.3, omegas, KernelOptions())["Xp"][0]
    gaps = [
        abs(
            compute_points(0.4, 0.3, omegas, KernelOptions(solver="smoothed", eta=eta))["Xp"][0]
            - exact
        )
        for eta in (1e2, 1e3, 1e4, 1e5)
    ]
    assert all(b < 0.5 * a for a, b in itertools.pairwise(gaps)), gaps


# Omega2 = 1.5856 at mu = 0.4, beta = 0.3 (capsule.limits): below it the exact solver never
# slips backward; the smoothed law creeps backward near FX = -mu N (V ~ -0.002 at 1.55), which
# is stick, not slip (capsule.solvers.creep). Above Omega2 both slip backward.
CREEP_CASES = [(1.3, Regime.FORWARD), (1.55, Regime.FORWARD), (1.7, Regime.FORWARD_BACKWARD)]


@pytest.mark.slow
def test_smoothed_creep_is_not_backward_slip_in_simulate_and_kernels() -> None:
    from capsule.limits import characteristic_limits

    omega2 = characteristic_limits(0.4, 0.3)["omega2"]
    assert CREEP_CASES[1][0] < omega2 < CREEP_CASES[2][0]
    omegas = np.array([om for om, _ in CREEP_CASES])
    for solver in ("exact", "smoothed"):
        got = compute_points(0.4, 0.3, omegas, KernelOptions(solver=solver))
        for j, (omega, expected) in enumerate(CREEP_CASES):
            ref = simulate(Parameters(omega=omega), solver=solver, record=False)
            assert ref.regime is expected, (solver, omega, ref.regime)
            assert got["regime"][j] == REGIME_CODES[expected], (solver, omega)
            if expected is Regime.FORWARD:
                assert ref.backward_fraction == 0.0
            else:
                assert ref.backward_fraction > 0.1  # exact: 0.2485 at Omega = 1.7
