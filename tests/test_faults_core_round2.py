"""Second round of fault injection on the core: code stamps of sweep chunks, truncated
continuations, pickling of results, sweep folders and API values, design feasibility,
damaged kernel caches and concurrent first compilations."""

from __future__ import annotations

import json
import os
import pickle
import re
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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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


# --- sweep folders, stale files and API values -------------------------------------------


def _cli_sweep(out: Path, *extra: str) -> int:
    from capsule.cli import main

    axes = [text for name, value in GRID.items() for text in ("--" + name, value)]
    return main(
        ["sweep", *axes, "--chunk-size", str(CHUNK), "--no-progress", "--out", str(out), *extra]
    )


def _one_error_line(capsys, *words: str) -> None:
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for word in words:
        assert word in err, err


def test_a_folder_in_place_of_a_chunk_is_one_error_line(spec, tmp_path, capsys) -> None:
    out = tmp_path / "cube.nc"
    run_sweep(spec, out, progress=False, keep_parts=True)
    out.unlink()
    chunk = parts_folder(out) / "chunk-000001.npz"
    chunk.unlink()
    chunk.mkdir()
    capsys.readouterr()
    assert _cli_sweep(out) == 2
    _one_error_line(capsys, "chunk-000001.npz is a folder")
    assert chunk.is_dir()  # not ours to remove


def test_a_lock_path_that_is_a_folder_is_one_error_line(tmp_path, capsys) -> None:
    out = tmp_path / "cube.nc"
    Path(str(out) + ".lock").mkdir()
    assert _cli_sweep(out) == 2
    _one_error_line(capsys, "cube.nc.lock is a folder")


def test_a_parts_path_that_is_a_file_is_one_error_line(tmp_path, capsys) -> None:
    out = tmp_path / "cube.nc"
    parts_folder(out).write_text("mine")
    assert _cli_sweep(out) == 2
    _one_error_line(capsys, "cube.nc.parts is a file")
    assert parts_folder(out).read_text() == "mine"


def test_a_parts_folder_that_cannot_be_written_is_one_error_line(
    tmp_path, capsys, monkeypatch
) -> None:
    import capsule.sweep as sweep_module

    def immutable(path, write, *, sync=True):  # what chattr +i or a read-only mount gives
        raise PermissionError(1, "Operation not permitted", str(path) + ".tmp")

    monkeypatch.setattr(sweep_module, "_write_atomic", immutable)
    out = tmp_path / "cube.nc"
    assert _cli_sweep(out) == 2
    _one_error_line(capsys, "cannot write the sweep's parts folder", "Operation not permitted")


def test_a_refused_static_friction_sweep_does_not_block_the_corrected_one(tmp_path, capsys) -> None:
    from capsule.cli import main

    out = tmp_path / "static.nc"
    common = ["sweep", "--mu", "0.3", "--beta", "0.3", "--omega", "1:1.6:0.2"]
    common += ["--friction", "static", "--no-progress", "--out", str(out)]
    assert main([*common, "--mu-static", "0.2"]) == 2
    _one_error_line(capsys, "mu_static")
    assert not parts_folder(out).exists()
    assert main([*common, "--mu-static", "0.4"]) == 0
    assert out.exists()


def test_a_manifest_without_chunks_does_not_block_another_sweep(spec, tmp_path) -> None:
    out = tmp_path / "cube.nc"
    parts_folder(out).mkdir()
    (parts_folder(out) / "manifest.json").write_text('{"another": "sweep"}')
    run_sweep(spec, out, progress=False)
    assert out.exists() and not parts_folder(out).exists()


def test_a_stale_partial_of_the_output_is_removed(spec, tmp_path, capsys) -> None:
    out = tmp_path / "cube.nc"
    stale = tmp_path / ".cube.nc.k2j4x9ab.partial"  # left by a SIGKILL during the write
    stale.write_bytes(b"\x89HDF half a file")
    other = tmp_path / ".other.nc.k2j4x9ab.partial"  # another output's: not ours
    other.write_bytes(b"")
    run_sweep(spec, out, progress=False)
    assert not stale.exists() and other.exists() and out.exists()
    assert ".cube.nc.k2j4x9ab.partial" in capsys.readouterr().err


@pytest.mark.parametrize(
    "options, message",
    [
        ({"samples_per_period": 0}, "samples_per_period must be an integer from 2 to"),
        ({"samples_per_period": 2.5}, "samples_per_period must be an integer from 2 to"),
        ({"steady_tolerance": -1.0}, "steady_tolerance must satisfy 0.0 < steady_tolerance"),
        ({"max_steady_periods": 0}, "max_steady_periods must be an integer from 1 to"),
    ],
)
def test_simulate_checks_its_options(options, message) -> None:
    with pytest.raises(ParameterError, match="^" + re.escape(message)):
        simulate(Parameters(), steady_state=True, **options)


@pytest.mark.parametrize("params", ["x", None, 5, {"omega": 1.7}])
def test_simulate_needs_parameters(params) -> None:
    with pytest.raises(ParameterError, match=r"^params must be a capsule\.Parameters"):
        simulate(params)


@pytest.mark.parametrize("out", [5, None, 2.5])
def test_run_sweep_needs_a_path(out, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ParameterError, match=r"^out must be a file path"):
        run_sweep(Parameters(), out, omega=[1.0])
    assert list(tmp_path.iterdir()) == []


# --- design: a gait the motor cannot drive; the radius range ------------------------------


def test_a_gait_above_the_supply_voltage_is_infeasible(capsys) -> None:
    from capsule.cli import main

    assert main(["design", "--voltage", "0.1", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["success"] is False and data["status"] == -2
    assert data["status_name"] == "infeasible" and data["drive_feasible"] is False
    assert data["si"]["peak_voltage_v"] > 0.1
    assert "supply voltage 0.1 V" in data["message"] and "--voltage" in data["message"]
    assert main(["design", "--json"]) == 0  # the default motor drives the default gait
    data = json.loads(capsys.readouterr().out)
    assert data["success"] is True and data["drive_feasible"] is True
    assert data["si"]["peak_voltage_v"] < data["si"]["voltage_limit_v"]


def test_a_gait_above_the_current_limit_is_infeasible(capsys) -> None:
    from capsule.cli import main

    assert main(["design", "--current", "0.01", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["status_name"] == "infeasible" and "current limit 0.01 A" in data["message"]


@pytest.mark.parametrize("radius", ["1e-300", "1e-7", "2000", "0"])
def test_design_radius_is_range_checked(radius, capsys) -> None:
    from capsule.cli import main

    assert main(["design", "--radius", radius]) == 2
    _one_error_line(capsys, "--radius must satisfy 1e-06 <= --radius <= 1000.0")


# --- a damaged kernel cache is discarded and recompiled -----------------------------------

_LEAF_KERNEL = """
import numpy as np
from capsule.kernels import exact
print(exact.make_parameters(1.7, 0, np.array([0.4]), 0.3, 0.0).tolist())
"""
_DAMAGED = "capsule: discarded the damaged kernel cache entry exact.make_parameters"


def _leaf_run(cache: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "CAPSULE_QUIET"}
    env.update(NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT))
    return subprocess.run(
        [sys.executable, "-c", _LEAF_KERNEL], env=env, cwd=ROOT, capture_output=True,
        text=True, timeout=600, check=False,
    )  # fmt: skip


@pytest.fixture(scope="module")
def filled_cache(tmp_path_factory) -> tuple[Path, str]:
    """A kernel cache holding ``exact.make_parameters`` (a small kernel) and its output."""
    cache = tmp_path_factory.mktemp("kernel-cache")
    done = _leaf_run(cache)
    assert done.returncode == 0, done.stderr
    return cache, done.stdout


@pytest.mark.slow
@pytest.mark.parametrize("part", ["nbi", "nbc"])
@pytest.mark.parametrize("damage", ["garbage", "empty", "truncated"])
def test_a_damaged_cache_entry_is_discarded_and_compiled_again(
    filled_cache, tmp_path, part, damage
) -> None:
    template, expected = filled_cache
    cache = tmp_path / "cache"
    shutil.copytree(template, cache)
    (entry,) = cache.rglob(f"exact.make_parameters-*.{part}")
    data = entry.read_bytes()
    entry.write_bytes(
        {"garbage": b"\x80\x04garbage" * 9, "empty": b"", "truncated": data[: len(data) // 2]}[
            damage
        ]
    )
    first = _leaf_run(cache)
    assert first.returncode == 0 and first.stdout == expected, first.stderr
    assert "Traceback" not in first.stderr
    lines = [line for line in first.stderr.splitlines() if line.startswith(_DAMAGED)]
    assert len(lines) == 1 and str(entry.parent) in lines[0], first.stderr
    again = _leaf_run(cache)  # repaired: loaded, nothing said
    assert again.returncode == 0 and again.stdout == expected and again.stderr == ""


@pytest.mark.slow
def test_an_optimal_control_result_pickles() -> None:
    from ocp import RotorProblem, SolverOptions, Status, solve

    problem = RotorProblem(mu=0.4, beta=0.3, omega=1.7, w_max=2.0, u_max=3.0)
    result = solve(problem, SolverOptions(intervals=40, mode_sequences=("+0-0",), workers=1))
    assert result.status is Status.CONVERGED, result.message
    copy = _round_trip(result)
    assert copy.status is Status.CONVERGED and copy.Xp == result.Xp
    as_text = {"sort_keys": True, "default": str}  # NaN == NaN as text
    assert json.dumps(copy.summary(), **as_text) == json.dumps(result.summary(), **as_text)
    np.testing.assert_array_equal(
        copy.sample([0.5, 1.5]).X.values, result.sample([0.5, 1.5]).X.values
    )
