"""Starting the command line is cheap: it imports only what a command uses; --quiet, --version."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numba", "llvmlite", "dask", "distributed", "xarray", "sympy", "casadi", "matplotlib")

_PROBE = """
import contextlib, io, json, sys
from capsule.cli import main
stdout = io.StringIO()
try:
    with contextlib.redirect_stdout(stdout):
        status = main(sys.argv[1:])
except SystemExit as stop:
    status = stop.code
print(json.dumps({"status": status, "stdout": stdout.getvalue(),
                  "modules": sorted({m.split(".")[0] for m in sys.modules}),
                  "submodules": sorted(sys.modules)}))
"""


def _probe(*argv: str, cwd: Path = ROOT) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, *argv],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=300,
        check=True,
    )
    return json.loads(done.stdout.splitlines()[-1])


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv",
    [
        ("--help",),
        ("limits", "--mu", "0.4", "--beta", "0.3", "--omega", "1.7", "--json"),
        ("simulate", "--omega", "1.3", "--json"),
    ],
    ids=["help", "limits", "simulate"],
)
def test_light_commands_import_no_heavy_library(argv: tuple[str, ...]) -> None:
    probe = _probe(*argv)
    assert probe["status"] == 0
    loaded = sorted(set(HEAVY) & set(probe["modules"]))
    assert loaded == [], f"capsule {argv[0]} imported {loaded}"
    if argv[0] != "--help":
        assert "Vp" in probe["stdout"] or "omega1" in probe["stdout"]
        json.loads(probe["stdout"])  # --json: nothing but the JSON on stdout
    if argv[0] == "limits":
        assert "scipy" not in probe["modules"]
    if argv[0] == "simulate":  # Coulomb at constant speed: closed-form arcs, no integrator
        assert "scipy.integrate" not in probe["submodules"]
        assert "scipy.optimize" not in probe["submodules"]  # roots: capsule.solvers.roots


@pytest.mark.slow
def test_local_sweep_imports_neither_xarray_nor_dask(tmp_path) -> None:
    """One process, no cluster: the NetCDF file is written without xarray, Dask or SciPy's
    integrators; what the sweep loads is numba (the kernels) and h5netcdf (the file)."""
    out = tmp_path / "map.nc"
    grid = ("--mu", "0.2:0.4:0.2", "--beta", "0.3", "--omega", "1.0:1.5:0.5")
    probe = _probe("--quiet", "sweep", *grid, "--json", "--out", str(out), cwd=tmp_path)
    assert probe["status"] == 0 and json.loads(probe["stdout"])["points"] == 4
    assert out.exists()
    loaded = set(probe["modules"])
    assert not {"xarray", "dask", "distributed", "pandas", "sympy", "casadi"} & loaded
    assert {"numba", "h5netcdf"} <= loaded


def test_version_flag_prints_the_package_version(capsys) -> None:
    import capsule
    from capsule.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"capsule {capsule.__version__}"


def test_quiet_silences_progress_before_or_after_the_subcommand(monkeypatch, capsys) -> None:
    import capsule.limits
    from capsule import progress
    from capsule.cli import main

    seen = []

    def limits_with_progress(mu, beta, omega=None):
        seen.append(progress.is_quiet())
        progress.step("working on the limits")
        return {"omega1": 1.0}

    monkeypatch.setattr(capsule.limits, "characteristic_limits", limits_with_progress)
    monkeypatch.setattr(progress, "_quiet", False)
    base = ["limits", "--mu", "0.4", "--beta", "0.3", "--json"]
    for argv in (["--quiet", *base], [*base, "--quiet"], ["-q", *base]):
        assert main(argv) == 0
        captured = capsys.readouterr()
        assert captured.err == "", argv
        assert json.loads(captured.out) == {"omega1": 1.0}
    assert main(base) == 0
    captured = capsys.readouterr()
    assert captured.err == "capsule: working on the limits\n"
    assert json.loads(captured.out) == {"omega1": 1.0}
    assert seen == [True, True, True, False]
    assert progress.is_quiet() is False  # restored after each quiet call


@pytest.mark.slow
def test_quiet_reaches_spawned_worker_processes(monkeypatch) -> None:
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    from capsule import progress

    monkeypatch.delenv("CAPSULE_QUIET", raising=False)
    monkeypatch.setattr(progress, "_quiet", False)
    try:
        progress.set_quiet(True)
        spawn = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=1, mp_context=spawn) as pool:
            assert pool.submit(progress.is_quiet).result() is True
    finally:
        progress.set_quiet(False)
    assert "CAPSULE_QUIET" not in os.environ


@pytest.mark.slow
@pytest.mark.parametrize(
    ("argv", "lines"),
    [
        (["simulate", "--k", "2"], [f"simulate: {j}/3 periods" for j in (1, 2, 3)]),
        (
            ["simulate", "--k", "1", "--solver", "smoothed"],
            ["simulate: 1/2 periods", "simulate: 2/2 periods"],
        ),
        (["design", "--k", "1"], ["design: 1/2 periods", "design: 2/2 periods"]),
    ],
    ids=["exact", "smoothed", "design"],
)
def test_long_runs_report_progress_that_quiet_silences(monkeypatch, capsys, argv, lines) -> None:
    """A simulation prints how many periods are done every LINE_INTERVAL_S seconds (here
    0: after every period) on stderr; stdout keeps nothing but the JSON; --quiet and a
    library call print nothing."""
    from capsule import Parameters, progress, simulate
    from capsule.cli import main

    monkeypatch.setattr(progress, "LINE_INTERVAL_S", 0.0)
    monkeypatch.setattr(progress, "_quiet", False)
    assert main([*argv, "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [f"capsule: {line}" for line in lines]
    loud = json.loads(captured.out)
    assert main(["--quiet", *argv, "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and json.loads(captured.out)["Xp"] == loud["Xp"]
    simulate(Parameters(), k=2)
    assert capsys.readouterr().err == ""


@pytest.mark.slow
def test_continuation_reports_its_points(monkeypatch, capsys) -> None:
    from capsule import progress
    from capsule.cli import main

    monkeypatch.setattr(progress, "LINE_INTERVAL_S", 0.0)
    monkeypatch.setattr(progress, "_quiet", False)
    argv = ["continue", "--param", "omega", "--from", "1.0", "--to", "1.1", "--points", "2"]
    assert main([*argv, "--json"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["success"] is True
    err = captured.err.splitlines()
    assert err[0] == "capsule: continue: omega from 1 to 1.1"
    assert err[1:3] == [
        "capsule: continue: 1 points, omega = 1",
        "capsule: continue: 2 points, omega = 1.05",
    ]
    assert err[-1].startswith("capsule: continue: 3 points")
    assert main(["-q", *argv, "--json"]) == 0
    assert capsys.readouterr().err == ""


@pytest.mark.slow
def test_sweep_without_a_terminal_reports_points_done(monkeypatch, capsys, tmp_path) -> None:
    """stderr is not a terminal here, so no bar: lines of the points done instead."""
    from capsule import progress
    from capsule.cli import main

    monkeypatch.setattr(progress, "LINE_INTERVAL_S", 0.0)
    monkeypatch.setattr(progress, "_quiet", False)
    grid = ["--mu", "0.2:0.4:0.2", "--beta", "0.3", "--omega", "1.0:1.5:0.5", "--chunk-size", "2"]
    argv = ["sweep", *grid, "--json", "--out", str(tmp_path / "map.nc")]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["points"] == 4
    err = [line for line in captured.err.splitlines() if "compil" not in line]
    assert err[0].startswith("capsule: sweep: 4 points in 2 chunks")
    assert err[1:] == ["capsule: sweep: 2/4 points", "capsule: sweep: 4/4 points"]
    for silent in (["--quiet", *argv], [*argv, "--no-progress"]):
        assert main(silent) == 0
        assert capsys.readouterr().err == ""
