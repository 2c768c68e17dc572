"""Simulation results for scripts and notebooks: histories, sampling, Dataset, display,
plots and the status convention."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure

from capsule import ParameterError, Parameters, simulate
from capsule.results import CodedStatus, Regime, Result, SimulationStatus
from capsule.solvers.exact import ExactOptions
from derivation.model import numpy_functions

BASIC = Parameters(mu=0.4, beta=0.3, omega=1.7)


@pytest.fixture(scope="module")
def exact():
    return simulate(BASIC)


@pytest.fixture(scope="module")
def smoothed():
    return simulate(BASIC, solver="smoothed", samples_per_period=200)


@pytest.mark.parametrize("which", ["exact", "smoothed"])
def test_histories_on_a_strictly_increasing_grid(which, exact, smoothed):
    result = exact if which == "exact" else smoothed
    assert result.tau.size > 100
    assert np.all(np.diff(result.tau) > 0)
    assert result.tau[0] == 0.0
    assert result.tau[-1] == pytest.approx(result.periods * result.period, rel=1e-12)
    for name in ("X", "V", "alpha", "w", "u", "FX", "N"):
        assert getattr(result, name).shape == result.tau.shape, name
    # The rotor at constant speed and the derivation's forces (Eqs. 9a-9b) on the grid.
    assert np.allclose(result.alpha, BASIC.omega * result.tau, atol=1e-12)
    assert np.all(result.w == BASIC.omega) and np.all(result.u == 0.0)
    fx, normal = numpy_functions()["forces"](result.alpha, result.w, result.u, BASIC.beta)
    assert np.allclose(result.FX, fx, atol=1e-14) and np.allclose(result.N, normal, atol=1e-14)
    assert result.N.min() == pytest.approx(result.min_normal_reaction, abs=1e-4)


def test_exact_grid_keeps_every_distinct_time(exact):
    # The phases share their ends: only those repeats are dropped.
    from capsule.solvers.drive import Drive
    from capsule.solvers.exact import ExactSolver, sample_arcs

    engine = ExactSolver(Drive(BASIC.model, exact.rotor))
    arcs, _, _ = engine.run(0.0, 0.0, 0.0, exact.periods)
    raw, _, _ = sample_arcs(arcs, exact.period, 400)
    assert raw.size > np.unique(raw).size  # the raw samples repeat the phase ends
    assert np.array_equal(exact.tau, np.unique(raw))


@pytest.mark.slow
def test_exact_sample_matches_an_independent_arc_integration(exact):
    # Closed-form Coulomb arcs against DOP853-integrated arcs of the same model.
    integrated = simulate(BASIC, exact_options=ExactOptions(arc_method="integrate"))
    times = np.linspace(0.0, exact.periods * exact.period, 97)
    a, b = exact.sample(times), integrated.sample(times)
    assert np.max(np.abs(a.X.values - b.X.values)) < 1e-8
    assert np.max(np.abs(a.V.values - b.V.values)) < 1e-8
    assert np.allclose(a.alpha.values, BASIC.omega * times)


@pytest.mark.slow
def test_smoothed_sample_interpolates_to_a_finer_record(smoothed):
    fine = simulate(BASIC, solver="smoothed", samples_per_period=2000)
    inside = (fine.tau > 0) & (fine.tau < fine.tau[-1])
    times = fine.tau[inside][::7]
    sampled = smoothed.sample(times)
    # Coarse record (200 per period) interpolated against the solver's fine output; the
    # stiff arctan law (eta = 1e4) bends V sharply at stick, so V is looser than X.
    error_x = np.max(np.abs(sampled.X.values - fine.X[inside][::7]))
    error_v = np.max(np.abs(sampled.V.values - fine.V[inside][::7]))
    assert error_x < 2e-5 and error_v < 3e-3
    linear_x = np.max(np.abs(np.interp(times, smoothed.tau, smoothed.X) - fine.X[inside][::7]))
    linear_v = np.max(np.abs(np.interp(times, smoothed.tau, smoothed.V) - fine.V[inside][::7]))
    assert error_x < linear_x / 4 and error_v < linear_v / 2


def test_sample_rejects_times_outside_the_run(exact):
    with pytest.raises(ParameterError, match=r"tau must lie in \[0, "):
        exact.sample([-0.1, 1.0])
    with pytest.raises(ParameterError, match="tau must lie"):
        exact.sample(exact.periods * exact.period + 1.0)


def test_to_xarray_has_units_parameters_status_and_provenance(exact, tmp_path):
    from capsule.provenance import provenance

    ds = exact.to_xarray()
    assert set(ds.data_vars) == {"X", "V", "alpha", "w", "u", "FX", "N"}
    assert list(ds.dims) == ["tau"] and ds.tau.attrs["units"] == "1 / omega0"
    assert ds.X.attrs["units"] == "r" and ds.V.attrs["units"] == "r omega0"
    assert ds.N.attrs["units"] == "M g" and "Eq. 9b" in ds.N.attrs["long_name"]
    assert ds.attrs["Xp"] == exact.Xp and ds.attrs["regime"] == "forward_backward"
    assert ds.attrs["parameter_mu"] == 0.4 and ds.attrs["status"] == 0
    assert ds.attrs["merit_valid"] == 1
    info = provenance()
    assert ds.attrs["version"] == info["version"] and ds.attrs["commit"] == str(info["commit"])
    path = tmp_path / "run.nc"
    ds.to_netcdf(path, engine="h5netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as back:
        assert np.array_equal(back.X.values, exact.X)


def test_repr_is_short_and_html_is_a_table(exact):
    text = repr(exact)
    assert len(text) < 600 and "array" not in text
    assert text.startswith("SimulationResult(") and "Xp=0.755907" in text
    html = exact._repr_html_()
    assert html.startswith("<table>") and "forward_backward" in html and "0.755907" in html


def test_lift_off_is_a_finding_with_invalid_measures():
    result = simulate(BASIC.replace(omega=2.2))  # above Omegamax = 1.94 (Eq. 12)
    assert result.status == SimulationStatus.LIFT_OFF == 1 and str(result.status) == "lift_off"
    assert result.success and not result.merit_valid
    assert math.isnan(result.Xp) and result.regime is Regime.LIFT_OFF
    assert "lift_off" in repr(result) and "Omegamax" in repr(result)
    with pytest.raises(ParameterError, match="no solution to sample"):
        result.sample(1.0)
    ignored = simulate(BASIC.replace(omega=2.2), ignore_lift_off=True)
    assert ignored.status == 0 and math.isfinite(ignored.Xp) and not ignored.merit_valid


def test_status_is_an_integer_with_a_name(exact):
    assert isinstance(exact, Result)
    assert isinstance(exact.status, int) and isinstance(exact.status, CodedStatus)
    assert exact.status == 0 and exact.success and exact.merit_valid
    assert SimulationStatus(-1) is SimulationStatus("failed") is SimulationStatus.FAILED
    summary = json.loads(json.dumps(exact.as_dict()))
    assert summary["status"] == 0 and summary["merit_valid"] is True


@pytest.mark.slow
def test_plot_returns_the_figure_and_saves_only_when_asked(exact, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fig = exact.plot(["X", "V", "N"])
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    assert os.listdir(tmp_path) == []
    own = Figure()
    ax = own.add_subplot()
    assert exact.plot("FX", ax=ax) is own and len(ax.lines) == 1
    # One Axes takes every variable; a sequence of Axes must hold one per variable.
    assert exact.plot(["X", "V"], ax=ax) is own and len(ax.lines) == 3
    three = own.subplots(3, 1)
    with pytest.raises(ParameterError, match="ax must hold 2 Axes"):
        exact.plot(["X", "V"], ax=three)
    with pytest.raises(ParameterError, match="variables must be among"):
        exact.plot("Xp")
    exact.plot(path=tmp_path / "history.svg")
    assert (tmp_path / "history.svg").stat().st_size > 1000
