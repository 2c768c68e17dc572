"""With the rotor fixed (u = 0, w = Omega) the OCP is a periodic BVP: it must reproduce
the simulator's constant-speed steady state (paper, Table 1: Xp = 0.756 at the basic
dataset, Omega = 1.7, eta = 1e4, k = 2)."""

from __future__ import annotations

import pytest

from capsule.parameters import Parameters
from capsule.simulation import simulate
from ocp.problem import RotorProblem
from ocp.solver import SolverOptions, solve_fixed_rotor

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


@pytest.mark.slow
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


@pytest.mark.slow
def test_fixed_rotor_smoothed_reproduces_smoothed_simulator():
    # With u = 0 and w = Omega the smoothed (arctan, eta = 1e4) OCP must give
    # the smoothed simulator's steady Xp (0.755943; a stiff Radau integration of the same
    # ODE, scipy rtol 1e-11, gives 0.7559434102, so the reference is the ODE's). The OCP
    # is solved on the exact solution's mode-adapted mesh (switch times at mesh nodes);
    # the creep layers at the stick/slip transitions (time scale ~1/(eta mu N) ~ 3e-4,
    # far below a step of T/200 = 0.018) are under-resolved, which is the collocation
    # error: measured 1.5e-4 relative at 200 intervals, degree 3; 5.6e-5 at 400 / degree
    # 3 and 5.7e-5 at 200 / degree 5. Tolerance 1e-3 relative, and refinement must shrink it.
    smoothed = simulate(Parameters(eta=1e4), solver="smoothed", k=6, periods=7, steady_state=True)
    reference = smoothed.steady_displacement_per_period
    assert reference == pytest.approx(PAPER_TABLE1_XP, abs=5e-4)
    errors = {}
    for degree in (3, 5):
        options = SolverOptions(intervals=200, degree=degree, formulation="smoothed")
        result = solve_fixed_rotor(RotorProblem(), options=options)
        assert result.converged, result.message
        assert result.formulation == "smoothed"
        assert [s.name for s in result.stages][-1].startswith("smoothed eta=10000")
        errors[degree] = abs(result.Xp - reference) / reference
        assert result.Xp == pytest.approx(reference, rel=1e-3)
    assert errors[5] < 0.7 * errors[3], errors
