"""One-parameter sweeps: a Dataset over the swept parameter only, with regime names and the
status convention, and its 1-D plot with regime bands."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from matplotlib.figure import Figure

from capsule import ParameterError, Parameters, characteristic_limits, plot_sweep_line, simulate
from capsule import sweep_line as line
from capsule.line_sweep import regime_bands, with_status

BASIC = Parameters(mu=0.4, beta=0.3)


@pytest.fixture(scope="module")
def omega_line():
    return line(BASIC, "omega", np.round(np.arange(0.5, 2.5 + 1e-9, 0.02), 12))


def test_one_dimension_with_regime_names_and_status(omega_line):
    ds = omega_line
    assert list(ds.dims) == ["omega"] and ds.sizes["omega"] == 101
    assert float(ds.mu) == 0.4 and float(ds.beta) == 0.3  # fixed parameters: scalar coords
    names = set(ds.regime_name.values.tolist())
    assert names == {"rest", "forward", "forward_backward", "lift_off"}
    lift = ds.regime_name.values == "lift_off"
    assert np.all(ds.status.values[lift] == 1) and np.all(ds.status.values[~lift] == 0)
    assert ds.attrs["success"] == 1 and ds.attrs["status"] == 0
    assert np.array_equal(ds.merit_valid.values, ~lift)
    assert np.all(np.isnan(ds.Xp.values[lift])) and np.all(np.isfinite(ds.Xp.values[~lift]))


def test_regime_bands_change_at_the_characteristic_speeds(omega_line):
    # Closed-form Omega1, Omega2, Omegamax (Eqs. 11-12) against the kernels' regimes.
    limits = characteristic_limits(0.4, 0.3)
    bands = regime_bands(omega_line)
    assert [b[0] for b in bands] == ["rest", "forward", "forward_backward", "lift_off"]
    step = 0.02
    for (_, _, end), key in zip(bands[:-1], ("omega1", "omega2", "omega_max"), strict=True):
        assert abs(end - limits[key]) <= step, (key, end, limits[key])
    assert bands[0][1] == 0.5 and bands[-1][2] == 2.5


def test_values_agree_with_the_simulator(omega_line):
    for omega in (0.9, 1.3, 1.7, 2.2):
        point = omega_line.sel(omega=omega)
        result = simulate(BASIC.replace(omega=omega))
        assert str(point.regime_name.values) == result.regime.value
        assert bool(point.merit_valid) == result.merit_valid
        if result.merit_valid:
            assert float(point.Xp) == pytest.approx(result.Xp, abs=1e-9)
        else:
            assert math.isnan(float(point.Xp))


def test_other_parameters_and_bad_input():
    ds = line(Parameters(omega=1.7), "mu", [0.2, 0.4, 0.6])
    assert list(ds.dims) == ["mu"] and float(ds.omega) == 1.7
    # Omegamax < 1.7 is impossible here, Omega2(mu) > 1.7 once mu is large enough.
    assert ds.regime_name.values.tolist() == ["forward_backward", "forward_backward", "forward"]
    with pytest.raises(ParameterError, match="name must be one of mu, beta, omega"):
        line(BASIC, "speed", [1.0])
    with pytest.raises(ParameterError, match="omega"):
        line(BASIC, "omega", [-1.0, 1.0])
    with pytest.raises(ParameterError, match="values must be given when sweeping mu"):
        line(BASIC, "mu")


@pytest.mark.slow
def test_plot_shades_every_band_and_saves_only_when_asked(omega_line, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    fig = plot_sweep_line(omega_line, "Vp")
    assert isinstance(fig, Figure) and os.listdir(tmp_path) == []
    (ax,) = fig.axes
    labels = [p.get_label() for p in ax.patches]
    assert labels == ["rest", "forward", "forward-backward", "lift-off"]
    assert ax.patches[-1].get_hatch() == "//"  # lift-off is hatched
    assert len(ax.get_lines()) == 1 + 3  # the curve and Omega1, Omega2, Omegamax
    own = Figure()
    target = own.add_subplot()
    assert plot_sweep_line(omega_line, "Xp", ax=target, limits=False) is own
    with pytest.raises(ParameterError, match="variable must be one of"):
        plot_sweep_line(omega_line, "speed")
    plot_sweep_line(omega_line, path=tmp_path / "line.pdf")
    assert (tmp_path / "line.pdf").stat().st_size > 1000


def test_status_variables_on_a_map():
    from capsule import grid_from_strings, sweep_dataset

    cube = with_status(
        sweep_dataset(grid_from_strings(mu="0.4", beta="0.1:0.5:0.2", omega="1:2.2:0.6"))
    )
    assert cube.status.dims == cube.regime.dims == ("mu", "beta", "omega")
    lift = cube.regime_name.values == "lift_off"
    assert lift.any() and (~lift).any()
    assert np.array_equal(cube.status.values == 1, lift)
    # Omegamax(beta) from Eq. 12 decides lift-off at every point of the map.
    for beta in cube.beta.values:
        omega_max = characteristic_limits(0.4, float(beta))["omega_max"]
        row = cube.sel(mu=0.4, beta=beta)
        assert np.array_equal(row.regime_name.values == "lift_off", row.omega.values > omega_max)
