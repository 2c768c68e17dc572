"""Shared fixtures.

``quick_report``: the ``--quick`` report build of the whole test session (the report's
tests share it: a quick build is the slowest thing they do, so it runs once per session);
``quick_report_under_load``: its optimal-control section built again beside a busy
process, to check that the build does not depend on the machine's load.
"""

from __future__ import annotations

import functools
import os
import shutil
import tempfile
from typing import Any

import pytest

# Matplotlib (imported by the report, its worker processes and the examples) writes its
# font cache under $HOME (~/.cache, ~/.config) unless MPLCONFIGDIR says otherwise: with
# HOME=/nonexistent_dir a quick build created that folder at the filesystem root. Tests
# keep it in a temporary folder (set before any test module imports matplotlib;
# subprocesses inherit it).
_MPLCONFIGDIR = None
if "MPLCONFIGDIR" not in os.environ:
    _MPLCONFIGDIR = tempfile.mkdtemp(prefix="capsule-tests-mpl-")
    os.environ["MPLCONFIGDIR"] = _MPLCONFIGDIR


# The compiled kernels' cache (capsule.kernels.cache) goes under $HOME too unless
# NUMBA_CACHE_DIR says otherwise: the tests keep one in the temporary folder, shared by
# the subprocesses they start and kept from one session to the next (a cold compilation
# of the kernels costs most of a minute on two cores: paid once per machine, not once per
# session, so that `pytest -m "not slow"` stays fast). numba's cache checks each entry
# against its source file and capsule.kernels.cache against the package version and the
# derivation, so a stale entry is recompiled, never loaded. tests/test_startup_cache.py
# compiles into an empty cache of its own.
def _kept_numba_cache() -> str:
    """The tests' kernel cache: this user's private folder in the temporary folder (a
    fresh one if that name is taken by a folder another user could write: numba's cache
    holds pickles, which run code when loaded)."""
    uid = os.getuid() if hasattr(os, "getuid") else None
    folder = os.path.join(
        tempfile.gettempdir(), f"capsule-tests-numba-{'user' if uid is None else uid}"
    )
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
        info = os.lstat(folder)
        private = os.path.isdir(folder) and not os.path.islink(folder)
        private = private and (uid is None or info.st_uid == uid) and not info.st_mode & 0o022
    except OSError:
        private = False
    return folder if private else tempfile.mkdtemp(prefix="capsule-tests-numba-")


if "NUMBA_CACHE_DIR" not in os.environ:
    os.environ["NUMBA_CACHE_DIR"] = _kept_numba_cache()

# `capsule report` keeps its background jobs' results under $HOME (reports.cache): the
# tests' builds compute everything (what they test), and write nothing there.
os.environ["CAPSULE_REPORT_CACHE"] = "off"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The kernel-cache tests first: while the tests' kernel cache is still empty (the
    first session on a machine), their cold compilation of the map kernels goes into it
    (``tests/test_startup_cache.py``), and every later test loads those kernels instead
    of compiling them a second time."""
    first = [item for item in items if item.path.name == "test_startup_cache.py"]
    if first:
        items[:] = first + [item for item in items if item.path.name != "test_startup_cache.py"]


def pytest_unconfigure(config: pytest.Config) -> None:
    if _MPLCONFIGDIR is not None:
        shutil.rmtree(_MPLCONFIGDIR, ignore_errors=True)


def _progress(config: pytest.Config, what: str):
    """A build's log lines on the terminal as they come (a build takes minutes: a silent
    session would look hung), prefixed with ``what``."""
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    capture = config.pluginmanager.get_plugin("capturemanager")

    def log(message: str) -> None:
        if reporter is None:
            return
        if capture is None:
            reporter.write_line(f"[{what}] {message}")
            return
        with capture.global_and_fixture_disabled():  # past pytest's capture, to the terminal
            reporter.write_line(f"[{what}] {message}")

    return log


def _once_per_run(request: pytest.FixtureRequest, tmp_path_factory, name: str, compute):
    """``compute(folder)`` once per test run: under pytest-xdist the first worker that asks
    computes it, holding a lock in the folder the workers share, and the others wait for
    it and read the pickled result; in one process it is simply computed."""
    if not hasattr(request.config, "workerinput"):  # one process: nothing to share
        return compute(tmp_path_factory.mktemp(name))
    import fcntl
    import pickle

    shared = tmp_path_factory.getbasetemp().parent  # the run's folder, above each worker's
    saved = shared / f"{name}.pickle"
    with open(shared / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if saved.is_file():
            return pickle.loads(saved.read_bytes())
        folder = shared / name
        folder.mkdir(exist_ok=True)
        result = compute(folder)
        saved.write_bytes(pickle.dumps(result))
        return result


@pytest.fixture(scope="session")
def quick_report(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Any:
    """The ``--quick`` build of the default report, once per test run (what the report's
    tests read; a third of the suite's work), in the run's temp folder; it prints its
    progress."""
    from reports.build import build_report

    def build(folder):
        return build_report(
            folder / "report.pdf",
            quick=True,
            provenance=_provenance(),
            log=_progress(request.config, "quick report"),
        )

    return _once_per_run(request, tmp_path_factory, "quick_report", build)


@pytest.fixture(scope="session")
def search_optimum_w3_u3(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Any:
    """The full default search of the basic problem with ``w_max = 3``, ``u_max = 3``
    (``ocp.solve``), once per test run: the search's tests and the one-sequence call's
    read the same answer."""
    from ocp import RotorProblem, solve

    return _once_per_run(
        request,
        tmp_path_factory,
        "search_optimum_w3_u3",
        lambda folder: solve(RotorProblem(w_max=3.0, u_max=3.0)),
    )


@pytest.fixture(scope="session")
def quick_report_under_load(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Any:
    """The optimal-control section (the parallel OCP solves, where a wall-clock limit
    would show first) built again as a ``--quick`` report of its own while another
    process keeps a core busy: its figures and numbers must be those of ``quick_report``."""
    import subprocess
    import sys

    from reports.build import build_report
    from reports.sections import optimal_control

    load = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        return build_report(
            tmp_path_factory.mktemp("report_b") / "report.pdf",
            quick=True,
            sections=[optimal_control.build],
            provenance=_provenance(),
            log=_progress(request.config, "quick report under load"),
        )
    finally:
        load.kill()
        load.wait()


@functools.cache
def _provenance() -> dict[str, Any]:
    """One provenance record for the session's builds: other work may commit to the tree
    between them, and the commit is printed in the PDF."""
    from reports.sections.provenance import collect

    return collect()
