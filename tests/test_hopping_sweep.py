"""Maps continued above Omegamax (``capsule sweep --allow-lift-off``): the planar points
unchanged, the lift-off points the hopping simulator's numbers."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from capsule import Parameters, simulate, sweep_dataset
from capsule.hopping_map import continue_above_lift_off
from capsule.results import REGIME_CODES, Regime

OMEGAS = [1.7, 2.2, 2.6]


@pytest.mark.slow  # loads the compiled map kernels: some seconds
def test_continued_map_keeps_planar_points_and_fills_lift_off_with_hopping() -> None:
    planar = sweep_dataset(Parameters(mu=0.4), beta=[0.3], omega=OMEGAS)
    continued = continue_above_lift_off(planar, restitution=0.25)
    lift = planar["regime"].values == REGIME_CODES[Regime.LIFT_OFF]
    assert lift.sum() == 2  # Omegamax = 1.94 at beta = 0.3 (paper, Eq. 12)
    assert np.array_equal(continued["Xp"].values[~lift], planar["Xp"].values[~lift])
    assert np.all(continued["regime"].values[lift] == REGIME_CODES[Regime.HOPPING])
    assert np.all(continued["status"].values == 0) and bool(continued["merit_valid"].all())
    assert np.all(continued["flight_fraction"].values[~lift] == 0.0)
    for omega in OMEGAS[1:]:
        point = {"mu": 0.4, "beta": 0.3, "omega": omega}
        result = simulate(Parameters(**point), allow_lift_off=True, restitution=0.25)
        here = continued.sel(point)
        assert float(here["Xp"]) == result.Xp
        assert float(here["flight_fraction"]) == result.hopping.flight_fraction
        assert float(here["max_hop_height"]) == result.hopping.max_hop_height
    assert continued.attrs["allow_lift_off"] == 1 and continued.attrs["restitution"] == 0.25
    assert "hopping" in continued.attrs["message"]


@pytest.mark.slow
def test_cli_sweep_allow_lift_off(tmp_path) -> None:
    import xarray as xr

    out = tmp_path / "map.nc"
    command = [sys.executable, "-m", "capsule", "sweep", "--mu", "0.4", "--beta", "0.3:0.4:0.1"]
    command += ["--omega", "1.8:2.4:0.2", "--out", str(out), "--json", "--allow-lift-off"]
    done = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert (
        summary["regimes"]["hopping"] == 7
    )  # Omegamax 1.94, 1.78 and summary["regimes"]["lift_off"] == 0
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert float(ds["max_hop_height"].max()) > 0.0
        assert int(ds.attrs["allow_lift_off"]) == 1
    figure = tmp_path / "hop.png"
    drawn = subprocess.run(
        [sys.executable, "-m", "capsule", "map", str(out), "--variable", "max_hop_height",
         "--at", "mu=0.4", "--plane", "omega,beta", "--out", str(figure), "--json"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert drawn.returncode == 0, drawn.stderr
    assert figure.stat().st_size > 0 and "hops" in json.loads(drawn.stdout)["caption"]
    bad = subprocess.run([*command, "--restitution", "2"], capture_output=True, text=True)
    assert bad.returncode == 2 and "restitution" in bad.stderr
