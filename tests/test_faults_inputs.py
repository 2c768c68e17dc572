"""Bad inputs a new user tries: each gives a one-line error naming what is wrong."""

from __future__ import annotations

import pytest

from capsule.cli import main
from capsule.sweep import grid_from_strings, open_sweep, parts_folder, run_sweep


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweeps")
    moving = folder / "moving.nc"
    run_sweep(
        grid_from_strings(mu="0.3:0.5:0.1", beta="0.2:0.4:0.1", omega="1.3:1.5:0.1"),
        moving,
        progress=False,
    )
    # Omega = 2, 2.2 is above Omegamax for beta = 0.3, 0.4 (Eq. 12): lift-off everywhere.
    lifting = folder / "lifting.nc"
    run_sweep(
        grid_from_strings(mu="0.3:0.5:0.1", beta="0.3:0.4:0.1", omega="2:2.2:0.2"),
        lifting,
        progress=False,
    )
    return moving, lifting


@pytest.mark.parametrize(
    ("at", "fragment"),
    [("mu=5", "0.3"), ("mu=0.1", "0.5"), ("mu=nan", "finite"), ("mu=inf", "finite")],
)
def test_map_at_outside_the_grid_is_refused(sweeps, tmp_path, capsys, at, fragment) -> None:
    out = tmp_path / "map.pdf"
    assert main(["map", str(sweeps[0]), "--at", at, "--out", str(out)]) == 2
    err = _one_line_error(capsys)
    assert "--at" in err and "mu" in err and fragment in err
    assert not out.exists()


@pytest.mark.slow
def test_map_at_inside_the_grid_takes_the_nearest_value(sweeps, tmp_path, capsys) -> None:
    out = tmp_path / "map.pdf"
    assert main(["map", str(sweeps[0]), "--at", "mu=0.44", "--out", str(out), "--json"]) == 0
    assert "mu = 0.4" in capsys.readouterr().out


@pytest.mark.slow
def test_an_all_nan_panel_is_warned_about(sweeps, tmp_path, capsys) -> None:
    out = tmp_path / "map.pdf"
    assert main(["map", str(sweeps[1]), "--plane", "mu,beta", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "Xp" in err and "Vp" in err and "(mu, beta)" in err
    assert out.exists()
    assert main(["map", str(sweeps[0]), "--out", str(tmp_path / "fine.pdf")]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize(
    ("content", "fragment"),
    [(b"", "empty"), (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "not UTF-8 text"), (None, "directory")],
)
def test_bad_batch_files_are_one_line_errors(tmp_path, capsys, content, fragment) -> None:
    batch = tmp_path / "cases.jsonl"
    if content is None:
        batch.mkdir()
    else:
        batch.write_bytes(content)
    assert main(["simulate", "--batch", str(batch), "--json"]) == 2
    err = _one_line_error(capsys)
    assert str(batch) in err and fragment in err
    assert capsys.readouterr().out == ""


def test_a_corrupt_manifest_is_named(tmp_path, capsys) -> None:
    out = tmp_path / "cube.nc"
    parts = parts_folder(out)
    parts.mkdir()
    (parts / "manifest.json").write_text('{"axes": {"mu": [0.4')  # cut short
    argv = ["sweep", "--mu", "0.4", "--beta", "0.3", "--omega", "1.7", "--out", str(out)]
    assert main([*argv, "--no-progress"]) == 2
    err = _one_line_error(capsys)
    assert str(parts / "manifest.json") in err and "--overwrite" in err
    assert main([*argv, "--no-progress", "--overwrite"]) == 0
    assert open_sweep(out)["Xp"].size == 1


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["sweep", "--mu", "-0.2:0.5:0.1", "--beta", "0.3", "--omega", "1.7"], "mu must satisfy"),
        (["sweep", "--mu", "0.4", "--beta", "0.3", "--omega", "-inf"], "omega"),
        (["simulate", "--v0", "-inf"], "v0 must be finite"),
        (["simulate", "--mu", "-1e-3"], "mu must satisfy"),
        (["limits", "--mu", "0.4", "--beta", "-inf"], "beta"),
    ],
)
def test_values_with_a_leading_minus_reach_the_range_check(tmp_path, capsys, argv, fragment):
    if argv[0] == "sweep":
        argv = [*argv, "--out", str(tmp_path / "x.nc")]
    assert main(argv) == 2  # not argparse's "expected one argument" (SystemExit)
    err = _one_line_error(capsys)
    assert fragment in err and "expected one argument" not in err
