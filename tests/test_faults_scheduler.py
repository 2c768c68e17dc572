"""``sweep --scheduler``: the trust Dask needs is stated, and a dead address is one line."""

from __future__ import annotations

import socket

import pytest

from capsule.cli import build_parser, main
from capsule.sweep import remote_scheduler_warning


def _closed_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]  # nothing listens here once the socket is closed


def test_help_says_dask_trusts_the_scheduler(capsys) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["sweep", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--scheduler" in text and "trusts the scheduler" in text


@pytest.mark.parametrize(
    ("address", "remote"),
    [
        ("tcp://127.0.0.1:8786", False),
        ("tcp://localhost:8786", False),
        ("tcp://[::1]:8786", False),
        ("tcp://192.0.2.7:8786", True),
        ("tls://scheduler.example.org:8786", True),
    ],
)
def test_a_scheduler_off_this_machine_is_warned_about(address: str, remote: bool) -> None:
    warning = remote_scheduler_warning(address)
    assert (warning is not None) == remote
    if remote:
        assert address in warning and "trusts" in warning


def test_a_closed_port_is_a_one_line_error(tmp_path, capsys) -> None:
    address = f"tcp://127.0.0.1:{_closed_port()}"
    out = tmp_path / "x.nc"
    argv = ["sweep", "--mu", "0.4", "--beta", "0.3", "--omega", "1.7", "--no-progress"]
    assert main([*argv, "--scheduler", address, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and "\n" not in err
    assert address in err and "connect" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no parts folder, no lock
