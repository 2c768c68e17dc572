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
                  "modules": sorted(m.split(".")[0] for m in sys.modules)}))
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
