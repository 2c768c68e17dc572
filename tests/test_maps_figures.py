"""Maps (Figs. 9, 11, 13): limit curves, working region, Stribeck gain, figures and CLI."""

from __future__ import annotations

import re

import numpy as np
import pytest

from capsule import maps
from capsule.cli import main
from capsule.figures import save_figure
from capsule.kernels import KernelOptions
from capsule.sweep import grid_from_strings, run_sweep


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    folder = tmp_path_factory.mktemp("maps")
    grid = {"mu": "0.1:0.7:0.1", "beta": "0.1:0.6:0.1", "omega": "0.8:2.2:0.1"}
    coulomb = run_sweep(grid_from_strings(**grid), folder / "c.nc", progress=False)
    stribeck = run_sweep(
        grid_from_strings(**grid, delta="2", options=KernelOptions(friction="stribeck")),
        folder / "s.nc",
        progress=False,
    )
    return folder, coulomb, stribeck


def test_limit_values_are_the_papers() -> None:
    """Sec. 3: Omega1 ~ 1.04, Omega2 ~ 1.59, Omegamax ~ 1.94 (basic dataset); at Omega = 1.7
    beta_max ~ 0.48 and beta2 ~ 0.24; Omega2 = Omegamax at mu = 1/2 for every beta."""
    lim = maps.limit_values(0.4, 0.3, 1.7)
    assert float(lim["omega1"]) == pytest.approx(1.04, abs=0.005)
    assert float(lim["omega2"]) == pytest.approx(1.59, abs=0.005)
    assert float(lim["omega_max"]) == pytest.approx(1.94, abs=0.005)
    assert float(lim["beta_max"]) == pytest.approx(0.48, abs=0.005)
    assert float(lim["beta2"]) == pytest.approx(0.24, abs=0.005)
    for beta in (0.1, 0.7, 1.4):
        half = maps.limit_values(0.5, beta, 1.0)
        assert float(half["omega2"]) == pytest.approx(float(half["omega_max"]), rel=1e-12)


def test_working_region_excludes_rest_and_backward(sweeps) -> None:
    _, coulomb, _ = sweeps
    region = maps.working_region(coulomb)
    regime = coulomb["regime"].values
    assert region.any()
    assert np.all(regime[region] == 1)  # forward only inside Omega1 < Omega < min(Omega2, Omegamax)


def test_stribeck_gives_higher_values_in_the_working_region(sweeps) -> None:
    """Paper, Sec. 4: Stribeck (delta = 2) gives Xp and Vp higher than Coulomb there."""
    _, coulomb, stribeck = sweeps
    gain = maps.stribeck_gain(coulomb, stribeck)
    assert gain["points"] > 20
    assert gain["q25_ratio"] > 1.0  # higher at (at least) three quarters of the region
    # The paper's "about 25%" is read off the colour-scale tops of Figs. 9 and 11, i.e.
    # the ratio of the maxima: to +-0.1 (a reading of two colour bars; this coarse grid,
    # step 0.1, gives 1.24; the Table 2 grid 1.27).
    assert gain["max_ratio"] == pytest.approx(1.25, abs=0.1)
    # Pointwise, the gain lies between Fig. 13's ~20% (Omegamax) and ~50% (Omega = 1.3).
    assert 1.2 <= gain["median_ratio"] <= 1.5
    by_plane = maps.stribeck_gain_by_plane(coulomb, stribeck)
    assert set(by_plane) == {"omega,beta", "mu,omega", "mu,beta"}
    for plane, stats in by_plane.items():
        assert stats["points"] > 0
        assert stats["max_ratio_whole_plane"] == pytest.approx(1.25, abs=0.1), plane


@pytest.mark.slow
def test_fig_13_relative_differences_match_the_paper() -> None:
    """Paper: delta = 2 vs 0 differ by about 50% at Omega = 1.3 and about 20% at Omega ~ 1.94;
    values grow with delta."""
    rel = maps.fig_13_relative_differences()
    x2 = rel["relative_Xp"]["2"]
    assert 0.40 < x2[0] < 0.60 and 0.15 < x2[-1] < 0.25
    for i in range(len(rel["omegas"])):
        assert rel["relative_Xp"]["1"][i] < rel["relative_Xp"]["2"][i] < rel["relative_Xp"]["3"][i]
    # Independent of the kernels: the simulator's exact solver at Omega = 1.3 (k = 5).
    from capsule.parameters import Parameters
    from capsule.simulation import simulate

    assert rel["omegas"][0] == pytest.approx(1.3)
    base = Parameters(omega=1.3)
    coulomb_vp = simulate(base, record=False).Vp
    stribeck_vp = simulate(base.replace(friction="stribeck", delta=2.0), record=False).Vp
    expected = (stribeck_vp - coulomb_vp) / coulomb_vp
    assert rel["relative_Vp"]["2"][0] == pytest.approx(expected, abs=1e-6)


@pytest.mark.slow
def test_plane_maps_have_captions_and_limit_curves(sweeps, tmp_path) -> None:
    _, coulomb, stribeck = sweeps
    fig = maps.plane_map(coulomb, "omega,beta", "Xp")
    caption = fig.caption
    assert r"$\mu = 0.4$" in caption and "Coulomb friction" in caption and "$k = 5$" in caption
    assert r"$X_p$ on the $(\Omega, \beta)$ plane" in caption
    assert "the paper's Eqs. 11, 12" in caption and r"$\beta_1, \beta_2, \beta_{max}$" in caption
    # Typeset symbols only: no bare ASCII names of symbols in the words of a caption.
    words = re.sub(r"\$[^$]*\$", "", caption)
    assert not re.search(r"\b(Xp|Vp|mu|beta|Omega\w*|eta|delta)\b", words), words
    labels = {line.get_label() for line in fig.axes[0].get_lines()}
    assert {r"$\beta_1$", r"$\beta_{max}$"} <= labels
    fig = maps.plane_map(coulomb, ("mu", "omega"), "Vp")
    labels = {line.get_label() for line in fig.axes[0].get_lines()}
    assert {r"$\Omega_1$", r"$\Omega_2$", r"$\Omega_{max}$"} <= labels
    full = maps.map_figure(stribeck)
    assert full.caption.startswith("The paper's Fig. 11") and len(full.axes) == 12  # + colorbars
    words = re.sub(r"\$[^$]*\$", "", full.caption)
    assert not re.search(r"\b(Xp|Vp|mu|beta|Omega\w*|eta|delta)\b", words), words
    # Deterministic: the same inputs give the same bytes (a fresh figure each time, as
    # constrained layout refines itself on every draw of one figure).
    a = save_figure(full, tmp_path / "a.pdf")
    b = save_figure(maps.map_figure(stribeck), tmp_path / "b.pdf")
    assert a.read_bytes() == b.read_bytes()


def test_steady_values_map_needs_them(sweeps) -> None:
    _, coulomb, _ = sweeps
    with pytest.raises(ValueError, match="steady"):
        maps.plane_map(coulomb, "mu,omega", use_steady=True)


@pytest.mark.slow
def test_map_cli(sweeps, tmp_path, capsys, monkeypatch) -> None:
    import json

    from capsule import progress

    folder, _, _ = sweeps
    out = tmp_path / "map.pdf"
    monkeypatch.setattr(progress, "_quiet", False)
    argv = ["map", str(folder / "c.nc"), "--plane", "omega,beta", "--out", str(out), "--json"]
    assert main(argv) == 0
    assert out.exists() and out.read_bytes().startswith(b"%PDF")
    captured = capsys.readouterr()
    assert json.loads(captured.out)["out"] == str(out)  # stdout: the JSON only
    assert captured.err.splitlines() == [
        f"capsule: map: drawing omega,beta of {folder / 'c.nc'}",
        f"capsule: map: writing {out}",
    ]
    assert main(["--quiet", *argv]) == 0
    assert capsys.readouterr().err == ""
    assert main(["map", str(folder / "c.nc"), "--plane", "beta,mu", "--out", str(out)]) == 2
    assert "plane must be one of" in capsys.readouterr().err


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


def test_map_of_a_file_that_is_not_netcdf_is_a_one_line_error(tmp_path, capsys) -> None:
    junk = tmp_path / "passwd"
    junk.write_text("root:x:0:0:root:/root:/bin/bash\n")
    argv = ["map", str(junk), "--plane", "omega,beta", "--out", str(tmp_path / "x.pdf")]
    assert main(argv) == 2
    err = _one_line_error(capsys)
    assert err.startswith("capsule map: error:") and "not a NetCDF sweep file" in err


def test_map_of_a_netcdf_that_is_not_a_sweep_is_a_one_line_error(tmp_path, capsys) -> None:
    import xarray as xr

    other = tmp_path / "other.nc"
    xr.Dataset({"T": ("x", np.arange(3.0))}, coords={"x": [0, 1, 2]}).to_netcdf(
        other, engine="h5netcdf"
    )
    argv = ["map", str(other), "--out", str(tmp_path / "x.pdf")]
    assert main(argv) == 2
    err = _one_line_error(capsys)
    assert "not a capsule sweep file" in err and "Xp" in err


@pytest.mark.slow
def test_map_on_a_single_valued_axis_names_the_axis(tmp_path, capsys) -> None:
    sweep = tmp_path / "line.nc"
    run_sweep(grid_from_strings(mu="0.4", beta="0.3", omega="1.0:2.0:0.5"), sweep, progress=False)
    argv = ["map", str(sweep), "--plane", "omega,beta", "--out", str(tmp_path / "x.pdf")]
    assert main(argv) == 2
    err = _one_line_error(capsys)
    assert "single beta value" in err
    assert not (tmp_path / "x.pdf").exists()


@pytest.mark.slow
def test_limit_labels_stay_inside_their_panel_clear_of_the_title(sweeps) -> None:
    """Drawn: every limit-curve label lies inside its axes and below the panel title."""
    _, coulomb, _ = sweeps
    fig = maps.map_figure(coulomb)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # a Figure made without pyplot has no drawing canvas
    canvas.draw()
    renderer = canvas.get_renderer()
    checked = 0
    for ax in [axes for axes in fig.axes if axes.get_title()]:  # panels, not colour bars
        box = ax.get_window_extent(renderer)
        title = ax.title.get_window_extent(renderer)
        for label in ax.texts:
            extent = label.get_window_extent(renderer)
            assert box.x0 <= extent.x0 and extent.x1 <= box.x1, label.get_text()
            assert box.y0 <= extent.y0 and extent.y1 <= box.y1, label.get_text()
            assert not extent.overlaps(title), label.get_text()
            checked += 1
    assert checked >= 6
