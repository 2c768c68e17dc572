"""SIGTERM (what ``timeout``, batch schedulers and container stops send) ends a long
command like Ctrl-C: one line on stderr, exit status 143 (128 + SIGTERM), no traceback,
and the finished work kept. The report and the optimal-control search have their own
tests (tests/test_faults_report.py, tests/test_ocp_lifecycle.py); these cover the
sweep and the continuation, which share ``capsule.cli.main``'s handling.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from capsule.sweep import parts_folder

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals"),
]


def _start(arguments: list[str]) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "capsule", *arguments],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _terminate(process: subprocess.Popen) -> str:
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=120)
    return stderr


def _wait_for(condition, process: subprocess.Popen, seconds: float = 240) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and process.poll() is None and not condition():
        time.sleep(0.01)
    assert process.poll() is None, "the command ended before it could be stopped"


def test_sigterm_ends_a_sweep_with_143_keeping_its_chunks(tmp_path) -> None:
    out = tmp_path / "s.nc"
    parts = parts_folder(out)
    process = _start(
        [
            "sweep", "--mu", "0.1:0.8:0.05", "--beta", "0.1:0.6:0.025", "--omega", "1:2:0.025",
            "--friction", "stribeck", "--delta", "2", "--chunk-size", "20", "--no-progress",
            "--out", str(out),
        ]
    )  # fmt: skip
    _wait_for(lambda: parts.exists() and any(parts.glob("chunk-*.npz")), process)
    stderr = _terminate(process)
    assert process.returncode == 143, stderr
    assert "Traceback" not in stderr, stderr
    assert stderr.strip().splitlines()[-1] == "capsule sweep: terminated", stderr
    assert any(parts.glob("chunk-*.npz")), "finished chunks were lost"
    assert not out.exists()


def test_sigterm_ends_a_continuation_with_143_and_one_line(tmp_path) -> None:
    log = tmp_path / "continue.log"
    with open(log, "w") as stderr:
        # 90000 steps: far more work than the test waits for (the branch is stopped early).
        process = subprocess.Popen(
            [
                sys.executable, "-m", "capsule", "continue", "--param", "omega",
                "--from", "0.5", "--to", "2.5", "--points", "90000", "--max-points", "200000",
                "--out", str(tmp_path / "b.nc"),
            ],
            stdout=subprocess.DEVNULL,
            stderr=stderr,
            text=True,
        )  # fmt: skip
    # The command names the branch once its SIGTERM handler is in place, before the work
    # (a quiet machine may finish the whole branch before its first progress line).
    _wait_for(lambda: "continue: omega from" in log.read_text(), process)
    process.send_signal(signal.SIGTERM)
    process.wait(timeout=120)
    text = log.read_text()
    assert process.returncode == 143, text
    assert "Traceback" not in text, text
    assert text.strip().splitlines()[-1] == "capsule continue: terminated", text
    assert not (tmp_path / "b.nc").exists()
