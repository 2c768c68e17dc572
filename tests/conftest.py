"""Shared fixtures.

``quick_report_builds``: the two ``--quick`` report builds of the whole test session
(the report's tests share them; a quick build is the slowest thing the report tests do,
so it runs exactly twice per session, the second only to check byte-identity).
"""

from __future__ import annotations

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
# NUMBA_CACHE_DIR says otherwise: one temporary cache per session, shared by the
# subprocesses the tests start (they compile once per session, not once per process).
_NUMBA_CACHE_DIR = None
if "NUMBA_CACHE_DIR" not in os.environ:
    _NUMBA_CACHE_DIR = tempfile.mkdtemp(prefix="capsule-tests-numba-")
    os.environ["NUMBA_CACHE_DIR"] = _NUMBA_CACHE_DIR


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The kernel-cache tests first: their cold compilation of the map kernels then goes
    into the session's still empty cache (``tests/test_startup_cache.py``), and every later
    test loads those kernels instead of compiling them a second time."""
    first = [item for item in items if item.path.name == "test_startup_cache.py"]
    if first:
        items[:] = first + [item for item in items if item.path.name != "test_startup_cache.py"]


def pytest_unconfigure(config: pytest.Config) -> None:
    for folder in (_MPLCONFIGDIR, _NUMBA_CACHE_DIR):
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="session")
def quick_report_builds(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    """Two ``--quick`` builds of the default report, each in its own session temp folder.

    The second runs while another process keeps a core busy: a result that depends on the
    machine's load (a wall-clock limit anywhere in the build) makes the two PDFs differ.
    """
    import subprocess
    import sys

    from reports.build import build_report
    from reports.sections.provenance import collect

    # The same provenance record for both: other work may commit to the tree between the
    # two builds, and the commit is printed in the PDF.
    provenance = collect()
    first = build_report(
        tmp_path_factory.mktemp("report_a") / "report.pdf", quick=True, provenance=provenance
    )
    load = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        second = build_report(
            tmp_path_factory.mktemp("report_b") / "report.pdf", quick=True, provenance=provenance
        )
    finally:
        load.kill()
        load.wait()
    return first, second


@pytest.fixture(scope="session")
def quick_report(quick_report_builds: tuple[Any, Any]) -> Any:
    """The first quick build (what tests that only read a report use)."""
    return quick_report_builds[0]
