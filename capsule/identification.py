"""Friction from a measured run: the stick-slip model fitted to a position record.

``identify(data, beta=..., friction=...)`` takes a record of the box position ``X(tau)``
(dimensionless, paper Eq. 6; or ``x(t)`` in metres and seconds with ``r`` and ``g``) under
a known rotor drive and returns the friction law's parameters with 95 % confidence
intervals (``Identification``):

* **Model.** The exact stick-slip motion (Filippov; Eqs. 4, 7, 9, 13, 15 with
  ``eta -> infinity``) from an unknown state ``(X, V)`` at the first sample: the law's
  parameters plus the initial velocity ``v0`` and the offset ``x0`` of ``X`` are the
  unknowns. At constant rotor speed every evaluation runs the simulator's compiled
  kernel (``capsule.kernels.exact.advance``: closed-form Coulomb arcs, DOP853 arcs with
  located events otherwise) from sample to sample; a rotor program (an optimal-control
  result) runs the exact solver with its compiled slip acceleration.
* **Fit.** Least squares on ``X`` (``scipy.optimize.least_squares``, trust-region with
  bounds ``mu > 0``, ``delta >= 0``, ``mu_static >= mu``), its Jacobian by central
  differences through the event-located simulation: the stick and slip events move with
  the parameters, so the sensitivities include the shifts of the event times. ``X`` has
  a kink at ``v0 = 0`` (a switch of the Filippov motion), so the ``v0`` difference near
  it is one-sided, on ``v0``'s side (``_Problem.initial_velocity_sensitivity``). Starts
  from the best point of each shape of the law on a coarse grid (each ``delta``, each
  ``mu_static / mu``; ``_Problem.starting_points``), the least RSS kept; every iteration
  limit is a count.
* **Intervals.** Profile likelihood (default): ``(RSS(theta_i = c) - RSS_min) / s^2 <=
  t^2`` with ``s^2 = RSS_min / (n - p)`` and ``t`` the 97.5 % Student quantile of
  ``n - p`` degrees of freedom (the F test of a nested fit, exact for a linear model),
  continued through the basin of the fit and through that of any other local minimum
  the starts found within the threshold (the interval is the hull of both);
  or Wald intervals from the Fisher information ``J^T J / s^2``.
* **Law choice.** ``friction="auto"`` fits Coulomb, Stribeck and static friction and
  keeps the least BIC (``n log(RSS / n) + k log n``); AIC is reported beside it.
* **Closed-form cross-check.** For Coulomb friction, a gait without backward slip
  dissipates ``D = mu / (1 + mu) (Delta X - Delta V^2 / 2)`` in units of
  ``(M + 2m) g r``, and ``D = W - Delta V^2 / 2`` with ``W = int FX dX / (1 + 2 beta)``
  the work of the propelling force (from the slip equation ``(1 + 2 beta) V' = FX -
  mu N``, ``N = 1 + 2 beta - FX``); on a periodic orbit ``W / X = mu / (1 + mu)``. ``W``
  is a Stieltjes sum of the data, so ``mu`` follows from the record with only the end
  velocities taken from the fit.

Bad records (missing columns, time not increasing, NaN rows, fewer than two periods, a
box that never moves, a drive that lifts the box off) raise ``DataError`` naming the
problem; nothing is fitted to them.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from capsule.model import ParameterError, friction_law
from capsule.parameters import STANDARD_GRAVITY, check_range
from capsule.rotor import ConstantSpeed, PiecewiseAcceleration, RotorProfile

LAWS = ("coulomb", "stribeck", "static")
"""The registry's laws ``identify`` fits (``friction="auto"`` compares them)."""
LAW_PARAMETERS = {"coulomb": ("mu",), "stribeck": ("mu", "delta"), "static": ("mu", "mu_static")}
"""The law parameters estimated for each law (static friction: Coulomb kinetic friction,
``delta = 0``, with ``mu_static >= mu``)."""
REPORTED = ("mu", "delta", "mu_static")
STATE = ("v0", "x0")
CONFIDENCE = 0.95
INTERVALS = ("profile", "wald")
MAX_EVALUATIONS = 400
"""Model evaluations allowed to one least-squares solve (a count, never a time)."""
PROFILE_SOLVE_EVALUATIONS = 200
"""Model evaluations allowed to each constrained solve of a profile."""
PROFILE_POINTS = 15
"""Points of each profile-likelihood curve (``Identification.profiles``)."""
CONSTANT_SPEED_TOLERANCE = 1e-2
"""Largest rms deviation [rad] of an ``alpha`` column from a straight line for which the
drive counts as constant speed (an encoder of some 600 counts per turn)."""
BREAKAWAY_WINDOW = 0.06
"""Slip after the first stick exit (periods) fitted to locate the break-away."""
PROGRAM_STEPS_PER_PERIOD = 2000
"""Runge-Kutta steps per period of the rotor-program kernel (its error ~1e-10 in X)."""
PROGRAM_STATIC_TOLERANCE = 1e-12
"""Static friction holds while ``FX - bound <= tol`` under a rotor program (units of M g)."""
UPPER_BOUNDS = {"mu": 10.0, "delta": 1e3, "excess": 10.0, "mu_static": 20.0}
MU_FLOOR = 1e-9


class DataError(ParameterError):
    """A measured record the model cannot be fitted to; the message names the problem."""


# -- the record ----------------------------------------------------------------------------
@dataclass(frozen=True)
class MeasuredRun:
    """A position record under a known drive (dimensionless, paper Eq. 6).

    Attributes:
        tau: sample times ``tau = omega0 t``, strictly increasing.
        X: box positions ``X = x / r`` at ``tau`` (noisy; the noise is not known).
        beta: mass ratio ``m / M``.
        rotor: the drive (``ConstantSpeed`` or a ``PiecewiseAcceleration`` program).
        source: where the record came from (a file name, ``arrays``).
        metadata: the ``# key: value`` comment lines of a CSV record.
    """

    tau: np.ndarray
    X: np.ndarray
    beta: float
    rotor: RotorProfile
    source: str = "arrays"
    metadata: dict = field(default_factory=dict)

    @property
    def periods(self) -> float:
        """Rotor periods the record spans."""
        return float((self.tau[-1] - self.tau[0]) / self.rotor.period)

    def rotor_text(self) -> str:
        """The drive in words (constant speed and angle, or a program's period)."""
        if isinstance(self.rotor, ConstantSpeed):
            return f"constant speed Omega={self.rotor.omega:.12g} alpha0={self.rotor.alpha0:.12g}"
        return f"rotor program, period {self.rotor.period:.12g}"


def measured_run(
    data: Any,
    *,
    beta: float,
    omega: float | None = None,
    alpha0: float = 0.0,
    rotor: RotorProfile | str | Path | None = None,
    r: float | None = None,
    g: float = STANDARD_GRAVITY,
) -> MeasuredRun:
    """A checked ``MeasuredRun`` from a CSV path, a mapping of columns or a ``MeasuredRun``.

    Columns: ``tau`` and ``X`` (dimensionless), or ``t`` [s] and ``x`` [m] with ``r`` [m]
    and ``g`` [m/s^2] (``tau = t sqrt(g / r)``, ``X = x / r``). The drive: ``rotor`` (a
    profile or the path of an optimal-control NetCDF file), else ``omega`` (constant
    speed, rotor angle ``alpha0 + Omega tau``), else an ``alpha`` column (an encoder's
    angle [rad], which must follow a constant speed: ``CONSTANT_SPEED_TOLERANCE``).
    """
    beta = check_range("beta", beta, low=0.0, low_inclusive=False)
    if isinstance(data, MeasuredRun):
        return _checked(data)
    metadata: dict = {}
    if isinstance(data, str | Path):
        source = str(data)
        columns, metadata = read_csv_columns(data)
    elif isinstance(data, Mapping):
        source = "arrays"
        columns = {str(k): np.asarray(v, dtype=float).ravel() for k, v in data.items()}
    else:
        raise DataError(
            f"data must be a CSV path, a mapping of columns or a MeasuredRun, got "
            f"{type(data).__name__}"
        )
    tau, x = _time_and_position(columns, r, g, source)
    _check_finite(columns, source)
    if rotor is not None:
        profile = rotor if isinstance(rotor, RotorProfile) else read_rotor_program(rotor)
    elif omega is not None:
        profile = ConstantSpeed(check_range("omega", omega, low=0.0, low_inclusive=False), alpha0)
    elif "alpha" in columns:
        profile = _constant_speed_from_angle(tau, columns["alpha"], source)
    else:
        raise DataError(
            f"{source}: the rotor drive is not given: add an 'alpha' column (rotor angle) "
            "or give omega (constant speed) or rotor (an optimal-control program)"
        )
    return _checked(MeasuredRun(tau, x, beta, profile, source, metadata))


def read_csv_columns(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Columns of a CSV record by header name, and its ``# key: value`` comment lines.

    Lines starting with ``#`` are comments (the synthetic records of ``capsule simulate
    --csv`` keep their parameters there); the first other line is the header.
    """
    path = Path(path)
    if path.is_dir():
        raise DataError(f"{path} is a directory; expected a CSV file")
    if not path.exists():
        raise DataError(f"{path}: no such file")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise DataError(f"{path} is not UTF-8 text; expected a CSV file") from None
    metadata: dict[str, str] = {}
    rows: list[tuple[int, list[str]]] = []
    header: list[str] | None = None
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            key, _, value = stripped[1:].partition(":")
            if value:
                metadata[key.strip()] = value.strip()
            continue
        cells = next(csv.reader([stripped]))
        if header is None:
            header = [c.strip() for c in cells]
            continue
        rows.append((number, cells))
    if header is None:
        raise DataError(f"{path}: no header line; expected columns tau, X (or t, x)")
    if not rows:
        raise DataError(f"{path}: no data rows below the header")
    values = np.full((len(rows), len(header)), np.nan)
    for i, (number, cells) in enumerate(rows):
        if len(cells) != len(header):
            raise DataError(
                f"{path}: line {number} has {len(cells)} fields, the header {len(header)}"
            )
        for j, cell in enumerate(cells):
            try:
                values[i, j] = float(cell) if cell.strip() else math.nan
            except ValueError:
                raise DataError(
                    f"{path}: line {number}, column {header[j]}: {cell.strip()!r} is not a number"
                ) from None
    columns = {name: values[:, j] for j, name in enumerate(header)}
    columns["_line"] = np.array([number for number, _ in rows], dtype=float)
    return columns, metadata


def read_rotor_program(path: str | Path) -> PiecewiseAcceleration:
    """The rotor program of an optimal-control NetCDF file (``capsule ocp --out``).

    Reads the knots ``knot``, the accelerations ``u_interval`` and ``alpha(0)``, ``w(0)``
    of the profile; zero-width intervals (vanished phases) are dropped.
    """
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise DataError(f"--rotor {path}: no such file")
    try:
        with xr.open_dataset(path) as ds:
            missing = [n for n in ("knot", "u_interval", "alpha", "w") if n not in ds]
            if missing:
                raise DataError(
                    f"--rotor {path}: not a rotor program (no {', '.join(missing)}); "
                    "expected the NetCDF file of capsule ocp --out"
                )
            knots = np.asarray(ds["knot"].values, float)
            u = np.asarray(ds["u_interval"].values, float)
            alpha0 = float(ds["alpha"].values[0])
            w0 = float(ds["w"].values[0])
    except (OSError, ValueError) as error:
        if isinstance(error, DataError):
            raise
        raise DataError(f"--rotor {path}: cannot be read as NetCDF ({error})") from None
    widths = np.diff(knots)
    keep = widths > 1e-12 * max(1.0, abs(knots[-1]))
    knots = np.concatenate([[knots[0]], knots[1:][keep]])
    return PiecewiseAcceleration(
        tuple(knots - knots[0]), tuple(u[keep]), alpha0=alpha0, w0=w0, speed_tolerance=1e-6
    )


def _time_and_position(columns, r, g, source) -> tuple[np.ndarray, np.ndarray]:
    if "tau" in columns and "X" in columns:
        return np.asarray(columns["tau"], float), np.asarray(columns["X"], float)
    if "t" in columns and "x" in columns:
        if r is None:
            raise DataError(
                f"{source}: columns t [s] and x [m] need the rotor radius r [m] (--r) for "
                "the scaling X = x / r, tau = t sqrt(g / r)"
            )
        r = check_range("r", r, low=0.0, low_inclusive=False)
        g = check_range("g", g, low=0.0, low_inclusive=False)
        return np.asarray(columns["t"], float) * math.sqrt(g / r), np.asarray(
            columns["x"], float
        ) / r
    names = ", ".join(n for n in columns if not n.startswith("_")) or "none"
    raise DataError(
        f"{source}: missing columns: need tau and X (dimensionless) or t and x "
        f"(SI, with --r); found {names}"
    )


def _check_finite(columns, source) -> None:
    lines = columns.get("_line")
    for name in ("tau", "X", "t", "x", "alpha"):
        if name not in columns:
            continue
        bad = np.flatnonzero(~np.isfinite(columns[name]))
        if bad.size:
            where = f"line {int(lines[bad[0]])}" if lines is not None else f"row {int(bad[0]) + 1}"
            more = f" (and {bad.size - 1} more rows)" if bad.size > 1 else ""
            raise DataError(f"{source}: {name} is NaN or empty at {where}{more}; nothing fitted")


def _constant_speed_from_angle(tau, alpha, source) -> ConstantSpeed:
    """``alpha0 + Omega tau`` fitted to an encoder angle; refused when the speed varies."""
    design = np.column_stack([np.ones_like(tau), tau - tau[0]])
    (a_first, omega), *_ = np.linalg.lstsq(design, alpha, rcond=None)
    deviation = float(np.sqrt(np.mean((design @ (a_first, omega) - alpha) ** 2)))
    if not omega > 0.0:
        raise DataError(f"{source}: the alpha column does not increase (rotor speed {omega:.3g})")
    if deviation > CONSTANT_SPEED_TOLERANCE:
        raise DataError(
            f"{source}: the alpha column departs {deviation:.3g} rad (rms) from a constant "
            f"speed (at most {CONSTANT_SPEED_TOLERANCE:g}); give the rotor program with --rotor"
        )
    return ConstantSpeed(float(omega), float(a_first - omega * tau[0]))


def _checked(run: MeasuredRun) -> MeasuredRun:
    from capsule.solvers.drive import LIFT_OFF_TOLERANCE, Drive

    tau, x = np.asarray(run.tau, float), np.asarray(run.X, float)
    where = run.source
    if tau.shape != x.shape or tau.ndim != 1:
        raise DataError(f"{where}: tau and X must be 1-D of one length")
    if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(x))):
        raise DataError(f"{where}: tau or X holds NaN or infinite values; nothing fitted")
    steps = np.diff(tau)
    if np.any(steps <= 0.0):
        i = int(np.flatnonzero(steps <= 0.0)[0])
        raise DataError(
            f"{where}: time must increase strictly: sample {i + 2} (tau={tau[i + 1]:.6g}) "
            f"does not come after sample {i + 1} (tau={tau[i]:.6g})"
        )
    run = MeasuredRun(tau, x, run.beta, run.rotor, run.source, dict(run.metadata))
    if run.periods < 2.0:
        raise DataError(
            f"{where}: fewer than two rotor periods: the record spans {run.periods:.3g} "
            f"periods (tau_p = {run.rotor.period:.6g}); need at least 2"
        )
    if tau.size < 12:
        raise DataError(f"{where}: {tau.size} samples; need at least 12")
    spread = float(np.ptp(x))
    noise = _noise_scale(x)
    if spread <= 10.0 * noise + 1e-12 * (1.0 + float(np.max(np.abs(x)))):
        raise DataError(
            f"{where}: the box never moves: X spans {spread:.3g}, within the noise "
            f"({noise:.3g}); friction cannot be identified from a run at rest"
        )
    from capsule.model import Model

    drive = Drive(Model.create("coulomb", beta=run.beta), run.rotor)
    min_n, at = drive.normal_reaction_min(float(tau[0]), float(tau[-1]))
    if min_n < -LIFT_OFF_TOLERANCE:
        raise DataError(
            f"{where}: lift-off: the drive makes the normal reaction {min_n:.4g} < 0 at "
            f"tau={at:.6g} (Eq. 12); the planar model does not hold, nothing fitted"
        )
    return run


def _noise_scale(x: np.ndarray) -> float:
    """Robust noise level of ``x``: the median absolute second difference / 0.6745 / sqrt 6."""
    if x.size < 3:
        return 0.0
    second = np.diff(x, 2)
    return float(np.median(np.abs(second - np.median(second))) / 0.6745 / math.sqrt(6.0))


# -- the forward model ---------------------------------------------------------------------
class _Forward:
    """``X`` at the record's times for law values ``q`` and the initial state ``(v0, x0)``."""

    def __init__(self, run: MeasuredRun, law: str) -> None:
        self.run = run
        self.law = friction_law(law)
        self.tau = np.asarray(run.tau, float)
        self.compiled = isinstance(run.rotor, ConstantSpeed)
        self.evaluations = 0

    def law_values(self, values: Mapping[str, float]) -> tuple[float, ...]:
        mu = values["mu"]
        if self.law.name == "coulomb":
            return (mu,)
        if self.law.name == "stribeck":
            return (mu, values["delta"])
        return (mu, values["mu_static"], 0.0)

    def simulate(self, values: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray, dict]:
        """``(X, V, motion)`` at the record's times; ``motion``: stick, backward, exits."""
        self.evaluations += 1
        q = np.asarray(self.law_values(values), float)
        if self.compiled:
            return self._compiled(q, float(values["v0"]), float(values["x0"]))
        return self._program(q, float(values["v0"]), float(values["x0"]))

    def _compiled(self, q, v0, x0):
        from capsule import identification_kernels
        from capsule.kernels import exact as kernel
        from capsule.kernels.cache import call_compiled

        rotor = self.run.rotor
        p = kernel.make_parameters(rotor.omega, self.law.code, q, self.run.beta, rotor.alpha0)
        acc = np.zeros(kernel.N_ACC)
        acc[kernel.A_STEP] = 0.05 * p[kernel.P_PERIOD]
        tau = self.tau
        acc[kernel.A_W0], acc[kernel.A_W1] = tau[0], tau[-1]
        exits = np.empty((kernel.EXIT_CAPACITY, 3))
        xs = np.empty(tau.size)
        vs = np.empty(tau.size)
        arguments = (p, tau, x0, v0, acc, exits, xs, vs)
        first_exit = call_compiled(
            identification_kernels.sample_motion, "the sampled stick-slip motion", *arguments
        )
        if acc[kernel.A_FAILED] != 0.0 or not np.all(np.isfinite(xs)):
            raise _ModelFailure("the exact kernel failed (too many events)")
        motion = {
            "stick": float(acc[kernel.A_STICK]),
            "backward": float(acc[kernel.A_BWD]),
            "stick_exits": int(acc[kernel.A_NEXITS]),
            "first_stick_exit": float(first_exit),
        }
        return xs, vs, motion

    def _program(self, q, v0, x0):
        """A rotor program: the compiled stick-slip kernel of the optimal control's
        verification (``capsule.kernels.rotor_program.run_program``: Runge-Kutta steps
        inside the control intervals, events located by bisection), one period per call,
        from ``(x0, v0)`` at the program's ``tau = 0``; ``X, V`` at the record's times by
        cubic Hermite interpolation of the steps (slope ``V``, and ``V`` by its chords)."""
        from capsule.kernels import rotor_program as kernel
        from capsule.kernels.cache import call_compiled

        rotor = self.run.rotor
        knots = np.ascontiguousarray(np.asarray(rotor.tau_knots, float) - rotor.tau_knots[0])
        u = np.ascontiguousarray(np.asarray(rotor.u, float))
        period = rotor.period
        tau = self.tau
        periods = math.floor(tau[-1] / period) + 1
        rows = kernel.trace_rows(knots, PROGRAM_STEPS_PER_PERIOD)
        record = np.zeros((1, kernel.N_RECORD))
        trace = np.zeros((rows, 3))
        times, xs, vs = [], [], []
        x, v, stick, exits, first_exit = x0, v0, 0.0, 0, math.nan
        backward = 0.0
        for k in range(periods):
            call_compiled(
                kernel.run_program,
                "the stick-slip motion under a rotor program",
                knots,
                u,
                float(rotor.alpha0 + k * rotor.angle_per_period),
                float(rotor.w0),
                float(v),
                self.law.code,
                q,
                float(self.run.beta),
                1,
                PROGRAM_STEPS_PER_PERIOD,
                0.0,
                PROGRAM_STATIC_TOLERANCE,
                record,
                trace,
            )
            t_k = k * period + trace[:, 0]
            times.append(t_k)
            xs.append(x + trace[:, 1])
            vs.append(trace[:, 2].copy())
            resting = trace[:, 2] == 0.0
            moves = np.flatnonzero(resting[:-1] & ~resting[1:])
            if k == 0:  # a start from rest is no stick exit (as the constant-speed kernel)
                moves = moves[moves > 0]
            exits += moves.size
            if math.isnan(first_exit) and moves.size:
                first_exit = float(t_k[moves[0]])
            widths = np.diff(t_k)
            stick += float(np.sum(widths[resting[1:] & resting[:-1]]))
            backward += float(np.sum(widths[(trace[1:, 2] < 0.0) | (trace[:-1, 2] < 0.0)]))
            x, v = x + record[0, kernel.R_XP], record[0, kernel.R_V_END]
        t_all = np.concatenate(times)
        keep = np.concatenate([[True], np.diff(t_all) > 0.0])
        t_all = t_all[keep]
        x_all = np.concatenate(xs)[keep]
        v_all = np.concatenate(vs)[keep]
        if not (np.all(np.isfinite(x_all)) and np.all(np.isfinite(v_all))):
            raise _ModelFailure("the rotor-program kernel gave non-finite states")
        from scipy.interpolate import CubicHermiteSpline

        x_s = CubicHermiteSpline(t_all, x_all, v_all)(tau)
        v_s = np.interp(tau, t_all, v_all)
        motion = {
            "stick": stick,
            "backward": backward,
            "stick_exits": exits,
            "first_stick_exit": first_exit,
        }
        return x_s, v_s, motion


class _ModelFailure(RuntimeError):
    pass


def evaluate_arcs(arcs, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``X, V`` at ``tau`` from the exact solver's phases of motion (each its own closed
    form or dense output)."""
    kept = [arc for arc in arcs if arc.duration > 0.0]
    starts = np.array([arc.start for arc in kept])
    index = np.clip(np.searchsorted(starts, tau, side="right") - 1, 0, len(kept) - 1)
    xs, vs = np.empty(tau.size), np.empty(tau.size)
    for i in np.unique(index):
        where = index == i
        xi, vi = kept[i].evaluate(tau[where])
        xs[where] = np.broadcast_to(xi, tau[where].shape)
        vs[where] = np.broadcast_to(vi, tau[where].shape)
    return xs, vs


# -- least squares -------------------------------------------------------------------------
@dataclass
class _Solve:
    values: dict[str, float]
    rss: float
    jacobian: np.ndarray  # over ``names``
    names: tuple[str, ...]
    evaluations: int
    status: int
    message: str


class _Problem:
    """The least-squares problem of one law on one record."""

    def __init__(self, run: MeasuredRun, law: str) -> None:
        self.run = run
        self.law = law
        self.forward = _Forward(run, law)
        self.law_names = LAW_PARAMETERS[law]

    def residuals(self, values: Mapping[str, float]) -> np.ndarray:
        try:
            x, _, _ = self.forward.simulate(values)
        except _ModelFailure:
            return np.full(self.run.X.size, 1e3)
        return x - self.run.X

    def solve(
        self,
        start: Mapping[str, float],
        free: Sequence[str],
        fixed: Mapping[str, float] | None = None,
        max_evaluations: int = MAX_EVALUATIONS,
        tolerance: float = 1e-13,
    ) -> _Solve:
        """Minimise the RSS over ``free`` (``excess``: ``mu_static - mu >= 0``)."""
        from scipy.optimize import least_squares

        fixed = dict(fixed or {})
        lower, upper = [], []
        for name in free:
            lo, hi = self._bounds(name, fixed)
            lower.append(lo)
            upper.append(hi)
        x_start = np.clip(
            [self._start_value(name, start) for name in free],
            np.nextafter(lower, np.inf),
            np.nextafter(upper, -np.inf),
        )

        def natural(theta) -> dict[str, float]:
            values = dict(start)
            values.update(fixed)
            values.update(zip(free, (float(t) for t in theta), strict=True))
            if "excess" in free:
                values["mu_static"] = values["mu"] + values.pop("excess")
            values.pop("excess", None)
            return values

        def fun(theta):
            return self.residuals(natural(theta))

        found = least_squares(
            fun,
            x_start,
            jac="3-point",
            bounds=(lower, upper),
            method="trf",
            x_scale="jac",
            ftol=tolerance,
            xtol=tolerance,
            gtol=tolerance,
            max_nfev=max_evaluations,
        )
        values = natural(found.x)
        residual = self.residuals(values)
        return _Solve(
            values=values,
            rss=float(residual @ residual),
            jacobian=np.asarray(found.jac, float),
            names=tuple(free),
            evaluations=int(found.nfev),
            status=int(found.status),
            message=str(found.message),
        )

    def _bounds(self, name: str, fixed: Mapping[str, float]) -> tuple[float, float]:
        if name == "mu":
            return MU_FLOOR, min(UPPER_BOUNDS["mu"], fixed.get("mu_static", math.inf))
        if name == "mu_static":
            return fixed.get("mu", MU_FLOOR), UPPER_BOUNDS["mu_static"]
        if name in ("delta", "excess"):
            return 0.0, UPPER_BOUNDS[name]
        return -np.inf, np.inf

    @staticmethod
    def _start_value(name: str, start: Mapping[str, float]) -> float:
        if name == "excess":
            return start["mu_static"] - start["mu"]
        return start[name]

    def natural_jacobian(self, values: Mapping[str, float], names: Sequence[str]) -> np.ndarray:
        """Central differences of ``X`` in the natural parameters ``names`` at ``values``.

        ``v0`` within one step of zero takes a one-sided second-order difference on its
        own side (``initial_velocity_sensitivity``): ``X`` has a kink at ``v0 = 0``.
        """
        columns = []
        base = dict(values)
        for name in names:
            h = 1e-6 * max(1.0, abs(base[name]))
            if name == "v0" and abs(base["v0"]) < h:
                columns.append(self.initial_velocity_sensitivity(base, h))
                continue
            lo, hi = self._bounds(name, base)
            up = dict(base)
            down = dict(base)
            up[name] = min(base[name] + h, hi) if name != "mu_static" else base[name] + h
            down[name] = max(base[name] - h, lo)
            if name == "mu" and self.law == "static":
                down["mu"] = max(base["mu"] - h, MU_FLOOR)
                up["mu"] = min(base["mu"] + h, base["mu_static"])
            step = up[name] - down[name]
            if step <= 0.0:
                columns.append(np.zeros(self.run.X.size))
                continue
            columns.append((self.residuals(up) - self.residuals(down)) / step)
        return np.column_stack(columns)

    def initial_velocity_sensitivity(self, values: Mapping[str, float], h: float) -> np.ndarray:
        """``dX / dv0`` at the samples from differences on the side of ``v0``'s sign only.

        ``v0 = 0`` is a switch of the Filippov motion: a start with ``V`` against the
        drive is a short slip the other way that friction stops, so ``X`` is
        continuous in ``v0`` but its slope jumps there (from a start at rest into
        forward slip the two slopes are in the ratio of the slip accelerations the two
        ways, near 3 on the benchmark's records). A central
        difference across zero averages the two slopes; this is the second-order
        one-sided difference ``(-3 X(v0) + 4 X(v0 + s h) - X(v0 + 2 s h)) / (2 s h)``,
        ``s = +1`` for ``v0 >= 0`` and ``-1`` below, whose points all lie on one side.
        """
        side = 1.0 if values["v0"] >= 0.0 else -1.0
        points = [self.residuals({**values, "v0": values["v0"] + k * side * h}) for k in (0, 1, 2)]
        return (-3.0 * points[0] + 4.0 * points[1] - points[2]) / (2.0 * side * h)

    def starting_points(self, count: int = 2) -> list[dict[str, float]]:
        """Starts from a coarse grid of the law's parameters (``x0`` projected): the best
        point of each shape of the law (each ``delta``, each ratio ``mu_static / mu``),
        then the next best points up to ``count``, least RSS first.

        One start per shape because the best grid points may all lie in one wrong basin:
        from ``mu_static = mu`` (the Coulomb end of the static law) a fit to a record of
        ``mu_static / mu = 1.43`` can end at ``mu_static = 0.37`` instead of 0.5, or stall
        at the bound ``mu_static >= mu`` without converging.
        """
        tau, x = self.run.tau, self.run.X
        window = tau <= tau[0] + 0.05 * self.run.rotor.period
        if np.count_nonzero(window) >= 3:
            slope = float(np.polyfit(tau[window] - tau[0], x[window], 1)[0])
        else:
            slope = float((x[1] - x[0]) / (tau[1] - tau[0]))
        mus = np.linspace(0.05, 1.0, 20)
        extra = {"coulomb": [{}], "stribeck": [{"delta": d} for d in (0.0, 0.5, 2.0, 6.0)]}
        candidates = []
        for mu in mus:
            options = extra.get(self.law) or [{"mu_static": mu * f} for f in (1.0, 1.2, 1.6)]
            for shape, more in enumerate(options):
                for v0 in (slope, 0.0):
                    values = {"mu": float(mu), **more, "v0": v0, "x0": 0.0}
                    try:
                        xs, _, _ = self.forward.simulate(values)
                    except _ModelFailure:
                        continue
                    offset = float(np.mean(x - xs))
                    rss = float(np.sum((xs + offset - x) ** 2))
                    candidates.append((rss, shape, {**values, "x0": offset}))
        candidates.sort(key=lambda item: item[0])
        chosen: list[int] = []
        shapes: set[int] = set()
        for i, (_, shape, _) in enumerate(candidates):
            if shape not in shapes:
                shapes.add(shape)
                chosen.append(i)
        for i in range(len(candidates)):
            if len(chosen) >= max(count, len(shapes)):
                break
            if i not in chosen:
                chosen.append(i)
        return [candidates[i][2] for i in sorted(chosen)]


# -- the result ----------------------------------------------------------------------------
@dataclass(frozen=True, repr=False)
class Identification:
    """Friction parameters fitted to a measured run, with 95 % confidence intervals.

    ``estimates`` and ``intervals`` by name (``mu``, ``delta``, ``mu_static``, ``v0``,
    ``x0``; ``None`` where not estimated), ``identifiable`` with a reason per parameter,
    ``law`` the registry's name of the fitted law, ``selection`` the AIC/BIC comparison
    of ``friction="auto"``, ``profiles`` the profile-likelihood curves, ``closed_form``
    the energy cross-check. ``summary()`` is the JSON record, ``to_xarray()`` a Dataset
    of the record and the fit.
    """

    law: str
    estimates: dict
    intervals: dict
    wald_intervals: dict
    identifiable: dict
    interval_method: str
    residual_rms: float
    noise_sigma: float
    samples: int
    dof: int
    rss: float
    covariance: np.ndarray
    covariance_names: tuple
    selection: dict | None
    profiles: dict
    closed_form: dict
    motion: dict
    fit: dict
    beta: float
    rotor: RotorProfile
    source: str
    periods: float
    tau: np.ndarray = field(repr=False)
    X: np.ndarray = field(repr=False)
    X_fit: np.ndarray = field(repr=False)
    V_fit: np.ndarray = field(repr=False)

    def __repr__(self) -> str:
        parts = []
        for name in REPORTED:
            value = self.estimates.get(name)
            if value is None:
                continue
            low, high = self.intervals.get(name) or (math.nan, math.nan)
            parts.append(f"{name}={value:.6g} [{low:.6g}, {high:.6g}]")
        return (
            f"Identification(law={self.law!r}, {', '.join(parts)}, "
            f"residual_rms={self.residual_rms:.3g})"
        )

    @property
    def success(self) -> bool:
        """The least-squares fit converged (a tolerance met within its evaluation count)."""
        return bool(self.fit.get("success"))

    def summary(self) -> dict[str, Any]:
        """The JSON record (``capsule identify --json``); ``None`` where not estimated."""
        from capsule.provenance import provenance

        data: dict[str, Any] = {"law": self.law}
        for name in (*REPORTED, *STATE):
            data[name] = _num(self.estimates.get(name))
            interval = self.intervals.get(name)
            data[f"{name}_ci"] = None if interval is None else [_num(v) for v in interval]
        data.update(
            {
                "confidence": CONFIDENCE,
                "interval_method": self.interval_method,
                "wald_ci": {
                    k: (None if v is None else [_num(a) for a in v])
                    for k, v in self.wald_intervals.items()
                },
                "residual_rms": _num(self.residual_rms),
                "noise_sigma": _num(self.noise_sigma),
                "identifiable": self.identifiable,
                "model_selection": self.selection,
                "closed_form": self.closed_form,
                "motion": self.motion,
                "samples": self.samples,
                "periods": _num(self.periods),
                "beta": self.beta,
                "rotor": _rotor_text(self.rotor),
                "source": self.source,
                "fit": self.fit,
                "success": self.success,
                "status": 0 if self.success else -1,
                "message": self.fit.get("message", ""),
                "merit_valid": self.success,
                "provenance": provenance(),
            }
        )
        return data

    def to_xarray(self):
        """The record, the fitted motion and the profile curves as an ``xarray.Dataset``.

        Variables over ``tau``: ``X`` (measured), ``X_fit``, ``V_fit``, ``residual``; per
        profiled parameter ``profile_NAME`` (the statistic ``(RSS - RSS_min) / s^2``) over
        ``NAME_grid``. Estimates, intervals, law and provenance are attributes.
        """
        import json

        import xarray as xr

        from capsule.provenance import netcdf_attributes

        data = {
            "X": ("tau", self.X, {"long_name": "measured box position X = x / r", "units": "r"}),
            "X_fit": ("tau", self.X_fit, {"long_name": "fitted box position", "units": "r"}),
            "V_fit": ("tau", self.V_fit, {"long_name": "fitted velocity", "units": "r omega0"}),
            "residual": ("tau", self.X - self.X_fit, {"long_name": "X - X_fit", "units": "r"}),
        }
        for name, curve in self.profiles.items():
            data[f"profile_{name}"] = (
                f"{name}_grid",
                np.asarray(curve["statistic"], float),
                {
                    "long_name": f"(RSS - RSS_min) / s^2 with {name} held",
                    "threshold": curve["threshold"],
                },
            )
        coords = {
            "tau": ("tau", self.tau, {"long_name": "dimensionless time", "units": "1 / omega0"}),
            **{
                f"{name}_grid": (f"{name}_grid", np.asarray(curve["value"], float))
                for name, curve in self.profiles.items()
            },
        }
        attrs: dict[str, Any] = {
            "title": "capsule identify: friction fitted to a measured run",
            "law": self.law,
            "beta": self.beta,
            "rotor": _rotor_text(self.rotor),
            "interval_method": self.interval_method,
            "residual_rms": self.residual_rms,
            "summary_json": json.dumps(
                {k: v for k, v in self.summary().items() if k != "provenance"}, default=str
            ),
            **netcdf_attributes(),
        }
        for name in (*REPORTED, *STATE):
            value = self.estimates.get(name)
            if value is not None:
                attrs[name] = value
                low, high = self.intervals.get(name) or (math.nan, math.nan)
                attrs[f"{name}_ci_low"], attrs[f"{name}_ci_high"] = low, high
        return xr.Dataset(data, coords=coords, attrs=attrs)


def _num(value):
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _rotor_text(rotor) -> str:
    if isinstance(rotor, ConstantSpeed):
        return f"constant speed Omega={rotor.omega:.12g} alpha0={rotor.alpha0:.12g}"
    return f"rotor program, period {rotor.period:.12g}"


# -- the fit of one law --------------------------------------------------------------------
def _t_quantile(dof: int) -> float:
    """The ``(1 + CONFIDENCE) / 2`` quantile of Student's t with ``dof`` degrees of freedom."""
    from scipy.special import stdtrit

    return float(stdtrit(dof, 0.5 + CONFIDENCE / 2.0))


def _fit_law(run: MeasuredRun, law: str, intervals: str, profile_curves: bool) -> Identification:
    problem = _Problem(run, law)
    free_main = [
        "mu",
        *(["excess"] if law == "static" else []),
        *(["delta"] if law == "stribeck" else []),
        "v0",
        "x0",
    ]
    best: _Solve | None = None
    solves = []
    for start in problem.starting_points():
        solved = problem.solve(start, free_main)
        solves.append(solved)
        if best is None or solved.rss < best.rss:
            best = solved
    assert best is not None
    values = best.values
    x_fit, v_fit, motion = problem.forward.simulate(values)
    n = run.X.size
    natural = [*problem.law_names, *STATE]
    identifiable = {}
    held = set()
    if law == "static" and motion["stick_exits"] == 0:
        identifiable["mu_static"] = {
            "identifiable": False,
            "reason": "the box never leaves a stick phase in the record: static friction "
            "is never put to the test",
        }
        held.add("mu_static")
    names = [name for name in natural if name not in held]
    jac = problem.natural_jacobian(values, names)
    p = len(names)
    dof = max(n - p, 1)
    s2 = best.rss / dof
    scales = np.linalg.norm(jac, axis=0)
    for name, scale in zip(names, scales, strict=True):
        if scale <= 1e-9 * max(1.0, float(np.max(scales))) * math.sqrt(n):
            identifiable[name] = {
                "identifiable": False,
                "reason": f"X does not depend on {name} over the record (zero sensitivity)"
                + ("; the box is at rest at the first sample" if name == "v0" else ""),
            }
            held.add(name)
    names = [name for name in names if name not in held]
    jac = problem.natural_jacobian(values, names) if held else jac
    information = jac.T @ jac
    try:
        covariance = s2 * np.linalg.inv(information)
    except np.linalg.LinAlgError:
        covariance = np.full((len(names), len(names)), np.nan)
    tq = _t_quantile(dof)
    standard = {
        name: float(math.sqrt(covariance[i, i])) if covariance[i, i] >= 0 else math.nan
        for i, name in enumerate(names)
    }
    wald = {}
    for name in natural:
        if name in standard and math.isfinite(standard[name]):
            low, high = values[name] - tq * standard[name], values[name] + tq * standard[name]
            lo_bound, hi_bound = problem._bounds(name, {})
            if name == "mu_static":
                lo_bound = values["mu"]
            wald[name] = (max(low, lo_bound), min(high, hi_bound))
        else:
            wald[name] = None
    threshold = tq * tq
    chosen = dict(wald)
    basins = _other_basins(solves, best, s2, threshold, problem.law_names)
    profiles: dict[str, dict] = {}
    if s2 > 0.0:
        for name in problem.law_names:
            if name in held or wald.get(name) is None:
                continue
            curve = _Profile(problem, best, name, s2, threshold, standard[name])
            if intervals == "profile":
                chosen[name] = curve.interval()
                for other in basins:
                    side = _Profile(problem, other, name, s2, threshold, standard[name], best.rss)
                    chosen[name] = _hull(chosen[name], side.interval())
            if profile_curves:
                profiles[name] = curve.curve(chosen[name])
    elif intervals == "profile":
        # A noiseless record: the data pin the parameters; the interval is the point.
        for name in problem.law_names:
            if name not in held:
                chosen[name] = (values[name], values[name])
    for name in natural:
        if name in identifiable:
            continue
        interval = chosen.get(name)
        width = None if interval is None else interval[1] - interval[0]
        identifiable[name] = {
            "identifiable": interval is not None and math.isfinite(width),
            "reason": _reason(name, motion, law),
        }
    estimates = {name: None for name in (*REPORTED, *STATE)}
    for name in natural:
        estimates[name] = None if name in held and name != "v0" else float(values[name])
    if law == "static" and "mu_static" in held:
        estimates["mu_static"] = None
    residual = x_fit - run.X
    for name in (*REPORTED, *STATE):
        chosen.setdefault(name, None)
        wald.setdefault(name, None)
    return Identification(
        law=law,
        estimates=estimates,
        intervals={k: (None if k in held else chosen[k]) for k in chosen},
        wald_intervals={k: (None if k in held else wald[k]) for k in wald},
        identifiable=identifiable,
        interval_method=intervals,
        residual_rms=float(np.sqrt(np.mean(residual**2))),
        noise_sigma=float(math.sqrt(s2)),
        samples=int(n),
        dof=int(dof),
        rss=best.rss,
        covariance=covariance,
        covariance_names=tuple(names),
        selection=None,
        profiles=profiles,
        closed_form={
            **energy_cross_check(run, values, x_fit, v_fit, motion, law),
            "breakaway": breakaway_cross_check(run, values, v_fit, motion),
        },
        motion={**motion, "first_stick_exit": _num(motion["first_stick_exit"])},
        fit={
            "success": best.status > 0,
            "status": best.status,
            "message": best.message,
            "evaluations": problem.forward.evaluations,
            "parameters": len(free_main),
            "other_minima": len(basins),
        },
        beta=run.beta,
        rotor=run.rotor,
        source=run.source,
        periods=run.periods,
        tau=run.tau,
        X=run.X,
        X_fit=x_fit,
        V_fit=v_fit,
    )


def _reason(name: str, motion: Mapping[str, Any], law: str) -> str:
    if name == "mu":
        return "the box slips: kinetic friction shapes every slip phase"
    if name == "delta":
        return "slip at varying speed: the decay 1 + delta |V| of Eq. 15 shapes it"
    if name == "mu_static":
        return f"{motion['stick_exits']} stick exit(s) in the record: break-away at mu_static N"
    if name == "v0":
        return "the first slip phase depends on the initial velocity"
    return "the offset of X shifts every sample"


def _other_basins(solves, best: _Solve, s2: float, threshold: float, names) -> list[_Solve]:
    """Converged fits from other starts at other local minima whose RSS is within the
    profile threshold of the least (``(RSS - RSS_min) / s^2 < t^2``): the confidence set
    then reaches into their basins too (a bimodal likelihood: at high noise, static
    friction's break-away can be placed at two stick exits)."""
    found: list[_Solve] = []
    if not s2 > 0.0:
        return found
    for solved in solves:
        if solved.status <= 0 or (solved.rss - best.rss) / s2 >= threshold:
            continue
        if all(
            any(
                abs(solved.values[n] - kept.values[n]) > 1e-5 * max(1.0, abs(kept.values[n]))
                for n in names
            )
            for kept in (best, *found)
        ):
            found.append(solved)
    return found


def _hull(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """The least interval holding ``a`` and ``b`` (an end NaN, unbounded, stays NaN)."""
    low = math.nan if math.isnan(a[0]) or math.isnan(b[0]) else min(a[0], b[0])
    high = math.nan if math.isnan(a[1]) or math.isnan(b[1]) else max(a[1], b[1])
    return low, high


class _Profile:
    """The profile-likelihood statistic of one parameter, ``(RSS(c) - RSS_min) / s^2``,
    continued from the least-squares fit ``best`` through its basin (``rss_min``: the
    least RSS of all basins; ``best.rss`` by default)."""

    def __init__(
        self, problem: _Problem, best: _Solve, name: str, s2, threshold, se, rss_min=None
    ) -> None:
        self.problem = problem
        self.best = best
        self.rss_min = best.rss if rss_min is None else rss_min
        self.name = name
        self.s2 = s2
        self.threshold = threshold
        self.se = se if math.isfinite(se) and se > 0 else 1e-3 * max(1.0, abs(best.values[name]))
        self.free = [n for n in (*problem.law_names, *STATE) if n != name]
        self.cache: dict[float, tuple[float, dict]] = {}
        self.low, self.high = problem._bounds(name, {})
        if name == "mu_static":
            self.low = 2.0 * MU_FLOOR  # mu in (MU_FLOOR, mu_static]: a non-empty range

    def statistic(self, value: float) -> float:
        if value in self.cache:
            return self.cache[value][0]
        start = self._nearest_start(value)
        solved = self.problem.solve(
            start,
            self.free,
            {self.name: value},
            max_evaluations=PROFILE_SOLVE_EVALUATIONS,
            tolerance=1e-10,
        )
        stat = max((solved.rss - self.rss_min) / self.s2, 0.0)
        self.cache[value] = (stat, solved.values)
        return stat

    def _nearest_start(self, value: float) -> dict:
        start = dict(self.best.values)
        if self.cache:
            nearest = min(self.cache, key=lambda v: abs(v - value))
            if abs(nearest - value) < abs(self.best.values[self.name] - value):
                start = dict(self.cache[nearest][1])
        start[self.name] = value
        # Keep the constraint mu <= mu_static feasible for the start.
        if self.name == "mu" and "mu_static" in start:
            start["mu_static"] = max(start["mu_static"], value)
        if self.name == "mu_static":
            start["mu"] = min(start["mu"], value)
        return start

    def _end(self, direction: float) -> float:
        from scipy.optimize import brentq

        centre = self.best.values[self.name]
        bound = self.low if direction < 0 else self.high
        inside = centre
        step = 2.0 * self.se
        for _ in range(12):
            candidate = centre + direction * step
            if (candidate - bound) * direction >= 0:
                candidate = bound
            if self.statistic(candidate) > self.threshold:
                g = lambda c: self.statistic(c) - self.threshold  # noqa: E731
                return float(brentq(g, inside, candidate, xtol=1e-4 * self.se, maxiter=40))
            if candidate == bound:
                return float(bound)
            inside = candidate
            step *= 2.0
        return math.nan

    def interval(self) -> tuple[float, float]:
        return self._end(-1.0), self._end(1.0)

    def curve(self, interval) -> dict:
        centre = self.best.values[self.name]
        half = 1.6 * max(
            abs(centre - interval[0]) if math.isfinite(interval[0]) else self.se,
            abs(interval[1] - centre) if math.isfinite(interval[1]) else self.se,
            1e-12,
        )
        grid = np.linspace(
            max(centre - half, self.low), min(centre + half, self.high), PROFILE_POINTS
        )
        grid = np.unique(np.append(grid, centre))
        return {
            "value": grid.tolist(),
            "statistic": [self.statistic(float(c)) for c in grid],
            "threshold": self.threshold,
        }


def energy_cross_check(run, values, x_fit, v_fit, motion, law) -> dict[str, Any]:
    """``mu`` from the work per distance of a gait without backward slip (Coulomb).

    ``(W - Delta V^2 / 2) / (Delta X - Delta V^2 / 2) = mu / (1 + mu)`` (module
    docstring) over the record from the first sample after the first stick exit (the
    transient of the unknown initial state left out), with ``W = int FX dX / (1 + 2 beta)``
    in units of ``(M + 2m) g r``, integrated by parts, ``[FX X] - int FX' X dtau``, with
    Simpson's rule on the measured ``X`` (no derivative of the data), and ``Delta V^2``
    from the fitted end velocities (zero over whole periods of a periodic orbit). Applies
    to Coulomb kinetic friction (also the kinetic part of the static law) without
    backward slip.
    """
    from scipy.integrate import simpson

    from capsule.model import Model
    from capsule.solvers.drive import Drive

    kinetic_coulomb = law in ("coulomb", "static") or values.get("delta", 0.0) == 0.0
    if not kinetic_coulomb:
        return {"mu_energy": None, "applies": False, "reason": "kinetic friction depends on V"}
    first = motion["first_stick_exit"]
    if not math.isfinite(first):
        return {"mu_energy": None, "applies": False, "reason": "the box never sticks"}
    window = run.tau >= first
    if np.count_nonzero(window) < run.rotor.period / np.mean(np.diff(run.tau)):
        return {"mu_energy": None, "applies": False, "reason": "less than a period after stick"}
    if np.any(v_fit[window] < 0.0):
        return {"mu_energy": None, "applies": False, "reason": "the box slips backward"}
    tau, x = run.tau[window], run.X[window]
    drive = Drive(Model.create("coulomb", beta=run.beta), run.rotor)
    step = 1e-5 * run.rotor.period
    fx = np.broadcast_to(drive.forces(tau)[0], tau.shape)
    fx_rate = (drive.forces(tau + step)[0] - drive.forces(tau - step)[0]) / (2.0 * step)
    fx_rate = np.broadcast_to(fx_rate, tau.shape)
    by_parts = fx[-1] * x[-1] - fx[0] * x[0] - simpson(fx_rate * x, x=tau)
    work = float(by_parts) / (1.0 + 2.0 * run.beta)
    dx = float(x[-1] - x[0])
    dv2 = float(v_fit[window][-1] ** 2 - v_fit[window][0] ** 2)
    ratio = (work - 0.5 * dv2) / (dx - 0.5 * dv2)
    if not (0.0 < ratio < 1.0):
        return {
            "mu_energy": None,
            "applies": False,
            "reason": f"W / X = {ratio:.3g} outside (0, 1)",
        }
    mu_energy = ratio / (1.0 - ratio)
    return {
        "mu_energy": mu_energy,
        "work_per_distance": ratio,
        "difference": mu_energy - values["mu"],
        "applies": True,
        "reason": "Coulomb kinetic friction, no backward slip: W / X = mu / (1 + mu)",
    }


def breakaway_cross_check(run, values, v_fit, motion) -> dict[str, Any]:
    """The static coefficient from the break-away of the first slip out of stick.

    The box leaves stick where the propelling force reaches the static bound,
    ``|FX| = mu_static N`` (Eqs. 4, 9), so ``mu_static = |FX| / N`` at the break-away
    time ``tau_b``. ``tau_b`` is read from the record alone: near the first stick exit
    the samples are fitted by ``X = c`` before ``tau_b`` and ``c + A s^2 + B s^3``,
    ``s = tau - tau_b``, after it (the acceleration jumps from 0 to ``A``: zero for
    Coulomb friction, ``(mu_static - mu) N / (1 + 2 beta)`` above it), ``tau_b`` by a
    bounded search; the fit only says where to look. Compared with the fitted static
    bound (``mu_static``, or ``mu`` for Coulomb and Stribeck friction).
    """
    from scipy.optimize import minimize_scalar

    from capsule.model import Model
    from capsule.solvers.drive import Drive

    first = motion["first_stick_exit"]
    if not math.isfinite(first):
        return {"applies": False, "reason": "the box never leaves a stick phase"}
    period = run.rotor.period
    tau, x = run.tau, run.X
    before = np.flatnonzero((tau < first) & (v_fit == 0.0))
    if before.size < 3:
        return {"applies": False, "reason": "fewer than 3 samples of stick before break-away"}
    start = int(before[-1])  # back over the stick phase, at most 0.2 periods
    while start > 0 and v_fit[start - 1] == 0.0 and tau[start - 1] >= first - 0.2 * period:
        start -= 1
    window = (tau >= tau[start]) & (tau <= first + BREAKAWAY_WINDOW * period)
    tw, xw = tau[window], x[window]
    if np.count_nonzero(tw > first) < 4:
        return {"applies": False, "reason": "fewer than 4 samples of slip after break-away"}

    def rss(tb: float) -> float:
        s_ = np.clip(tw - tb, 0.0, None)
        design = np.column_stack([np.ones_like(tw), s_**2, s_**3, s_**4])
        coef, *_ = np.linalg.lstsq(design, xw, rcond=None)
        r = design @ coef - xw
        return float(r @ r)

    step = float(np.mean(np.diff(tw)))
    grid = np.linspace(first - 2.0 * step, first + 2.0 * step, 41)
    best = float(grid[np.argmin([rss(t) for t in grid])])
    found = minimize_scalar(
        rss,
        bounds=(best - 0.1 * step, best + 0.1 * step),
        method="bounded",
        options={"xatol": 1e-9 * period, "maxiter": 200},
    )
    tb = float(found.x)
    drive = Drive(Model.create("coulomb", beta=run.beta), run.rotor)
    fx, normal = (float(np.asarray(f)) for f in drive.forces(tb))
    coefficient = abs(fx) / normal
    fitted = values.get("mu_static", values["mu"])
    return {
        "applies": True,
        "tau_breakaway": tb,
        "tau_breakaway_fit": first,
        "static_coefficient": coefficient,
        "difference": coefficient - fitted,
        "reason": "break-away at |FX| = mu_static N (Eqs. 4, 9), located in the record: "
        "a check for records of low noise (the onset of slip is smooth, s^2 or s^3)",
    }


# -- entry point ---------------------------------------------------------------------------
def identify(
    data: Any,
    *,
    beta: float,
    friction: str = "coulomb",
    omega: float | None = None,
    alpha0: float = 0.0,
    rotor: RotorProfile | str | Path | None = None,
    r: float | None = None,
    g: float = STANDARD_GRAVITY,
    intervals: str = "profile",
    profile_curves: bool = True,
) -> Identification:
    """Fit the exact stick-slip model to a measured run (module docstring).

    Args:
        data: a CSV path, a mapping of columns (``tau, X`` or ``t, x``; ``alpha``) or a
            ``MeasuredRun``.
        beta: mass ratio ``m / M`` (known), ``> 0``.
        friction: ``coulomb`` (mu), ``stribeck`` (mu, delta), ``static`` (mu, mu_static),
            or ``auto``: the law of least BIC among the three.
        omega, alpha0: a constant rotor speed ``Omega`` and the angle at ``tau = 0``.
        rotor: a rotor profile or an optimal-control NetCDF file (``capsule ocp --out``).
        r, g: rotor radius [m] and gravity [m/s^2] for SI columns ``t, x``.
        intervals: ``profile`` (profile likelihood) or ``wald`` (Fisher information).
        profile_curves: keep the profile-likelihood curves (``Identification.profiles``).
    """
    if intervals not in INTERVALS:
        raise ParameterError(f"intervals must be one of {', '.join(INTERVALS)}, got {intervals!r}")
    choice = str(friction).lower()
    if choice not in (*LAWS, "auto"):
        raise ParameterError(f"friction must be one of {', '.join(LAWS)}, auto; got {friction!r}")
    run = measured_run(data, beta=beta, omega=omega, alpha0=alpha0, rotor=rotor, r=r, g=g)
    if choice != "auto":
        return _fit_law(run, choice, intervals, profile_curves)
    # The comparison needs the least-squares fits only; the intervals and profiles are
    # computed for the chosen law alone.
    fits = {law: _fit_law(run, law, "wald", False) for law in LAWS}
    return _select(fits, lambda law: _fit_law(run, law, intervals, profile_curves))


def _select(fits: Mapping[str, Identification], refit=None) -> Identification:
    """The fit of least BIC, with every law's AIC and BIC and the margins (``refit(law)``:
    the chosen law's fit with its intervals, else its fit in ``fits``)."""
    import dataclasses

    scores = {}
    for law, fit in fits.items():
        n = fit.samples
        k = fit.fit["parameters"] + 1  # the noise level counts too
        rss = max(fit.rss, np.finfo(float).tiny * n)
        log_likelihood = n * math.log(rss / n)
        scores[law] = {
            "rss": fit.rss,
            "parameters": k,
            "aic": log_likelihood + 2.0 * k,
            "bic": log_likelihood + k * math.log(n),
        }
    chosen = min(scores, key=lambda law: scores[law]["bic"])
    runner_up = min((law for law in scores if law != chosen), key=lambda law: scores[law]["bic"])
    margin = scores[runner_up]["bic"] - scores[chosen]["bic"]
    selection = {
        "criterion": "BIC",
        "chosen": chosen,
        "runner_up": runner_up,
        "delta_bic": margin,
        "delta_aic": scores[runner_up]["aic"] - scores[chosen]["aic"],
        "scores": scores,
        "verdict": f"{chosen} preferred over {runner_up} by Delta BIC = {margin:.3g}"
        + (" (strong evidence)" if margin > 10 else " (weak evidence)" if margin < 2 else ""),
    }
    final = fits[chosen] if refit is None else refit(chosen)
    return dataclasses.replace(final, selection=selection)


# -- synthetic records -----------------------------------------------------------------------
def synthetic_record(result, samples_per_period: int, noise: float = 0.0, seed: int = 0):
    """``(tau, X, alpha)`` of a simulation at ``samples_per_period`` per period, with
    Gaussian noise of standard deviation ``noise`` on ``X`` (``numpy`` generator ``seed``)."""
    noise = check_range("noise", noise, low=0.0)
    if (
        isinstance(samples_per_period, bool)
        or not isinstance(samples_per_period, int)
        or samples_per_period < 2
    ):
        raise ParameterError(
            f"samples_per_period must be an integer >= 2, got {samples_per_period!r}"
        )
    count = result.periods * samples_per_period + 1
    tau = np.linspace(0.0, result.periods * result.period, count)
    if result.arcs:  # the exact solver: its own phases of motion, no Dataset built
        x, _ = evaluate_arcs(result.arcs, tau)
        alpha = np.broadcast_to(result.rotor.angle(tau), tau.shape).astype(float)
    else:
        sampled = result.sample(tau)
        x = np.asarray(sampled["X"].values, float)
        alpha = np.asarray(sampled["alpha"].values, float)
    if noise > 0.0:
        x = x + np.random.default_rng(seed).normal(0.0, noise, size=x.size)
    return tau, x, alpha


def write_record_csv(path, result, samples_per_period: int, noise: float, seed: int) -> Path:
    """A synthetic record ``tau, X, alpha`` with ``# key: value`` lines of its provenance."""
    import json

    from capsule.provenance import provenance

    tau, x, alpha = synthetic_record(result, samples_per_period, noise, seed)
    path = Path(path)
    head = {
        "capsule record": "synthetic run of capsule simulate (exact stick-slip)",
        "parameters": json.dumps(result.parameters.as_dict()),
        "rotor": _rotor_text(result.rotor) if result.rotor is not None else "none",
        "samples_per_period": str(samples_per_period),
        "noise": repr(float(noise)),
        "seed": str(seed),
        "provenance": json.dumps(provenance()),
    }
    lines = [f"# {key}: {value}" for key, value in head.items()]
    lines.append("tau,X,alpha")
    lines += [
        f"{t!r},{xi!r},{a!r}"
        for t, xi, a in zip(tau.tolist(), x.tolist(), alpha.tolist(), strict=True)
    ]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
