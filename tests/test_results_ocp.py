"""An optimal-control result for scripts and notebooks: back into the simulator, sampling,
Dataset, display, plots and the status convention."""

from __future__ import annotations

import os

import numpy as np
import pytest
from matplotlib.figure import Figure

from capsule import ParameterError, PiecewiseAcceleration, simulate
from ocp import RotorProblem, SolverOptions, Status, solve

PROBLEM = RotorProblem(mu=0.4, beta=0.3, omega=1.7, w_max=2.0, u_max=3.0)


@pytest.fixture(scope="module")
def optimum():
    result = solve(PROBLEM, SolverOptions(intervals=40, mode_sequences=("+0-0",), workers=1))
    assert result.status is Status.CONVERGED, result.message
    return result


def test_status_convention(optimum):
    from capsule.results import Result

    assert isinstance(optimum, Result)
    assert optimum.status == 0 and isinstance(optimum.status, int)
    assert optimum.success and optimum.merit_valid and optimum.converged
    assert str(optimum.status) == optimum.status.value == "converged"
    summary = optimum.summary()
    assert summary["status"] == 0 and type(summary["status"]) is int
    assert summary["status_name"] == "converged" and "status_code" not in summary
    assert summary["success"] is True and summary["merit_valid"] is True
    failed = optimum.replace(status=Status.NOT_CONVERGED, message="no candidate converged")
    assert failed.status == 1 and not failed.success and not failed.merit_valid
    assert "not valid" in repr(failed) and "no candidate converged" in repr(failed)
    assert Status(2) is Status("infeasible") is Status.INFEASIBLE


def test_rotor_program_goes_straight_back_into_simulate(optimum):
    rotor = optimum.rotor
    assert isinstance(rotor, PiecewiseAcceleration)
    assert rotor.period == pytest.approx(optimum.T, rel=1e-8)
    assert np.allclose(rotor.speed(optimum.tau[1:-1]), optimum.w[1:-1], atol=1e-7)
    replay = simulate(optimum.parameters, rotor=optimum.rotor, k=0)
    # The verification's compiled kernel from the same state, and the OCP's own value.
    assert replay.Xp == pytest.approx(optimum.verification.Xp_from_ocp_state, rel=1e-7)
    assert replay.Xp == pytest.approx(optimum.Xp, rel=optimum.verification.tolerance)
    assert replay.merit_valid


@pytest.mark.slow
def test_sample_agrees_with_the_exact_replay_between_grid_points(optimum):
    replay = simulate(optimum.parameters, rotor=optimum.rotor, k=0)
    grid = optimum.tau
    middles = 0.5 * (grid[1:] + grid[:-1])[np.diff(grid) > 0]
    middles = middles[middles < replay.period]
    ours, exact = optimum.sample(middles), replay.sample(middles)
    assert np.max(np.abs(ours.X.values - exact.X.values)) < 1e-5
    assert np.max(np.abs(ours.V.values - exact.V.values)) < 1e-4
    # Linear interpolation of the same states is far worse: the slopes matter.
    linear = np.interp(middles, grid, optimum.V)
    assert np.max(np.abs(linear - exact.V.values)) > 10 * np.max(
        np.abs(ours.V.values - exact.V.values)
    )
    assert np.allclose(ours.w.values, optimum.rotor.speed(middles))
    with pytest.raises(ParameterError, match=r"tau must lie in \[0, "):
        optimum.sample([optimum.T * 1.5])


def test_to_xarray_units_status_and_provenance(optimum, tmp_path):
    import xarray as xr

    ds = optimum.to_xarray()
    assert {"X", "V", "alpha", "w", "u", "FX", "N", "u_interval", "knot"} <= set(ds.variables)
    assert ds.w.attrs["units"] == "omega0" and ds.N.attrs["units"] == "M g"
    assert ds.attrs["status"] == 0 and ds.attrs["status_name"] == "converged"
    assert "status_code" not in ds.attrs
    assert ds.attrs["Xp"] == optimum.Xp and ds.attrs["merit_valid"] == 1
    assert ds.attrs["problem_u_max"] == 3.0 and "commit" in ds.attrs and "version" in ds.attrs
    path = tmp_path / "optimum.nc"
    ds.to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as back:
        assert np.array_equal(back.w.values, optimum.w)


def test_repr_is_short(optimum):
    text = repr(optimum)
    assert len(text) < 600 and "array" not in text and "Xp=1.07" in text
    assert "<table>" in optimum._repr_html_()


@pytest.mark.slow
def test_plot_returns_the_figure_and_saves_only_when_asked(optimum, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fig = optimum.plot(constant=False)
    assert isinstance(fig, Figure) and len(fig.axes) == 6
    assert os.listdir(tmp_path) == []
    own = Figure()
    axes = own.subplots(3, 2)
    assert optimum.plot(ax=axes, constant=False) is own
    optimum.plot(path=tmp_path / "optimum.png", constant=False)
    assert (tmp_path / "optimum.png").stat().st_size > 1000
