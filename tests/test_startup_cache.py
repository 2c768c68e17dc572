"""Compiled kernels are kept on disk: a second process loads them instead of compiling.

One cold compilation of the exact solver's map kernel (the cost of the first run of an installation)
into an empty temporary ``NUMBA_CACHE_DIR``: the session's own while nothing is cached in
it (conftest.py runs this file first), so the rest of the suite loads these kernels; then
a second process, through the command line, must use that cache: no compile message, the
same numbers, clean ``--json`` stdout.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numba
import pytest

ROOT = Path(__file__).resolve().parents[1]
COMPILING = "capsule: compiling the map kernel of the exact solver"

_POINTS = """
import json, sys
import numpy as np
from capsule.kernels import KernelOptions, compute_points
out = compute_points(np.array([0.4, 0.2]), np.array([0.3, 0.6]), np.array([1.7, 1.2]),
                     KernelOptions())
print(json.dumps([float(v) for v in out["Xp"]]))
print("scipy.linalg" in sys.modules)
"""


def _run(argv: list[str], env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        argv, capture_output=True, text=True, env=env, cwd=cwd, timeout=900, check=True
    )


def _environment(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "CAPSULE_QUIET")}
    env["PYTHONPATH"] = str(ROOT)
    env.update(extra)
    return env


def _empty_session_cache() -> Path | None:
    """This session's kernel cache (``NUMBA_CACHE_DIR``, see conftest.py) if nothing is
    cached in it yet: the cold compilation then fills it for the rest of the session."""
    folder = os.environ.get("NUMBA_CACHE_DIR")
    if not folder or not Path(folder).is_dir() or any(Path(folder).rglob("*.nbi")):
        return None
    return Path(folder)


@pytest.fixture(scope="module")
def first_runs(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[Path, list[subprocess.CompletedProcess]]:
    """The first two processes of an installation, started together: nothing is cached,
    so one compiles the kernels while the other waits for it (the compile lock) and then
    loads them."""
    cache = _empty_session_cache() or tmp_path_factory.mktemp("numba-cache")
    env = _environment(NUMBA_CACHE_DIR=str(cache))
    started = [
        subprocess.Popen(
            [sys.executable, "-c", _POINTS],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            cwd=ROOT,
        )
        for _ in range(2)
    ]
    runs = []
    for process in started:
        out, err = process.communicate(timeout=900)
        assert process.returncode == 0, err
        runs.append(subprocess.CompletedProcess(process.args, 0, out, err))
    return cache, runs


@pytest.fixture(scope="module")
def first_run(first_runs) -> tuple[Path, subprocess.CompletedProcess]:
    """The one of the first two processes that compiled the kernels."""
    cache, runs = first_runs
    compiled = [run for run in runs if COMPILING in run.stderr]
    return cache, (compiled or runs)[0]


@pytest.mark.slow
def test_processes_started_together_compile_once(first_runs) -> None:
    _, runs = first_runs
    compiling = [run for run in runs if COMPILING in run.stderr]
    assert len(compiling) == 1, [run.stderr for run in runs]
    (waiting,) = [run for run in runs if run is not compiling[0]]
    assert "compil" not in waiting.stderr.replace("waiting for another process compiling", "")
    assert runs[0].stdout.splitlines()[0] == runs[1].stdout.splitlines()[0]  # the same Xp


@pytest.mark.slow
def test_first_run_announces_the_compilation_and_writes_the_cache(first_run) -> None:
    cache, done = first_run
    lines = done.stderr.splitlines()
    assert sum(line.startswith(COMPILING) for line in lines) == 1, done.stderr
    assert str(cache) in done.stderr  # says where the compiled code is kept
    assert any(line.startswith("capsule: compiled the map kernel of the exact") for line in lines)
    indexes = {path.name.split("-")[0] for path in cache.rglob("*.nbi")}
    assert {"points._exact_kernel", "exact.exact_point"} <= indexes
    # Exact points only: the smoothed solver's kernels are not compiled.
    assert not {name for name in indexes if "smoothed" in name}, indexes
    assert list(cache.rglob("*.nbc")), "no compiled code was written"


@pytest.mark.slow
def test_cache_stamp_holds_the_build_key(first_run) -> None:
    """Freshness covers the package version and derivation, not only the kernel's file."""
    from capsule.kernels.cache import build_key

    cache, _ = first_run
    (index,) = cache.rglob("points._exact_kernel-*.nbi")
    with index.open("rb") as handle:
        assert pickle.load(handle) == numba.__version__
        stamp, overloads = pickle.loads(handle.read())
    assert stamp[1] == build_key() and overloads


@pytest.mark.slow
def test_nothing_is_written_into_the_source_tree(first_run) -> None:
    for package in ("capsule", "derivation"):
        assert not list((ROOT / package).rglob("*.nbi")), package


@pytest.mark.slow
def test_second_process_uses_the_cache(first_run, tmp_path: Path) -> None:
    cache, first = first_run
    env = _environment(NUMBA_CACHE_DIR=str(cache))
    again = _run([sys.executable, "-c", _POINTS], env, ROOT)
    assert "compil" not in again.stderr, again.stderr
    first_xp, first_linalg = first.stdout.splitlines()
    again_xp, again_linalg = again.stdout.splitlines()
    assert json.loads(again_xp) == json.loads(first_xp)
    # Compiling refreshes numba's registries (numba.np.linalg imports scipy.linalg);
    # loading the cached kernel does not (capsule.kernels.cache._load_overload).
    assert (first_linalg, again_linalg) == ("True", "False")
    argv = [sys.executable, "-m", "capsule", "sweep", "--mu", "0.4", "--beta", "0.3"]
    argv += ["--omega", "1.2:1.7:0.1", "--json", "--out", str(tmp_path / "map.nc")]
    sweep = _run(argv, env, tmp_path)
    assert "compil" not in sweep.stderr, sweep.stderr
    assert json.loads(sweep.stdout)["points"] == 6


_REFRESH_SYMBOLS = """
import json
import llvmlite.binding as ll

registered = []
add_symbol, load_library = ll.add_symbol, ll.load_library_permanently


def logged_add(name, address):
    registered.append(name)
    add_symbol(name, address)


def logged_load(name):
    registered.append("library " + name)
    load_library(name)


ll.add_symbol, ll.load_library_permanently = logged_add, logged_load
from numba.core.registry import cpu_target
from capsule.kernels import cache

context = cpu_target.target_context
before = len(registered)
cache.prepare_runtime(context)
light = set(registered)
context.refresh()
print(json.dumps([len(light) - before, sorted(set(registered) - light)]))
"""


@pytest.mark.slow
def test_cached_load_registers_every_symbol_the_refresh_would() -> None:
    """The cached kernels load without numba's registry refresh: sound only while that
    refresh registers no run-time symbol (``llvmlite.binding.add_symbol``) or library the
    light load does not; a kernel linking to a missing symbol would abort the process."""
    from capsule.kernels.cache import LIGHT_LOAD

    assert LIGHT_LOAD
    done = _run([sys.executable, "-c", _REFRESH_SYMBOLS], _environment(), ROOT)
    light_count, only_by_refresh = json.loads(done.stdout)
    assert only_by_refresh == []
    assert light_count > 0  # the NRT's symbols and the hash secrets: the logging works


@pytest.mark.slow
def test_cache_folder_rules(tmp_path: Path) -> None:
    """XDG_CACHE_HOME when set; never creates a missing home; NUMBA_CACHE_DIR wins."""
    probe = "from capsule.kernels.cache import cache_directory; print(cache_directory())"
    xdg = tmp_path / "xdg"
    env = _environment(XDG_CACHE_HOME=str(xdg))
    done = _run([sys.executable, "-c", probe], env, tmp_path)
    assert Path(done.stdout.strip()) == xdg / "capsule" / "numba"
    missing_home = tmp_path / "no-such-home"
    env = _environment(HOME=str(missing_home), TMPDIR=str(tmp_path))
    env.pop("XDG_CACHE_HOME", None)
    done = _run([sys.executable, "-c", probe], env, tmp_path)
    assert not missing_home.exists()
    assert Path(done.stdout.strip()) == tmp_path / f"capsule-numba-{os.getuid()}"
    chosen = tmp_path / "numba-dir"
    env = _environment(NUMBA_CACHE_DIR=str(chosen), XDG_CACHE_HOME=str(xdg))
    done = _run([sys.executable, "-c", probe], env, tmp_path)
    assert Path(done.stdout.strip()) == chosen


def test_compile_message_only_when_numba_compiles(capsys, monkeypatch) -> None:
    from capsule import progress
    from capsule.kernels.cache import call_compiled

    monkeypatch.setattr(progress, "_quiet", False)

    @numba.njit(cache=False)
    def twice(x):
        return 2.0 * x

    assert call_compiled(twice, "a probe", 1.5) == 3.0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("capsule: compiling a probe (") and err[0].endswith(") ...")
    assert err[1].startswith("capsule: compiled a probe in ") and err[1].endswith(" s")
    assert call_compiled(twice, "a probe", 2.5) == 5.0
    assert capsys.readouterr().err == ""
