"""The candidate search reaches the independent reference optima, and the same inputs
give the same floats on a quiet and on a loaded machine."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from ocp.problem import Formulation, RotorProblem
from ocp.result import Status
from ocp.search import canonical, code_of, cyclic_sequences, insertions, modes_of, splits
from ocp.solver import QUICK, SolverOptions, solve
from ocp.transcription import Guess, Transcription

# Independent reference (exact multi-phase collocation written separately, Radau
# degree 3, ~200 intervals, six mode sequences x three starts, each optimum
# re-simulated from rest by an event-driven Filippov integrator): mu 0.4, beta 0.3,
# mean speed 1.7, Coulomb, w_max 3, u_max 3: Xp = 1.4735 with modes +0-.
REFERENCE_COULOMB_W3_U3 = 1.4735
RELATIVE_GAP = 0.003


def test_cyclic_sequences_up_to_five_phases():
    codes = cyclic_sequences(5)
    assert len(codes) == 15 and len(set(codes)) == 15
    for code in ("+0", "+0-", "+0-0", "+-0+-", "+-0+0", "+-"):
        assert code in codes
    for code in codes:
        n = len(code)
        assert code[0] == "+" and all(code[i] != code[(i + 1) % n] for i in range(n))
    # Rotations are one sequence; the literature's spelling is the canonical one.
    assert canonical("-0+-+") == "+-0+-" and canonical("0+0+-") == "+-0+0"
    grown = {code for code, _, _ in insertions("+0-", codes)}
    assert {"+0-0", "+-0-", "+-+0"} <= grown and "+0-" not in grown
    # A slip inside a stick phase: two more phases.
    assert splits("+0", codes) == [("+0+0", 1, "+"), ("+0-0", 1, "-")]
    assert {code for code, _, _ in splits("+0-", codes)} == {"+0-+0", "+0-0-"}
    assert splits("+-", codes) == []  # no stick phase
    assert splits("+0-0", codes) == []  # six phases: above max_phases


# A problem no default was tuned for (mu 0.666, beta 0.334, mean speed 1.826, w_max
# 2.08, u_max 3.38, Coulomb): a second forward slip inside the stick phase. On the
# coarse screening mesh it collapses from every screening start, and a short phase
# inserted into the one-slip optimum collapses too. Best known from a much heavier
# search without phases grown inside phases (1.5x mesh, 2x screening mesh, 4x
# iterations, more sequences grown and refined): Xp = 1.1358, its +0+0 gait.
TWO_SLIP_PROBLEM = dict(mu=0.666, beta=0.334, omega=1.826, w_max=2.08, u_max=3.38)
TWO_SLIP_BEST_KNOWN = 1.1358


@pytest.mark.slow
def test_a_slip_grown_inside_the_stick_phase_reaches_the_two_slip_gait():
    problem = RotorProblem(**TWO_SLIP_PROBLEM)
    options = dataclasses.replace(QUICK, mode_sequences=("+0", "+0+0"))
    grown = solve(problem, options)
    assert grown.status is Status.CONVERGED, grown.message
    assert canonical(code_of(grown.modes)) == "+0+0"
    assert grown.verification.Xp_from_rest >= TWO_SLIP_BEST_KNOWN * (1 - RELATIVE_GAP)
    assert any("+ inside 0" in c.start for c in grown.candidates)
    # Without the grow step the search stays on the one-slip gait, more than 1 % lower.
    plain = solve(problem, dataclasses.replace(options, grow=0))
    assert plain.converged and len(plain.modes) == 2
    assert plain.verification.Xp_from_rest < 0.99 * grown.verification.Xp_from_rest


@pytest.fixture(scope="module")
def coulomb_w3_u3(search_optimum_w3_u3):
    return search_optimum_w3_u3  # conftest.py: one search per test run


@pytest.mark.slow
def test_search_reaches_the_reference_optimum(coulomb_w3_u3):
    r = coulomb_w3_u3
    assert r.status is Status.CONVERGED, r.message
    assert r.Xp >= REFERENCE_COULOMB_W3_U3 * (1 - RELATIVE_GAP)
    v = r.verification
    assert v.passed and v.reached_from_rest and abs(v.floquet_multiplier) < 1.0
    assert v.Xp_from_rest >= REFERENCE_COULOMB_W3_U3 * (1 - RELATIVE_GAP)
    assert v.certificates.passed and v.certificates.dense_points >= 20_000
    # Every sequence was screened, and each candidate says what became of it.
    screened = {c.sequence for c in r.candidates if c.start.startswith("screen")}
    assert screened == set(cyclic_sequences(5))
    assert sum(c.status == "accepted" for c in r.candidates) == 1
    assert all(c.reason for c in r.candidates)


@pytest.mark.slow
def test_omega_below_the_stick_exit_speed_does_not_return_rest():
    # At mean speed 1.0 the constant-speed box rests (below Omega_1), so a search from
    # the constant speed alone would stay at rest; the pumped start moves it. The
    # constant-speed reference is at rest: the optimum must be far above zero.
    problem = RotorProblem(omega=1.0)
    options = SolverOptions(intervals=80, mode_sequences=("+0-", "+0-0"), refine=1)
    r = solve(problem, options)
    assert r.constant_speed_regime == "rest"
    assert r.status is Status.CONVERGED, r.message
    assert r.Xp > 1.0 and r.verification.passed
    assert any("pumped" in c.start for c in r.candidates)


def _fingerprint(result) -> tuple:
    return (
        result.status.value,
        result.Xp,
        tuple(result.durations),
        tuple(result.u_intervals),
        tuple((c.sequence, c.start, c.value, c.status) for c in result.candidates),
        result.verification.Xp_from_rest,
    )


@pytest.mark.slow
def test_same_floats_on_a_loaded_machine(monkeypatch):
    # Limits are iteration counts only: the result is bit-identical whether or not
    # another process competes for the cores (the candidates run on two workers), and
    # whether or not the align solve and the refined second start of a finalist stopped
    # at the coarse iteration limit were started ahead, beside the last refinements.
    import ocp.pipeline

    ahead = []
    start_task = ocp.pipeline.start_task

    def counted(task, workers):
        job = start_task(task, workers)
        ahead.append(job is not None)
        return job

    monkeypatch.setattr(ocp.pipeline, "start_task", counted)
    problem = RotorProblem(w_max=2.0, u_max=3.0)
    options = SolverOptions(intervals=60, mode_sequences=("+0-", "+0-0", "+-0+0"), workers=2)
    quiet = solve(problem, options)
    assert ahead == [True, True]  # the align solve, then the second start
    assert sum(c.start.startswith("refine") for c in quiet.candidates) == 4
    assert any(c.start.startswith("align") for c in quiet.candidates)
    burner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        loaded = solve(problem, options)
    finally:
        burner.kill()
        burner.wait()
    assert quiet.converged, quiet.message
    assert _fingerprint(quiet) == _fingerprint(loaded)
    # And one worker gives the same floats as two: no dependence on the schedule.
    serial = solve(problem, SolverOptions(**{**options.__dict__, "workers": 1}))
    assert ahead == [True, True] * 2 + [False, False]  # one worker: nothing runs ahead
    assert _fingerprint(serial) == _fingerprint(quiet)
    assert np.array_equal(serial.X, quiet.X)


@pytest.mark.slow
@pytest.mark.parametrize("alpha0", [None, 0.3])
def test_no_search_nlp_has_more_equalities_than_variables(alpha0):
    # A stick phase fixes V at every collocation point; its collocation rows for V would
    # then count as equalities too, and a sequence whose stick phases hold most of the
    # mesh would be "overconstrained" (CasADi warns, whatever the solve does).
    problem = RotorProblem(alpha0=alpha0)
    for code in cyclic_sequences(5):
        counts = [40 if letter == "0" else 1 for letter in code]
        nlp = Transcription(problem, modes_of(code), counts, 3, Formulation.EXACT)
        assert nlp.n_equalities <= nlp.n_variables, (code, nlp.n_equalities, nlp.n_variables)


@pytest.mark.slow
def test_a_stick_heavy_candidate_prints_no_casadi_warning(capfd):
    nlp = Transcription(
        RotorProblem(), modes_of("+0"), [2, 30], 3, Formulation.EXACT,
        ipopt_options={"ipopt.max_iter": 1},
    )  # fmt: skip
    durations = [1.0, RotorProblem().T - 1.0]
    speed = RotorProblem().omega
    guess = Guess(
        np.array(durations),
        lambda t: 0.0 * np.asarray(t),
        lambda t: 0.0 * np.asarray(t),
        lambda t: speed * np.asarray(t),
        lambda t: speed + 0.0 * np.asarray(t),
        lambda t: 0.0 * np.asarray(t),
    )
    nlp.solve(nlp.initial_vector(guess))
    assert "overconstrained" not in capfd.readouterr().err


@pytest.mark.slow
def test_nlps_of_one_problem_share_their_interval_functions_and_solve_the_same():
    # The interval functions are cached per problem, mode and mesh; a transcription built
    # on cached ones must be the same NLP as one built on fresh ones, to the last bit.
    from ocp.transcription import interval_function

    problem = RotorProblem()
    speed = problem.omega
    guess = Guess(
        np.array([2.0, 0.5, problem.T - 2.5]),
        lambda t: 0.1 * np.asarray(t),
        lambda t: 0.1 + 0.0 * np.asarray(t),
        lambda t: speed * np.asarray(t),
        lambda t: speed + 0.0 * np.asarray(t),
        lambda t: 0.0 * np.asarray(t),
    )

    def solved():
        nlp = Transcription(
            problem, modes_of("+0-"), [8, 4, 6], 3, Formulation.EXACT,
            ipopt_options={"ipopt.max_iter": 15},
        )  # fmt: skip
        return nlp.solve(nlp.initial_vector(guess))["x"]

    interval_function.cache_clear()
    fresh = solved()
    built = interval_function.cache_info()
    assert (built.hits, built.misses) == (0, 3)  # one function per mode
    cached = solved()
    assert interval_function.cache_info().hits == 3
    assert np.array_equal(cached, fresh)


def test_a_coarse_solve_stopped_at_a_feasible_point_still_ranks_its_sequence():
    from types import SimpleNamespace

    from ocp.search import ITERATION_LIMIT, SEED_FEASIBILITY_TOL, Outcome

    def outcome(stage, status, violation, ok=False):
        return Outcome(SimpleNamespace(stage=stage), None, None, ok, status, violation)

    assert outcome("screen", ITERATION_LIMIT, 0.1 * SEED_FEASIBILITY_TOL).seeds
    assert outcome("grow", ITERATION_LIMIT, 0.1 * SEED_FEASIBILITY_TOL).seeds
    assert not outcome("screen", ITERATION_LIMIT, 10 * SEED_FEASIBILITY_TOL).seeds
    assert not outcome("screen", "Restoration_Failed", 0.0).seeds
    # A full-mesh solve must converge to count.
    assert not outcome("refine", ITERATION_LIMIT, 0.0).seeds
    assert outcome("refine", "Solve_Succeeded", 0.0, ok=True).seeds


def test_a_finalist_stopped_at_the_iteration_limit_is_refined_from_its_next_start_too():
    # The iterate at the limit does not rank the starts of its sequence: the next start
    # (here an infeasible-looking iterate that is not a seed) refines to the better
    # optimum on some problems, so it is refined too; only for the first such finalist.
    from types import SimpleNamespace

    from ocp.search import ITERATION_LIMIT, SECOND_START_FEASIBILITY_TOL, Outcome, second_start

    def outcome(label, start, value, status=ITERATION_LIMIT, violation=1e-8, stage="screen"):
        task = SimpleNamespace(stage=stage, label=label, start=start)
        result = SimpleNamespace(objective=value)
        return Outcome(task, result, None, status != ITERATION_LIMIT, status, violation)

    converged = outcome("+0", "constant speed", 1.6, status="Solve_Succeeded")
    capped = outcome("+0+0", "+0 optimum, + inside 0", 1.5, stage="grow")
    near = outcome("+0+0", "constant speed", 1.45, violation=0.5 * SECOND_START_FEASIBILITY_TOL)
    lower = outcome("+0+0", "pumped twice", 1.44)
    far = outcome("+0+0", "pumped", 1.49, violation=2 * SECOND_START_FEASIBILITY_TOL)
    later = outcome("+-0-", "pumped", 1.4)
    other = outcome("+-0-", "constant speed", 1.39)
    outcomes = [converged, capped, near, lower, far, later, other]
    assert not near.seeds  # refined only as a second start, never ranked
    assert second_start(outcomes, [converged, capped, later]) is near
    assert second_start(outcomes, [converged, later, capped]) is other
    assert second_start(outcomes, [converged]) is None
    assert second_start([converged, capped], [converged, capped]) is None


def test_candidate_solves_stop_at_the_candidate_tolerance_with_the_constraints_met():
    from ocp.pipeline import stage_task_builder
    from ocp.settings import SETTINGS

    problem = RotorProblem()

    def ipopt(stage, options):
        builder = stage_task_builder(problem, options, stage)
        task = builder("+0-", "+0-", "constant speed", None, (1.0, 1.0, 1.0))
        return dict(task.ipopt)

    for stage in ("refine", "align"):
        settings = ipopt(stage, SolverOptions())
        assert settings["ipopt.tol"] == SETTINGS.candidate.tol == 1e-6
        # Ten times inside the certificate's periodicity bound.
        assert settings["ipopt.constr_viol_tol"] == SETTINGS.candidate.constraint_tol == 1e-7
        # A looser user tolerance applies; a user's constraint tolerance is kept.
        loose = SolverOptions(tol=1e-4, ipopt_options={"ipopt.constr_viol_tol": 1e-9})
        assert ipopt(stage, loose)["ipopt.tol"] == 1e-4
        assert ipopt(stage, loose)["ipopt.constr_viol_tol"] == 1e-9
    # The screening keeps its own tolerance; the fixed-rotor and smoothed solves use ``tol``.
    assert ipopt("screen", SolverOptions())["ipopt.tol"] == SETTINGS.screen.tol
    assert "ipopt.constr_viol_tol" not in ipopt("screen", SolverOptions())
    assert SolverOptions().ipopt()["ipopt.tol"] == SolverOptions().tol == 1e-9
