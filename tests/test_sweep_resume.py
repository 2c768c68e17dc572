"""Kill a running ``capsule sweep`` mid-way, resume it, compare with an uninterrupted run.

The interrupted run is a real ``capsule sweep`` subprocess killed with SIGKILL (no cleanup
at all) once some chunks are on disk. The resumed run (the same command line) must keep
those chunks untouched (not recomputed), compute the rest, and give a Dataset identical
to an uninterrupted sweep's.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import xarray as xr

from capsule.cli import main
from capsule.kernels import KernelOptions
from capsule.sweep import grid_from_strings, open_sweep, parts_folder, run_sweep

# Exact Stribeck (integrated arcs): slow enough per chunk to be caught mid-way.
GRID = {"mu": "0.1:0.8:0.05", "beta": "0.1:0.6:0.025", "omega": "1:2:0.025"}  # 15 x 21 x 41
CHUNK = 200
ARGS = [
    "--mu", GRID["mu"], "--beta", GRID["beta"], "--omega", GRID["omega"],
    "--friction", "stribeck", "--delta", "2", "--chunk-size", str(CHUNK), "--no-progress",
]  # fmt: skip


def _sweep_command(out) -> list[str]:
    return [sys.executable, "-m", "capsule", "sweep", *ARGS, "--out", str(out)]


def test_kill_and_resume_gives_identical_results(tmp_path, capsys) -> None:
    spec = grid_from_strings(
        **GRID, delta="2", options=KernelOptions(friction="stribeck"), chunk_size=CHUNK
    )
    out = tmp_path / "resumed.nc"
    parts = parts_folder(out)
    log = tmp_path / "interrupted.log"
    with open(log, "wb") as stderr:
        proc = subprocess.Popen(
            _sweep_command(out), stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=True
        )
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            done = sorted(parts.glob("chunk-*.npz")) if parts.exists() else []
            if len(done) >= 3 or proc.poll() is not None:
                break
            time.sleep(0.005)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL, log.read_text()[-2000:]
    kept = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in parts.glob("chunk-*.npz")}
    assert 3 <= len(kept) < spec.n_chunks  # killed mid-way, some chunks written
    assert not out.exists()

    # Resume with the same command line (in this process: one numba compilation less).
    assert main(["sweep", *ARGS, "--out", str(out), "--keep-parts", "--json"]) == 0
    assert f'"chunks_resumed": {len(kept)}' in capsys.readouterr().out
    for name, (mtime, data) in kept.items():  # finished chunks were neither redone nor lost
        path = parts / name
        assert path.stat().st_mtime_ns == mtime and path.read_bytes() == data
    assert len(list(parts.glob("chunk-*.npz"))) == spec.n_chunks

    reference = run_sweep(spec, tmp_path / "uninterrupted.nc", progress=False)
    result = open_sweep(out)
    # Other work may be committed while this test runs: the commit attribute may differ.
    for ds in (result, reference):
        ds.attrs.pop("git_commit")
    xr.testing.assert_identical(result, reference)
