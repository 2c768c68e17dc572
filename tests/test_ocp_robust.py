"""Robust rotor programs over a friction range, and the sensitivities of an optimum.

References are independent: the nominal NLP of ``solve_sequence`` (a one-point range
must reproduce it), the nominal program re-simulated over the same check grid (the
robust worst case may not be below it), central finite differences of warm-started
re-solves (the envelope-theorem sensitivities).
"""

from __future__ import annotations

import numpy as np
import pytest

from capsule.cli import main
from ocp.problem import RotorProblem
from ocp.uncertain import Interval, UncertaintyError, Values

MESH = 24  # the robust default's coarse mesh


@pytest.mark.parametrize(
    ("values", "name"),
    [
        ({"mu": (0.5, 0.3)}, "mu"),  # reversed
        ({"mu": "0.5:0.3"}, "mu"),
        ({"mu": (-0.1, 0.3)}, "mu"),  # negative
        ({"mu": []}, "mu"),  # empty list
        ({"delta": (1.0, 2.0)}, "delta"),  # Coulomb has no delta
        ({"mu_static": "0.5:0.6"}, "mu_static"),
        ({"friction": "stribeck", "delta": (3.0, 1.0)}, "delta"),
        ({"beta": (0.2, 0.3)}, "beta"),  # not a friction parameter
    ],
)
def test_bad_ranges_are_one_line_errors_naming_the_parameter(values, name):
    with pytest.raises(UncertaintyError) as error:
        RotorProblem(**values)
    message = str(error.value)
    assert isinstance(error.value, ValueError)
    assert name in message and "\n" not in message


def test_ranges_set_the_nominal_midpoint_and_are_kept_by_replace():
    problem = RotorProblem(mu=(0.3, 0.5))
    assert problem.mu == pytest.approx(0.4)
    assert dict(problem.uncertain) == {"mu": Interval(0.3, 0.5)}
    assert problem.replace(w_max=2.0).uncertain == problem.uncertain
    assert problem.replace(mu=0.35).uncertain == ()  # a number makes it exact again
    listed = RotorProblem(mu="0.5,0.3,0.4")
    assert dict(listed.uncertain) == {"mu": Values((0.3, 0.4, 0.5))}
    stribeck = RotorProblem(friction="stribeck", delta="1:3")
    assert stribeck.delta == pytest.approx(2.0)
    assert stribeck.as_dict()["uncertain"] == "delta=1:3"
    assert "uncertain" not in RotorProblem().as_dict()


@pytest.mark.parametrize(
    "argv",
    [
        ["--mu", "0.5:0.3", "--robust", "worst"],
        ["--mu", ",", "--robust", "mean"],
        ["--mu", "-0.1:0.3", "--robust", "worst"],
        ["--delta", "1:2", "--robust", "worst"],
        ["--mu", "0.3:0.5"],  # a range without --robust
    ],
)
def test_cli_bad_ranges_exit_2_without_traceback(argv, capsys):
    assert main(["ocp", *argv, "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert ("mu" in err) or ("delta" in err)


@pytest.mark.slow
def test_stribeck_sensitivity_to_delta_matches_central_differences():
    from ocp.sensitivity import with_sensitivities
    from ocp.sequence import solve_sequence

    problem = RotorProblem(friction="stribeck", delta=2.0)
    optimum = with_sensitivities(solve_sequence(problem, "+0-", mesh=MESH))
    assert optimum.converged and set(optimum.sensitivities) == {"mu", "beta", "delta"}
    step = 1e-3
    up, down = (
        solve_sequence(problem.replace(delta=2.0 + h), "+0-", mesh=MESH, start=optimum)
        for h in (step, -step)
    )
    assert up.modes == down.modes == optimum.modes
    difference = (up.objective - down.objective) / (2 * step)
    assert optimum.dXp_ddelta == pytest.approx(difference, rel=1e-4)


@pytest.mark.slow
def test_static_friction_sensitivity_to_mu_static_matches_central_differences():
    from ocp.sequence import solve_sequence

    problem = RotorProblem(friction="static", mu_static=0.6)
    optimum = solve_sequence(problem, "+0-", mesh=MESH)
    assert optimum.converged and "mu_static" in optimum.sensitivities
    step = 1e-3
    up, down = (
        solve_sequence(problem.replace(mu_static=0.6 + h), "+0-", mesh=MESH, start=optimum)
        for h in (step, -step)
    )
    assert up.modes == down.modes == optimum.modes
    difference = (up.objective - down.objective) / (2 * step)
    # abs: a static bound that is not active at the optimum gives a zero derivative.
    assert optimum.dXp_dmu_static == pytest.approx(difference, rel=1e-4, abs=1e-7)


@pytest.mark.slow
def test_sensitivities_match_central_differences_of_re_solves():
    from ocp.sensitivity import with_sensitivities
    from ocp.sequence import solve_sequence

    problem = RotorProblem()
    optimum = with_sensitivities(solve_sequence(problem, "+0-", mesh=MESH))
    assert optimum.converged
    sensitivities = optimum.sensitivities
    assert set(sensitivities) == {"mu", "beta"}
    step = 1e-3
    for name, value in (("mu", problem.mu), ("beta", problem.beta)):
        up = solve_sequence(
            problem.replace(**{name: value + step}), "+0-", mesh=MESH, start=optimum
        )
        down = solve_sequence(
            problem.replace(**{name: value - step}), "+0-", mesh=MESH, start=optimum
        )
        assert up.converged and down.converged
        assert up.modes == down.modes == optimum.modes
        difference = (up.objective - down.objective) / (2 * step)
        assert sensitivities[name] == pytest.approx(difference, rel=1e-4)
    assert optimum.dXp_dmu == sensitivities["mu"] and optimum.dXp_dbeta == sensitivities["beta"]
    assert np.isnan(optimum.dXp_ddelta)  # Coulomb friction has no delta
    summary = optimum.summary()
    assert summary["dXp_dmu"] == sensitivities["mu"] and "dXp_ddelta" not in summary


@pytest.mark.slow
def test_one_point_range_gives_the_nominal_optimum():
    from ocp.robust import RobustSettings, solve_robust
    from ocp.sequence import solve_sequence

    settings = RobustSettings(compare=False)
    nominal = solve_sequence(RotorProblem(mu=0.4), settings.modes, mesh=settings.mesh)
    for robust in ("worst", "mean"):
        result = solve_robust(RotorProblem(mu=(0.4, 0.4)), robust, settings=settings)
        assert result.converged, result.message
        assert len(result.scenarios) == 1 and len(result.check_Xp) == 1
        assert result.optimum.objective == pytest.approx(nominal.objective, rel=1e-9, abs=1e-9)
        assert result.scenario_Xp[0] == pytest.approx(nominal.objective, rel=1e-9, abs=1e-9)


@pytest.mark.slow
def test_robust_worst_case_is_not_below_the_nominal_programs():
    from ocp.robust import Program, RobustSettings, at, check_grid, curve, solve_robust

    problem = RotorProblem(mu=(0.3, 0.5))
    result = solve_robust(problem, "worst", settings=RobustSettings(compare=False))
    assert result.converged, result.message
    names, checks = check_grid(problem, 21)
    assert len(result.check_Xp) == len(checks) == 21 and names == ("mu",)
    assert result.check("mu") == pytest.approx(list(np.linspace(0.3, 0.5, 21)))
    nominal = curve([at(problem, v) for v in checks], Program.of(result.nominal))
    assert result.worst_case_Xp >= np.min(nominal) - 1e-12
    # The check grid's worst case is within 0.1 % of the scenarios' (the stopping rule).
    scenarios = curve([at(problem, v) for v in result.scenarios], Program.of(result.optimum))
    assert result.worst_case_Xp >= (1 - 1e-3) * np.min(scenarios)
    summary = result.summary()
    assert summary["Xp"] == summary["worst_case_Xp"] == result.worst_case_Xp
    assert summary["check_mu"] == result.check("mu") and len(summary["scenario_mu"]) >= 2


@pytest.mark.slow
def test_cli_robust_json_and_netcdf_hold_the_verified_curve(tmp_path, capsys):
    import json

    import xarray as xr

    out = tmp_path / "robust.nc"
    argv = ["ocp", "--mu", "0.35:0.45", "--robust", "worst", "--json", "--out", str(out)]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["robust"] == "worst" and data["status_name"] == "converged"
    assert data["Xp"] == data["worst_case_Xp"] == min(data["check_Xp"])
    assert len(data["check_mu"]) == len(data["check_Xp"]) == len(data["regret"]) == 21
    assert data["worst_case_mu"] in data["check_mu"] and data["scenario_mu"][0] == 0.35
    # Compared over the same grid: the robust worst case is the best of the three.
    assert data["worst_case_Xp"] >= data["nominal_worst_case_Xp"] - 1e-12
    assert data["worst_case_Xp"] > data["constant_speed_worst_case_Xp"]
    assert data["nominal_dXp_dmu"] > 0  # the nominal optimum's sensitivity
    # Regret against each point's own optimum (its nominal sequence, warm-started).
    regret = np.array(data["own_optimum_Xp"]) - np.array(data["check_Xp"])
    assert data["regret"] == pytest.approx(list(regret), abs=1e-15)
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        for name in ("knot", "u_interval", "tau", "w", "alpha", "check_mu", "check_Xp"):
            assert name in ds.variables
        assert list(ds["check_Xp"].values) == pytest.approx(data["check_Xp"])
        assert ds.attrs["Xp"] == pytest.approx(data["worst_case_Xp"])
        assert ds.attrs["uncertain"] == "mu=0.35:0.45" and "version" in ds.attrs
