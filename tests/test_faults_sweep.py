"""Sweep chunks on disk: versions are never mixed, damaged or misplaced chunks are redone."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import capsule
import capsule.sweep as sweep_module
from capsule.parameters import ParameterError
from capsule.sweep import grid_from_strings, open_sweep, parts_folder, run_sweep, sweep_dataset

# 4 x 1 x 4 = 16 points in 4 chunks of 4 (exact Coulomb: closed-form arcs, fast).
GRID = {"mu": "0.2:0.5:0.1", "beta": "0.3", "omega": "1:1.6:0.2"}
CHUNK = 4


@pytest.fixture(scope="module")
def spec():
    return grid_from_strings(**GRID, chunk_size=CHUNK)


@pytest.fixture(scope="module")
def reference(spec):
    return sweep_dataset(spec)


def _assert_same_numbers(result, reference) -> None:
    for name in ("Xp", "Vp", "regime", "stick_fraction"):
        np.testing.assert_array_equal(result[name].values, reference[name].values)


def _interrupted_sweep(spec, out, keep: list[int]) -> None:
    """Leave the parts folder as a sweep killed with only the chunks ``keep`` done."""
    run_sweep(spec, out, progress=False, keep_parts=True)
    out.unlink()
    for index in range(spec.n_chunks):
        if index not in keep:
            (parts_folder(out) / f"chunk-{index:06d}.npz").unlink()


def test_chunks_of_another_code_version_are_recomputed(
    spec, reference, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "cube.nc"
    real_compute = sweep_module.compute_points

    def older_code(*args, **kwargs):  # an older release that gave other numbers
        result = real_compute(*args, **kwargs)
        result["Xp"] = result["Xp"] + 1.0
        return result

    with monkeypatch.context() as patch:
        patch.setattr(capsule, "__version__", "0.0.1-older")
        patch.setattr(sweep_module, "compute_points", older_code)
        _interrupted_sweep(spec, out, keep=[0, 1])
    result = run_sweep(spec, out, progress=False)
    _assert_same_numbers(result, reference)
    err = capsys.readouterr().err
    assert "chunk-000000.npz" in err and "chunk-000001.npz" in err and "0.0.1-older" in err


def test_resume_with_the_same_code_keeps_the_chunks(spec, reference, tmp_path, capsys, monkeypatch):
    out = tmp_path / "cube.nc"
    _interrupted_sweep(spec, out, keep=[0, 2])
    kept = {i: (parts_folder(out) / f"chunk-{i:06d}.npz").read_bytes() for i in (0, 2)}
    calls = []
    real_compute = sweep_module.compute_chunk

    def counting(spec, index):
        calls.append(index)
        return real_compute(spec, index)

    monkeypatch.setattr(sweep_module, "compute_chunk", counting)
    result = run_sweep(spec, out, progress=False, keep_parts=True)
    assert sorted(calls) == [1, 3]
    for index, data in kept.items():
        assert (parts_folder(out) / f"chunk-{index:06d}.npz").read_bytes() == data
    _assert_same_numbers(result, reference)
    assert "discard" not in capsys.readouterr().err


def test_a_misplaced_chunk_is_named_and_recomputed(spec, reference, tmp_path, capsys):
    out = tmp_path / "cube.nc"
    _interrupted_sweep(spec, out, keep=[0, 1, 2, 3])
    parts = parts_folder(out)
    shutil.copyfile(parts / "chunk-000000.npz", parts / "chunk-000002.npz")
    result = run_sweep(spec, out, progress=False)
    _assert_same_numbers(result, reference)
    err = capsys.readouterr().err
    assert "chunk-000002.npz" in err and "chunk-000000.npz" not in err


@pytest.mark.parametrize("damage", ["truncated", "empty", "edited"])
def test_a_damaged_chunk_is_named_and_recomputed(spec, reference, tmp_path, capsys, damage):
    out = tmp_path / "cube.nc"
    _interrupted_sweep(spec, out, keep=[0, 1, 2])
    path = parts_folder(out) / "chunk-000001.npz"
    data = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        path.write_bytes(b"")
    else:  # a valid archive whose numbers were changed after it was written
        with np.load(path, allow_pickle=False) as archive:
            contents = {name: archive[name] for name in archive.files}
        contents["Xp"] = contents["Xp"] * 2.0
        with open(path, "wb") as handle:
            np.savez(handle, **contents)
    result = run_sweep(spec, out, progress=False)
    _assert_same_numbers(result, reference)
    err = capsys.readouterr().err
    assert "chunk-000001.npz" in err
    assert len(err.strip().splitlines()) == 1


def _cli(out, *extra: str) -> list[str]:
    axes = [text for name, value in GRID.items() for text in ("--" + name, value)]
    return ["sweep", *axes, "--chunk-size", str(CHUNK), "--no-progress", "--out", str(out), *extra]


def test_an_existing_file_of_another_grid_is_kept_unless_overwrite(tmp_path, capsys) -> None:
    from capsule.cli import main

    out = tmp_path / "cube.nc"
    other = ["sweep", "--mu", "0.4", "--beta", "0.3", "--omega", "1.7", "--out", str(out)]
    assert main([*other, "--no-progress"]) == 0
    before = out.read_bytes()
    capsys.readouterr()
    assert main(_cli(out)) == 2
    err = capsys.readouterr().err.strip()
    assert "--overwrite" in err and str(out) in err and "\n" not in err
    assert out.read_bytes() == before
    assert main(_cli(out, "--overwrite")) == 0
    assert open_sweep(out)["Xp"].shape == (4, 1, 4)


def test_an_existing_file_of_the_same_grid_is_rewritten_without_overwrite(tmp_path) -> None:
    from capsule.cli import main

    out = tmp_path / "cube.nc"
    assert main(_cli(out)) == 0
    assert main(_cli(out)) == 0
    assert open_sweep(out)["Xp"].shape == (4, 1, 4)


def test_a_file_that_is_not_a_sweep_is_kept_unless_overwrite(tmp_path, capsys) -> None:
    from capsule.cli import main

    out = tmp_path / "notes.nc"
    out.write_text("my notes\n")
    assert main(_cli(out)) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert out.read_text() == "my notes\n"


def test_a_second_sweep_on_the_same_output_exits_2(tmp_path, capsys) -> None:
    from capsule.cli import main

    out = tmp_path / "cube.nc"
    with sweep_module.output_lock(out):  # as a running sweep holds it
        assert main(_cli(out)) == 2
        err = capsys.readouterr().err.strip()
        assert "another capsule sweep" in err and "\n" not in err
        assert not out.exists()
    assert main(_cli(out)) == 0  # released: the next sweep runs
    assert not Path(str(out) + ".lock").exists()


def test_results_from_workers_running_other_code_are_refused(spec, tmp_path, monkeypatch):
    def stamped_by_another_worker(spec, index):
        result, stamp = real_stamped(spec, index)
        return result, {**stamp, "version": "0.0.1-older"}

    real_stamped = sweep_module.stamped_chunk
    monkeypatch.setattr(sweep_module, "stamped_chunk", stamped_by_another_worker)
    out = tmp_path / "cube.nc"
    with pytest.raises(ParameterError, match=r"0\.0\.1-older"):
        run_sweep(spec, out, progress=False)
    assert not out.exists()
    assert list(parts_folder(out).glob("chunk-*.npz")) == []
