"""Outputs, inputs and the command line, second round of fault injection.

Result files end in ``.nc`` and a figure never replaces a result or an input; every
derived path is checked before the work; an existing result is replaced only with
``--overwrite``; a computed OCP result is printed even when its files cannot be written;
number options are range-checked after conversion; damaged sweep files and batch lines
are one-line errors naming what is wrong.
"""

from __future__ import annotations

import errno
import json
import os
import select
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import capsule.continuation
import capsule.sweep
from capsule import maps
from capsule.cli import main
from capsule.sweep import grid_from_strings, run_sweep

LONG_NAME = "n" * 300  # longer than any common file system's 255-byte name limit


def _must_not_run(*args, **kwargs):
    raise AssertionError("computed although an input or output is unusable")


def _one_line_error(capsys, *fragments: str) -> str:
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert "error:" in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    return err


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sweep") / "small.nc"
    run_sweep(grid_from_strings(mu="0.4", beta="0.2:0.4:0.1", omega="1.5:1.9:0.2"), out)
    return out


@pytest.fixture()
def no_solve(monkeypatch):
    import ocp.pareto
    import ocp.solver

    monkeypatch.setattr(ocp.solver, "solve", _must_not_run)
    monkeypatch.setattr(ocp.pareto, "pareto_front", _must_not_run)
    monkeypatch.setattr(capsule.sweep, "write_sweep", _must_not_run)
    monkeypatch.setattr(capsule.continuation, "continue_steady_state", _must_not_run)


COMMANDS = {
    "ocp": ["ocp", "--quick", "--json"],
    "pareto": ["pareto", "--points", "3", "--json"],
    "sweep": ["sweep", "--mu", "0.4", "--beta", "0.3", "--omega", "1.7"],
    "continue": ["continue", "--param", "omega", "--from", "1", "--to", "2"],
}


# --- 1. result files end in .nc; a figure never replaces an input or the result ---------


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_result_file_must_end_in_nc(command, tmp_path, capsys, no_solve) -> None:
    out = tmp_path / "r.png"
    assert main([*COMMANDS[command], "--out", str(out)]) == 2
    _one_line_error(capsys, "--out", ".nc")
    assert list(tmp_path.iterdir()) == []


def test_map_never_writes_over_its_input(sweep_file, tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(maps, "map_figure", _must_not_run)
    named_like_a_figure = tmp_path / "s.png"
    named_like_a_figure.write_bytes(sweep_file.read_bytes())
    link = tmp_path / "link.png"
    link.symlink_to(named_like_a_figure)
    before = named_like_a_figure.read_bytes()
    for out in (named_like_a_figure, link):
        assert main(["map", str(named_like_a_figure), "--out", str(out)]) == 2
        _one_line_error(capsys, "--out", "input")
    assert named_like_a_figure.read_bytes() == before


# --- 2. every derived path is checked before the work ------------------------------------


@pytest.mark.parametrize("command", ["ocp", "pareto"])
def test_a_folder_named_like_the_figure_is_refused_first(command, tmp_path, capsys, no_solve):
    (tmp_path / "g.png").mkdir()
    assert main([*COMMANDS[command], "--out", str(tmp_path / "g.nc")]) == 2
    _one_line_error(capsys, "g.png", "directory")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.png"]


def _report_folder(tmp_path: Path) -> Path:
    """A previous report's STEM_files/ (with its marker), to see it is left alone."""
    from reports.build import FILES_MARKER

    files = tmp_path / "paper_files"
    files.mkdir()
    (files / FILES_MARKER).write_text("capsule report\n")
    (files / "earlier.pdf").write_bytes(b"an earlier build's figure")
    return files


def test_report_refuses_a_json_folder_before_touching_its_files(tmp_path, capsys, monkeypatch):
    import reports.build

    monkeypatch.setattr(reports.build, "build_report", _must_not_run)
    files = _report_folder(tmp_path)
    (tmp_path / "paper.json").mkdir()
    assert main(["report", "--out", str(tmp_path / "paper.pdf")]) == 2
    _one_line_error(capsys, "paper.json", "directory")
    assert (files / "earlier.pdf").read_bytes() == b"an earlier build's figure"


def test_report_never_replaces_a_users_own_json(tmp_path, capsys, monkeypatch) -> None:
    import reports.build
    from reports.cli import REPORT_JSON_KEYS, check_report_paths

    monkeypatch.setattr(reports.build, "build_report", _must_not_run)
    _report_folder(tmp_path)
    own = tmp_path / "paper.json"
    for content in ('{"my": "numbers"}', "not json at all", "[1, 2]"):
        own.write_text(content)
        assert main(["report", "--out", str(tmp_path / "paper.pdf")]) == 2
        _one_line_error(capsys, "paper.json", "not written by capsule report")
        assert own.read_text() == content
    # A report's own JSON (what reports.build writes) may be replaced by the next build.
    own.write_text(json.dumps({key: {} for key in REPORT_JSON_KEYS}))
    check_report_paths(str(tmp_path / "paper.pdf"))


@pytest.mark.slow
def test_a_report_accepts_the_json_of_its_own_earlier_build(tmp_path) -> None:
    import matplotlib.pyplot as plt

    from reports.build import build_report
    from reports.cli import check_report_paths
    from reports.sections import BuildContext, Section

    def small_section(ctx: BuildContext) -> Section:
        fig, ax = plt.subplots()
        ax.plot([0, 1], [0, 1])
        return Section("small", "A small section", ctx.figure(fig, "line", caption="a line"))

    out = tmp_path / "paper.pdf"
    first = build_report(out, sections=[small_section], log=lambda line: None)
    assert check_report_paths(str(out)) == out  # what the build wrote is its own
    assert first.json_path.is_file()


@pytest.mark.parametrize("command", ["ocp", "sweep", "continue"])
def test_an_unknown_user_in_out_is_one_line(command, capsys, no_solve) -> None:
    assert main([*COMMANDS[command], "--out", "~nosuchuser_capsule/x.nc"]) == 2
    _one_line_error(capsys, "--out", "~nosuchuser_capsule")


def test_a_too_long_file_name_is_one_line(tmp_path, capsys, no_solve, monkeypatch) -> None:
    import capsule.simulation

    monkeypatch.setattr(capsule.simulation, "simulate", _must_not_run)
    for argv in (
        ["simulate", "--plot", str(tmp_path / f"{LONG_NAME}.pdf")],
        [*COMMANDS["sweep"], "--out", str(tmp_path / f"{LONG_NAME}.nc")],
        [*COMMANDS["ocp"], "--out", str(tmp_path / f"{LONG_NAME}.nc")],
        ["derive", "--out", str(tmp_path / LONG_NAME)],
    ):
        assert main(argv) == 2
        _one_line_error(capsys, "bytes long", "at most")


def test_a_too_long_path_is_one_line(tmp_path, capsys) -> None:
    deep = tmp_path.joinpath(*["d" * 200] * 25)  # each name fits, the path does not
    for argv in (["simulate", "--plot", str(deep / "h.pdf")], ["derive", "--out", str(deep)]):
        assert main(argv) == 2
        _one_line_error(capsys, "the path is", "bytes long")
    assert list(tmp_path.iterdir()) == []


def test_derive_onto_a_file_is_one_line(tmp_path, capsys) -> None:
    blocker = tmp_path / "derivation-out"
    blocker.write_text("a file")
    assert main(["derive", "--out", str(blocker)]) == 2
    _one_line_error(capsys, "--out", "is a file")
    assert main(["derive", "--out", str(blocker / "sub")]) == 2
    _one_line_error(capsys, "--out", "is a file")
    assert blocker.read_text() == "a file"


@pytest.fixture()
def immutable_folder(tmp_path):
    """A folder no file can be created in, even by root (``chattr +i``)."""
    folder = tmp_path / "immutable"
    folder.mkdir()
    made = subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode == 0
    if not made:
        if os.geteuid() == 0:
            pytest.skip("chattr +i is not available and root ignores folder permissions")
        folder.chmod(0o555)
    try:
        yield folder
    finally:
        if made:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
        folder.chmod(0o755)


def test_derive_into_an_immutable_folder_is_one_line(immutable_folder, capsys) -> None:
    assert main(["derive", "--out", str(immutable_folder)]) == 2
    _one_line_error(capsys, "--out", "cannot write")
    assert main(["simulate", "--plot", str(immutable_folder / "h.pdf")]) == 2
    _one_line_error(capsys, "--plot", "writ")  # "not writable" or "cannot write"


# --- an existing result is replaced only with --overwrite (as capsule sweep) -------------


@pytest.mark.parametrize("command", ["ocp", "pareto", "continue"])
def test_an_existing_result_is_kept_without_overwrite(command, sweep_file, tmp_path, capsys,
                                                      no_solve) -> None:  # fmt: skip
    out = tmp_path / "r.nc"
    out.write_bytes(sweep_file.read_bytes())  # a sweep file, say
    assert main([*COMMANDS[command], "--out", str(out)]) == 2
    _one_line_error(capsys, "--out", "exists", "--overwrite")
    assert out.read_bytes() == sweep_file.read_bytes()


@pytest.mark.parametrize("command", ["ocp", "pareto"])
def test_an_existing_figure_beside_the_result_is_kept(command, tmp_path, capsys, no_solve):
    (tmp_path / "r.png").write_bytes(b"my figure")
    assert main([*COMMANDS[command], "--out", str(tmp_path / "r.nc")]) == 2
    _one_line_error(capsys, "r.png", "exists", "--overwrite")
    assert (tmp_path / "r.png").read_bytes() == b"my figure"


# --- the OCP result is printed even when its files cannot be written ---------------------


@pytest.fixture(scope="module")
def quick_optimum():
    from ocp.cli import options_from_args, problem_from_args
    from ocp.solver import solve

    args = _parsed(["ocp", "--quick", "--modes", "+0-", "--workers", "1"])
    return solve(problem_from_args(args), options_from_args(args))


def _parsed(argv):
    from capsule.cli import build_parser

    return build_parser().parse_args(argv)


def _full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.slow
@pytest.mark.parametrize("failing", ["netcdf", "figure"])
def test_a_full_disk_does_not_lose_the_ocp_result(quick_optimum, failing, tmp_path, capsys,
                                                  monkeypatch) -> None:  # fmt: skip
    import ocp.cli
    import ocp.plots
    import ocp.solver

    monkeypatch.setattr(ocp.solver, "solve", lambda problem, options: quick_optimum)
    if failing == "netcdf":
        monkeypatch.setattr(ocp.cli, "write_netcdf", _full_disk)
    else:
        monkeypatch.setattr(ocp.plots, "plot_result", _full_disk)
    out = tmp_path / "r.nc"
    assert main(["ocp", "--quick", "--json", "--out", str(out)]) == 1
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["Xp"] == quick_optimum.summary()["Xp"]  # JSON keeps every digit
    assert "No space left" in summary["write_error"]
    err = captured.err.strip().splitlines()[-1]
    assert "--out" in err and "No space left" in err
    if failing == "netcdf":
        assert "out" not in summary and "plot" not in summary
        assert list(tmp_path.iterdir()) == []  # no partial file either
    else:
        assert summary["out"] == str(out) and out.is_file() and "plot" not in summary
        assert sorted(p.name for p in tmp_path.iterdir()) == ["r.nc"]


@pytest.mark.slow
def test_overwrite_replaces_a_result_and_its_figure(quick_optimum, tmp_path, capsys,
                                                   monkeypatch) -> None:  # fmt: skip
    import ocp.solver

    monkeypatch.setattr(ocp.solver, "solve", lambda problem, options: quick_optimum)
    out = tmp_path / "r.nc"
    out.write_bytes(b"an older result")
    (tmp_path / "r.png").write_bytes(b"an older figure")
    assert main(["ocp", "--quick", "--json", "--overwrite", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["out"] == str(out) and summary["plot"] == str(tmp_path / "r.png")
    assert out.read_bytes().startswith(b"\x89HDF") and b"older" not in out.read_bytes()
    assert (tmp_path / "r.png").read_bytes().startswith(b"\x89PNG")


# --- number options are range-checked after conversion -----------------------------------


@pytest.mark.parametrize(
    ("argv", "option", "fragment"),
    [
        (["simulate", "--omega", "1e-321"], "--omega", "subnormal"),
        (["simulate", "--v0", "1e308"], "--v0", "at most"),
        (["limits", "--mu", "0.4", "--beta", "0.3", "--omega", "1e-321"], "--omega", "subnormal"),
        (["continue", "--param", "omega", "--from", "1e-321", "--to", "1"], "--from", "subnormal"),
        (["ocp", "--quick", "--u-max", "1e300"], "--u-max", "at most"),
        (["ocp", "--quick", "--w-max", "1e300"], "--w-max", "at most"),
        (["pareto", "--u-max", "1e300"], "--u-max", "at most"),
        (["design", "--radius", "1e-320"], "--radius", "subnormal"),
        ([*COMMANDS["sweep"], "--omega", "1:2:1e-321", "--out", "x.nc"], "--omega", "subnormal"),
        ([*COMMANDS["sweep"], "--omega", "1e300", "--out", "x.nc"], "--omega", "at most"),
        ([*COMMANDS["sweep"], "--workers", "9" * 22, "--out", "x.nc"], "--workers", "[1, 64]"),
    ],
)
def test_numbers_are_checked_after_conversion(
    argv, option, fragment, tmp_path, capsys, no_solve, monkeypatch
):
    import capsule.simulation

    monkeypatch.setattr(capsule.simulation, "simulate", _must_not_run)
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    _one_line_error(capsys, option, fragment)
    assert list(tmp_path.iterdir()) == []


# --- a damaged or string-valued sweep file given to map ----------------------------------


def _write_variant(sweep_file: Path, path: Path, change) -> Path:
    change(capsule.sweep.open_sweep(sweep_file)).to_netcdf(path, engine="h5netcdf")
    return path


def _with_attribute(name, value):
    def change(ds):
        ds.attrs[name] = value
        return ds

    return change


VARIANTS = {
    "string Xp": lambda ds: ds.assign(Xp=ds["Xp"].astype(str)),
    "string regime": lambda ds: ds.assign(regime=ds["regime"].astype(str)),
    "regime out of range": lambda ds: ds.assign(regime=ds["regime"] + 40),
    "string axis": lambda ds: ds.assign_coords(omega=[str(v) for v in ds["omega"].values]),
    "repeated axis value": lambda ds: ds.assign_coords(omega=np.zeros(ds.sizes["omega"])),
    "empty axis": lambda ds: ds.isel(omega=slice(0, 0)),
    "Vp on other axes": lambda ds: ds.assign(Vp=ds["Vp"].isel(mu=0)),
    "string attribute": _with_attribute("delta", "abc"),
    "number friction": _with_attribute("friction", 5),
}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_a_malformed_sweep_file_is_one_line(variant, sweep_file, tmp_path, capsys) -> None:
    bad = _write_variant(sweep_file, tmp_path / "bad.nc", VARIANTS[variant])
    out = tmp_path / "map.png"
    assert main(["map", str(bad), "--out", str(out)]) == 2
    _one_line_error(capsys, str(bad), "not a valid capsule sweep file")
    assert not out.exists()


@pytest.mark.slow
def test_a_bit_flipped_sweep_file_is_one_line(sweep_file, tmp_path, capsys) -> None:
    data = sweep_file.read_bytes()
    flipped = tmp_path / "flipped.nc"
    detected = []
    # Forty bytes spread over the file: its header, metadata and data.
    for position in np.linspace(0, len(data) - 1, 40).astype(int):
        damaged = bytearray(data)
        damaged[position] ^= 0x40
        flipped.write_bytes(bytes(damaged))
        try:
            maps.read_sweep(flipped)
        except ValueError as error:
            assert str(flipped) in str(error) and "\n" not in str(error)
            detected.append(position)
    assert detected  # HDF5 checksums of the metadata catch some of the flips
    damaged = bytearray(data)
    damaged[detected[-1]] ^= 0x40
    flipped.write_bytes(bytes(damaged))
    assert main(["map", str(flipped), "--out", str(tmp_path / "map.png")]) == 2
    _one_line_error(capsys, str(flipped))


# --- batch input -------------------------------------------------------------------------


def _batch(tmp_path: Path, capsys, content: bytes) -> tuple[int, list[dict]]:
    batch = tmp_path / "cases.jsonl"
    batch.write_bytes(content)
    code = main(["simulate", "--batch", str(batch), "--json"])
    return code, [json.loads(line) for line in capsys.readouterr().out.splitlines()]


GOOD = b'{"k": 1, "omega": 1.3}'


@pytest.mark.parametrize("inside", ["\u2028", "\x0c", "\x1c", "\x85", "\r"])
def test_a_line_separator_inside_a_line_does_not_shift_the_numbers(inside, tmp_path, capsys):
    middle = b'{"k": 1,' + inside.encode() + b' "omega": 1.5}'
    code, out = _batch(tmp_path, capsys, b"\n".join([GOOD, middle, GOOD]) + b"\n")
    assert [record["line"] for record in out] == [1, 2, 3]
    assert out[0]["status"] == 0 and out[2]["status"] == 0
    assert out[0]["Xp"] == out[2]["Xp"]  # line 3 is the third line, with omega 1.3
    assert code in (0, 1)


def test_a_byte_order_mark_is_accepted(tmp_path, capsys) -> None:
    code, out = _batch(tmp_path, capsys, b"\xef\xbb\xbf" + GOOD + b"\r\n" + GOOD + b"\r\n")
    assert code == 0 and [r["line"] for r in out] == [1, 2] and out[0]["Xp"] == out[1]["Xp"]


def test_a_byte_that_is_not_utf8_fails_only_its_line(tmp_path, capsys) -> None:
    bad = b'{"k": 1, "friction": "coul\xffomb"}'
    code, out = _batch(tmp_path, capsys, b"\n".join([GOOD, bad, GOOD]))
    assert code == 1 and [record["line"] for record in out] == [1, 2, 3]
    assert out[0]["status"] == 0 and out[2]["status"] == 0
    assert out[1]["status"] == -1 and out[1]["error"].startswith("line 2: not UTF-8")
    assert "0xff" in out[1]["error"]


def test_a_batch_value_is_range_checked_like_a_flag(tmp_path, capsys) -> None:
    code, out = _batch(tmp_path, capsys, b'{"k": 1, "omega": 1e-321}\n' + GOOD)
    assert code == 1 and out[0]["status"] == -1 and "subnormal" in out[0]["error"]
    assert out[1]["status"] == 0


def _read_line(process, timeout_s: float) -> dict:
    """The next result line of ``process``; fails (no hang) if none comes in time."""
    ready, _, _ = select.select([process.stdout], [], [], timeout_s)
    assert ready, f"no result line within {timeout_s} s"
    return json.loads(process.stdout.readline())


@pytest.mark.slow
def test_batch_from_stdin_answers_each_line_before_the_next_arrives(tmp_path) -> None:
    argv = [sys.executable, "-m", "capsule", "--quiet", "simulate", "--batch", "-", "--json"]
    with subprocess.Popen(
        argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, cwd=tmp_path
    ) as process:
        try:
            process.stdin.write(b"\xef\xbb\xbf" + GOOD + b"\n")
            process.stdin.flush()
            first = _read_line(process, 60)  # stdin is still open: no EOF yet
            assert first["line"] == 1 and first["status"] == 0 and np.isfinite(first["Xp"])
            process.stdin.write(b'{"k": 1, "omega": 1.7}\n')
            process.stdin.close()
            second = _read_line(process, 60)
            assert second["line"] == 2 and second["Xp"] != first["Xp"]
            assert process.wait(timeout=60) == 0
        finally:
            if process.poll() is None:
                process.kill()


@pytest.mark.parametrize(("stdin", "fragment"), [("empty", "is empty"), ("closed", "is closed")])
def test_batch_from_an_empty_or_closed_stdin_is_one_line(stdin, fragment, tmp_path) -> None:
    argv = [sys.executable, "-m", "capsule", "--quiet", "simulate", "--batch", "-", "--json"]
    done = subprocess.run(
        argv,
        stdin=subprocess.DEVNULL if stdin == "empty" else None,
        preexec_fn=(lambda: os.close(0)) if stdin == "closed" else None,
        capture_output=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert done.returncode == 2 and done.stdout == b""
    err = done.stderr.decode().strip()
    assert "\n" not in err and "--batch -" in err and fragment in err


def test_a_nul_byte_after_the_start_fails_only_its_line(tmp_path, capsys) -> None:
    padded = GOOD + b" " * 8000  # past the 8000 bytes in which a NUL means a binary file
    code, out = _batch(tmp_path, capsys, b"\n".join([padded, b'{"k": 1,\x00}', GOOD]))
    assert code == 1 and [record["line"] for record in out] == [1, 2, 3]
    assert out[1]["status"] == -1 and out[1]["error"].startswith("line 2: ")
    assert out[0]["status"] == 0 and out[2]["status"] == 0


@pytest.mark.slow
def test_a_full_disk_does_not_lose_the_branch(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(capsule.continuation, "write_branch", _full_disk)
    out = tmp_path / "branch.nc"
    argv = ["continue", "--param", "omega", "--from", "1", "--to", "1.2", "--points", "4"]
    assert main([*argv, "--json", "--out", str(out)]) == 1
    captured = capsys.readouterr()
    branch = json.loads(captured.out)
    assert branch["success"] is True and branch["points"] >= 5
    assert "No space left" in branch["write_error"] and "out" not in branch
    err = captured.err.strip().splitlines()[-1]
    assert "--out" in err and "No space left" in err
    assert list(tmp_path.iterdir()) == []
