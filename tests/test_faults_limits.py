"""Size guards: grids and period counts past a documented limit are refused before work."""

from __future__ import annotations

import json

import pytest

from capsule.cli import main
from capsule.parameters import PERIOD_LIMIT, ParameterError, Parameters
from capsule.simulation import simulate
from capsule.sweep import POINT_LIMIT, grid_from_strings


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


@pytest.mark.parametrize(
    ("axes", "name"),
    [
        (["--mu", "0:1:1e-9", "--beta", "0.3", "--omega", "1.7"], "mu"),  # 1e9 values on one axis
        (  # 10001 x 10000 x 30000 = 3e12 points, each axis small
            ["--mu", "0:1:1e-4", "--beta", "1e-4:1:1e-4", "--omega", "1e-4:3:1e-4"],
            "grid",
        ),
    ],
)
def test_a_grid_past_the_point_limit_is_refused(tmp_path, capsys, axes, name) -> None:
    out = tmp_path / "big.nc"
    assert main(["sweep", *axes, "--out", str(out)]) == 2
    err = _one_line_error(capsys)
    assert name in err and "--max-points" in err and f"{POINT_LIMIT}" in err
    assert not out.exists() and not (tmp_path / "big.nc.parts").exists()


def test_the_point_limit_can_be_raised_explicitly() -> None:
    axes = {"mu": "0.1:0.4:0.1", "beta": "0.3", "omega": "1:1.6:0.2"}  # 16 points
    with pytest.raises(ParameterError, match="max-points"):
        grid_from_strings(**axes, max_points=15)
    assert grid_from_strings(**axes, max_points=16).n_points == 16


def test_sweep_k_past_the_period_limit_is_refused(tmp_path, capsys) -> None:
    argv = ["sweep", "--mu", "0.4", "--beta", "0.3", "--omega", "1.7", "--k", "10000000"]
    assert main([*argv, "--out", str(tmp_path / "k.nc")]) == 2
    err = _one_line_error(capsys)
    assert "k" in err and "--max-periods" in err and f"{PERIOD_LIMIT}" in err


@pytest.mark.parametrize("k", ["10000000", str(10**29)])
def test_simulate_k_past_the_period_limit_is_refused(capsys, k) -> None:
    assert main(["simulate", "--k", k, "--json"]) == 2
    err = _one_line_error(capsys)
    assert "--max-periods" in err and f"{PERIOD_LIMIT}" in err


def test_the_period_limit_is_explicit_in_the_api() -> None:
    with pytest.raises(ParameterError, match="max_periods"):
        simulate(Parameters(), k=10**29)
    with pytest.raises(ParameterError, match="max_periods"):
        simulate(Parameters(), k=3, max_periods=3)
    assert simulate(Parameters(), k=3, max_periods=4).periods == 4


def test_a_batch_line_past_the_period_limit_is_its_own_error(tmp_path, capsys) -> None:
    batch = tmp_path / "cases.jsonl"
    batch.write_text('{"k": 100000000000000000000000000000}\n{"k": 1}\n')
    assert main(["simulate", "--batch", str(batch), "--json"]) == 1
    first, second = (json.loads(line) for line in capsys.readouterr().out.splitlines())
    assert "line 1" in first["error"] and "max" in first["error"]
    assert second["status"] == 0
