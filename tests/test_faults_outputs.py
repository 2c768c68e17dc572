"""``simulate --plot`` and ``map --out``: the path is checked before any computing."""

from __future__ import annotations

import pytest

import capsule.maps
import capsule.simulation
from capsule.cli import main
from capsule.sweep import grid_from_strings, run_sweep


def _must_not_run(*args, **kwargs):
    raise AssertionError("computed although the output path is unusable")


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "small.nc"
    spec = grid_from_strings(mu="0.3:0.5:0.1", beta="0.2:0.4:0.1", omega="1.5:1.9:0.2")
    run_sweep(spec, out, progress=False)
    return out


def _bad_paths(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    return {
        "directory": (tmp_path, "directory"),
        "parent is a file": (blocker / "fig.pdf", "not a folder"),
        "format": (tmp_path / "fig.txt", ".pdf"),
    }


@pytest.mark.parametrize("case", ["directory", "parent is a file", "format"])
def test_simulate_plot_path_is_checked_first(tmp_path, capsys, monkeypatch, case) -> None:
    path, fragment = _bad_paths(tmp_path)[case]
    monkeypatch.setattr(capsule.simulation, "simulate", _must_not_run)
    assert main(["simulate", "--plot", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--plot" in err and fragment in err and "\n" not in err


@pytest.mark.parametrize("case", ["directory", "parent is a file", "format"])
def test_map_out_path_is_checked_first(sweep_file, tmp_path, capsys, monkeypatch, case) -> None:
    path, fragment = _bad_paths(tmp_path)[case]
    monkeypatch.setattr(capsule.maps, "map_figure", _must_not_run)
    monkeypatch.setattr(capsule.maps, "plane_map", _must_not_run)
    assert main(["map", str(sweep_file), "--out", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--out" in err and fragment in err and "\n" not in err


@pytest.mark.slow
def test_missing_parent_folders_are_created(sweep_file, tmp_path, capsys) -> None:
    plot = tmp_path / "new" / "deeper" / "history.pdf"
    figure = tmp_path / "other" / "map.svg"
    assert main(["simulate", "--k", "1", "--plot", str(plot)]) == 0
    assert main(["map", str(sweep_file), "--out", str(figure), "--at", "mu=0.4"]) == 0
    assert plot.read_bytes().startswith(b"%PDF") and b"<svg" in figure.read_bytes()
    leftovers = [p.name for p in tmp_path.rglob("*") if p.is_file() and p not in (plot, figure)]
    assert leftovers == []  # no temporary files left beside them
