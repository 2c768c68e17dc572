"""Exact (Filippov) stick-slip: the limit eta -> infinity of the smoothed laws.

Modes: ``stick`` (``V = 0``, held by static friction while ``|FX|`` is within the law's
static bound, ``mu N`` for Coulomb friction), ``forward`` and ``backward`` slip (the
law's kinetic friction, e.g. ``mu N / (1 + delta |V|)``, opposing the motion; paper
Eqs. 7, 13, 15 with ``eta -> infinity``). The friction law comes with the ``Model``.

* Slip arcs at constant speed where the law has a closed form (kinetic friction
  independent of ``V``, e.g. Coulomb): the closed form ``coulomb_arc`` of the
  derivation. The end of the arc (``V = 0``) is bracketed on pieces where ``V`` is
  monotone -- between the extrema of ``FX`` and the zeros of the slip acceleration,
  which is affine in ``FX`` -- and located with Brent's method
  (``capsule.solvers.roots.brentq``, which does not import SciPy).
* Other slip arcs (Stribeck, prescribed rotor profiles, or on request): DOP853 with
  dense output over each segment; ``V = 0`` is located on the dense output; every local
  minimum of ``slip * V`` (a zero of the acceleration, tracked as its own event) is
  checked too, so a dip of ``V`` through zero and back inside one step is not missed.
* Stick: ends at the first time ``FX - bound`` rises above 0 (forward) or ``FX + bound``
  falls below 0 (backward), bracketed on the same segments.

Traps handled (each has a test):
* a slip starting tangentially from stick: the acceleration is ~0 at the start; roots
  of ``V`` within ``start_guard`` of the start are ignored, and a slip whose acceleration
  points the wrong way after ``start_guard`` is a zero-length arc;
* a stick end computed a hair before the current time: brackets always start at the
  current time and the exit time is clamped to it, so no period is skipped;
* two sign changes of ``V`` in one integrator step: see above.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from capsule.progress import advance
from capsule.solvers.drive import BACKWARD, FORWARD, STICK, Drive
from capsule.solvers.roots import brentq
from capsule.solvers.trajectory import EngineFailure, Trajectory

ROOT_XTOL = 1e-15
ROOT_RTOL = 4.0 * np.finfo(float).eps


def _root(f: Callable[[float], float], a: float, b: float) -> float:
    return brentq(f, a, b, xtol=ROOT_XTOL, rtol=ROOT_RTOL, maxiter=200)


def _interior_extreme(f: Callable[[float], float], a: float, b: float, *, largest: bool) -> float:
    """Where the smooth ``f`` is largest (or least) on ``[a, b]``: bounded Brent search.

    Only stick ends under a prescribed rotor profile need it; SciPy is imported here.
    """
    from scipy.optimize import minimize_scalar

    sign = -1.0 if largest else 1.0
    found = minimize_scalar(
        lambda t: sign * f(t), bounds=(a, b), method="bounded", options={"xatol": 1e-12}
    )
    return float(found.x)


@dataclass(frozen=True)
class ExactOptions:
    """Tolerances of the exact solver (dimensionless).

    margin_tolerance: static friction fails only when ``FX - bound > tol`` (or
        ``FX + bound < -tol``); touching within ``tol`` is not a slip (tangency).
    start_guard: time after a slip starts from rest during which ``V = 0`` is not an
        arc end (the acceleration is ~0 there, ``V ~ 1e-20``).
    rtol, atol: DOP853 tolerances of integrated arcs.
    max_step_fraction: integrated arcs take steps of at most this fraction of a period.
    arc_method: ``auto`` (closed form where it exists), ``closed_form`` or ``integrate``.
    max_arcs_per_period: a guard against Zeno-like chattering; exceeding it is a failure.
    compiled_rhs: integrated arcs evaluate the slip acceleration with the compiled
        ``capsule.kernels.slip_rhs`` (the same generated expressions in one compiled call,
        several times faster; imports numba) rather than through ``Drive`` in Python.
        Rotor profiles other than constant speed and piecewise acceleration use ``Drive``.
    """

    margin_tolerance: float = 1e-12
    start_guard: float = 1e-10
    rtol: float = 1e-12
    atol: float = 1e-13
    max_step_fraction: float = 1.0 / 32.0
    arc_method: str = "auto"
    max_arcs_per_period: int = 1000
    compiled_rhs: bool = False

    def __post_init__(self) -> None:
        if self.arc_method not in ("auto", "closed_form", "integrate"):
            raise ValueError(
                f"arc_method must be auto, closed_form or integrate, got {self.arc_method!r}"
            )


@dataclass(frozen=True)
class Arc:
    """One phase of motion on ``[start, stop]``; ``evaluate(tau) -> (X, V)``."""

    mode: int
    start: float
    stop: float
    x_start: float
    v_start: float
    x_stop: float
    v_stop: float
    evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    blocked: bool = False  # a slip that could not start (acceleration the wrong way)

    @property
    def duration(self) -> float:
        return self.stop - self.start


_default_options = ExactOptions()


@contextlib.contextmanager
def default_options(options: ExactOptions) -> Iterator[None]:
    """Within the block, exact solvers given no options use ``options`` (for instance
    ``compiled_rhs=True`` for a program that runs many Stribeck or rotor-program arcs,
    where numba is loaded anyway); calls with explicit options are unchanged."""
    global _default_options
    saved, _default_options = _default_options, options
    try:
        yield
    finally:
        _default_options = saved


def current_default_options() -> ExactOptions:
    """The options exact solvers given none use here (``default_options``)."""
    return _default_options


def _compiled_slip_acceleration(drive: Drive, slip: int):
    """``(tau, V) -> X''`` in slip ``slip`` by ``capsule.kernels.slip_rhs``, or None for a
    rotor profile it does not cover."""
    from capsule.kernels import slip_rhs
    from capsule.kernels.cache import call_compiled
    from capsule.rotor import ConstantSpeed, PiecewiseAcceleration

    model, rotor = drive.model, drive.rotor
    law, beta, sign = model.law.code, model.beta, drive.sign
    q = np.asarray(model.friction, dtype=float)
    if type(rotor) is ConstantSpeed:
        omega, alpha0 = float(rotor.omega), float(rotor.alpha0)
        arguments = (slip, omega, alpha0, law, q, beta, sign)
        call_compiled(slip_rhs.constant_speed, "the slip acceleration", 0.0, 0.0, *arguments)
        return lambda t, v: slip_rhs.constant_speed(t, v, slip, omega, alpha0, law, q, beta, sign)
    if type(rotor) is PiecewiseAcceleration:
        knots = np.asarray(rotor.tau_knots, dtype=float)
        u = np.asarray(rotor.u, dtype=float)
        angles = np.asarray(rotor._angles, dtype=float)
        speeds = np.asarray(rotor._speeds, dtype=float)
        turn = float(rotor.angle_per_period)
        arguments = (slip, knots, u, angles, speeds, turn, law, q, beta, sign)
        call_compiled(
            slip_rhs.program, "the slip acceleration of rotor programs", 0.0, 0.0, *arguments
        )
        return lambda t, v: slip_rhs.program(
            t, v, slip, knots, u, angles, speeds, turn, law, q, beta, sign
        )
    return None


class SolverFailure(EngineFailure):
    """The exact solver could not continue (reported as a result status, not raised out)."""


class ExactSolver:
    """Event-driven stick-slip integration of one ``Drive`` (``capsule.solvers.trajectory``)."""

    steady_tolerance = 1e-10
    fixed_point_tolerance = 1e-13

    def trajectory(
        self,
        x0: float,
        v0: float,
        periods: int,
        window: tuple[float, float],
        record: bool = True,
        samples_per_period: int = 400,
    ) -> Trajectory:
        """``periods`` periods from ``(x0, v0)`` at 0; mode fractions over ``window``."""
        arcs, bx, bv = self.run(0.0, x0, v0, periods)
        times = arc_time_in(arcs, *window)
        total = sum(times.values())  # = the window up to rounding of the period ends
        stick, forward, backward = (times[m] / total for m in (STICK, FORWARD, BACKWARD))
        samples = sample_arcs(arcs, self.drive.period, samples_per_period) if record else ()
        return Trajectory(bx, bv, stick, forward, backward, *samples, arcs=tuple(arcs))

    def period_map(self, velocity: float) -> tuple[float, float]:
        """One period from ``V = velocity`` at phase 0: ``(V after, displacement)``."""
        _, bx, bv = self.run(0.0, 0.0, velocity, 1)
        return float(bv[-1]), float(bx[-1] - bx[0])

    def __init__(self, drive: Drive, options: ExactOptions | None = None) -> None:
        self.drive = drive
        self.options = options or _default_options
        method = self.options.arc_method
        can_close = drive.closed_form and not drive.mirror
        if method == "closed_form" and not can_close:
            raise ValueError(
                "closed-form arcs need constant speed and a law with a closed form (Coulomb)"
            )
        self.closed_form = can_close if method == "auto" else method == "closed_form"

    # -- stick ------------------------------------------------------------------------
    def stick_exit(self, start: float, stop: float) -> tuple[float, int]:
        """First ``tau`` in ``[start, stop]`` where static friction fails.

        Returns ``(tau, FORWARD | BACKWARD)``, or ``(stop, STICK)`` if it holds throughout.
        The search starts *at* ``start``: a margin already failed there exits at once.
        """
        tol = self.options.margin_tolerance
        forward = self.drive.forward_margin
        backward = self.drive.backward_margin
        ends = [start, *self.drive.segment_ends(start, stop).tolist(), stop]
        fa, ba = forward(start), backward(start)
        if fa > tol:
            return start, FORWARD
        if ba < -tol:
            return start, BACKWARD
        # At constant speed the margins are affine in FX, so monotone between the extrema
        # of FX that end the pieces. Under a prescribed profile they are only smooth on a
        # piece: an excursion past the limit and back between the piece's ends is found at
        # the piece's interior extreme of each margin.
        smooth_only = not self.drive.constant_speed
        for a, b in itertools.pairwise(ends):
            fb, bb = forward(b), backward(b)
            f_end, b_end = b, b
            if smooth_only and fb <= tol:
                f_end = _interior_extreme(forward, a, b, largest=True)
                if forward(f_end) <= tol:
                    f_end = b
            if smooth_only and bb >= -tol:
                b_end = _interior_extreme(backward, a, b, largest=False)
                if backward(b_end) >= -tol:
                    b_end = b
            candidates = []
            if forward(f_end) > tol:
                t = a if fa >= 0.0 else _root(forward, a, f_end)
                candidates.append((max(t, start), FORWARD))
            if backward(b_end) < -tol:
                t = a if ba <= 0.0 else _root(backward, a, b_end)
                candidates.append((max(t, start), BACKWARD))
            if candidates:
                return min(candidates)
            fa, ba = fb, bb
        return stop, STICK

    # -- slip -------------------------------------------------------------------------
    def slip_arc(self, slip: int, start: float, x0: float, v0: float, stop: float) -> Arc:
        """Slip in direction ``slip`` from ``(start, x0, v0)`` until ``V = 0`` or ``stop``."""
        if v0 == 0.0:
            probe = start + self.options.start_guard
            if probe >= stop or slip * float(self.drive.slip_acceleration(probe, 0.0, slip)) <= 0:
                return self._zero_length(slip, start, x0)
        if self.closed_form:
            return self._closed_form_arc(slip, start, x0, v0, stop)
        return self._integrated_arc(slip, start, x0, v0, stop)

    def _zero_length(self, slip: int, start: float, x0: float) -> Arc:
        return Arc(slip, start, start, x0, 0.0, x0, 0.0, _AtRest(x0), blocked=True)

    def _closed_form_arc(self, slip: int, start: float, x0: float, v0: float, stop: float) -> Arc:
        drive = self.drive

        def velocity(t: float) -> float:
            return float(drive.coulomb_arc(t, start, x0, v0, slip)[1])

        def acceleration(t: float) -> float:
            return float(drive.coulomb_arc(t, start, x0, v0, slip)[2])

        guard = start + self.options.start_guard if v0 == 0.0 else start
        low = start  # last piece end with slip * V > 0 (or the start)
        for _a, b in _pieces(drive, start, stop, acceleration):
            if b <= guard and b < stop:
                continue
            vb = slip * velocity(b)
            if vb <= 0.0:
                if v0 == 0.0 and low == start:
                    # V moved the wrong way on the first piece: no motion in this direction.
                    return self._zero_length(slip, start, x0)
                end = _root(velocity, low, b) if low != b else b
                return self._closed_arc(slip, start, x0, v0, max(end, start), True)
            low = b
        return self._closed_arc(slip, start, x0, v0, stop, False)

    def _closed_arc(
        self, slip: int, start: float, x0: float, v0: float, end: float, stopped: bool
    ) -> Arc:
        evaluate = _CoulombArc(self.drive, slip, start, x0, v0)
        x_end, v_end, _ = self.drive.coulomb_arc(end, start, x0, v0, slip)
        return Arc(
            slip, start, end, x0, v0, float(x_end), 0.0 if stopped else float(v_end), evaluate
        )

    def _integrated_arc(self, slip: int, start: float, x0: float, v0: float, stop: float) -> Arc:
        # Imported here: SciPy's integrate package costs a process more to import than a
        # Coulomb simulation at constant speed (closed-form arcs only) takes to run.
        from scipy.integrate import solve_ivp

        drive, opt = self.drive, self.options
        acceleration = _compiled_slip_acceleration(drive, slip) if opt.compiled_rhs else None
        if acceleration is None:

            def rhs(t, y):
                return np.array([y[1], float(drive.slip_acceleration(t, y[1], slip))])

        else:

            def rhs(t, y):
                return np.array([y[1], acceleration(float(t), float(y[1]))])

        guard = start + opt.start_guard if v0 == 0.0 else start
        ends = [start, *drive.segment_ends(start, stop).tolist(), stop]
        pieces: list[tuple[float, float, object]] = []
        y = np.array([x0, v0], dtype=float)
        max_step = opt.max_step_fraction * drive.period
        for a, b in itertools.pairwise(ends):
            sol = solve_ivp(
                rhs,
                (a, b),
                y,
                method="DOP853",
                rtol=opt.rtol,
                atol=opt.atol,
                dense_output=True,
                max_step=max_step,
            )
            if sol.status < 0:
                raise SolverFailure(f"slip arc integration failed at tau={a}: {sol.message}")
            dense = sol.sol
            end = self._first_stop(slip, dense, sol.t, guard, rhs)
            if end is not None:
                pieces.append((a, end, dense))
                x_end = float(dense(end)[0])
                return Arc(slip, start, end, x0, v0, x_end, 0.0, _Piecewise(pieces))
            pieces.append((a, b, dense))
            y = sol.y[:, -1].copy()
        return Arc(slip, start, stop, x0, v0, float(y[0]), float(y[1]), _Piecewise(pieces))

    @staticmethod
    def _first_stop(slip, dense, steps, guard, rhs) -> float | None:
        """First ``tau`` after ``guard`` on this dense solution where ``slip * V`` reaches 0.

        Per step: a sign change of ``V`` at the step ends, or a local minimum of
        ``slip * V`` inside the step (zero of the acceleration) at which ``slip * V <= 0``
        -- the double sign change a plain event function would miss.
        """

        def velocity(t):
            return float(dense(t)[1])

        def acceleration(t):
            return float(rhs(t, dense(t))[1])

        steps = np.asarray(steps, dtype=float)
        if guard >= steps[-1]:
            return None
        if guard > steps[0]:
            steps = np.concatenate(([guard], steps[steps > guard]))
        va = slip * velocity(steps[0])
        for a, b in itertools.pairwise(steps):
            vb = slip * velocity(b)
            aa, ab = slip * acceleration(a), slip * acceleration(b)
            if aa < 0.0 < ab:
                turn = _root(acceleration, a, b)
                if slip * velocity(turn) <= 0.0:
                    return _root(velocity, a, turn) if va > 0.0 else a
            if vb <= 0.0:
                if va > 0.0:
                    return _root(velocity, a, b)
                # First step after a start from rest (V ~ 0 at the guard): V rose to a
                # maximum (acceleration + to -) and came back through zero after it.
                if aa > 0.0 > ab:
                    peak = _root(acceleration, a, b)
                    if slip * velocity(peak) > 0.0:
                        return _root(velocity, peak, b)
                return a
            va = vb
        return None

    # -- driver -----------------------------------------------------------------------
    def run(
        self, start: float, x0: float, v0: float, periods: int
    ) -> tuple[list[Arc], np.ndarray, np.ndarray]:
        """Integrate ``periods`` periods from ``start``; arcs and the state at each boundary.

        Every arc ends at a period boundary at the latest, so boundary states are exact.
        """
        drive = self.drive
        period = drive.period
        arcs: list[Arc] = []
        boundary_x = [x0]
        boundary_v = [v0]
        t, x, v = start, x0, v0
        mode = FORWARD if v > 0 else BACKWARD if v < 0 else STICK
        search_from = t
        for j in range(periods):
            t_end = start + (j + 1) * period
            count = 0
            while t < t_end:
                count += 1
                if count > self.options.max_arcs_per_period:
                    raise SolverFailure(
                        f"more than {self.options.max_arcs_per_period} arcs in period {j} "
                        f"(chattering near tau={t:.6g})"
                    )
                if mode == STICK:
                    exit_time, next_mode = self.stick_exit(max(search_from, t), t_end)
                    arcs.append(_stick_arc(t, exit_time, x))
                    t, v, mode = exit_time, 0.0, next_mode
                    continue
                arc = self.slip_arc(mode, t, x, v, t_end)
                arcs.append(arc)
                t, x, v = arc.stop, arc.x_stop, arc.v_stop
                if arc.blocked:
                    # The slip could not start: static friction holds; search past the
                    # guard, or the same exit would be found again and again.
                    mode, search_from = STICK, t + self.options.start_guard
                elif v == 0.0:
                    mode, search_from = STICK, t
            t = t_end  # exactly the boundary
            boundary_x.append(x)
            boundary_v.append(v)
            advance("{}/{} periods", j + 1, periods)
        return arcs, np.array(boundary_x), np.array(boundary_v)


# The arcs' evaluators are module-level classes, not closures, so that an Arc (and the
# SimulationResult holding it) pickles: results cross process boundaries (executors, Dask).
@dataclass(frozen=True, eq=False)
class _AtRest:
    """``(X, V) = (x, 0)`` at every time: a stick phase, or a slip that cannot start."""

    x: float

    def __call__(self, tau):
        tau = np.asarray(tau, dtype=float)
        return np.full_like(tau, self.x), np.zeros_like(tau)


@dataclass(frozen=True, eq=False)
class _CoulombArc:
    """The closed-form Coulomb slip from ``(start, x0, v0)`` in direction ``slip``."""

    drive: Drive
    slip: int
    start: float
    x0: float
    v0: float

    def __call__(self, tau):
        x, v, _ = self.drive.coulomb_arc(tau, self.start, self.x0, self.v0, self.slip)
        return np.asarray(x, dtype=float), np.asarray(v, dtype=float)


class _Piecewise:
    """Dense outputs of consecutive integrated pieces ``(start, stop, dense)`` as one arc."""

    def __init__(self, pieces: list[tuple[float, float, object]]) -> None:
        self.pieces = pieces
        self.starts = np.array([p[0] for p in pieces])

    def __call__(self, tau):
        pieces = self.pieces
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        index = np.clip(np.searchsorted(self.starts, tau, side="right") - 1, 0, len(pieces) - 1)
        x = np.empty_like(tau)
        v = np.empty_like(tau)
        for i in np.unique(index):
            mask = index == i
            y = pieces[i][2](np.clip(tau[mask], pieces[i][0], pieces[i][1]))
            x[mask], v[mask] = y[0], y[1]
        return x, v


def _stick_arc(start: float, stop: float, x: float) -> Arc:
    return Arc(STICK, start, stop, x, 0.0, x, 0.0, _AtRest(x))


def _pieces(drive: Drive, start: float, stop: float, acceleration: Callable[[float], float]):
    """Pieces of ``[start, stop]`` on which ``V`` is monotone (closed-form arcs).

    Between extrema of ``FX`` the Coulomb slip acceleration is monotone, so it has at
    most one zero there; splitting at that zero leaves ``V`` monotone on each piece.
    Generated lazily: most arcs end within the first few pieces.
    """
    ends = [start, *drive.segment_ends(start, stop).tolist(), stop]
    for a, b in itertools.pairwise(ends):
        fa, fb = acceleration(a), acceleration(b)
        if fa * fb < 0.0:
            z = _root(acceleration, a, b)
            if a < z < b:
                yield a, z
                yield z, b
                continue
        yield a, b


def arc_time_in(arcs: list[Arc], start: float, stop: float) -> dict[int, float]:
    """Time spent in each mode within ``[start, stop]``."""
    totals = {STICK: 0.0, FORWARD: 0.0, BACKWARD: 0.0}
    for arc in arcs:
        overlap = min(arc.stop, stop) - max(arc.start, start)
        if overlap > 0:
            totals[arc.mode] += overlap
    return totals


def sample_arcs(arcs: list[Arc], period: float, per_period: int) -> tuple[np.ndarray, ...]:
    """Time histories ``(tau, X, V)`` at ~``per_period`` points per period plus arc ends."""
    taus, xs, vs = [], [], []
    for arc in arcs:
        if arc.duration <= 0.0:
            continue
        n = max(2, math.ceil(arc.duration / period * per_period) + 1)
        tau = np.linspace(arc.start, arc.stop, n)
        x, v = arc.evaluate(tau)
        taus.append(tau)
        xs.append(np.broadcast_to(x, tau.shape))
        vs.append(np.broadcast_to(v, tau.shape))
    if not taus:
        return np.empty(0), np.empty(0), np.empty(0)
    return np.concatenate(taus), np.concatenate(xs), np.concatenate(vs)
