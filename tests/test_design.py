"""SI design mode (capsule.design, capsule design): SI in, SI out, the groups shown."""

from __future__ import annotations

import json
import math

import pytest

from capsule.cli import main
from capsule.design import RobotDesign
from capsule.parameters import ParameterError


def test_design_command_reports_si_figures_consistent_with_the_dimensionless_run(capsys):
    assert main(["design", "--rpm", "114", "--k", "5", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    si, groups = data["si"], data["groups"]
    design = RobotDesign()
    assert groups["beta"] == pytest.approx(0.3)
    assert groups["Omega"] == pytest.approx(114 * 2 * math.pi / 60 / math.sqrt(9.81 / 0.2))
    # m/s = Vp r omega0; W = E (M + 2m) g r / period in seconds; J/m = E (M+2m) g r / (Xp r).
    assert si["mean_velocity_m_s"] == pytest.approx(data["Vp"] * 0.2 * design.omega0)
    energy = data["electrical_energy_per_period"] * 1.6 * 9.81 * 0.2
    assert si["mean_electrical_power_w"] == pytest.approx(energy / si["period_s"])
    assert si["energy_per_distance_j_m"] == pytest.approx(energy / (data["Xp"] * 0.2))
    assert si["period_s"] == pytest.approx(60 / 114)
    assert si["peak_current_a"] < si["current_limit_a"]
    assert si["peak_voltage_v"] < si["voltage_limit_v"]
    assert data["energy_balance_residual"] < 1e-6


@pytest.mark.parametrize(
    ("argv", "words"),
    [(["--box-mass", "-1"], "--box-mass"), (["--gear-ratio", "0"], "gear_ratio")],
)
def test_design_bad_input_exits_2(capsys, argv, words):
    assert main(["design", *argv]) == 2
    assert words in capsys.readouterr().err


def test_design_validation():
    with pytest.raises(ParameterError, match="radius_m"):
        RobotDesign(radius_m=0.0)
