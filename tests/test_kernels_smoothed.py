"""Compiled smoothed-friction kernel (Radau IIA) against the simulator's smoothed solver.

Reference: ``capsule.simulate.simulate(..., solver="smoothed")`` (scipy LSODA at rtol 1e-10,
the paper's method), point by point at random points; tolerance 1e-6 on Xp (issue 4).
"""

from __future__ import annotations

import itertools

import numpy as np

from capsule.kernels import KernelOptions, compute_points
from capsule.parameters import Parameters
from capsule.results import REGIME_CODES, Regime
from capsule.simulate import simulate

RNG_SEED = 4
TOLERANCE = 1e-6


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
    steadily from eta = 1e2 to 1e5 (issue 3's convergence claim, through the kernels)."""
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
