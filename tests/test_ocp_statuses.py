"""Every way a solve can fail is a status with a reason, and then no figure of merit;
bad options are one-line errors naming the parameter and the allowed range."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from capsule.cli import main
from capsule.parameters import ParameterError
from ocp.problem import RotorProblem
from ocp.result import Status, Verification
from ocp.solver import SolverOptions, solve

SMALL = {"intervals": 40, "mode_sequences": ("+0-0",), "refine": 1, "grow": 0}
FIGURES = ("Xp", "Vp", "objective", "gain_over_constant_speed")


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"intervals": 8.7}, "intervals"),
        ({"intervals": 5000}, "intervals"),
        ({"intervals": True}, "intervals"),
        ({"time_limit_s": -1.0}, "time_limit_s"),
        ({"time_limit_s": math.nan}, "time_limit_s"),
        ({"tol": math.nan}, "tol"),
        ({"tol": 0.0}, "tol"),
        ({"workers": 0}, "workers"),
        ({"ipopt_options": {"ipopt.max_wall_time": 15.0}}, "max_wall_time"),
    ],
)
def test_solver_options_reject_bad_values(changes, name):
    with pytest.raises(ParameterError, match=name):
        SolverOptions(**changes)


def test_large_mesh_needs_the_override():
    assert SolverOptions(intervals=5000, allow_large_mesh=True).intervals == 5000
    assert SolverOptions(intervals=8.0).intervals == 8


@pytest.mark.slow
def test_cli_limits_intervals_and_checks_out_before_solving(tmp_path, capsys):
    assert main(["ocp", "--intervals", "5000", "--json"]) == 2
    assert "1000" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("x")
    start = time.perf_counter()
    assert main(["ocp", "--json", "--out", str(blocker / "sub" / "opt.nc")]) == 2
    assert time.perf_counter() - start < 5.0  # refused before any solve
    assert "--out" in capsys.readouterr().err
    # A missing parent folder is created, and the file is written whole.
    out = tmp_path / "new" / "deeper" / "opt.nc"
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
            "+0-0",
            "--json",
            "--out",
            str(out),
        ]
    )
    assert code == 0 and out.exists() and out.with_suffix(".png").exists()
    assert not list(out.parent.glob("*.partial"))


@pytest.mark.slow
def test_eight_intervals_is_an_honest_result():
    result = solve(RotorProblem(w_max=2.0, u_max=3.0), SolverOptions(intervals=8))
    summary = result.summary()
    assert result.status.value in {s.value for s in Status}
    assert result.message
    if result.status is Status.CONVERGED:
        assert result.verification.passed and summary["Xp"] == result.Xp
    else:
        assert all(summary[key] is None for key in FIGURES)


@pytest.mark.slow
def test_not_converged_has_no_figures_of_merit():
    # One IPOPT iteration: nothing converges; the last iterate is kept, labelled.
    options = SolverOptions(**SMALL, max_iter=1, screen_max_iter=1)
    result = solve(RotorProblem(w_max=2.0, u_max=3.0), options)
    summary = result.summary()
    assert result.status is Status.NOT_CONVERGED
    assert all(summary[key] is None for key in FIGURES)
    assert summary["last_iterate"]["label"].startswith("last iterate")
    assert all(c.status == "not_converged" for c in result.candidates)


@pytest.mark.slow
def test_smoothed_solve_that_fails_reports_no_figures(monkeypatch):
    # The smoothed polish stopped after two iterations cannot converge: its last
    # iterate (once Xp = 9.3e9 with N < 0) is not reported as a result.
    import ocp.pipeline as solve_module

    real = solve_module.smoothed_polish

    def capped_polish(problem, exact_result, options, stages, fixed_control=None):
        capped = SolverOptions(**{**options.__dict__, "max_iter": 2})
        return real(problem, exact_result, capped, stages, fixed_control)

    monkeypatch.setattr(solve_module, "smoothed_polish", capped_polish)
    options = SolverOptions(**SMALL, formulation="smoothed")
    result = solve(RotorProblem(w_max=2.0, u_max=3.0), options)
    assert result.status is Status.NOT_CONVERGED
    assert "last iterate" in result.message
    assert result.summary()["Xp"] is None


@pytest.mark.slow
def test_verification_failure_is_a_status(monkeypatch):
    import ocp.verify

    def always_fails(result, periods=400):
        return Verification(
            False,
            result.Xp,
            result.Xp,
            0.5 * result.Xp,
            0.0,
            0.5,
            0.0,
            0.1,
            10,
            "stick_slip",
            "not reached from rest: settles on half the Xp",
            0.005,
        )

    monkeypatch.setattr(ocp.verify, "verify", always_fails)
    result = solve(RotorProblem(w_max=2.0, u_max=3.0), SolverOptions(**SMALL))
    assert result.status is Status.VERIFICATION_FAILED
    assert "not reached from rest" in result.message
    assert result.summary()["Xp"] is None
    rejected = [c for c in result.candidates if c.status == "rejected"]
    assert rejected and all("not reached" in c.reason for c in rejected)


@pytest.mark.slow
def test_time_limit_aborts_without_a_result():
    result = solve(RotorProblem(w_max=2.0, u_max=3.0), SolverOptions(time_limit_s=1e-3))
    assert result.status is Status.TIME_LIMIT
    assert "time_limit_s" in result.message and math.isnan(result.Xp)


@pytest.mark.slow
@pytest.mark.parametrize(
    "stage",
    [
        "screening",  # the signal arrives while the worker processes are being forked
        "refining",  # the workers hold large half-sent tasks (a killed worker must not hang us)
    ],
)
def test_ctrl_c_exits_130_without_figures(tmp_path, stage):
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    env.pop("CAPSULE_QUIET", None)
    process = subprocess.Popen(
        [
            sys.executable,
            "-c",
            # A suite started as a background job inherits SIGINT ignored, and Python
            # then installs no KeyboardInterrupt handler: restore the interactive one.
            "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler);"
            " from capsule.cli import main; sys.exit(main(sys.argv[1:]))",
            "ocp",
            "--json",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        cwd=tmp_path,
    )
    try:
        seen = b""
        while stage.encode() not in seen:  # progress lines: the stage has started
            line = process.stderr.readline()
            assert line, seen.decode()[-500:]
            seen += line
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 130, (seen + err).decode()[-500:]
    assert b"interrupted" in err
    assert not out.strip() or json.loads(out).get("Xp") is None


@pytest.mark.slow
def test_registering_the_command_imports_no_solver():
    # `capsule --help` must stay fast: the ocp command's parser needs no heavy module.
    code = (
        "import sys, argparse, ocp.cli\n"
        "ocp.cli.register(argparse.ArgumentParser().add_subparsers())\n"
        "heavy = [m for m in ('casadi', 'numba', 'scipy', 'sympy') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, env=env, check=True)
    assert out.stdout.decode().strip() == ""
    from ocp.cli import MAX_INTERVALS as CLI_LIMIT
    from ocp.solver import MAX_INTERVALS

    assert CLI_LIMIT == MAX_INTERVALS
