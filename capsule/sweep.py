"""Parameter sweeps: grid specification, chunked and resumable computation, NetCDF maps.

A sweep evaluates the compiled kernels (``capsule.kernels``) on the Cartesian grid of
``mu, beta, omega`` and optionally ``delta`` and ``alpha0`` (paper, Table 2), in chunks of
consecutive grid points (C order over the dimensions). Each finished chunk is written
at once to ``OUT.parts/chunk-NNNNNN.npz`` (atomically: written aside, then renamed),
next to a ``manifest.json`` describing the sweep; an interrupted sweep resumes from the
chunks on disk, recomputing none and losing none. Each chunk records the code that
computed it (package version, derivation hash, hash of the package's source files, library
versions); on resume a chunk of any other code is named on stderr, discarded and
recomputed, so one file never mixes results of two versions of the code. Each chunk also records its index, the grid's hash and a
checksum of its numbers: a truncated, damaged or misplaced chunk is named, discarded and
recomputed, never used. The finished sweep is saved as NetCDF-4 with its provenance,
dimensions ``(mu, beta, omega[, delta][, alpha0])``, written by h5netcdf directly with
xarray's encoding (so a local sweep imports neither xarray nor Dask; ``open_sweep`` reads
it as an ``xarray.Dataset``); the parts folder is then removed.

Every point has ``status`` (``capsule.results.SimulationStatus``: 0 success, 1 lift-off,
-1 failed, CF flags) and ``merit_valid`` beside its ``regime`` code; the attributes
``success``, ``status`` and ``message`` summarise the sweep (``status_summary``). A
``capsule.Parameters`` gives the fixed values (``SweepSpec.from_parameters``,
``sweep_dataset(params, omega=..., ...)``).

Chunks are independent, so they can run on Dask distributed workers (an existing
scheduler, or a ``distributed.LocalCluster`` on loopback): each point's computation
does not depend on where or with which other points it runs, so results are
identical to the local run.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import json
import math
import os
import shutil
import socket
import sys
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from capsule.kernels import OUTPUT_FIELDS, KernelOptions, compute_points
from capsule.model import all_law_parameters, friction_law
from capsule.outputs import atomic_output, check_output_path
from capsule.parameters import (
    PERIOD_LIMIT,
    FrictionLaw,
    ParameterError,
    Parameters,
    check_periods,
    check_range,
)
from capsule.progress import advance, running, step
from capsule.results import REGIME_CODES, Regime, SimulationStatus
from capsule.solvers.drive import LIFT_OFF_TOLERANCE

LAW_DIMS = tuple(all_law_parameters())
"""The friction-law parameters of the registry (``mu`` first), each a possible axis."""
GRID_DIMS = ("mu", "beta", "omega", *LAW_DIMS[1:], "alpha0")
"""Dimension order of every sweep (``mu``, ``beta``, ``omega``, then the other law
parameters, ``delta`` first, and ``alpha0``, each only when swept)."""

TABLE2_GRID = {"mu": "0.02:1:0.01", "beta": "0.05:1.5:0.05", "omega": "0.5:2.5:0.05"}
"""The paper's Table 2 grid: 99 x 30 x 41 = 121,770 points."""

_AXIS_LIMITS = {
    **{
        p.name: {"low": p.low, "low_inclusive": p.low_inclusive}
        for p in all_law_parameters().values()
    },
    "beta": {"low": 0.0, "low_inclusive": False},
    "omega": {"low": 0.0, "low_inclusive": False},
    "alpha0": {},
}
_DECIMALS = 12  # grid values are rounded so that 0.1 + 2 * 0.05 prints as 0.2
DEFAULT_CHUNK_SIZE = 16384
"""Points per chunk: the unit of resuming and of a Dask task. Each chunk is one parallel
run of the compiled kernel, so larger chunks spend less time starting and joining the
threads and writing parts (the Table 2 cube is 8 chunks; the cost is timed by
``benchmarks/bench_startup.py``)."""
POINT_LIMIT = 2_000_000
"""Grid points a sweep computes unless raised (``max_points=``, ``--max-points``): about
16 times the paper's Table 2 cube, a few hundred MiB of results while assembling."""
BYTES_PER_POINT = 160  # results, their chunk copies and the assembled Dataset, per point
PARTS_SUFFIX = ".parts"
MANIFEST = "manifest.json"
MANIFEST_VERSION = 1


def _too_many_points(what: str, count: float, max_points: int) -> ParameterError:
    memory = count * BYTES_PER_POINT / 2**30
    return ParameterError(
        f"{what} has {count:.4g} grid points (about {memory:.3g} GiB), more than the limit "
        f"--max-points {max_points}; raise --max-points explicitly, or use coarser steps"
    )


def parse_axis(
    name: str, spec: str | float | Sequence[float], max_points: int = POINT_LIMIT
) -> np.ndarray:
    """Values of one grid axis from ``"A:B:STEP"`` (inclusive), ``"A"``, a number or a list.

    Raises ``ParameterError`` naming the axis when the range is malformed (not three
    numbers, ``STEP <= 0``, ``B < A``, ``(B - A) / STEP`` not a whole number), leaves
    the axis's allowed range or has more than ``max_points`` values (checked before the
    values are made).
    """
    if name not in _AXIS_LIMITS:
        raise ParameterError(f"unknown sweep axis {name!r}; axes are {', '.join(GRID_DIMS)}")
    if isinstance(spec, str):
        text = spec.strip()
        parts = text.split(":")
        try:
            numbers = [float(p) for p in parts]
        except ValueError:
            raise ParameterError(
                f"{name}: expected A:B:STEP or a single number, got {spec!r}"
            ) from None
        if len(numbers) == 1:
            values = np.array(numbers)
        elif len(numbers) == 3:
            start, stop, step = numbers
            if not all(math.isfinite(v) for v in numbers):
                raise ParameterError(f"{name}: range {spec!r} must be finite")
            if step <= 0:
                raise ParameterError(f"{name}: STEP must be > 0 in {spec!r}")
            if stop < start:
                raise ParameterError(f"{name}: B must be >= A in {spec!r}")
            count = (stop - start) / step
            if abs(count - round(count)) > 1e-9 * max(1.0, count):
                raise ParameterError(
                    f"{name}: (B - A) / STEP must be a whole number in {spec!r}, got {count:.6g}"
                )
            if count + 1 > max_points:
                raise _too_many_points(f"{name}: {spec!r}", count + 1, max_points)
            values = start + step * np.arange(round(count) + 1)
        else:
            raise ParameterError(f"{name}: expected A:B:STEP or a single number, got {spec!r}")
    else:
        values = np.atleast_1d(np.asarray(spec, dtype=float))
        if values.ndim != 1 or values.size == 0:
            raise ParameterError(f"{name}: expected one or more numbers")
    values = np.round(values.astype(np.float64), _DECIMALS) + 0.0  # no -0.0
    for value in (values.min(), values.max()):
        check_range(name, float(value), **_AXIS_LIMITS[name])
    if np.unique(values).size != values.size:
        raise ParameterError(f"{name}: values must be distinct")
    return values


def _hash(description: dict[str, Any]) -> str:
    text = json.dumps(description, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SweepSpec:
    """A grid and how to compute it.

    Attributes:
        axes: axis name -> values, for ``mu``, ``beta``, ``omega`` (required) and
            optionally ``delta``, ``alpha0``; values are validated by ``parse_axis``.
        options: the kernel options (friction, solver, eta, k, initial conditions).
        alpha0: initial rotor angle when not swept.
        law_values: the friction law's parameters other than ``mu`` when not swept
            (name -> value, e.g. ``{"delta": 2.0}`` for Stribeck decay, Eq. 15, or
            ``{"mu_static": 0.5}``); an absent ``delta`` is 0 (no decay), an absent
            ``mu_static`` follows ``mu``.
        chunk_size: grid points per chunk (the unit of resume and distribution).
        max_points: refuse grids of more points (``POINT_LIMIT`` by default).
        max_periods: refuse ``options.k + 1`` above it (``PERIOD_LIMIT`` by default).
    """

    axes: dict[str, np.ndarray]
    options: KernelOptions = field(default_factory=KernelOptions)
    alpha0: float = 0.0
    chunk_size: int = DEFAULT_CHUNK_SIZE
    max_points: int = POINT_LIMIT
    max_periods: int = PERIOD_LIMIT
    law_values: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        missing = [n for n in ("mu", "beta", "omega") if n not in self.axes]
        if missing:
            raise ParameterError(f"sweep needs the axes {', '.join(missing)}")
        axes = {
            n: parse_axis(n, self.axes[n], self.max_points) for n in GRID_DIMS if n in self.axes
        }
        count = math.prod(values.size for values in axes.values())
        if count > self.max_points:
            raise _too_many_points("the grid", count, self.max_points)
        check_periods(self.options.k, self.options.k + 1, self.max_periods)
        extra = set(self.axes) - set(GRID_DIMS)
        if extra:
            raise ParameterError(f"unknown sweep axis {sorted(extra)[0]!r}")
        object.__setattr__(self, "axes", axes)
        object.__setattr__(self, "alpha0", check_range("alpha0", self.alpha0))
        law = friction_law(self.options.friction, ParameterError)
        scalars = dict(self.law_values)
        for name, value in scalars.items():
            if name not in LAW_DIMS or name == "mu":
                raise ParameterError(f"{name!r} is not a scalar friction-law parameter")
            scalars[name] = all_law_parameters()[name].check(value, ParameterError)
            if name in axes and name in self.law_values:
                raise ParameterError(f"{name} is both an axis and a value")
        for name in LAW_DIMS:
            value = axes.get(name, scalars.get(name, 0.0))
            if name not in law.parameter_names and np.any(np.asarray(value) != 0.0):
                raise ParameterError(f"{name} must be 0 for friction={law.name!r}")
        object.__setattr__(self, "law_values", scalars)
        if int(self.chunk_size) != self.chunk_size or self.chunk_size < 1:
            raise ParameterError(f"chunk_size must be an integer >= 1, got {self.chunk_size}")
        object.__setattr__(self, "chunk_size", int(self.chunk_size))

    @classmethod
    def from_parameters(
        cls,
        params: Parameters,
        *,
        solver: str = "exact",
        k: int = 5,
        steady_values: bool = False,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        max_points: int = POINT_LIMIT,
        max_periods: int = PERIOD_LIMIT,
        **axes: str | float | Sequence[float],
    ) -> SweepSpec:
        """A sweep over ``axes`` with every other value from ``params``.

        The physics comes from ``params`` (``capsule.Parameters``): ``mu``, ``beta``,
        ``omega`` are one-value axes unless given in ``axes``; ``friction``, ``eta``,
        ``x0``, ``v0`` go to the kernel options; ``delta``, ``alpha0`` and the law's
        other parameters (``mu_static``) are fixed values unless given in ``axes``
        (``r``, ``g`` only convert to SI and play no part). ``axes``: parameter name ->
        values (a sequence, a number or an ``"A:B:STEP"`` range); each given one is a
        dimension of the sweep. ``solver``, ``k``, ``steady_values``, ``chunk_size``,
        ``max_points``, ``max_periods`` are how the points are computed.

        >>> from capsule import Parameters
        >>> spec = SweepSpec.from_parameters(Parameters(mu=0.3), omega=[1.0, 1.5], beta="0.1:0.3:0.1")
        >>> spec.dims, spec.shape, float(spec.axes["mu"][0])
        (('mu', 'beta', 'omega'), (1, 3, 2), 0.3)
        """
        if not isinstance(params, Parameters):
            raise ParameterError(
                f"params must be a capsule.Parameters, got {type(params).__name__}"
            )
        unknown = sorted(set(axes) - set(GRID_DIMS))
        if unknown:
            raise ParameterError(
                f"unknown sweep axis {unknown[0]!r}; axes are {', '.join(GRID_DIMS)}"
            )
        options = KernelOptions(
            friction=params.friction,
            solver=solver,
            eta=params.eta,
            k=k,
            x0=params.x0,
            v0=params.v0,
            steady_values=steady_values,
        )
        grid: dict[str, Any] = {n: [getattr(params, n)] for n in ("mu", "beta", "omega")}
        grid.update({n: parse_axis(n, values, max_points) for n, values in axes.items()})
        # The law's other parameters as set (one left to its default follows it: mu_static mu).
        # A parameter left to None with its own default (delta) takes the law's value.
        resolved = params.model.friction_parameters
        law_values = {
            n: resolved[n] if getattr(params, n) is None else getattr(params, n)
            for n in params.model.law.parameter_names
            if n != "mu"
            and n not in axes
            and (getattr(params, n) is not None or all_law_parameters()[n].default_from is None)
        }
        return cls(
            axes=grid,
            options=options,
            alpha0=params.alpha0 if "alpha0" not in axes else 0.0,
            chunk_size=chunk_size,
            max_points=max_points,
            max_periods=max_periods,
            law_values=law_values,
        )

    @property
    def dims(self) -> tuple[str, ...]:
        """The swept dimensions, in the grid's order."""
        return tuple(n for n in GRID_DIMS if n in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """Points along each swept dimension."""
        return tuple(self.axes[n].size for n in self.dims)

    @property
    def n_points(self) -> int:
        """Grid points in all."""
        return math.prod(self.shape)

    @property
    def n_chunks(self) -> int:
        """Chunks of ``chunk_size`` points (the last may be shorter)."""
        return -(-self.n_points // self.chunk_size)

    @property
    def grid_hash(self) -> str:
        """SHA-256 (hex, 16 digits) of the grid and settings: what a sweep file holds.

        Independent of the chunk size (which does not change the file's numbers).
        """
        chunking = ("manifest_version", "chunk_size", "n_chunks")
        return _hash({k: v for k, v in self.describe().items() if k not in chunking})

    @property
    def parts_hash(self) -> str:
        """SHA-256 (hex, 16 digits) of ``describe()``: which sweep a chunk belongs to."""
        return _hash(self.describe())

    def chunk_length(self, index: int) -> int:
        """Number of grid points in chunk ``index``."""
        return max(0, min(self.chunk_size, self.n_points - index * self.chunk_size))

    def chunk_points(self, index: int) -> dict[str, np.ndarray]:
        """Parameter values of the points of chunk ``index`` (flat C order over ``dims``)."""
        start = index * self.chunk_size
        flat = np.arange(start, min(start + self.chunk_size, self.n_points))
        coords = np.unravel_index(flat, self.shape)
        points = {n: self.axes[n][c] for n, c in zip(self.dims, coords, strict=True)}
        for name, value in self._fixed_law_values().items():
            points.setdefault(name, np.full(flat.size, value))
        points.setdefault("alpha0", np.full(flat.size, self.alpha0))
        return points

    def _fixed_law_values(self) -> dict[str, float]:
        # delta is 0 (no decay) unless given: every law's kernel reads it.
        return {"delta": 0.0, **self.law_values}

    def describe(self) -> dict[str, Any]:
        """JSON description (manifest): what a set of chunks belongs to."""
        o = self.options
        return {
            "manifest_version": MANIFEST_VERSION,
            "axes": {n: self.axes[n].tolist() for n in self.dims},
            "friction": o.friction.value,
            "solver": o.solver,
            "eta": o.eta,
            "k": o.k,
            "x0": o.x0,
            "v0": o.v0,
            "steady_values": o.steady_values,
            **self._fixed_law_values(),
            "alpha0": self.alpha0,
            "chunk_size": self.chunk_size,
            "n_chunks": self.n_chunks,
        }


def grid_from_strings(
    *,
    mu: str | float,
    beta: str | float,
    omega: str | float,
    delta: str | float | None = None,
    alpha0: str | float | None = None,
    options: KernelOptions | None = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    max_points: int = POINT_LIMIT,
    max_periods: int = PERIOD_LIMIT,
    **law_ranges: str | float | None,
) -> SweepSpec:
    """A ``SweepSpec`` from command-line style ranges; ``delta``, ``alpha0`` and the other
    law parameters (``law_ranges``, e.g. ``mu_static``) are swept when they give more
    than one value, otherwise they are attributes."""
    options = options or KernelOptions()
    axes: dict[str, Any] = {"mu": mu, "beta": beta, "omega": omega}
    scalars = {"alpha0": 0.0}
    unknown = set(law_ranges) - set(LAW_DIMS[1:])
    if unknown:
        raise ParameterError(f"unknown sweep parameter {sorted(unknown)[0]!r}")
    for name, spec in (("delta", delta), ("alpha0", alpha0), *law_ranges.items()):
        if spec is None:
            continue
        values = parse_axis(name, spec, max_points)
        if values.size > 1:
            axes[name] = values
        else:
            scalars[name] = float(values[0])
    return SweepSpec(
        axes=axes,
        options=options,
        alpha0=scalars.pop("alpha0"),
        chunk_size=chunk_size,
        max_points=max_points,
        max_periods=max_periods,
        law_values=scalars,
    )


def compute_chunk(spec: SweepSpec, index: int) -> dict[str, np.ndarray]:
    """The kernel outputs of chunk ``index`` (a pure function of ``spec`` and ``index``)."""
    points = spec.chunk_points(index)
    return compute_points(
        points["mu"],
        points["beta"],
        points["omega"],
        spec.options,
        alpha0=points["alpha0"],
        **{name: points[name] for name in LAW_DIMS[1:] if name in points},
    )


# --- parts folder ------------------------------------------------------------------


def parts_folder(out: str | os.PathLike) -> Path:
    return Path(str(out) + PARTS_SUFFIX)


def _chunk_path(folder: Path, index: int) -> Path:
    return folder / f"chunk-{index:06d}.npz"


def _write_atomic(path: Path, write, *, sync: bool = True) -> None:
    """Write ``path`` through a temporary file and a rename. ``sync=False`` skips the
    fsync, for files whose damage is detected when they are read (the chunks carry their
    checksum: a chunk lost in a crash is recomputed)."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as handle:
        write(handle)
        if sync:
            handle.flush()
            os.fsync(handle.fileno())
    os.replace(tmp, path)


def _open_parts(spec: SweepSpec, folder: Path, *, overwrite: bool = False) -> None:
    """Create the parts folder with its manifest, or check an existing one matches.

    With ``overwrite``, the chunks and manifest of another sweep are removed first (only
    those files: anything else in the folder is left alone).
    """
    description = spec.describe()
    manifest = folder / MANIFEST
    if folder.exists() and not folder.is_dir():
        raise ParameterError(
            f"{folder} is a file, not the parts folder of a sweep; remove it or choose "
            "another --out"
        )
    if manifest.is_dir():
        raise ParameterError(
            f"{manifest} is a folder, not a sweep manifest; remove it or choose another --out"
        )
    if manifest.exists():
        try:
            existing = json.loads(manifest.read_text())
        except (OSError, UnicodeDecodeError, ValueError) as error:
            existing = None
            problem = f"{manifest} is not a readable sweep manifest ({error})"
        else:
            problem = f"{folder} holds chunks of a different sweep"
        if existing != json.loads(json.dumps(description)):
            # The manifest of another sweep without any chunk holds no work (a sweep
            # refused or stopped before its first chunk): it does not block this one.
            unused = existing is not None and not any(folder.glob("chunk-*.npz"))
            if not overwrite and not unused:
                raise ParameterError(
                    f"{problem}; pass --overwrite to start this sweep afresh, "
                    "or choose another --out"
                )
            with _writing(folder):
                _clear_parts(folder)
        else:
            return
    text = json.dumps(description, indent=1, sort_keys=True).encode()
    with _writing(folder):
        folder.mkdir(parents=True, exist_ok=True)
        _write_atomic(manifest, lambda h: h.write(text))


@contextlib.contextmanager
def _writing(folder: Path) -> Iterator[None]:
    """Turn a failure to write into the parts folder into one ``ParameterError`` line."""
    try:
        yield
    except OSError as error:
        reason = error.strerror or type(error).__name__
        where = error.filename or folder
        raise ParameterError(
            f"cannot write the sweep's parts folder {folder} ({where}: {reason}); make it "
            "writable, or choose another --out"
        ) from None


def _clear_parts(folder: Path) -> None:
    for path in [folder / MANIFEST, *folder.glob("chunk-*.npz"), *folder.glob("*.tmp")]:
        path.unlink(missing_ok=True)


LOCK_SUFFIX = ".lock"


@contextlib.contextmanager
def output_lock(out: str | os.PathLike) -> Iterator[Path]:
    """Hold ``OUT.lock`` (an exclusive ``flock``) while a sweep writes ``out``.

    A second sweep on the same output raises ``ParameterError`` at once. The operating
    system releases the lock when its process ends, even when killed, so a stale lock file
    never blocks a later sweep.
    """
    path = Path(str(out) + LOCK_SUFFIX)
    while True:
        try:
            handle = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as error:
            what = "is a folder" if path.is_dir() else f"cannot be opened ({error.strerror})"
            raise ParameterError(
                f"--out {out}: its lock file {path} {what}; remove it or choose another --out"
            ) from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(handle, 64).decode(errors="replace").strip() or "unknown"
            os.close(handle)
            raise ParameterError(
                f"--out {out}: another capsule sweep (process {holder}) is writing it "
                f"(lock file {path}); wait for it to finish or choose another --out"
            ) from None
        # The previous holder may have removed the file between our open and flock.
        try:
            current = os.path.samestat(os.fstat(handle), os.stat(path))
        except FileNotFoundError:
            current = False
        if current:
            break
        os.close(handle)
    try:
        os.ftruncate(handle, 0)
        os.write(handle, f"{os.getpid()}\n".encode())
        yield path
    finally:
        path.unlink(missing_ok=True)
        os.close(handle)


def _recorded_sweep(path: Path) -> tuple[bool, str | None]:
    """Whether ``path`` is a capsule sweep file, and the ``grid_hash`` it records."""
    try:
        import h5netcdf

        with h5netcdf.File(path, "r") as file:
            title = str(file.attrs.get("title", ""))
            recorded = file.attrs.get("grid_hash")
    except Exception:  # not NetCDF, not readable: not a sweep file
        return False, None
    return title.startswith(SWEEP_TITLE_PREFIX), None if recorded is None else str(recorded)


def _check_existing_output(spec: SweepSpec, out: Path, overwrite: bool) -> None:
    """Refuse to replace a file that is not this grid's sweep, unless ``overwrite``."""
    if overwrite or not out.exists():
        return
    is_sweep, recorded = _recorded_sweep(out)
    if recorded == spec.grid_hash:
        return  # the same sweep: computing it again replaces it with the same grid
    what = "holds a sweep of another grid or other settings" if is_sweep else "is not a sweep file"
    raise ParameterError(
        f"--out {out} exists and {what}; pass --overwrite to replace it, or choose another --out"
    )


def code_stamp() -> dict[str, str]:
    """What computed a chunk: package version, derivation hash and the hash of the
    package's source files (``capsule.provenance.source_hash``), with the versions of the
    numerical libraries that compute the points.

    The source hash tells an edited checkout from its commit and two installs without
    git (a wheel, a tarball) from each other; the git commit is not part of the stamp (it
    neither sees uncommitted edits nor exists in an install). Evaluated where the chunk is
    computed (a Dask worker may run other code than the client), and compared on resume:
    chunks of other code are recomputed.
    """
    from capsule import __version__
    from capsule.provenance import derivation_hash, source_hash

    return {
        "version": str(__version__),
        "derivation_hash": derivation_hash(),
        "source_hash": source_hash(),
        "libraries": _library_versions(),
    }


@functools.cache
def _library_versions() -> str:
    # From the installed metadata: a resumed sweep whose chunks are all on disk need not
    # import numba or scipy just to compare stamps.
    from importlib.metadata import PackageNotFoundError, version

    def known(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "unknown"

    return ", ".join(f"{name} {known(name)}" for name in ("numpy", "scipy", "numba"))


def _describe_stamp(stamp: dict[str, str]) -> str:
    return (
        f"capsule {stamp.get('version', '?')}, derivation {stamp.get('derivation_hash', '?')}, "
        f"sources {stamp.get('source_hash', '?')}, {stamp.get('libraries', 'libraries ?')}"
    )


_STAMP_PREFIX = "code_"
_IDENTITY_PREFIX = "chunk_"


def _checksum(result: dict[str, np.ndarray]) -> str:
    """SHA-256 of a chunk's output arrays (names, dtypes, shapes and bytes)."""
    digest = hashlib.sha256()
    for name in sorted(result):
        values = np.ascontiguousarray(result[name])
        digest.update(f"{name}:{values.dtype.str}:{values.shape};".encode())
        digest.update(values.tobytes())
    return digest.hexdigest()


def _read_chunk(
    spec: SweepSpec, folder: Path, index: int, current: dict[str, str]
) -> tuple[dict[str, np.ndarray] | None, str | None]:
    """``(data, None)`` for a chunk that can be used, ``(None, why)`` for a bad one,
    ``(None, None)`` when it is not on disk. ``data`` holds the output fields only;
    ``current`` is this process's ``code_stamp()``."""
    path = _chunk_path(folder, index)
    if not path.exists():
        return None, None
    if path.is_dir():
        raise ParameterError(
            f"{path} is a folder, not a chunk of the sweep; remove it or choose another --out"
        )
    try:
        with open(path, "rb") as handle, np.load(handle, allow_pickle=False) as archive:
            contents = {name: archive[name] for name in archive.files}
    except Exception as error:  # zip, zlib, EOF, format errors: a truncated or foreign file
        return None, f"unreadable ({type(error).__name__}: {error})"
    identity = {
        key[len(_IDENTITY_PREFIX) :]: str(contents.pop(key))
        for key in list(contents)
        if key.startswith(_IDENTITY_PREFIX)
    }
    stamp = {
        key[len(_STAMP_PREFIX) :]: str(contents.pop(key))
        for key in list(contents)
        if key.startswith(_STAMP_PREFIX)
    }
    if set(identity) != {"index", "grid_hash", "checksum"}:
        return None, "it does not record its index, grid and checksum"
    if identity["index"] != str(index):
        return None, f"it holds chunk {identity['index']}, not chunk {index} (misplaced)"
    if identity["grid_hash"] != spec.grid_hash:
        return None, "it belongs to another grid or other sweep settings"
    if identity["checksum"] != _checksum(contents):
        return None, "its contents do not match its checksum (damaged)"
    expected = spec.chunk_length(index)
    if "Xp" not in contents or any(v.shape != (expected,) for v in contents.values()):
        return None, f"it does not hold the {expected} points of chunk {index}"
    if stamp != current:
        made_by = _describe_stamp(stamp) if stamp else "a version that did not record it"
        return None, f"computed by {made_by}, not by {_describe_stamp(current)}"
    return contents, None


def _save_chunk(
    spec: SweepSpec,
    folder: Path,
    index: int,
    result: dict[str, np.ndarray],
    stamp: dict[str, str],
) -> None:
    record = dict(result)
    identity = {"index": str(index), "grid_hash": spec.grid_hash, "checksum": _checksum(result)}
    record.update({_IDENTITY_PREFIX + key: np.array(value) for key, value in identity.items()})
    record.update({_STAMP_PREFIX + key: np.array(value) for key, value in stamp.items()})
    with _writing(folder):
        _write_atomic(_chunk_path(folder, index), lambda h: np.savez(h, **record), sync=False)


def _usable_chunks(spec: SweepSpec, folder: Path, *, discard: bool) -> list[int]:
    """Indices of the chunks on disk that belong to this sweep and this code.

    With ``discard``, every other chunk file is named on stderr and removed (it is then
    recomputed).
    """
    current = code_stamp()
    if discard:
        return sorted(_usable_chunk_data(spec, folder, current))
    return [
        index
        for index in range(spec.n_chunks)
        if _read_chunk(spec, folder, index, current)[0] is not None
    ]


def _usable_chunk_data(
    spec: SweepSpec, folder: Path, current: dict[str, str]
) -> dict[int, dict[str, np.ndarray]]:
    """The usable chunks on disk by index; every other chunk file is named on stderr and
    removed (it is then recomputed)."""
    usable = {}
    for index in range(spec.n_chunks):
        data, problem = _read_chunk(spec, folder, index, current)
        if data is not None:
            usable[index] = data
        elif problem is not None:
            path = _chunk_path(folder, index)
            print(
                f"capsule sweep: discarding {path}: {problem}; it is recomputed",
                file=sys.stderr,
                flush=True,
            )
            with _writing(folder):
                path.unlink(missing_ok=True)
    return usable


def finished_chunks(spec: SweepSpec, out: str | os.PathLike) -> list[int]:
    """Indices of chunks already on disk for this sweep, computed by this code."""
    folder = parts_folder(out)
    return _usable_chunks(spec, folder, discard=False) if folder.exists() else []


# --- running ------------------------------------------------------------------------


def _progress(total: int, initial: int, enabled: bool | None):
    from tqdm import tqdm

    from capsule.progress import is_quiet

    if is_quiet():
        enabled = False
    return tqdm(
        total=total,
        initial=initial,
        unit="pt",
        unit_scale=True,
        desc="sweep",
        file=sys.stderr,
        disable=(not enabled) if enabled is not None else None,
        dynamic_ncols=True,
    )


def stamped_chunk(spec: SweepSpec, index: int) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """``compute_chunk`` and the ``code_stamp`` of the process that computed it."""
    return compute_chunk(spec, index), code_stamp()


def _local_results(spec: SweepSpec, todo: Iterable[int]) -> Iterator[tuple[int, tuple]]:
    for index in todo:
        yield index, stamped_chunk(spec, index)


SCHEDULER_CONNECT_TIMEOUT_S = 10
"""How long to try to reach ``--scheduler`` before giving up (Dask's default is 30 s)."""

_LOCAL_HOSTS = {"localhost", "127.0.0.1", "::1", ""}


def remote_scheduler_warning(address: str) -> str | None:
    """A warning for a scheduler that is not on this machine, or None for a local one.

    Dask's protocol trusts the scheduler: it receives the pickled sweep and can make this
    process run arbitrary code, so a scheduler on another host must be one the user controls.
    """
    from urllib.parse import urlsplit

    text = address if "://" in address else f"tcp://{address}"
    try:
        host = urlsplit(text).hostname or ""
    except ValueError:
        host = ""
    if host in _LOCAL_HOSTS or host.startswith("127."):
        return None
    return (
        f"--scheduler {address} is not on this machine: Dask's protocol trusts the "
        "scheduler (it can run code in this process and receives the sweep's data); "
        "use only a scheduler you control"
    )


def _probe(address: str) -> None:
    """Open and close a TCP connection to a ``tcp://`` or ``tls://`` address.

    A refused or closed port fails here at once; Dask itself retries until its timeout.
    """
    from urllib.parse import urlsplit

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme not in ("tcp", "tls") or parts.hostname is None or parts.port is None:
        return
    with socket.create_connection((parts.hostname, parts.port), SCHEDULER_CONNECT_TIMEOUT_S):
        pass


def check_scheduler(address: str) -> None:
    """Raise one ``ParameterError`` line if nothing answers at ``address`` (TCP probe)."""
    _connect(lambda address, timeout: None, address)


def _connect(client_class, address: str):
    """A ``distributed.Client`` for ``address``; one ``ParameterError`` line if it fails."""
    try:
        _probe(address)
        return client_class(address, timeout=SCHEDULER_CONNECT_TIMEOUT_S)
    except Exception as error:  # OSError (refused, timed out), ValueError (bad address)
        if isinstance(error, TimeoutError):
            reason = f"no answer within {SCHEDULER_CONNECT_TIMEOUT_S} s"
        else:
            reason = " ".join(str(error).split()) or type(error).__name__
        raise ParameterError(
            f"--scheduler {address}: cannot connect ({reason}); is a Dask scheduler running there?"
        ) from None


def _dask_results(
    spec: SweepSpec, todo: list[int], scheduler: str | None, workers: int | None
) -> Iterator[tuple[int, dict]]:
    import logging

    from distributed import Client, LocalCluster

    # The cluster's INFO chatter would bury the progress bar; warnings still show.
    logging.getLogger("distributed").setLevel(logging.WARNING)
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            protocol="tcp://",
            host="127.0.0.1",
            dashboard_address=None,
            processes=True,
        )
        client = Client(cluster)
    else:
        client = _connect(Client, scheduler)
    try:
        yield from _client_results(client, spec, todo)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(
    spec: SweepSpec | Parameters,
    out: str | os.PathLike,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    keep_parts: bool = False,
    client: Any = None,
    overwrite: bool = False,
    **axes: Any,
):
    """Compute (or resume) the sweep, write ``out`` (NetCDF) and return the Dataset.

    Args:
        spec: the grid and kernel options; or a ``capsule.Parameters`` with the fixed
            values, the swept ones and the computing options in ``axes``
            (``SweepSpec.from_parameters``).
        out: the NetCDF file to write; chunks go to ``out + ".parts/"`` meanwhile.
        scheduler: address of an existing Dask scheduler (``tcp://HOST:PORT``).
        workers: run on a local ``distributed.LocalCluster`` of this many worker
            processes on 127.0.0.1 (ignored with ``scheduler``).
        progress: progress bar on stderr (default: only when stderr is a terminal).
        keep_parts: keep the parts folder after assembling the file.
        client: an existing ``distributed.Client`` to submit to (tests, notebooks).
        overwrite: replace an existing ``out`` (and parts folder) of another grid; without
            it, ``ParameterError`` (the same grid is always recomputed in place).

    Raises ``ParameterError`` before computing anything when another sweep holds the
    output's lock, or ``out`` exists and is not this grid's sweep file (unless
    ``overwrite``).
    """
    import xarray as xr

    spec = as_spec(spec, axes)
    merged = write_sweep(
        spec,
        out,
        scheduler=scheduler,
        workers=workers,
        progress=progress,
        keep_parts=keep_parts,
        client=client,
        overwrite=overwrite,
    )
    return _dataset(spec, {name: values.ravel() for name, values in merged.items()}, xr)


def write_sweep(
    spec: SweepSpec,
    out: str | os.PathLike,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    keep_parts: bool = False,
    client: Any = None,
    overwrite: bool = False,
) -> dict[str, np.ndarray]:
    """``run_sweep`` without building the Dataset: the output arrays, shaped as the grid.

    Writes the same file. Neither xarray nor Dask is imported unless Dask runs the chunks
    (``scheduler``, ``workers`` or ``client``), so a local sweep from the command line
    starts and ends quickly.
    """
    if not isinstance(spec, SweepSpec):
        raise ParameterError(f"spec must be a SweepSpec, got {type(spec).__name__}")
    if not isinstance(out, str | os.PathLike):
        raise ParameterError(f"out must be a file path (str or os.PathLike), got {out!r}")
    out = check_output_path(out)
    if scheduler is not None and client is None:
        check_scheduler(scheduler)  # before any file is made
    with output_lock(out):
        _check_existing_output(spec, out, overwrite)
        _remove_stale_partials(out)
        folder = parts_folder(out)
        made = not folder.exists()
        try:
            return _run_locked(
                spec, out, scheduler, workers, progress, keep_parts, client, overwrite
            )
        except ParameterError:
            # Refused before any chunk was done (an invalid law value at some grid point):
            # leave nothing that a corrected sweep would have to clear.
            if made and folder.is_dir() and not any(folder.glob("chunk-*.npz")):
                _clear_parts(folder)
                with contextlib.suppress(OSError):
                    folder.rmdir()
            raise


def _remove_stale_partials(out: Path) -> None:
    """Remove the hidden ``.OUT.*.partial`` files (``capsule.outputs.atomic_output``) of a
    sweep of ``out`` killed while writing it. Called under ``out``'s lock, so no sweep is
    writing them now."""
    import glob

    for path in out.parent.glob(f".{glob.escape(out.name)}.*.partial"):
        if path.is_file() and not path.is_symlink():
            print(
                f"capsule sweep: removing {path}, left by an interrupted write of {out}",
                file=sys.stderr,
                flush=True,
            )
            path.unlink(missing_ok=True)


def _run_locked(spec, out, scheduler, workers, progress, keep_parts, client, overwrite):
    folder = parts_folder(out)
    _open_parts(spec, folder, overwrite=overwrite)
    if progress is not False:
        step(
            f"sweep: {spec.n_points} points in {spec.n_chunks} chunks, {spec.options.k + 1} "
            f"periods each, about {spec.n_points * BYTES_PER_POINT / 2**20:.3g} MiB of results"
        )
    current = code_stamp()
    chunks = _usable_chunk_data(spec, folder, current)
    todo = [i for i in range(spec.n_chunks) if i not in chunks]
    done_points = spec.n_points - sum(spec.chunk_length(i) for i in todo)
    bar = _progress(spec.n_points, done_points, progress)
    # No bar (stderr is not a terminal): a line every few seconds, unless --no-progress.
    lines = running("sweep") if bar.disable and progress is not False else contextlib.nullcontext()
    try:
        with lines:
            if client is not None:
                results = _client_results(client, spec, todo)
            elif scheduler is not None or workers is not None:
                results = _dask_results(spec, todo, scheduler, workers)
            else:
                results = _local_results(spec, todo)
            for index, (result, stamp) in results:
                if stamp != current:  # a Dask worker running other code than this process
                    raise ParameterError(
                        f"chunk {index} was computed by {_describe_stamp(stamp)}, but this "
                        f"process runs {_describe_stamp(current)}; give the Dask workers the "
                        "same capsule version (results of two versions are never mixed)"
                    )
                _save_chunk(spec, folder, index, result, stamp)
                chunks[index] = result
                bar.update(result["Xp"].size)
                done_points += result["Xp"].size
                advance("{}/{} points", done_points, spec.n_points)
    finally:
        bar.close()
    merged = {
        name: np.concatenate([chunks[i][name] for i in range(spec.n_chunks)]) for name in chunks[0]
    }
    _write_sweep_file(spec, merged, out)
    if not keep_parts:
        shutil.rmtree(folder)
    return {name: values.reshape(spec.shape) for name, values in merged.items()}


def as_spec(spec: SweepSpec | Parameters, axes: dict[str, Any]) -> SweepSpec:
    """``spec``, or the sweep of ``SweepSpec.from_parameters(spec, **axes)``."""
    if isinstance(spec, Parameters):
        return SweepSpec.from_parameters(spec, **axes)
    if not isinstance(spec, SweepSpec):
        raise ParameterError(
            f"spec must be a SweepSpec or a capsule.Parameters, got {type(spec).__name__}"
        )
    if axes:
        raise ParameterError(
            f"{sorted(axes)[0]}: give axes and options with a Parameters, not with a SweepSpec"
        )
    return spec


def sweep_dataset(spec: SweepSpec | Parameters, **axes: Any):
    """Compute the sweep in memory (no files) and return the Dataset ``run_sweep`` would save.

    ``spec``: a ``SweepSpec``, or a ``capsule.Parameters`` holding the fixed values, with
    the swept ones in ``axes`` and the computing options (``solver``, ``k``, ...) beside
    them (``SweepSpec.from_parameters``).

    >>> from capsule import Parameters, sweep_dataset
    >>> ds = sweep_dataset(Parameters(mu=0.4), beta=[0.1, 0.3], omega=[1.3, 2.2])
    >>> ds.status.values.tolist(), bool(ds.attrs["success"]), ds.attrs["message"]
    ([[[0, 0], [0, 1]]], True, '4 points: 1 rest, 2 forward, 1 lift_off')
    """
    import xarray as xr

    spec = as_spec(spec, axes)

    names = None
    columns: dict[str, list[np.ndarray]] = {}
    for index in range(spec.n_chunks):
        result = compute_chunk(spec, index)
        names = names or list(result)
        for name in names:
            columns.setdefault(name, []).append(result[name])
    merged = {name: np.concatenate(columns[name]) for name in names or []}
    return _dataset(spec, merged, xr)


def _client_results(client, spec: SweepSpec, todo: list[int]) -> Iterator[tuple[int, tuple]]:
    from distributed import as_completed

    futures = [client.submit(stamped_chunk, spec, i, key=f"capsule-chunk-{i}") for i in todo]
    index_of = {f.key: i for f, i in zip(futures, todo, strict=True)}
    for future in as_completed(futures):
        yield index_of[future.key], future.result()
        future.release()


# --- assembly -----------------------------------------------------------------------

SWEEP_TITLE_PREFIX = "capsule parameter map"
SWEEP_REQUIRED_VARIABLES = ("Xp", "Vp", "regime")

_VARIABLE_ATTRS = {
    "Xp": {
        "long_name": "displacement per period X((k+1) tau_p) - X(k tau_p) (Eq. 16)",
        "units": "r",
    },
    "Vp": {"long_name": "average velocity per period Xp / tau_p (Eq. 16)", "units": "r omega0"},
    "stick_fraction": {"long_name": "fraction of the measured period in stick", "units": "1"},
    "steady": {"long_name": "the measured period is the periodic steady state", "units": "1"},
    "min_normal_reaction": {
        "long_name": "minimum normal reaction N / (M g) (Eq. 9b)",
        "units": "1",
    },
    "Xp_steady": {
        "long_name": "displacement per period in the periodic steady state",
        "units": "r",
    },
    "Vp_steady": {
        "long_name": "average velocity in the periodic steady state",
        "units": "r omega0",
    },
}


_COORDINATE_ATTRS = {
    "mu": {"long_name": "friction coefficient mu", "units": "1"},
    "beta": {"long_name": "mass ratio beta = m / M", "units": "1"},
    "omega": {
        "long_name": "rotor speed Omega = omega / omega0, omega0 = sqrt(g / r)",
        "units": "1",
    },
    "delta": {"long_name": "Stribeck decay delta (Eq. 15)", "units": "1 / (r omega0)"},
    "alpha0": {"long_name": "initial rotor angle alpha0", "units": "rad"},
}


def assemble(spec: SweepSpec, folder: Path):
    """The Dataset from the chunks in ``folder`` (all must be present)."""
    import xarray as xr

    parts: list[dict[str, np.ndarray]] = []
    current = code_stamp()
    for index in range(spec.n_chunks):
        chunk, problem = _read_chunk(spec, folder, index, current)
        if chunk is None:
            why = problem or "missing"
            raise ParameterError(f"chunk {index} of {folder} is {why}; run the sweep again")
        parts.append(chunk)
    merged = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    return _dataset(spec, merged, xr)


def _variables(
    spec: SweepSpec, merged: dict[str, np.ndarray]
) -> list[tuple[str, tuple[str, ...], np.ndarray, dict[str, Any]]]:
    """``(name, dims, values, attrs)`` of every variable of a sweep file, coordinates first."""
    variables = [(n, (n,), spec.axes[n], dict(_COORDINATE_ATTRS.get(n, {}))) for n in spec.dims]
    for name in (n for n in OUTPUT_FIELDS if n in merged):
        attrs = dict(_VARIABLE_ATTRS.get(name, {}))
        if name == "failed":  # the status says it, in the convention of every result
            status = point_status(merged["regime"], merged["failed"])
            valid = merit_valid(status, merged["Xp"])
            for extra, values in (("status", status), ("merit_valid", valid)):
                variables.append(
                    (extra, spec.dims, values.reshape(spec.shape), STATUS_ATTRS[extra])
                )
            continue
        if name == "regime":
            codes = sorted(REGIME_CODES.items(), key=lambda item: item[1])
            attrs = {
                "long_name": "motion regime over the measured period (-1 where status is failed)",
                "flag_values": np.array([c for _, c in codes], dtype=np.int8),
                "flag_meanings": " ".join(r.value for r, _ in codes),
                "units": "1",
            }
        variables.append((name, spec.dims, merged[name].reshape(spec.shape), attrs))
    return variables


STATUS_ATTRS = {
    "status": {
        "long_name": "status of the point (capsule.results.SimulationStatus)",
        "flag_values": np.array([int(s) for s in SimulationStatus], dtype=np.int8),
        "flag_meanings": " ".join(s.value for s in SimulationStatus),
        "units": "1",
    },
    "merit_valid": {
        "long_name": "Xp and Vp are numbers of the model inside its validity (status success)",
        "units": "1",
    },
}
"""Attributes of the per-point ``status`` (CF flags) and ``merit_valid`` of a sweep."""


def point_status(regime: np.ndarray, failed: np.ndarray | None = None) -> np.ndarray:
    """Per-point ``SimulationStatus`` codes (int8) from the regime codes.

    ``failed`` (-1) where the solver failed (regime -1 or ``failed``), ``lift_off`` (1)
    where the regime is lift-off (the planar model does not hold, Eq. 12), else
    ``success`` (0): the regime is ``rest``, ``forward``, ``forward_backward`` or
    ``backward``.
    """
    codes = np.asarray(regime).astype(int)
    bad = codes < 0 if failed is None else (codes < 0) | np.asarray(failed).astype(bool)
    lift = codes == REGIME_CODES[Regime.LIFT_OFF]
    status = np.where(lift, int(SimulationStatus.LIFT_OFF), int(SimulationStatus.SUCCESS))
    return np.where(bad, int(SimulationStatus.FAILED), status).astype(np.int8)


def merit_valid(status: np.ndarray, Xp: np.ndarray) -> np.ndarray:
    """Per point: ``Xp`` and ``Vp`` may be quoted (status success and a finite ``Xp``)."""
    return (np.asarray(status) == int(SimulationStatus.SUCCESS)) & np.isfinite(Xp)


def status_summary(regime: np.ndarray, failed: np.ndarray | None = None) -> dict[str, Any]:
    """``success``, ``status``, ``message`` of a whole sweep (Dataset attributes, ``--json``).

    ``success`` (1 or 0, as NetCDF has no booleans): no point failed; ``status``: -1
    (``failed``) when some point failed, else 0; ``message``: the number of points of
    each regime (lift-off points have no Xp, Vp), and of failed points.
    """
    codes = np.asarray(regime).astype(int).ravel()
    status = point_status(codes, None if failed is None else np.asarray(failed).ravel())
    failures = int(np.sum(status == int(SimulationStatus.FAILED)))
    counts = [
        f"{int(np.sum((codes == code) & (status >= 0)))} {r.value}"
        for r, code in sorted(REGIME_CODES.items(), key=lambda item: item[1])
        if np.any((codes == code) & (status >= 0))
    ]
    if failures:
        counts.append(f"{failures} failed")
    return {
        "success": int(failures == 0),
        "status": int(SimulationStatus.FAILED) if failures else int(SimulationStatus.SUCCESS),
        "message": f"{codes.size} points: " + ", ".join(counts),
    }


def _dataset(spec: SweepSpec, merged: dict[str, np.ndarray], xr):
    variables = _variables(spec, merged)
    coords = {
        name: (dims, values, attrs) for name, dims, values, attrs in variables[: len(spec.dims)]
    }
    data_vars = {
        name: (dims, values, attrs) for name, dims, values, attrs in variables[len(spec.dims) :]
    }
    attrs = {**dataset_attrs(spec), **status_summary(merged["regime"], merged.get("failed"))}
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def _write_sweep_file(spec: SweepSpec, merged: dict[str, np.ndarray], out: Path) -> None:
    """Write the sweep file as ``write_netcdf`` of its Dataset does, without xarray.

    The NetCDF-4 encoding is xarray's: float variables and coordinates carry
    ``_FillValue = NaN``, booleans are stored as ``int8`` with ``dtype = "bool"``, data
    variables are gzip-compressed (level 4); ``open_sweep`` decodes the file to the same
    Dataset as ``run_sweep`` returns (tested).
    """
    import h5netcdf

    with atomic_output(out) as temporary, h5netcdf.File(temporary, "w") as file:
        file.dimensions = dict(zip(spec.dims, spec.shape, strict=True))
        summary = status_summary(merged["regime"], merged.get("failed"))
        for key, value in {**dataset_attrs(spec), **summary}.items():
            file.attrs[key] = value
        for index, (name, dims, values, attrs) in enumerate(_variables(spec, merged)):
            fill = None
            if values.dtype == np.bool_:
                values = values.astype(np.int8)
                attrs = {**attrs, "dtype": "bool"}
            elif values.dtype.kind == "f":
                fill = np.nan
            coordinate = index < len(spec.dims)
            compression = {} if coordinate else {"compression": "gzip", "compression_opts": 4}
            variable = file.create_variable(
                name, dimensions=dims, dtype=values.dtype, fillvalue=fill, **compression
            )
            variable[...] = values
            for key, value in attrs.items():
                variable.attrs[key] = value


def dataset_attrs(spec: SweepSpec) -> dict[str, Any]:
    """Provenance and settings recorded on every sweep file."""
    from capsule.provenance import netcdf_attributes

    o = spec.options
    info = netcdf_attributes()
    attrs: dict[str, Any] = {
        "title": f"{SWEEP_TITLE_PREFIX}: displacement and velocity per period (Eq. 16)",
        "friction": o.friction.value,
        "solver": o.solver,
        "solver_detail": (
            "exact stick-slip: closed-form Coulomb arcs"
            if o.solver == "exact" and o.friction is FrictionLaw.COULOMB
            else "exact stick-slip: DOP853 slip arcs with event location (closed-form arcs "
            "where the law has them)"
            if o.solver == "exact"
            else "smoothed friction (Eqs. 14-15): Radau IIA order 5, rtol 1e-8, atol 1e-10"
        ),
        "eta": o.eta,
        "eta_used": int(o.solver == "smoothed"),
        "k": o.k,
        "x0": o.x0,
        "v0": o.v0,
        "steady_values": int(o.steady_values),
        "grid_hash": spec.grid_hash,
        # The keys of capsule.provenance.provenance(), plus the older names examples/ and
        # tests read.
        **info,
        "package_version": info["version"],
        "git_commit": info["commit"],
        "lift_off": f"min N < -{LIFT_OFF_TOLERANCE:g}: Xp, Vp, stick_fraction NaN, regime lift_off",
    }
    law_values = spec._fixed_law_values()
    if "delta" in spec.axes:
        del law_values["delta"]
    attrs.update(law_values)
    if "alpha0" not in spec.axes:
        attrs["alpha0"] = spec.alpha0
    return attrs


def write_netcdf(dataset, out: str | os.PathLike) -> Path:
    """Save as NetCDF4 (h5netcdf engine), written aside then renamed into place."""
    out = check_output_path(out)
    encoding = {name: {"zlib": True, "complevel": 4} for name in dataset.data_vars}
    with atomic_output(out) as temporary:
        dataset.to_netcdf(temporary, engine="h5netcdf", encoding=encoding)
    return out


def open_sweep(path: str | os.PathLike):
    """Load a sweep file written by ``run_sweep`` (fully into memory)."""
    import xarray as xr

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such sweep file: {path}")
    if path.is_dir():
        raise ValueError(f"{path} is a directory, not a sweep file")
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            dataset = ds.load()
    except (OSError, ValueError) as exc:
        # h5py raises OSError for non-HDF5 files; xarray raises ValueError for
        # unreadable contents. Both mean: not a sweep file.
        raise ValueError(f"{path} is not a NetCDF sweep file ({type(exc).__name__})") from None
    missing = [name for name in SWEEP_REQUIRED_VARIABLES if name not in dataset.data_vars]
    missing += [dim for dim in ("mu", "beta", "omega") if dim not in dataset.coords]
    if missing or not str(dataset.attrs.get("title", "")).startswith(SWEEP_TITLE_PREFIX):
        what = f"missing {', '.join(missing)}" if missing else "no capsule sweep title"
        raise ValueError(f"{path} is not a capsule sweep file ({what})")
    return dataset


__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "GRID_DIMS",
    "POINT_LIMIT",
    "TABLE2_GRID",
    "SweepSpec",
    "assemble",
    "check_output_path",
    "compute_chunk",
    "finished_chunks",
    "grid_from_strings",
    "open_sweep",
    "output_lock",
    "parse_axis",
    "parts_folder",
    "run_sweep",
    "sweep_dataset",
    "write_netcdf",
    "write_sweep",
]
