"""Relaxing a bound never lowers the reported optimum; infeasible settings give a status."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math

import pytest

from capsule.cli import main
from ocp.families import solve_bounds_path
from ocp.problem import RotorProblem
from ocp.result import Status
from ocp.solver import SolverOptions, constant_speed_steady_state, solve

OPTIONS = SolverOptions(
    intervals=60,
    verify=False,
    mode_sequences=(("stick", "forward", "stick", "backward"), ("stick", "forward")),
)


@pytest.mark.slow
def test_relaxing_bounds_never_lowers_the_optimum():
    problems = [
        RotorProblem(w_max=2.0, u_max=1.0),
        RotorProblem(w_max=2.0, u_max=3.0),
        RotorProblem(w_max=3.0, u_max=3.0),
    ]
    results = solve_bounds_path(problems, OPTIONS)
    assert all(r.converged for r in results), [r.message for r in results]
    for tight, relaxed in itertools.pairwise(results):
        assert relaxed.problem.relaxes(tight.problem)
        assert relaxed.Xp >= tight.Xp - 1e-9
    # against a cold start of the relaxed problem: the warm path tries the cold start's
    # guesses too, so it is never worse
    cold = solve(problems[1], OPTIONS)
    assert results[1].Xp >= cold.Xp - 1e-9


@pytest.mark.slow
def test_relaxing_an_active_bound_strictly_improves_by_a_solve():
    # The monotonicity above holds by construction (a worse relaxed solve keeps the warm
    # start). This one can fail: where |u| <= u_max is active in the tighter optimum, its
    # multiplier is nonzero, so raising u_max must raise the optimum, and the relaxed
    # optimum must come from a converged NLP solve, not from the kept warm start.
    # Measured (60 intervals): Coulomb, w_max = 3, Xp 1.2921 at u_max = 1, 1.4355 at 3.
    tight_problem = RotorProblem(w_max=3.0, u_max=1.0)
    relaxed_problem = RotorProblem(w_max=3.0, u_max=3.0)
    tight, relaxed = solve_bounds_path([tight_problem, relaxed_problem], OPTIONS)
    assert tight.converged and relaxed.converged, (tight.message, relaxed.message)
    assert tight.origin == "solved"
    assert max(abs(tight.u_intervals)) == pytest.approx(1.0, abs=1e-6)  # bound active
    assert relaxed.Xp > tight.Xp + 0.05
    assert relaxed.origin == "solved"
    assert not any(s.name.startswith("kept warm start") for s in relaxed.stages)
    assert relaxed.summary()["origin"] == "solved"
    # And the record says so when the warm start is kept: an iteration cap of 1 lets no
    # relaxed candidate converge, so the tighter solution is reported, labelled.
    capped = dataclasses.replace(OPTIONS, max_iter=1, screen_max_iter=1)
    kept = solve(relaxed_problem, capped, warm_start=tight)
    assert kept.origin == "kept_warm_start"
    assert kept.Xp == tight.Xp and kept.problem == relaxed_problem
    # A new result: the warm start itself is left as it was.
    assert kept is not tight and tight.problem == tight_problem and tight.origin == "solved"
    assert any(s.name.startswith("kept warm start") for s in kept.stages)


@pytest.mark.slow
def test_omega_above_omega_max_with_tight_u_max_is_infeasible():
    # Omega_max = 1.94 at beta = 0.3: at alpha = pi/4 the speed must be below it, which a
    # mean of 2.3 cannot allow with |u| <= 0.2.
    result = solve(RotorProblem(omega=2.3, w_max=3.0, u_max=0.2), OPTIONS)
    assert result.status is Status.INFEASIBLE
    assert result.message.startswith("locally infeasible (IPOPT: ")
    assert math.isnan(result.Xp)
    assert not result.constant_speed_feasible


@pytest.mark.slow
def test_infeasible_is_confirmed_on_the_problems_own_mesh():
    # The 60-interval feasibility NLP's verdict is local and mesh dependent: it is
    # retried on the OCP's mesh (here 80 intervals, degree 3) before "infeasible".
    options = dataclasses.replace(OPTIONS, intervals=80)
    result = solve(RotorProblem(omega=2.3, w_max=3.0, u_max=0.2), options)
    assert result.status is Status.INFEASIBLE
    names = [s.name for s in result.stages]
    assert names == [
        "rotor_feasibility (60 intervals, degree 3)",
        "rotor_feasibility (80 intervals, degree 3)",
    ]
    assert "at 60 intervals" in result.message and "at 80 intervals" in result.message


@pytest.mark.slow
def test_coarse_feasibility_failure_alone_does_not_declare_infeasible(monkeypatch):
    # A spurious failure on the coarse mesh only (simulated): the retry on the OCP's own
    # mesh succeeds and the search runs.
    import ocp.baselines as baselines

    real = baselines.rotor_feasibility

    def coarse_fails(problem, intervals=60, degree=3):
        feasible, status, stage = real(problem, intervals, degree)
        if (intervals, degree) == baselines.COARSE_FEASIBILITY_MESH:
            return False, "Infeasible_Problem_Detected", stage
        return feasible, status, stage

    monkeypatch.setattr(baselines, "rotor_feasibility", coarse_fails)
    options = dataclasses.replace(OPTIONS, intervals=80, mode_sequences=OPTIONS.mode_sequences[:1])
    result = solve(RotorProblem(w_max=2.0, u_max=3.0), options)
    assert result.converged, result.message
    assert result.stages[1].name == "rotor_feasibility (80 intervals, degree 3)"
    assert result.stages[1].return_status == "Solve_Succeeded"


def test_omega_above_w_max_is_infeasible():
    result = solve(RotorProblem(omega=2.5, w_max=2.0), OPTIONS)
    assert result.status is Status.INFEASIBLE
    assert "w_max" in result.message


@pytest.mark.slow
def test_cli_reports_infeasible_status(capsys):
    code = main(["ocp", "--omega", "2.3", "--u-max", "0.2", "--quick", "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == Status.INFEASIBLE == 2 and data["status_name"] == "infeasible"


def test_bad_option_is_an_error(capsys):
    assert main(["ocp", "--u-max", "-1", "--json"]) == 2


@pytest.mark.slow
def test_constant_speed_above_omega_max_reports_no_xp(capsys):
    # Omega_max = 1.94 at the basic dataset (characteristic_limits): the constant speed
    # 2.5 lifts off, so the planar model's Xp there (1.3067, past its validity) must not
    # be reported; the regime says why.
    from capsule.limits import characteristic_limits

    assert 2.5 > characteristic_limits(0.4, 0.3)["omega_max"]
    code = main(["ocp", "--omega", "2.5", "--u-max", "0.1", "--quick", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["Xp_constant_speed"] is None
    assert out["constant_speed_regime"] == "lift_off"
    assert out["constant_speed_feasible"] is False
    # Below Omega_max the number is reported, with the simulator's regime.
    ref = constant_speed_steady_state(RotorProblem(omega=1.7))
    assert ref.regime == "forward_backward" and ref.feasible
    assert ref.Xp == pytest.approx(0.756, abs=5e-4)
