"""Second round of fault injection on the core: code stamps of sweep chunks, truncated
continuations, pickling of results, sweep folders and API values, design feasibility,
damaged kernel caches and concurrent first compilations."""

from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys
import textwrap
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import capsule
import capsule.provenance
from capsule import Parameters, simulate
from capsule.parameters import ParameterError
from capsule.sweep import grid_from_strings, parts_folder, run_sweep, sweep_dataset

ROOT = Path(capsule.__file__).resolve().parents[1]

# 4 x 1 x 4 = 16 points in 4 chunks of 4 (exact Coulomb: closed-form arcs, fast).
GRID = {"mu": "0.2:0.5:0.1", "beta": "0.3", "omega": "1:1.6:0.2"}
CHUNK = 4


@pytest.fixture(scope="module")
def spec():
    return grid_from_strings(**GRID, chunk_size=CHUNK)


@pytest.fixture(scope="module")
def reference(spec):
    return sweep_dataset(spec)


# --- a resumed sweep never mixes code ----------------------------------------------------

EDITED_CHUNK = """
def compute_chunk(spec, index):  # edited: other numbers, without the compiled kernels
    n = spec.chunk_length(index)
    out = {name: np.full(n, 7.0) for name in ("Xp", "Vp", "stick_fraction", "min_normal_reaction")}
    out.update(regime=np.zeros(n, np.int8), steady=np.zeros(n, bool), failed=np.zeros(n, bool))
    return out
"""


def _install(tmp_path: Path, name: str = "install", *, edited: bool = True) -> Path:
    """A copy of the package without ``.git`` (as a wheel or a tarball installs it), same
    version and derivation; ``edited``: its ``compute_chunk`` gives other numbers."""
    root = tmp_path / name
    for package in ("capsule", "derivation"):
        shutil.copytree(
            ROOT / package, root / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    if edited:
        sweep_py = root / "capsule" / "sweep.py"
        sweep_py.write_text(sweep_py.read_text() + EDITED_CHUNK)
    return root


def _source_hash_of(install: Path) -> str:
    probe = "from capsule.provenance import source_hash; print(source_hash())"
    env = {**os.environ, "PYTHONPATH": str(install)}
    return subprocess.run(
        [sys.executable, "-c", probe],
        env=env,
        cwd=install,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()


def test_chunks_of_edited_code_of_the_same_version_are_recomputed(
    spec, reference, tmp_path, monkeypatch, capsys
):
    install = _install(tmp_path)
    out = tmp_path / "cube.nc"
    script = textwrap.dedent(f"""
        from capsule.sweep import grid_from_strings, run_sweep
        spec = grid_from_strings(**{GRID!r}, chunk_size={CHUNK})
        run_sweep(spec, {str(out)!r}, progress=False, keep_parts=True)
    """)
    env = {**os.environ, "PYTHONPATH": str(install)}
    subprocess.run([sys.executable, "-c", script], env=env, check=True, cwd=tmp_path)
    out.unlink()
    for index in (2, 3):  # interrupted after chunks 0 and 1
        (parts_folder(out) / f"chunk-{index:06d}.npz").unlink()
    # This process: the same version without a known commit, as another install would be.
    monkeypatch.setattr(capsule.provenance, "git_commit", lambda path=None: "unknown")
    result = run_sweep(spec, out, progress=False)
    for name in ("Xp", "Vp", "regime", "stick_fraction"):
        np.testing.assert_array_equal(result[name].values, reference[name].values)
    err = capsys.readouterr().err
    assert "chunk-000000.npz" in err and "chunk-000001.npz" in err and "sources" in err


def test_the_source_hash_is_that_of_the_package_files(tmp_path) -> None:
    pristine = _install(tmp_path, "pristine", edited=False)
    edited = _install(tmp_path, "edited")
    assert _source_hash_of(edited) != _source_hash_of(pristine)
    (edited / "capsule" / "sweep.py").write_bytes((pristine / "capsule" / "sweep.py").read_bytes())
    assert _source_hash_of(edited) == _source_hash_of(pristine)
    (edited / "capsule" / "kernels" / "extra.py").write_text("# a new module\n")
    assert _source_hash_of(edited) != _source_hash_of(pristine)


# --- a truncated continuation is not a success -------------------------------------------


def test_a_branch_cut_before_its_end_is_a_failure_naming_the_limit() -> None:
    from capsule.continuation import continue_steady_state

    branch = continue_steady_state(Parameters(), "omega", 1.0, 1.2, max_points=5)
    assert not branch.success and int(branch.status) == -1 and not branch.merit_valid
    assert "max_points = 5" in branch.message and "before reaching omega = 1.2" in branch.message
    assert branch.as_dict()["success"] is False


@pytest.mark.parametrize("max_points", [1, 0, 10**7, 2.5, "100", True])
def test_max_points_is_range_checked(max_points) -> None:
    from capsule.continuation import continue_steady_state

    with pytest.raises(ParameterError, match=r"^max_points must be an integer from 2 to 1000000"):
        continue_steady_state(Parameters(), "omega", 1.0, 1.2, max_points=max_points)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--points", "50000"], "--points must be below --max-points 20000"),
        (["--points", "1000000000"], "--points must be an integer from 2 to 100000"),
        (["--points", "1"], "--points must be an integer from 2 to 100000"),
        (["--max-points", "1"], "--max-points must be an integer from 2 to 1000000"),
        (["--max-points", "10000000"], "--max-points must be an integer from 2 to 1000000"),
    ],
)
def test_continue_refuses_a_limit_it_would_hit_before_any_work(extra, message, capsys) -> None:
    from capsule.cli import main

    args = ["continue", "--param", "omega", "--from", "0.5", "--to", "2.5", "--json", *extra]
    assert main(args) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and message in captured.err
    assert len(captured.err.strip().splitlines()) == 1


def test_the_command_limits_are_the_library_s() -> None:
    from capsule import continuation
    from capsule.commands import continue_

    assert continue_.MAX_POINTS == continuation.MAX_POINTS
    assert continue_.MAX_POINTS_LIMIT == continuation.MAX_POINTS_LIMIT


def test_a_cut_branch_exits_1_with_success_false(monkeypatch, capsys) -> None:
    import json

    from capsule import continuation
    from capsule.cli import main

    real = continuation.continue_steady_state

    def few_points(*args, **kwargs):  # what --max-points 5 gives on a finer branch
        return real(*args, **{**kwargs, "max_points": 5})

    monkeypatch.setattr(continuation, "continue_steady_state", few_points)
    args = ["continue", "--param", "omega", "--from", "1.0", "--to", "1.2", "--json"]
    assert main(args) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["success"] is False and data["status"] == -1 and "max_points" in data["message"]


# --- every result pickles ----------------------------------------------------------------


def _round_trip(value):
    return pickle.loads(pickle.dumps(value))


@pytest.mark.parametrize(
    "params, solver",
    [
        (Parameters(omega=1.7), "exact"),  # closed-form Coulomb arcs
        (Parameters(omega=1.7, friction="stribeck", delta=1.0), "exact"),  # integrated arcs
        (Parameters(omega=1.7), "smoothed"),
    ],
)
def test_a_simulation_result_pickles_with_its_arcs_and_energy(params, solver) -> None:
    result = simulate(params, solver=solver, steady_state=True)
    copy = _round_trip(result)
    assert copy.Xp == result.Xp and copy.steady_velocity == result.steady_velocity
    assert copy.energy == result.energy
    times = np.linspace(0.5, 20.0, 7)
    np.testing.assert_array_equal(copy.sample(times).X.values, result.sample(times).X.values)


def test_simulate_runs_in_a_process_pool() -> None:
    params = Parameters(omega=1.7)
    with ProcessPoolExecutor(max_workers=1) as pool:
        remote = pool.submit(simulate, params).result(timeout=300)
    assert remote.Xp == simulate(params).Xp


def test_steady_orbit_branch_atlas_and_line_results_pickle() -> None:
    from capsule import atlas
    from capsule.continuation import continue_steady_state
    from capsule.line_sweep import sweep_line
    from capsule.steady_state import steady_orbit

    params = Parameters(omega=1.7)
    orbit = steady_orbit(params.model, 1.7)
    assert _round_trip(orbit).Xp == orbit.Xp
    branch = continue_steady_state(params, "omega", 1.0, 1.2)
    assert _round_trip(branch).as_dict() == branch.as_dict()
    motions = atlas.coexisting_motions(params.model, 1.7, velocities=3, phases=1)
    assert _round_trip(motions) == motions
    curve = atlas.BoundaryCurve("stick_vanishes", "FSBS", "FBS", "beta", [0.1, 0.2], [1.5, 1.6])
    assert _round_trip(curve).modes_after == "FBS"
    line = sweep_line(params, "omega", [1.0, 1.5])
    assert _round_trip(line).identical(line)
