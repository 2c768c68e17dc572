"""One vocabulary: one name per quantity in the public API and on the command line,
``Parameters`` accepted by the OCP and the sweeps, one status convention on every result
and every ``--json`` output."""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import inspect
import json
import math

import numpy as np
import pytest

from capsule import KernelOptions, Parameters, sweep_dataset
from capsule.cli import build_parser, main
from capsule.parameters import ParameterError
from capsule.results import REGIME_CODES, Regime, SimulationStatus
from capsule.sweep import SweepSpec, point_status, status_summary
from ocp import RotorProblem, solve
from ocp.problem import as_problem

# Synonyms that once named the rotor speed Omega (now ``omega``) or the Stribeck decay
# (now ``delta``); ``w`` is the instantaneous rotor speed alpha'.
FORBIDDEN = ("mean_speed", "speed", "omega_bar", "stribeck_decay", "decay")
FORBIDDEN_FLAGS = ("--mean-speed", "--speed", "--omega-bar", "--decay")


def public_names() -> list[tuple[str, str]]:
    """``(where, name)`` of every parameter, field and option a user types."""
    found: list[tuple[str, str]] = []
    for package in ("capsule", "ocp"):
        module = importlib.import_module(package)
        for name in module.__all__:
            obj = getattr(module, name)
            targets = [obj]
            if inspect.isclass(obj):
                targets = [obj.__init__] + [
                    getattr(obj, m)
                    for m, value in vars(obj).items()
                    if not m.startswith("_") and isinstance(value, classmethod | staticmethod)
                ]
                if dataclasses.is_dataclass(obj):
                    found += [(f"{package}.{name}", f.name) for f in dataclasses.fields(obj)]
            for target in targets:
                if callable(target):
                    try:
                        signature = inspect.signature(target)
                    except (TypeError, ValueError):
                        continue
                    found += [(f"{package}.{name}", p) for p in signature.parameters]
    return found


def command_flags() -> dict[str, set[str]]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {
        command: {flag for action in p._actions for flag in action.option_strings}
        for command, p in sub.choices.items()
    }


def test_public_signatures_use_one_name_per_quantity():
    names = public_names()
    assert ("ocp.RotorProblem", "omega") in names and ("capsule.Parameters", "omega") in names
    bad = [(where, name) for where, name in names if name.lower() in FORBIDDEN]
    assert not bad, f"synonyms in the public API: {bad}"


def test_command_line_flags_use_one_name_per_quantity():
    flags = command_flags()
    for command in ("simulate", "ocp", "pareto", "continue"):
        assert "--omega" in flags[command], command
    bad = [(c, f) for c, fs in flags.items() for f in fs if f in FORBIDDEN_FLAGS]
    assert not bad, f"synonym flags: {bad}"


def test_rotor_problem_from_parameters_takes_the_physics():
    params = Parameters(mu=0.3, beta=0.25, omega=1.5, friction="stribeck", delta=2.0, eta=500.0)
    problem = RotorProblem.from_parameters(params, w_max=2.5, u_max=4.0)
    for name in ("mu", "beta", "omega", "delta", "eta"):
        assert getattr(problem, name) == getattr(params, name), name
    assert problem.friction == params.friction and problem.model == params.model
    assert (problem.w_max, problem.u_max) == (2.5, 4.0)
    assert problem.alpha0 is None  # a periodic optimum's phase stays free
    # A field given beside the Parameters wins; a Model gives everything but omega.
    assert RotorProblem.from_parameters(params, omega=1.2).omega == 1.2
    from_model = RotorProblem.from_parameters(params.model, omega=1.5)
    assert from_model.model == problem.model and from_model.mu == 0.3
    static = RotorProblem.from_parameters(Parameters(friction="static", mu_static=0.6))
    assert static.model.friction_parameters["mu_static"] == 0.6
    assert as_problem(problem) is problem
    assert as_problem(params, w_max=2.5, u_max=4.0) == problem
    with pytest.raises(ParameterError, match="speed is not a field of RotorProblem"):
        RotorProblem.from_parameters(params, speed=1.0)
    with pytest.raises(ParameterError, match=r"physics must be a capsule\.Parameters"):
        RotorProblem.from_parameters({"mu": 0.3})


def test_solve_accepts_parameters():
    # omega above w_max is infeasible before any NLP is built: the problem solved must
    # be the one the Parameters describe.
    result = solve(Parameters(mu=0.3, omega=2.5), w_max=2.0)
    assert str(result.status) == "infeasible" and not result.success
    assert result.problem.omega == 2.5 and result.problem.mu == 0.3
    assert result.problem.w_max == 2.0


def test_family_accepts_parameters():
    from ocp import solve_family

    results = solve_family(Parameters(mu=0.3, omega=2.5), "w_max", [2.0, 2.2])
    assert [r.problem.w_max for r in results] == [2.0, 2.2]
    assert all(r.problem.omega == 2.5 and r.problem.mu == 0.3 for r in results)
    assert all(str(r.status) == "infeasible" for r in results)  # omega above w_max


def test_sweep_from_parameters_is_the_same_sweep():
    params = Parameters(mu=0.4, friction="stribeck", delta=1.5, alpha0=0.3)
    by_parameters = sweep_dataset(params, beta=[0.1, 0.3], omega="1:2.2:0.4")
    spec = SweepSpec(
        axes={"mu": [0.4], "beta": [0.1, 0.3], "omega": [1.0, 1.4, 1.8, 2.2]},
        options=KernelOptions(friction="stribeck"),
        law_values={"delta": 1.5},
        alpha0=0.3,
    )
    import xarray as xr

    xr.testing.assert_identical(by_parameters, sweep_dataset(spec))
    with pytest.raises(ParameterError, match="unknown sweep axis 'speed'"):
        SweepSpec.from_parameters(params, speed=[1.0])
    with pytest.raises(ParameterError, match="not with a SweepSpec"):
        sweep_dataset(spec, omega=[1.0])
    with pytest.raises(ParameterError, match="spec must be a SweepSpec or a capsule"):
        sweep_dataset({"mu": 0.4})


def test_run_sweep_accepts_parameters(tmp_path):
    from capsule import open_sweep, run_sweep

    ds = run_sweep(Parameters(mu=0.4), tmp_path / "map.nc", omega=[1.3, 2.2], progress=False)
    assert ds.status.values.ravel().tolist() == [0, 1]
    import xarray as xr

    xr.testing.assert_identical(open_sweep(tmp_path / "map.nc"), ds)


def test_sweep_status_follows_the_regimes():
    ds = sweep_dataset(Parameters(mu=0.4), beta=[0.1, 0.3, 0.5], omega="0.8:2.4:0.4")
    lift = ds.regime.values == REGIME_CODES[Regime.LIFT_OFF]
    assert lift.any() and (~lift).any()
    assert np.array_equal(ds.status.values == int(SimulationStatus.LIFT_OFF), lift)
    assert np.all(ds.status.values[~lift] == 0)
    assert np.array_equal(ds.merit_valid.values, ~lift)
    assert np.all(np.isnan(ds.Xp.values[lift]))
    flags = dict(
        zip(
            ds.status.attrs["flag_values"].tolist(),
            ds.status.attrs["flag_meanings"].split(),
            strict=True,
        )
    )
    assert flags == {0: "success", 1: "lift_off", -1: "failed"}
    assert ds.attrs["success"] == 1 and ds.attrs["status"] == 0
    counts = {r.value: int(np.sum(ds.regime.values == c)) for r, c in REGIME_CODES.items()}
    expected = ", ".join(f"{n} {name}" for name, n in counts.items() if n)
    assert ds.attrs["message"] == f"{ds.Xp.size} points: {expected}"
    assert "failed" not in ds.data_vars  # the status says it


def test_failed_points_make_the_sweep_unsuccessful():
    # A failed point (regime -1 or the kernel's failed flag) is status -1 and makes the
    # whole sweep unsuccessful; lift-off alone does not.
    lift = REGIME_CODES[Regime.LIFT_OFF]
    regime = np.array([0, 1, lift, -1, 2], dtype=np.int8)
    failed = np.array([False, False, False, True, True])
    assert point_status(regime, failed).tolist() == [0, 0, 1, -1, -1]
    summary = status_summary(regime, failed)
    assert summary["success"] == 0 and summary["status"] == -1
    assert summary["message"] == "5 points: 1 rest, 1 forward, 1 lift_off, 2 failed"
    assert status_summary(regime[:3])["success"] == 1


FOUR_KEYS = {"success", "status", "message", "merit_valid"}


def test_simulate_json_has_the_four_keys(capsys):
    assert main(["--quiet", "simulate", "--omega", "2.2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert FOUR_KEYS <= set(data)
    assert data["success"] is True and data["status"] == 1 and data["merit_valid"] is False


def test_sweep_json_has_the_four_keys(tmp_path, capsys):
    out = tmp_path / "map.nc"
    argv = ["--quiet", "sweep", "--mu", "0.4", "--beta", "0.3", "--omega", "1.3:2.5:0.6"]
    assert main([*argv, "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert FOUR_KEYS <= set(data)
    assert data["success"] is True and data["status"] == 0
    assert data["merit_valid"] is False and data["merit_valid_points"] == 2  # 2.2 lifts off
    from capsule import open_sweep

    ds = open_sweep(out)
    assert (
        ds.attrs["message"]
        == data["message"]
        == "3 points: 1 forward, 1 forward_backward, 1 lift_off"
    )
    assert ds.status.values.ravel().tolist() == [0, 0, 1]


def test_ocp_json_has_the_four_keys(capsys):
    assert main(["--quiet", "ocp", "--omega", "2.5", "--w-max", "2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert FOUR_KEYS <= set(data)
    assert data["success"] is False and data["merit_valid"] is False
    assert data["status"] == 2 and type(data["status"]) is int  # ocp.Status.INFEASIBLE
    assert data["status_name"] == "infeasible" and "status_code" not in data


def test_continue_json_has_the_four_keys(capsys):
    argv = ["--quiet", "continue", "--param", "omega", "--from", "1.6", "--to", "2.2"]
    assert main([*argv, "--points", "4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert FOUR_KEYS <= set(data)
    # Omegamax = 1.94 at mu 0.4, beta 0.3 (Eq. 12): the branch ends at lift-off.
    assert data["status"] == 1 and data["success"] is True
    assert data["message"].startswith("lift-off") and data["message"] == data["end"]
    assert data["merit_valid"] is all(math.isfinite(x) for x in data["branch"]["Xp"])


def test_result_files_use_one_name_per_quantity():
    # The keys a result file or a JSON output records for the physics.
    from capsule import simulate

    keys = set(RotorProblem().as_dict()) | set(Parameters().as_dict())
    keys |= set(simulate(Parameters(), record=False).attributes())
    ds = sweep_dataset(Parameters(), omega=[1.7])
    keys |= set(ds.attrs) | set(ds.variables)
    assert {"omega", "delta"} <= keys
    bad = sorted(
        k
        for k in keys
        if any(f in k.lower() for f in ("mean_speed", "omega_bar", "decay"))
        or "speed" in k.lower().split("_")
    )
    assert not bad, f"synonyms in result files: {bad}"
