"""Where numba keeps the compiled kernels between processes, and when it must recompile.

Every kernel is jitted with ``cache=ENABLED`` (True unless this numba lacks the cache
internals used here, or no folder is writable). Importing this module registers a numba cache
locator for the files of ``capsule`` and ``derivation`` (other code jitted in the same
process keeps numba's own rules). Its folder:

1. ``NUMBA_CACHE_DIR`` if set (numba's own setting, respected as it is);
2. otherwise ``$XDG_CACHE_HOME/capsule/numba``, or ``~/.cache/capsule/numba`` when the home
   folder exists (it is never created);
3. otherwise a private folder in the system temporary directory.

The package's source tree is never written to, so a read-only install works as well as an
editable one. A compiled kernel inlines the functions it calls and the module constants it
reads, which numba's own check (the content of the kernel's own file) does not see; so the
freshness stamp also holds :func:`build_key`: the package version, the derivation's hash
(``capsule.provenance.derivation_hash``, which covers the generated model functions), the
content of the kernel sources and of the modules whose constants they freeze, and the
SciPy version (the DOP853 coefficients). When any of these changes the cache is stale and
numba recompiles, overwriting the stale entries (the folder does not grow per version).

Loading a cached kernel skips numba's refresh of its compiler registries, which a load
does not need (:func:`_load_overload`; a compilation still refreshes them).

A cache entry that cannot be loaded (garbage, empty or truncated index or data files) is
discarded, with one stderr line naming it and its folder, and the kernel is compiled again
(:func:`_discard`). Processes started together on an empty cache compile each kernel once:
a kernel is compiled under a file lock beside its entry (:func:`compile_lock`, ``flock``);
the others wait, then load what the first saved.

``NUMBA_CACHE_LOCATOR_CLASSES`` (numba's override of the locator list) disables all this.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import glob
import hashlib
import os
import stat
import sys
import tempfile
import time
from collections.abc import Iterator
from importlib import import_module
from pathlib import Path

from numba.core import caching, config

from capsule.progress import step

_CAPSULE_DIR = Path(__file__).resolve().parents[1]
_DERIVATION_DIR = _CAPSULE_DIR.parent / "derivation"
_FROZEN_SOURCES = (
    "capsule/kernels/*.py",
    "capsule/solvers/creep.py",
    "capsule/solvers/drive.py",
    "capsule/results.py",
    "capsule/parameters.py",
)
"""Files whose code or constants end up inside the compiled kernels."""


@functools.cache
def build_key() -> str:
    """Hex digest that changes whenever a compiled kernel could have changed (see above)."""
    import scipy

    from capsule import __version__
    from capsule.provenance import derivation_hash

    digest = hashlib.sha256()
    digest.update(f"capsule {__version__}\0scipy {scipy.__version__}\0".encode())
    digest.update(derivation_hash().encode())
    root = _CAPSULE_DIR.parent
    for pattern in _FROZEN_SOURCES:
        for path in sorted(root.glob(pattern)):
            digest.update(path.relative_to(root).as_posix().encode() + b"\0")
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def _private(folder: Path) -> bool:
    """Owned by this user and not writable by others (a shared /tmp must not feed us code)."""
    try:
        info = folder.stat()
    except OSError:
        return False
    if not hasattr(os, "getuid"):  # no POSIX owners (Windows): a per-user temp folder
        return True
    return info.st_uid == os.getuid() and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


@functools.cache
def cache_directory() -> Path | None:
    """The folder the kernels are cached in (rules in the module docstring), or None."""
    if config.CACHE_DIR:
        folder = Path(config.CACHE_DIR)
        return folder if _writable(folder) else None
    candidates = []
    if os.environ.get("XDG_CACHE_HOME"):
        candidates.append(Path(os.environ["XDG_CACHE_HOME"]) / "capsule" / "numba")
    try:
        home = Path.home()
    except (RuntimeError, KeyError):
        home = None
    if home is not None and home.is_dir():
        candidates.append(home / ".cache" / "capsule" / "numba")
    for folder in candidates:
        if _writable(folder):
            return folder
    user = os.getuid() if hasattr(os, "getuid") else "user"
    private = Path(tempfile.gettempdir()) / f"capsule-numba-{user}"
    try:
        private.mkdir(mode=0o700, exist_ok=True)
    except OSError:
        return None
    return private if _private(private) and _writable(private) else None


def _is_package_file(path: str) -> bool:
    resolved = Path(path).resolve()
    return any(resolved.is_relative_to(folder) for folder in (_CAPSULE_DIR, _DERIVATION_DIR))


_LOCATOR_BASES = tuple(
    getattr(caching, name, None) for name in ("_SourceFileBackedLocatorMixin", "_CacheLocator")
)
_CACHE_IMPLEMENTATION = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)

if None not in _LOCATOR_BASES:

    class PackageCacheLocator(*_LOCATOR_BASES):
        """numba cache locator for this package's files: :func:`cache_directory`, stamped
        with the source file's content and :func:`build_key`."""

        def __init__(self, py_func, py_file: str) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            subfolder = self.get_suitable_cache_subpath(py_file)
            self._cache_path = str(cache_directory() / subfolder)

        def get_cache_path(self) -> str:
            return self._cache_path

        def get_source_stamp(self) -> object:
            return (super().get_source_stamp(), build_key())

        @classmethod
        def from_function(cls, py_func, py_file: str):
            if not _is_package_file(py_file) or cache_directory() is None:
                return None
            return super().from_function(py_func, py_file)


def _register() -> bool:
    """Put the locator first in numba's list; False if this numba has no such list or
    there is no writable folder (then the kernels are compiled in every process)."""
    locators = getattr(_CACHE_IMPLEMENTATION, "_locator_classes", None)
    if None in _LOCATOR_BASES or not isinstance(locators, list) or cache_directory() is None:
        return False
    if PackageCacheLocator not in locators:
        locators.insert(0, PackageCacheLocator)
    return True


ENABLED = _register()
"""Whether the kernels are cached on disk (their ``numba.njit(cache=ENABLED)``)."""


# numba's own, from the base class (the subclass is what gets the replacement below).
_NUMBA_LOAD_OVERLOAD = getattr(getattr(caching, "Cache", None), "load_overload", None)


def prepare_runtime(target_context) -> None:
    """Register the run-time symbols a cached kernel links against (see ``_load_overload``)."""
    from numba.core.runtime import nrt

    nrt.rtsys.initialize(target_context)
    import numba.cpython.hashing  # noqa: F401  (registers the hash-secret symbols)


def _load_overload(cache, sig, target_context):
    """``FunctionCache.load_overload`` for this package's kernels, without the registry refresh.

    numba refreshes the CPU target before every cache load: it imports and installs every
    typing and lowering registry it has (``numba.np.linalg`` with it, which imports
    ``scipy.linalg``), the largest fixed cost of a process that runs cached kernels
    (``benchmarks/bench_startup.py``). A cached kernel is machine code: loading it needs the run-time symbols it links against, not the
    compiler's registries. Those symbols are numba's C helpers (registered when the CPU
    context is made), the NRT's and the string-hash secrets (``prepare_runtime``) and the
    thread pool of a parallel kernel (the cached result's own ``reload_init``); that the
    refresh registers no other symbol is tested (``tests/test_startup_cache.py``). A
    compilation still refreshes everything (numba's compiler does so itself), so a cache
    miss compiles as before.
    """
    prepare_runtime(target_context)
    with cache._guard_against_spurious_io_errors():
        return cache._load_overload(sig, target_context)


def _load_overload_dispatch(self, sig, target_context):
    if not _is_ours(self):
        return _NUMBA_LOAD_OVERLOAD(self, sig, target_context)
    try:
        if LIGHT_LOAD:
            return _load_overload(self, sig, target_context)
        return _NUMBA_LOAD_OVERLOAD(self, sig, target_context)
    except Exception as error:  # garbage, empty, truncated: pickle, EOF, rebuild errors
        _discard(self, error)
        return None  # a cache miss: numba compiles the kernel and saves a sound entry


def _is_ours(cache) -> bool:
    impl = getattr(cache, "_impl", None)
    return ENABLED and isinstance(getattr(impl, "locator", None), PackageCacheLocator)


def _discard(cache, error: Exception) -> None:
    """Remove a cache entry that cannot be loaded (its index and data files), with one
    stderr line naming it and its folder; the kernel is then compiled afresh."""
    cache_file = cache._cache_file
    folder = Path(cache_file._cache_path)
    index = Path(cache_file._index_path)
    base = index.name[: -len(".nbi")]
    for path in [index, *folder.glob(glob.escape(base) + ".*.nbc")]:
        with contextlib.suppress(OSError):
            path.unlink()
    reason = " ".join(str(error).split())[:80] or "no detail"
    print(
        f"capsule: discarded the damaged kernel cache entry {base} in {folder} "
        f"({type(error).__name__}: {reason}); compiling it again",
        file=sys.stderr,
        flush=True,
    )


_FUNCTION_CACHE = getattr(caching, "FunctionCache", None)
LIGHT_LOAD = (
    ENABLED
    and _NUMBA_LOAD_OVERLOAD is not None
    and _FUNCTION_CACHE is not None
    and all(
        hasattr(_FUNCTION_CACHE, name)
        for name in ("_load_overload", "_guard_against_spurious_io_errors")
    )
)
"""Whether this package's cached kernels load without numba's registry refresh (False
with a numba lacking the internals used; its kernels then load as numba loads them)."""
if ENABLED and _NUMBA_LOAD_OVERLOAD is not None and _FUNCTION_CACHE is not None:
    _FUNCTION_CACHE.load_overload = _load_overload_dispatch


# --- one compilation per kernel across processes -------------------------------------
#
# Processes started together on an empty cache (the report's workers, parallel test
# runs) would each compile the same kernels. Each kernel of this package is compiled
# under an exclusive flock on ``NAME.lock`` beside its cache entry: the others wait,
# then find the entry on disk and load it. Locks are taken inside numba's own (in-process)
# compiler lock, so the threads of one process never wait on each other's file lock; a
# kernel's compilation takes the locks of the kernels it calls while holding its own,
# always from caller to callee, and the call graph has no cycles: no deadlock. The
# operating system releases a lock when its process dies, so a killed compilation blocks
# nobody.

_HELD: dict[str, tuple[int, int]] = {}
"""The compile locks this process holds: lock path -> (file descriptor, depth)."""


def _lock_path(dispatcher) -> Path | None:
    cache = getattr(dispatcher, "_cache", None)
    if cache is None or not _is_ours(cache):
        return None
    index = Path(cache._cache_file._index_path)
    return index.with_name(index.name[: -len(".nbi")] + ".lock")


@contextlib.contextmanager
def compile_lock(dispatcher, description: str | None = None) -> Iterator[None]:
    """Hold the compile lock of ``dispatcher`` (re-entrant in this process; nothing for a
    kernel not cached by this package). Call with numba's global compiler lock held."""
    path = _lock_path(dispatcher)
    key = str(path)
    if path is None:
        yield
        return
    if key in _HELD:
        handle, depth = _HELD[key]
        _HELD[key] = (handle, depth + 1)
        try:
            yield
        finally:
            handle, depth = _HELD[key]
            _HELD[key] = (handle, depth - 1)
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    except OSError:  # no lock possible here (read-only cache): compile as numba would
        yield
        return
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            what = description or f"the kernel {dispatcher.py_func.__qualname__}"
            step(f"waiting for another process compiling {what} into {path.parent} ...")
            fcntl.flock(handle, fcntl.LOCK_EX)
        _HELD[key] = (handle, 1)
        try:
            yield
        finally:
            del _HELD[key]
    finally:
        os.close(handle)  # releases the flock


def _compile_locked(self, sig):
    """``Dispatcher.compile`` under the kernel's compile lock (this package's kernels)."""
    from numba.core.compiler_lock import global_compiler_lock

    with global_compiler_lock, compile_lock(self):
        return _NUMBA_COMPILE(self, sig)


_DISPATCHER = getattr(import_module("numba.core.dispatcher"), "Dispatcher", None)
_NUMBA_COMPILE = getattr(_DISPATCHER, "compile", None)
COMPILE_LOCK = ENABLED and _NUMBA_COMPILE is not None
"""Whether concurrent processes wait for one compilation of each kernel (False with a
numba lacking ``Dispatcher.compile``: each process then compiles what it misses)."""
if COMPILE_LOCK:
    _DISPATCHER.compile = _compile_locked


def _cached_signatures(dispatcher) -> int:
    """How many signatures of ``dispatcher`` have a fresh on-disk cache entry (0 if unknown)."""
    try:
        return len(dispatcher._cache._cache_file._load_index())
    except Exception:  # a numba without these internals: announce the compilation anyway
        return 0


def call_compiled(dispatcher, description: str, *args):
    """``dispatcher(*args)``, announcing on stderr when numba has to compile it first.

    Before a call that will compile (nothing in memory, nothing fresh on disk) prints
    ``capsule: compiling DESCRIPTION ...``; after any call that did compile, the time it
    took. Calls served from memory or from the disk cache print nothing.
    """
    if dispatcher.signatures:
        return dispatcher(*args)
    from numba.core.compiler_lock import global_compiler_lock

    # Compiled (or loaded) under the kernel's lock, then run outside it: another process
    # waits for the compilation only, never for this run.
    with global_compiler_lock, compile_lock(dispatcher, description):
        if not dispatcher.signatures:
            if _cached_signatures(dispatcher) == 0:
                where = cache_directory()
                note = f"once, kept in {where}" if where else "no writable cache folder"
                step(f"compiling {description} ({note}) ...")
            misses = sum(dispatcher.stats.cache_misses.values())
            start = time.perf_counter()
            dispatcher.compile(tuple(dispatcher.typeof_pyval(a) for a in args))
            if sum(dispatcher.stats.cache_misses.values()) > misses:
                step(f"compiled {description} in {time.perf_counter() - start:.1f} s")
    return dispatcher(*args)
