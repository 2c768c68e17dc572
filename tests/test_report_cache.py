"""The report's result cache: a finished background job of the same code is read back,
never recomputed; anything else is a miss (``reports.cache``)."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from reports.cache import ResultCache, code_stamp
from reports.sections import BuildContext


def _square_and_count(calls: str, x: float) -> float:
    """A job that leaves one line in ``calls`` per run (worker side)."""
    with open(calls, "a", encoding="utf-8") as file:
        file.write("run\n")
    return x * x


def test_a_stored_result_is_read_back_under_the_same_job_only(tmp_path: Path) -> None:
    cache = ResultCache(tmp_path)
    key = cache.key("job", _square_and_count, ("a", 0.1), {})
    assert key is not None and key.startswith(code_stamp() + "-")
    assert cache.load(key) == (False, None)
    cache.store(key, {"Xp": 1.25})
    assert cache.load(key) == (True, {"Xp": 1.25})
    assert cache.key("job", _square_and_count, ("a", 0.1), {}) == key
    # One ulp in an argument, another name or another function: another job.
    assert cache.key("job", _square_and_count, ("a", 0.1 + 2**-56), {}) != key
    assert cache.key("other", _square_and_count, ("a", 0.1), {}) != key
    assert cache.key("job", abs, ("a", 0.1), {}) != key
    assert cache.key("job", _square_and_count, ("a",), {"x": 0.1}) != key


def test_unpicklable_arguments_are_never_cached(tmp_path: Path) -> None:
    cache = ResultCache(tmp_path)
    key = cache.key("job", _square_and_count, (lambda: 1,), {})
    assert key is None
    cache.store(key, 1.0)
    assert cache.load(key) == (False, None) and not list(tmp_path.iterdir())


def test_a_damaged_entry_is_a_miss_and_is_removed(tmp_path: Path) -> None:
    cache = ResultCache(tmp_path)
    key = cache.key("job", _square_and_count, (1.0,), {})
    cache.store(key, [1.0, 2.0])
    path = tmp_path / f"{key}.pickle"
    path.write_bytes(pickle.dumps([1.0, 2.0])[:-3])
    assert cache.load(key) == (False, None)
    assert not path.exists()


def test_recompute_reads_nothing_and_stores_the_new_result(tmp_path: Path) -> None:
    key = ResultCache(tmp_path).key("job", _square_and_count, (1.0,), {})
    ResultCache(tmp_path).store(key, "old")
    again = ResultCache(tmp_path, read=False)
    assert again.load(key) == (False, None)
    again.store(key, "new")
    assert ResultCache(tmp_path).load(key) == (True, "new")


def test_entries_of_other_code_are_removed_when_a_result_is_stored(tmp_path: Path) -> None:
    stale = tmp_path / "0123456789abcdef-000000000000000000000000.pickle"
    stale.write_bytes(pickle.dumps("from other code"))
    cache = ResultCache(tmp_path)
    cache.store(cache.key("job", _square_and_count, (2.0,), {}), 4.0)
    assert not stale.exists() and len(list(tmp_path.glob("*.pickle"))) == 1


@pytest.mark.slow
def test_a_second_build_reads_a_finished_job_instead_of_running_it(tmp_path: Path) -> None:
    calls = tmp_path / "calls.txt"
    results = []
    for build in ("first", "second"):
        ctx = BuildContext(files_dir=tmp_path / build, cache=ResultCache(tmp_path / "cache"))
        try:
            ctx.submit("square", _square_and_count, str(calls), 3.0, lane="one")
            ctx.submit("kept out", _square_and_count, str(calls), 4.0, reusable=False)
            results.append((ctx.result("square"), ctx.result("kept out")))
        finally:
            ctx.shutdown()
        reused = ctx.job_times["square"].get("reused", False)
        assert reused is (build == "second")
        assert not ctx.job_times["kept out"].get("reused", False)
    assert results == [(9.0, 16.0), (9.0, 16.0)]
    # Three runs: both jobs of the first build, the one kept out of the cache again.
    assert calls.read_text(encoding="utf-8").count("run") == 3


def test_the_folder_is_private_and_can_be_moved_or_turned_off(tmp_path, monkeypatch) -> None:
    from reports.cache import default_folder

    monkeypatch.setenv("CAPSULE_REPORT_CACHE", "off")
    assert default_folder() is None
    monkeypatch.setenv("CAPSULE_REPORT_CACHE", str(tmp_path / "kept"))
    folder = default_folder()
    assert folder == tmp_path / "kept" and folder.stat().st_mode & 0o077 == 0
    open_folder = tmp_path / "open"
    open_folder.mkdir(mode=0o777)
    open_folder.chmod(0o777)  # others may write: pickles from it are never read
    monkeypatch.setenv("CAPSULE_REPORT_CACHE", str(open_folder))
    assert default_folder() is None


@pytest.mark.slow
def test_a_map_sweep_kept_between_builds_is_assembled_not_computed(tmp_path, monkeypatch):
    """The maps' sweeps keep their chunks in the cache's folder (the sweep engine's own
    resume): the second build's file is the first's, byte for byte, without one chunk
    computed; a grid never kept is computed."""
    import capsule.sweep
    from reports.sections.maps import compute_sweep

    axes = {"mu": "0.2:0.6:0.1", "beta": "0.3", "omega": "1.0:2.0:0.25"}
    options = {"solver": "exact", "k": 5, "steady_values": True}
    kept = str(tmp_path / "kept")
    for build in ("first", "second"):
        (tmp_path / build).mkdir()
    compute_sweep(str(tmp_path / "first"), axes, "cube", options, kept)

    def no_chunk(*args, **kwargs):
        raise AssertionError("a kept chunk was computed again")

    monkeypatch.setattr(capsule.sweep, "compute_chunk", no_chunk)
    compute_sweep(str(tmp_path / "second"), axes, "cube", options, kept)
    first, second = ((tmp_path / b / "cube.nc").read_bytes() for b in ("first", "second"))
    assert first == second
    with pytest.raises(AssertionError, match="computed again"):
        compute_sweep(str(tmp_path / "second"), {**axes, "beta": "0.4"}, "cube", options, kept)
