"""``capsule derive`` and ``capsule limits`` from the command line."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from capsule.cli import main


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "capsule", *args], capture_output=True, text=True, check=False
    )


def test_limits_json_basic_dataset(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["limits", "--mu", "0.4", "--beta", "0.3", "--omega", "1.7", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    # Closed forms of Eqs. (11)-(12), evaluated independently here.
    s2 = math.sqrt(2)
    assert data["omega1"] == pytest.approx(math.sqrt(0.4 * 1.6 / (s2 * 1.4 * 0.3)), rel=1e-13)
    assert data["omega2"] == pytest.approx(math.sqrt(0.4 * 1.6 / (s2 * 0.6 * 0.3)), rel=1e-13)
    assert data["omega_max"] == pytest.approx(math.sqrt(1.6 / (s2 * 0.3)), rel=1e-13)
    assert data["beta2"] == pytest.approx(0.4 / (1.7**2 * s2 * 0.6 - 0.8), rel=1e-13)
    assert data["beta_max"] == pytest.approx(1 / (1.7**2 * s2 - 2), rel=1e-13)
    assert round(data["beta2"], 2) == 0.24 and round(data["beta_max"], 2) == 0.48


def test_limits_without_solution_are_null_with_reason(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["limits", "--mu", "1.2", "--beta", "0.3", "--omega", "0.9", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["omega2"] is None and "mu >= 1" in data["omega2_reason"]
    assert data["beta_max"] is None and "lift-off" in data["beta_max_reason"]
    assert data["beta2"] is None and data["beta2_reason"]


@pytest.mark.parametrize("mu", ["1", "1.0"])
def test_limits_at_unit_friction_is_null_not_a_crash(
    mu: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """mu = 1 is the edge of the paper's grid (Table 2): Omega2 -> infinity (Eq. 11)."""
    assert main(["limits", "--mu", mu, "--beta", "0.3", "--omega", "1.7", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["omega2"] is None and "mu >= 1" in data["omega2_reason"]
    assert data["beta2"] is None
    assert data["omega1"] == pytest.approx(math.sqrt(1.6 / (math.sqrt(2) * 2 * 0.3)), rel=1e-13)


def test_frictionless_limits_are_zero(capsys: pytest.CaptureFixture[str]) -> None:
    """mu = 0: any speed moves the box and slips it backward (Eq. 11 gives 0)."""
    assert main(["limits", "--mu", "0", "--beta", "0.3", "--omega", "1.7", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["omega1"] == data["omega2"] == data["beta1"] == data["beta2"] == 0.0
    assert data["omega_max"] == pytest.approx(math.sqrt(1.6 / (math.sqrt(2) * 0.3)), rel=1e-13)


def test_limits_without_omega_has_only_speeds(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["limits", "--mu", "0.4", "--beta", "0.3", "--json"]) == 0
    assert set(json.loads(capsys.readouterr().out)) == {"omega1", "omega2", "omega_max"}


def test_bad_input_exits_nonzero_with_one_line() -> None:
    result = run_cli("limits", "--mu", "-0.5", "--beta", "0.3")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "mu" in lines[0] and "0.0 <= mu" in lines[0]
    assert "Traceback" not in result.stderr


@pytest.mark.slow
def test_derive_is_deterministic_and_passes(tmp_path: Path) -> None:
    first, second = tmp_path / "a", tmp_path / "b"
    result = run_cli("derive", "--out", str(first))
    assert result.returncode == 0, result.stderr
    assert "FAIL" not in result.stdout and result.stdout.count("pass") >= 16
    assert run_cli("derive", "--out", str(second)).returncode == 0
    for name in ("equations.tex", "derivation.json"):
        assert (first / name).read_bytes() == (second / name).read_bytes()
    data = json.loads((first / "derivation.json").read_text())
    assert {"limit_omega1", "propelling_force", "normal_reaction"} <= set(data["equations"])
    assert all(c["passed"] for c in data["checks"])
