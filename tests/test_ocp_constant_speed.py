"""With the rotor fixed (u = 0, w = Omega_bar) the OCP is a periodic BVP: it must reproduce
the simulator's constant-speed steady state (paper, Table 1: Xp = 0.756 at the basic
dataset, Omega = 1.7, eta = 1e4, k = 2)."""

from __future__ import annotations

import pytest

from capsule.parameters import Parameters
from capsule.simulate import simulate
from ocp.problem import RotorProblem
from ocp.solve import SolverOptions, solve_fixed_rotor

PAPER_TABLE1_XP = 0.756  # Table 1, Omega = 1.70, three significant digits


def test_fixed_rotor_reproduces_exact_steady_state_coulomb():
    problem = RotorProblem()  # basic dataset, Coulomb
    result = solve_fixed_rotor(problem, options=SolverOptions(intervals=100))
    assert result.converged, result.message
    steady = simulate(Parameters(), solver="exact", k=6, periods=7, steady_state=True)
    # Independent method: event-driven exact simulation; switch times are free phase
    # boundaries of the OCP, so the collocation error is high order (measured 5e-8).
    assert result.Xp == pytest.approx(steady.steady_displacement_per_period, rel=1e-5)
    # The paper's smoothed (eta = 1e4) value, k = 2, to its three digits.
    assert result.Xp == pytest.approx(PAPER_TABLE1_XP, abs=5e-4)
    smoothed = simulate(Parameters(eta=1e4), solver="smoothed", k=2)
    assert result.Xp == pytest.approx(smoothed.Xp, rel=2e-4)


def test_fixed_rotor_stribeck_matches_simulator():
    problem = RotorProblem(friction="stribeck", delta=2.0)
    result = solve_fixed_rotor(problem, options=SolverOptions(intervals=200))
    assert result.converged, result.message
    steady = simulate(
        Parameters(friction="stribeck", delta=2.0),
        solver="exact",
        k=6,
        periods=7,
        steady_state=True,
    )
    # Stribeck converges at first order in the mesh (measured 3.9e-4 at 100 intervals,
    # 1.9e-4 at 200): well inside the 1 % verification tolerance.
    assert result.Xp == pytest.approx(steady.steady_displacement_per_period, rel=5e-4)
