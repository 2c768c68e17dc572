"""Sweep engine: grid parsing, NetCDF contents and provenance, determinism, Dask."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import capsule
from capsule.cli import main
from capsule.kernels import KernelOptions, compute_points
from capsule.parameters import ParameterError
from capsule.provenance import git_commit
from capsule.results import REGIME_CODES, Regime
from capsule.sweep import (
    TABLE2_GRID,
    grid_from_strings,
    open_sweep,
    parse_axis,
    parts_folder,
    run_sweep,
    write_netcdf,
)


def test_table2_grid_has_the_paper_sizes() -> None:
    sizes = [parse_axis(n, TABLE2_GRID[n]).size for n in ("mu", "beta", "omega")]
    assert sizes == [99, 30, 41]  # 121,770 points (Table 2)
    omega = parse_axis("omega", TABLE2_GRID["omega"])
    assert omega[0] == 0.5 and omega[-1] == 2.5 and 1.7 in omega  # rounded, exact grid values


def test_single_value_axis() -> None:
    assert parse_axis("beta", "0.3").tolist() == [0.3]


@pytest.mark.parametrize(
    ("name", "spec", "fragment"),
    [
        ("mu", "1:0:0.1", "B must be >= A"),
        ("beta", "0.1:1:0", "STEP must be > 0"),
        ("omega", "0.5:1:0.3", "whole number"),
        ("mu", "a:b:c", "A:B:STEP"),
        ("omega", "1:2", "A:B:STEP"),
        ("beta", "0:1:0.5", "beta must satisfy"),
        ("mu", "-0.1:0.5:0.1", "mu must satisfy"),
    ],
)
def test_bad_ranges_name_the_axis(name: str, spec: str, fragment: str) -> None:
    with pytest.raises(ParameterError) as error:
        parse_axis(name, spec)
    assert str(error.value).startswith(name) and fragment in str(error.value)


def test_cli_bad_range_is_one_line_error(tmp_path, capsys) -> None:
    out = tmp_path / "x.nc"
    code = main(
        ["sweep", "--mu", "0.1:0.5:0.3", "--beta", "0.3", "--omega", "1.7", "--out", str(out)]
    )
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("capsule sweep: error: mu:") and "\n" not in err
    assert not out.exists()


def _small_spec(chunk_size: int = 7, **options):
    return grid_from_strings(
        mu="0.1:0.5:0.2", beta="0.2:0.4:0.1", omega="1:2.2:0.3",
        options=KernelOptions(**options), chunk_size=chunk_size,
    )  # fmt: skip


@pytest.mark.slow
def test_netcdf_contents_and_provenance(tmp_path) -> None:
    spec = _small_spec()
    out = tmp_path / "map.nc"
    run_sweep(spec, out, progress=False)
    assert not parts_folder(out).exists()  # parts are removed once the file is written
    ds = open_sweep(out)
    assert ds["Xp"].dims == ("mu", "beta", "omega") and ds["Xp"].shape == (3, 3, 5)
    for name in ("Xp", "Vp", "regime", "steady", "min_normal_reaction", "stick_fraction"):
        assert name in ds
    attrs = ds.attrs
    assert attrs["friction"] == "coulomb" and attrs["solver"] == "exact"
    assert attrs["k"] == 5 and attrs["eta"] == 1e4 and attrs["delta"] == 0.0
    assert "Starosta" in attrs["model"]
    assert attrs["package_version"] == capsule.__version__
    assert attrs["git_commit"] == git_commit()
    # The file holds exactly what the kernels give point by point.
    mu, beta, omega = np.meshgrid(ds.mu, ds.beta, ds.omega, indexing="ij")
    direct = compute_points(mu, beta, omega, KernelOptions())
    np.testing.assert_array_equal(ds["Xp"].values, direct["Xp"])
    np.testing.assert_array_equal(ds["regime"].values, direct["regime"])
    lift = ds["regime"].values == REGIME_CODES[Regime.LIFT_OFF]
    assert lift.any() and np.all(np.isnan(ds["Xp"].values[lift]))
    assert np.all(np.isfinite(ds["Xp"].values[~lift]))
    assert ds["regime"].attrs["flag_meanings"].split()[REGIME_CODES[Regime.LIFT_OFF]] == "lift_off"


@pytest.mark.slow
def test_chunking_does_not_change_the_file(tmp_path) -> None:
    """Deterministic output: different chunk sizes give byte-identical NetCDF files."""
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    run_sweep(_small_spec(chunk_size=4), a, progress=False)
    run_sweep(_small_spec(chunk_size=45), b, progress=False)
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.slow
def test_sweep_file_decodes_as_the_xarray_written_dataset(tmp_path) -> None:
    """The sweep's own NetCDF writer (no xarray) and xarray's ``to_netcdf`` of the returned
    Dataset give files that open to identical Datasets with identical encodings."""
    spec = _small_spec(steady_values=True)
    returned = run_sweep(spec, tmp_path / "sweep.nc", progress=False)
    write_netcdf(returned, tmp_path / "xarray.nc")
    own, by_xarray = open_sweep(tmp_path / "sweep.nc"), open_sweep(tmp_path / "xarray.nc")
    xr.testing.assert_identical(own, by_xarray)
    xr.testing.assert_identical(own, returned)
    assert own["steady"].dtype == bool and own["regime"].dtype == np.int8
    for name in own.variables:
        ours = {k: v for k, v in own[name].encoding.items() if k != "source"}
        theirs = {k: v for k, v in by_xarray[name].encoding.items() if k != "source"}
        assert ours.keys() == theirs.keys(), name
        for key, value in ours.items():
            assert str(value) == str(theirs[key]), (name, key)


def test_swept_delta_is_a_dimension(tmp_path) -> None:
    spec = grid_from_strings(
        mu="0.4", beta="0.3", omega="1.3:1.7:0.2", delta="0:2:1",
        options=KernelOptions(friction="stribeck"),
    )  # fmt: skip
    ds = run_sweep(spec, tmp_path / "d.nc", progress=False)
    assert ds["Xp"].dims == ("mu", "beta", "omega", "delta")
    xp = ds["Xp"].sel(mu=0.4, beta=0.3, omega=1.7).values
    assert np.all(np.diff(xp) > 0)  # Stribeck decay raises Xp (paper, Fig. 13)
    assert "delta" not in ds.attrs


@pytest.mark.slow
def test_dask_local_cluster_gives_identical_results(tmp_path) -> None:
    import dask
    import distributed

    spec = _small_spec(chunk_size=5, friction="stribeck")
    local = run_sweep(spec, tmp_path / "local.nc", progress=False)
    # Generous timeouts: the machine running the suite may be heavily loaded.
    timeouts = {
        "distributed.comm.timeouts.connect": "120s",
        "distributed.comm.timeouts.tcp": "120s",
    }
    with dask.config.set(timeouts), distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, protocol="tcp://",
        host="127.0.0.1", dashboard_address=None,
    ) as cluster, distributed.Client(cluster) as client:  # fmt: skip
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        remote = run_sweep(spec, tmp_path / "dask.nc", progress=False, client=client)
        # --scheduler ADDRESS: a client of its own connects to the running cluster.
        by_address = run_sweep(
            spec, tmp_path / "address.nc", progress=False, scheduler=cluster.scheduler_address
        )
    xr.testing.assert_identical(local, remote)
    xr.testing.assert_identical(local, by_address)
    assert (tmp_path / "local.nc").read_bytes() == (tmp_path / "dask.nc").read_bytes()


def test_cli_out_directory_is_refused_before_computing(tmp_path, capsys, monkeypatch) -> None:
    import capsule.sweep

    def must_not_run(*args, **kwargs):
        raise AssertionError("the sweep ran although --out is a directory")

    monkeypatch.setattr(capsule.sweep, "run_sweep", must_not_run)
    monkeypatch.setattr(capsule.sweep, "write_sweep", must_not_run)
    argv = ["sweep", "--mu", "0.4", "--beta", "0.3", "--omega", "1.7", "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("capsule sweep: error: --out") and "directory" in err
    assert "\n" not in err


def test_provenance_dirty_flag_and_outside_a_checkout(tmp_path) -> None:
    import subprocess

    from capsule.provenance import provenance

    outside = provenance(str(tmp_path))  # not a git checkout: never fails
    assert outside["commit"] == "unknown" and outside["dirty"] is None
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]
    subprocess.run([*git, "init", "-q"], cwd=tmp_path, check=True)
    (tmp_path / "a.txt").write_text("a\n")
    subprocess.run([*git, "add", "a.txt"], cwd=tmp_path, check=True)
    subprocess.run([*git, "commit", "-qm", "a"], cwd=tmp_path, check=True)
    clean = provenance(str(tmp_path))
    assert len(clean["commit"]) == 40 and clean["dirty"] is False
    (tmp_path / "a.txt").write_text("b\n")
    assert provenance(str(tmp_path))["dirty"] is True


def test_netcdf_records_the_provenance_keys_and_units(tmp_path) -> None:
    from capsule.provenance import provenance

    out = tmp_path / "map.nc"
    run_sweep(_small_spec(), out, progress=False)
    ds = open_sweep(out)
    info = provenance()
    assert set(info) <= set(ds.attrs)
    assert ds.attrs["commit"] == info["commit"] and ds.attrs["version"] == info["version"]
    assert ds.attrs["dirty"] == {True: "true", False: "false", None: "unknown"}[info["dirty"]]
    for name in ("mu", "beta", "omega"):
        assert ds[name].attrs["units"] == "1" and ds[name].attrs["long_name"]
    for name in ds.data_vars:
        assert "units" in ds[name].attrs and ds[name].attrs["long_name"], name
    assert ds["Xp"].attrs["units"] == "r"


def test_one_lift_off_tolerance_for_simulator_kernels_and_files(tmp_path) -> None:
    import inspect

    from capsule import kernels
    from capsule.simulation import simulate
    from capsule.solvers.drive import LIFT_OFF_TOLERANCE

    default = inspect.signature(simulate).parameters["liftoff_tolerance"].default
    assert default is LIFT_OFF_TOLERANCE and kernels.LIFT_OFF_TOLERANCE is LIFT_OFF_TOLERANCE
    out = tmp_path / "m.nc"
    run_sweep(_small_spec(), out, progress=False)
    assert open_sweep(out).attrs["lift_off"].startswith(f"min N < -{LIFT_OFF_TOLERANCE:g}:")
