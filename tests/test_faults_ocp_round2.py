"""Faults of the optimal-control commands found by the second fault injection.

* a fixed period ``T`` other than ``2 pi / omega``: the constant-speed reference is the
  rotor that makes one revolution in ``T`` (mean speed ``2 pi / T``), and a free
  period's seed outside ``[period_min, period_max]`` is refused before the work;
* values beyond the numerically safe ranges (``u_max``, ``w_max``, ``omega``, ``period``)
  are refused up front, and the closed-form bound never overflows or loses area;
* a result that did not converge claims no verification;
* no CasADi "overconstrained" warning from ``ocp --quick`` or the drive-limited
  (energy) NLPs of a stick-heavy candidate.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from capsule.cli import main
from capsule.parameters import ParameterError, Parameters
from capsule.simulation import simulate
from ocp.baselines import constant_speed_steady_state
from ocp.bound import _forward_integral, upper_bound
from ocp.problem import SPEED_RANGE, U_MAX_LIMIT, RotorProblem
from ocp.result import OcpResult, Status, Verification


def _exact_steady_xp(omega: float) -> float:
    """Independent reference: the public simulator's steady Xp at constant speed."""
    run = simulate(Parameters(omega=omega), solver="exact", k=7, periods=8, steady_state=True)
    return float(run.steady_displacement_per_period)


# -- 1. a period other than 2 pi / omega ------------------------------------------------


@pytest.mark.parametrize("period", [4.0, 5.0, 7.0, 10.0, 50.0])
def test_the_constant_speed_reference_of_a_fixed_period_makes_one_revolution_in_it(period):
    # T = 5 .. 50 raised an IndexError (the simulated horizon was 8 periods of 2 pi / 1.7
    # while the last period was looked for at 7 T); T = 4 silently took several periods
    # of the wrong speed.
    ref = constant_speed_steady_state(RotorProblem(period=period))
    speed = 2.0 * math.pi / period
    assert ref.omega == pytest.approx(speed, rel=1e-15)
    assert ref.trajectory.T == pytest.approx(period, rel=1e-15)
    assert ref.trajectory.tau[0] == pytest.approx(0.0, abs=1e-9 * period)
    assert ref.trajectory.tau[-1] == pytest.approx(period, rel=1e-9)
    assert ref.trajectory.alpha[-1] - ref.trajectory.alpha[0] == pytest.approx(2 * math.pi)
    assert ref.Xp == pytest.approx(_exact_steady_xp(speed), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("period", [None, 3.0, 7.0])
def test_the_pumped_start_makes_one_revolution_in_the_period(period):
    # The pumped start oscillated about omega whatever the period: with T = 7 its rotor
    # turned 1.9 times per period, a start the periodicity rows then had to undo.
    from ocp.guesses import pumped_program

    problem = RotorProblem(period=period)
    knots, u, _, w0 = pumped_program(problem, 2, 0.3)
    w = w0 + np.concatenate([[0.0], np.cumsum(u * np.diff(knots))])
    turned = np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(knots))  # exact: w is linear
    assert knots[-1] == pytest.approx(problem.T)
    assert turned == pytest.approx(2.0 * math.pi, rel=1e-12)
    assert w.min() >= 0.0 and w.max() <= problem.w_max


def test_a_fixed_period_whose_constant_speed_lifts_off_says_so():
    # 2 pi / 2 = 3.14 is above Omegamax (1.94 for beta = 0.3, Eq. 12): no planar Xp.
    ref = constant_speed_steady_state(RotorProblem(period=2.0, w_max=4.0))
    assert ref.omega == pytest.approx(math.pi)
    assert ref.regime == "lift_off" and math.isnan(ref.Xp) and not ref.feasible


def test_without_a_period_the_reference_is_at_omega_as_before():
    ref = constant_speed_steady_state(RotorProblem())
    assert ref.omega == 1.7
    # Paper, Table 1: Xp = 0.756 at the basic dataset, Omega = 1.7 (three digits).
    assert ref.Xp == pytest.approx(0.756, abs=5e-4)


@pytest.mark.parametrize("seed", ["21", "50", "1e6"])
def test_a_free_period_seed_outside_its_bounds_is_refused_before_the_work(seed, capsys):
    code = main(["ocp", "--free-period", "--period", seed, "--quick", "--json"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "--period" in err and "period_min = 1 <= period <= period_max = 20" in err


@pytest.mark.slow
def test_ocp_with_a_long_fixed_period_solves_against_the_right_constant_speed(capsys):
    code = main(["--quiet", "ocp", "--period", "7", "--quick", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0
    assert summary["T"] == 7.0
    speed = 2.0 * math.pi / 7.0
    assert summary["constant_speed_omega"] == pytest.approx(speed, rel=1e-15)
    assert summary["Xp_constant_speed"] == pytest.approx(_exact_steady_xp(speed), rel=1e-9)
    assert summary["Vp_constant_speed"] == pytest.approx(summary["Xp_constant_speed"] / 7.0)
    if summary["status_name"] == "converged":
        # A verified optimum is admissible, so it cannot be below the relaxation bound.
        assert summary["Xp"] <= summary["upper_bound"]


# -- 2. ranges checked up front; the bound never overflows --------------------------------


@pytest.mark.parametrize(
    "field, value",
    [
        ("u_max", 1e300),
        ("u_max", U_MAX_LIMIT * 2),
        ("w_max", 1e300),
        ("omega", 1e-321),  # subnormal: 2 pi / omega overflows
        ("omega", SPEED_RANGE[0] / 2),
        ("period", 1e-320),
        ("period", 1e6),
    ],
)
def test_values_beyond_the_safe_ranges_are_refused_naming_the_parameter(field, value):
    with pytest.raises(ParameterError, match=rf"^{field} must satisfy .*<= {field} <="):
        RotorProblem(**{field: value})


@pytest.mark.parametrize(
    "argv",
    [
        ["ocp", "--u-max", "1e300"],
        ["ocp", "--w-max", "1e300"],
        ["ocp", "--omega", "1e-321"],
        ["pareto", "--u-max", "1e300"],
    ],
)
def test_the_commands_refuse_them_with_one_line_and_exit_2(argv, capsys):
    code = main([*argv, "--json"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    name = argv[1].lstrip("-").replace("-", "_")
    assert name in err.replace("-", "_")


def test_the_forward_integral_keeps_its_area_for_a_huge_acceleration_bound():
    # b (L - s) with b ~ 1e19 cuts the integrand on a sliver below one ulp of L: its
    # breakpoints rounded to L and the trapezoid lost the area before it, so the
    # "bound" fell below the integral without that constraint. The integral is
    # nondecreasing in b and tends to the one without the cut (b = inf).
    a, c_k, mu, rise = 0.9, 0.5, 0.4, 2.0
    for length in (0.5, 1.0, 2.0):
        limit = _forward_integral(length, a, math.inf, c_k, mu, rise)
        values = [_forward_integral(length, a, b, c_k, mu, rise) for b in (1e3, 1e6, 1e19, 1e300)]
        assert values == sorted(values)
        assert values[-2] == pytest.approx(limit, rel=1e-12)
        assert values[-1] == pytest.approx(limit, rel=1e-12)


def test_the_bound_is_finite_and_grows_with_the_limits_up_to_their_ranges():
    speed = [upper_bound(RotorProblem(u_max=u)).value for u in (10.0, 1e3, U_MAX_LIMIT)]
    assert all(math.isfinite(v) for v in speed) and speed == sorted(speed)
    top = upper_bound(RotorProblem(u_max=U_MAX_LIMIT, w_max=SPEED_RANGE[1])).value
    assert math.isfinite(top) and top >= speed[-1]
    free = upper_bound(RotorProblem(u_max=U_MAX_LIMIT, w_max=SPEED_RANGE[1], free_period=True))
    assert math.isfinite(free.value) and free.value > 0


# -- 3. a result that did not converge claims no verification -----------------------------


def _verification(passed: bool) -> Verification:
    return Verification(
        passed=passed,
        Xp_ocp=1.2,
        Xp_from_ocp_state=1.2,
        Xp_from_rest=1.2,
        mismatch_from_ocp_state=0.0,
        mismatch_from_rest=0.0,
        periodicity_residual=1e-9,
        min_normal_reaction=0.1,
        periods=3,
        regime="forward",
        message="passed" if passed else "not reached from rest",
        reached_from_rest=passed,
    )


def _result(status: Status, passed: bool) -> OcpResult:
    tau = np.linspace(0.0, RotorProblem().T, 5)
    return OcpResult(
        problem=RotorProblem(),
        status=status,
        message="no candidate converged (Maximum_Iterations_Exceeded)",
        objective=1.2,
        Xp=1.2,
        T=float(tau[-1]),
        tau=tau,
        X=0 * tau,
        V=0 * tau,
        alpha=1.7 * tau,
        w=0 * tau + 1.7,
        u=0 * tau,
        FX=0 * tau,
        N=0 * tau + 1.6,
        verification=_verification(passed),
    )


@pytest.mark.parametrize(
    "status", [Status.NOT_CONVERGED, Status.INFEASIBLE, Status.TIME_LIMIT, Status.INTERRUPTED]
)
def test_a_result_that_did_not_converge_claims_no_verification(status):
    result = _result(status, passed=True)
    summary = result.summary()
    assert summary["verification_passed"] is False
    for key in ("Xp_verified", "Xp_verified_from_rest", "verification_error"):
        assert math.isnan(summary[key]), key
    assert summary["certificates"] is None and summary["reached_from_rest"] is False
    # What it carries instead: the re-simulation of its last iterate, labelled as such.
    last = summary["last_iterate"]
    assert "not a result" in last["label"] and last["verification"]["passed"] is True
    attrs = result.attributes()
    assert attrs["verification_passed"] == 0 and "Xp_verified" not in attrs
    assert attrs["verification_message"].startswith("last iterate, not a result")
    assert dict(result._summary_items())["verified"] == "False"


def test_converged_and_verification_failed_results_keep_their_verification():
    good = _result(Status.CONVERGED, passed=True).summary()
    assert good["verification_passed"] is True and good["Xp_verified"] == 1.2
    failed = _result(Status.VERIFICATION_FAILED, passed=False).summary()
    assert failed["verification_passed"] is False and failed["Xp_verified"] == 1.2


# -- 4. no CasADi warning on stderr ---------------------------------------------------------


@pytest.mark.slow
def test_the_documented_quick_ocp_prints_no_casadi_warning():
    run = subprocess.run(
        [sys.executable, "-m", "capsule", "ocp", "--quick", "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    assert "CasADi" not in run.stderr and "WARNING" not in run.stderr, run.stderr
    summary = json.loads(run.stdout)
    assert summary["status_name"] == "converged" and summary["verification_passed"] is True


def _constant_speed_guess(durations, speed):
    from ocp.transcription import Guess

    return Guess(
        np.asarray(durations, float),
        lambda t: 0.0 * np.asarray(t),
        lambda t: 0.0 * np.asarray(t),
        lambda t: speed * np.asarray(t),
        lambda t: speed + 0.0 * np.asarray(t),
        lambda t: 0.0 * np.asarray(t),
    )


def _motor_problem() -> RotorProblem:
    from capsule.design import RobotDesign

    design = RobotDesign()
    return RotorProblem(mu=design.mu, beta=design.beta, motor=design.motor_groups())


@pytest.mark.slow
def test_no_energy_nlp_has_more_equalities_than_variables():
    # The drive's limits keep the stick phases' repeated V rows; on a coarse mesh with
    # long stick phases (the full report's Pareto screening: +0-0 and +0+0 on 8, 4, 4, 4
    # intervals) they outnumbered the variables and CasADi warned four times.
    from ocp.problem import Formulation
    from ocp.search import cyclic_sequences, modes_of
    from ocp.transcription import Transcription

    speed = _motor_problem()
    energy = speed.replace(objective="energy", target_mean_velocity=0.1)
    for problem in (speed, energy):
        assert problem.uses_energy
        # Up to four phases: every stick-phase pattern of the search (one or two stick
        # phases, after a slip or first).
        for code in cyclic_sequences(4):
            counts = [40 if letter == "0" else 1 for letter in code]
            nlp = Transcription(problem, modes_of(code), counts, 3, Formulation.EXACT)
            assert nlp.n_equalities <= nlp.n_variables, code


@pytest.mark.slow
def test_a_stick_heavy_energy_candidate_solves_without_a_casadi_warning(capfd):
    from ocp.problem import Formulation
    from ocp.search import modes_of
    from ocp.transcription import Transcription

    problem = _motor_problem()
    nlp = Transcription(problem, modes_of("+0+0"), [8, 4, 4, 4], 3, Formulation.EXACT)
    T = problem.T
    sol = nlp.solve(nlp.initial_vector(_constant_speed_guess([0.4 * T, 0.1 * T] * 2, 1.7)))
    err = capfd.readouterr().err
    assert "overconstrained" not in err and "CasADi" not in err, err
    assert sol["stats"]["return_status"] in {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
    assert sol["constraint_violation"] < 1e-6
    # A feasible periodic motion of the drive-limited problem, below the relaxation bound
    # of the same physics without the drive (the drive only removes profiles).
    assert (
        0.0
        < sol["displacement"]
        <= upper_bound(RotorProblem(mu=problem.mu, beta=problem.beta)).value
    )
