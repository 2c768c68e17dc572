"""``capsule simulate``: JSON output, batch JSON lines, plots, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from capsule.cli import main


def run(capsys, *argv):
    code = main(["simulate", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_defaults_are_the_basic_dataset(capsys):
    code, out, _ = run(capsys, "--json")
    assert code == 0
    data = json.loads(out)
    for key in ("Xp", "Vp", "tau_p", "regime", "steady", "min_normal_reaction"):
        assert key in data
    assert data["parameters"]["omega"] == 1.7 and data["solver"] == "exact"
    assert data["Xp"] == pytest.approx(0.7559074, abs=1e-6)
    assert data["provenance"]["version"]


@pytest.mark.slow
def test_flags_reach_the_simulation(capsys):
    code, out, _ = run(
        capsys, "--omega", "1.3", "--solver", "smoothed", "--eta", "1e4", "--k", "2", "--json"
    )
    data = json.loads(out)
    assert code == 0 and round(data["Xp"], 3) == 0.242 and data["k"] == 2  # Table 1
    code, out, _ = run(capsys, "--friction", "stribeck", "--json")
    assert json.loads(out)["parameters"]["delta"] == 2.0  # the CLI's Stribeck default


def test_lift_off_prints_null(capsys):
    code, out, _ = run(capsys, "--omega", "2.3", "--json")
    assert code == 0
    assert "NaN" not in out
    data = json.loads(out)
    assert data["Xp"] is None and data["Vp"] is None and data["regime"] == "lift_off"


@pytest.mark.parametrize(
    "argv",
    [
        ["--mu", "-1"],
        ["--delta", "1"],
        ["--k", "-1"],
        ["--omega", "0"],
        ["--batch", "/nonexistent"],
    ],
)
def test_errors_exit_2_with_one_line(capsys, argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and "error" in err


@pytest.mark.slow
def test_batch_one_result_per_line_in_order(capsys, tmp_path):
    lines = [
        '{"omega": 1.3, "k": 2}',
        "not json",
        '{"omega": 2.5}',
        '{"mu": -0.1}',
        '{"bogus": 1}',
        "",
        '{"friction": "stribeck", "solver": "smoothed", "k": 1}',
    ]
    path = tmp_path / "cases.jsonl"
    path.write_text("\n".join(lines) + "\n")
    code, out, err = run(capsys, "--batch", str(path), "--json")
    results = [json.loads(line) for line in out.splitlines()]
    assert [r["line"] for r in results] == list(range(1, 8))
    assert code == 1  # some lines failed
    assert results[0]["Xp"] == pytest.approx(0.2379666, abs=1e-6)
    assert "line 2" in results[1]["error"]
    assert results[2]["regime"] == "lift_off" and results[2]["Xp"] is None
    assert "mu" in results[3]["error"]
    assert "bogus" in results[4]["error"]
    assert "line 6" in results[5]["error"]
    assert results[6]["parameters"]["delta"] == 2.0 and results[6]["solver"] == "smoothed"
    assert "7/7" in err  # progress on stderr


def test_batch_all_good_exits_0(capsys, tmp_path):
    path = tmp_path / "ok.jsonl"
    path.write_text('{"omega": 1.3}\n{"omega": 1.7, "beta": 0.24}\n')
    code, out, _ = run(capsys, "--batch", str(path), "--json")
    assert code == 0 and len(out.splitlines()) == 2


@pytest.mark.slow
def test_plot_writes_a_pdf(capsys, tmp_path):
    target = tmp_path / "history.pdf"
    code, _, _ = run(capsys, "--omega", "1.3", "--plot", str(target))
    assert code == 0
    assert target.read_bytes().startswith(b"%PDF")


@pytest.mark.slow
def test_entry_point_runs_as_a_process():
    proc = subprocess.run(
        [sys.executable, "-m", "capsule", "simulate", "--omega", "0.9", "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["regime"] == "rest"
