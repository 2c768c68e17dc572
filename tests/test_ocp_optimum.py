"""The optimum of the basic problem: at least the constant-speed value, verified by the
exact simulator, within its constraints, and the result file."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import xarray as xr

from capsule.cli import main
from capsule.parameters import Parameters
from derivation.model import numpy_functions
from ocp.problem import RotorProblem
from ocp.result import Status
from ocp.solver import SolverOptions, solve

OPTIONS = SolverOptions(intervals=80, mode_sequences=(("stick", "forward", "stick", "backward"),))


@pytest.fixture(scope="module")
def basic_optimum():
    return solve(RotorProblem(w_max=2.0, u_max=3.0), OPTIONS)


def test_optimum_beats_constant_speed(basic_optimum):
    r = basic_optimum
    assert r.status is Status.CONVERGED, r.message
    # The constant speed is a feasible profile (w = 1.7 <= 2, N > 0), so the optimum
    # cannot be lower; it is well above it.
    assert r.constant_speed_feasible
    assert r.Xp >= r.Xp_constant_speed - 1e-9
    assert r.Xp > 1.05 * r.Xp_constant_speed


def test_verification_passes(basic_optimum):
    v = basic_optimum.verification
    assert v is not None and v.passed, v.message
    assert v.mismatch_from_ocp_state < 0.01 and v.mismatch_from_rest < 0.01
    assert v.min_normal_reaction >= -1e-6


def test_constraints_hold_on_the_profile(basic_optimum):
    r = basic_optimum
    p = r.problem
    assert np.all(r.w <= p.w_max + 1e-7) and np.all(r.w >= -1e-7)
    assert np.all(np.abs(r.u_intervals) <= p.u_max + 1e-7)
    # one revolution per period, w periodic, X(0) = 0
    assert r.alpha[-1] - r.alpha[0] == pytest.approx(2 * math.pi, abs=1e-8)
    assert r.w[-1] == pytest.approx(r.w[0], abs=1e-8)
    assert r.tau[0] == 0.0 and r.tau[-1] == pytest.approx(r.T)
    # FX and N on the grid are the derivation's forces of the profile
    fx, n = numpy_functions()["forces"](r.alpha, r.w, r.u, p.beta)
    assert np.allclose(r.FX, fx) and np.allclose(r.N, n)
    # The period mean of FX vanishes for a periodic rotor (why the problem is bounded):
    # integrate the derivation's FX over the replayed piecewise-quadratic rotor profile.
    forces = numpy_functions()["forces"]
    a, w = r.alpha[0], r.w[0]
    integral = 0.0
    s = np.linspace(0.0, 1.0, 201)
    for i, ui in enumerate(r.u_intervals):
        h = r.knots[i + 1] - r.knots[i]
        t = s * h
        fx_t = forces(a + w * t + 0.5 * ui * t * t, w + ui * t, ui + 0 * t, p.beta)[0]
        integral += np.sum(0.5 * (fx_t[1:] + fx_t[:-1]) * np.diff(t))
        a, w = a + w * h + 0.5 * ui * h * h, w + ui * h
    assert abs(integral) / r.T < 1e-6
    assert np.max(np.abs(r.FX)) > 0.5  # while FX itself is large


@pytest.mark.slow
def test_cli_json_and_netcdf(tmp_path, capsys):
    out = tmp_path / "opt.nc"
    code = main(
        [
            "ocp",
            "--w-max",
            "2",
            "--u-max",
            "3",
            "--intervals",
            "40",
            "--modes",
            "stick,forward,stick,backward",
            "--json",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    import json

    summary = json.loads(capsys.readouterr().out)
    for key in (
        "status",
        "Xp",
        "Vp",
        "Xp_constant_speed",
        "Xp_verified",
        "verification_error",
        "min_normal_reaction",
        "solve_time_s",
    ):
        assert key in summary
    assert summary["status"] == 0 and summary["status_name"] == "converged"
    assert summary["verification_passed"]
    assert summary["candidate_count"] == len(summary["candidates"]) >= 2
    assert summary["certificates"]["passed"]
    ds = xr.open_dataset(out, engine="h5netcdf")
    for name in ("alpha", "w", "u", "X", "V"):
        assert name in ds
    assert float(ds.tau[0]) == 0.0 and float(ds.tau[-1]) == pytest.approx(ds.attrs["T"])
    assert ds.attrs["Xp"] == pytest.approx(summary["Xp"])
    assert (tmp_path / "opt.png").exists()


@pytest.mark.slow
def test_free_period_gains_are_in_mean_velocity():
    # Free period: the objective is Vp = Xp / T, so the gains are Vp ratios. A constant
    # speed Omega <= min(w_max, Omegamax) with 2 pi / Omega in [period_min, period_max] is
    # a feasible profile of the free-period OCP, so the optimum's Vp is at least the best
    # of them. At the basic dataset Vp(Omega) = Xp Omega / 2 pi increases up to Omegamax
    # (1.94 < w_max = 3), so the best admissible constant speed is Omegamax itself.
    from capsule.limits import characteristic_limits
    from capsule.parameters import Parameters
    from capsule.simulation import simulate

    r = solve(RotorProblem(free_period=True), OPTIONS)
    assert r.converged, r.message
    s = r.summary()
    assert s["gain_measure"] == "Vp"
    omega_max = characteristic_limits(0.4, 0.3)["omega_max"]
    assert s["best_constant_speed"] == pytest.approx(omega_max, rel=1e-4)
    steady = simulate(Parameters(omega=omega_max), k=6, periods=7, steady_state=True)
    vp_omega_max = steady.steady_displacement_per_period * omega_max / (2 * math.pi)
    assert s["Vp_best_constant_speed"] == pytest.approx(vp_omega_max, rel=1e-4)
    vp_mean = simulate(Parameters(omega=1.7), k=6, periods=7, steady_state=True)
    steady_vp = vp_mean.steady_displacement_per_period * 1.7 / (2 * math.pi)
    assert s["Vp_constant_speed"] == pytest.approx(steady_vp, rel=1e-4)
    # The period changed (T != 2 pi / 1.7), so the Xp ratio would not be the Vp ratio.
    assert not math.isclose(r.T, 2 * math.pi / 1.7, rel_tol=1e-3)
    assert s["gain_over_constant_speed"] == pytest.approx(r.Vp / steady_vp, rel=1e-4)
    assert s["gain_over_best_constant_speed"] >= 1.0 - 1e-9
    assert s["gain_over_constant_speed"] > s["gain_over_best_constant_speed"]


def test_fixed_period_gain_is_in_displacement(basic_optimum):
    s = basic_optimum.summary()
    assert s["gain_measure"] == "Xp"
    assert s["gain_over_constant_speed"] == pytest.approx(s["Xp"] / s["Xp_constant_speed"])
    assert math.isnan(s["Vp_best_constant_speed"])


@pytest.mark.slow
def test_grid_dataset_records_provenance_and_separates_timing():
    from capsule.provenance import provenance
    from ocp.families import grid_dataset

    options = dataclasses.replace(OPTIONS, intervals=24, verify=False)
    # The physics from Parameters (mu 0.4, beta 0.3, omega 1.7), the bounds beside it.
    base = RotorProblem.from_parameters(Parameters(), w_max=2.0, u_max=3.0)
    ds = grid_dataset(base, {"mu": [0.4, 0.5]}, options)
    info = provenance()
    for key in ("package", "version", "commit", "model"):
        assert ds.attrs[key] == str(info[key])
    assert ds.attrs["dirty"] in {"true", "false", "unknown"}
    assert ds.attrs["problem_u_max"] == "3.0" and ds.attrs["solver_intervals"] == "24"
    assert "solve_time_s" not in ds
    assert ds["wall_time_s"].attrs["deterministic"].startswith("no")
    assert (ds["converged"] == 1).all()
    assert (ds["status"] == 0).all() and ds["merit_valid"].all()
    assert ds["status"].attrs["flag_meanings"].split()[0] == "converged"
    assert ds.attrs["success"] == 1 and ds.attrs["message"] == "2 points: 2 converged"
    assert (ds["constant_speed_lifts_off"] == 0).all()
    # A larger mu sticks longer at constant speed: the two points differ.
    assert float(ds["Xp_constant_speed"].sel(mu=0.5)) < float(ds["Xp_constant_speed"].sel(mu=0.4))


@pytest.mark.slow
def test_backoff_changes_xp_by_less_than_half_a_permille():
    # The one regularisation of the NLP: N >= margin + 1e-4. Re-solving the optimum's
    # own NLP (same sequence and mesh; no align stage, so the mesh is the recorded
    # one) with a backoff 100 times smaller, from the optimum, moves Xp by less than
    # 0.05 %; and it can only raise it (a relaxation).
    from ocp.guesses import trajectory_of
    from ocp.problem import Formulation
    from ocp.search import solve_nlp
    from ocp.transcription import Transcription

    r = solve(
        RotorProblem(w_max=2.0, u_max=3.0),
        dataclasses.replace(OPTIONS, align_switches=False),
    )
    assert r.converged, r.message
    values = {}
    for backoff in (1e-4, 1e-6):
        transcription = Transcription(
            r.problem,
            r.modes,
            r.raw["counts"],
            r.degree,
            Formulation.EXACT,
            normal_reaction_backoff=backoff,
        )
        guess = transcription.initial_vector(trajectory_of(r).guess(r.durations))
        sol, _, ok, status = solve_nlp(transcription, guess, f"backoff {backoff:g}")
        assert ok, status
        values[backoff] = sol["objective"]
    assert values[1e-6] >= values[1e-4] - 1e-9
    assert (values[1e-6] - values[1e-4]) / values[1e-4] < 5e-4
    assert values[1e-4] == pytest.approx(r.objective, rel=1e-6)


def test_optimal_control_is_piecewise_smooth(basic_optimum):
    # No chattering: apart from a few switches (jumps above 20 % of the control range
    # 2 u_max), the control's total variation is a few ranges (a chattering control
    # varies by about one range per interval: 80 here), and it does not oscillate
    # interval by interval. Measured: 1 switch, variation 1.2 ranges, 2 sign flips.
    r = basic_optimum
    u = np.asarray(r.u_intervals)
    span = 2.0 * r.problem.u_max
    du = np.diff(u)
    jumps = np.abs(du) > 0.2 * span
    assert jumps.sum() <= 6
    assert np.sum(np.abs(du[~jumps])) < 3.0 * span
    # chattering would flip the sign of du on most interval pairs
    smooth = du[~jumps]
    flips = np.sum(smooth[1:] * smooth[:-1] < -((0.01 * span) ** 2))
    assert flips <= 0.1 * smooth.size
