"""Event-driven hopping: stick-slip on the floor, flight above it, impacts on landing.

The box's height ``Y >= 0`` is free and the floor a unilateral constraint
(``derivation.hopping``). Phases of motion, at constant rotor speed (a rotor program
below):

* contact (``Y = W = 0``): the exact stick-slip of ``capsule.solvers.exact``, unchanged,
  run up to the next take-off;
* take-off: the first time the normal reaction ``N`` (Eq. 9b) falls below
  ``-takeoff_tolerance``; the box leaves where ``N = 0`` (between two extrema of ``FX``
  ``N`` is monotone, so the root is bracketed on those pieces). At constant speed this is
  ``sin(alpha + pi/4) = (Omegamax / Omega)^2`` (Eq. 12);
* flight (``N = T = 0``): the closed form ``flight_arc`` of the derivation (``X'' = FX /
  (1 + 2 beta)``, ``Y'' = FY / (1 + 2 beta) - 1``). The landing ``Y = 0`` is bracketed on
  pieces where ``Y`` is monotone: between extrema of ``FY`` ``Y''`` is monotone, so a
  piece split at the zero of ``Y''`` and then at the zero of ``W`` has ``Y`` monotone;
* landing (``Y = 0``, ``W < 0``): the impact of ``derivation.hopping`` with restitution
  ``e``: ``W+ = -e W-``, normal impulse ``p = (1 + e) |W-|``, friction impulse along the
  law's kinetic ratio (``V+ = sgn V max(|V| - mu p, 0)`` for Coulomb). With ``e > 0`` the
  bounces on a pressing floor shorten geometrically and would accumulate in finite time
  (chattering): a landing with ``|W-| < rest_speed`` is taken as plastic and ends the hop
  sequence, which shifts the settling time by ``O(rest_speed)``.

Under a rotor program ``A(tau)`` (``capsule.rotor.PiecewiseAcceleration`` or any
``RotorProfile``) the same phases, with:

* flight in the closed form ``flight_program`` of the derivation: the horizontal
  momentum is conserved and the vertical one falls with the weight, so ``X, V, Y, W``
  depend on the rotor's angle and speed at the flight's start and at ``tau`` only (the
  ``A''`` terms integrate exactly; no quadrature);
* events on the drive's pieces (its breakpoints, where ``A''`` and so ``N`` jump, and a
  grid of ``grid_per_period`` points): on a piece ``N`` is smooth but not monotone, so
  each piece is split at the interior extremes of ``N`` (bounded Brent searches) before
  the take-off root is bracketed; since ``Y'' = -N / (1 + 2 beta)`` in flight, the same
  split makes ``Y''`` monotone and the landing is bracketed as at constant speed. A jump
  of ``N`` below zero at a breakpoint is a take-off at the breakpoint.

``Arc`` objects of the contact phases are the exact solver's; flight phases are
``FlightArc`` (mode ``FLIGHT``), with the same ``evaluate(tau) -> (X, V)`` and a
``state(tau)`` that also gives ``Y, W`` and the accelerations. Each landing is an
``Impact`` record with its loss and the work the prescribed rotor does during it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from capsule.progress import advance
from capsule.solvers.drive import BACKWARD, FORWARD, LIFT_OFF_TOLERANCE, STICK, Drive
from capsule.solvers.exact import (
    Arc,
    ExactOptions,
    ExactSolver,
    SolverFailure,
    _interior_extreme,
    _root,
    _stick_arc,
)
from capsule.solvers.trajectory import Trajectory
from derivation import generated_hopping

FLIGHT = 2
"""Mode code of a flight phase (beside ``STICK``, ``FORWARD``, ``BACKWARD``)."""

HEIGHT_RESOLUTION = 1e-12
"""Heights and climb rates within this of zero (units of ``r``, ``r omega0``) are rounding
noise of the closed-form flight under a rotor program (a sum of ``O(1)`` terms)."""

REST_SPEED = 1e-6
"""Default ``rest_speed``: a landing slower than this (units of ``r omega0``) is plastic."""


@dataclass(frozen=True)
class HoppingOptions:
    """Settings of the hopping solver (dimensionless).

    restitution: ``e`` in ``[0, 1]``, ``W+ = -e W-`` at a landing (0: plastic).
    rest_speed: a landing with ``|W-| < rest_speed`` is plastic whatever ``e`` (the rule
        that ends a chattering sequence of bounces), ``>= 0``.
    takeoff_tolerance: the box leaves the floor only where ``N < -takeoff_tolerance``
        (``N`` touching zero, as at ``Omega = Omegamax``, is no take-off).
    max_events_per_period: phases of motion allowed per period (a guard, not a rule).
    exact: options of the contact phases' stick-slip solver.
    """

    restitution: float = 0.0
    rest_speed: float = REST_SPEED
    takeoff_tolerance: float = LIFT_OFF_TOLERANCE
    max_events_per_period: int = 5000
    exact: ExactOptions | None = None

    def __post_init__(self) -> None:
        e = self.restitution
        if not (isinstance(e, int | float) and 0.0 <= e <= 1.0):
            raise ValueError(f"restitution must be in [0, 1], got {e!r}")
        if not self.rest_speed >= 0.0:
            raise ValueError(f"rest_speed must be >= 0, got {self.rest_speed!r}")


@dataclass(frozen=True, eq=False)
class FlightState:
    """The closed-form flight from ``(start, x0, v0, y0, w0)`` (``derivation.hopping``):
    ``flight_arc`` at constant speed, ``flight_program`` under a rotor program."""

    drive: Drive
    start: float
    x0: float
    v0: float
    y0: float
    w0: float

    def state(self, tau):
        """``(X, V, Y, W, X'', Y'')`` at ``tau`` (local time, phase reduced mod 2 pi)."""
        drive = self.drive
        local = np.asarray(tau, dtype=float) - self.start
        s = drive.sign  # mirror image: x -> -x, the vertical motion unchanged
        beta = drive.model.beta
        if not drive.constant_speed:
            return self._program_state(np.asarray(tau, dtype=float), local)
        omega = drive.rotor.omega
        phase = math.fmod(drive.rotor.alpha0 + omega * self.start, 2.0 * math.pi)
        x, v, y, w, ax, ay = generated_hopping.flight_arc(
            local, 0.0, s * self.x0, s * self.v0, self.y0, self.w0, omega, phase, beta
        )
        return s * x, s * v, y, w, s * ax, ay

    def _program_state(self, tau: np.ndarray, local: np.ndarray):
        """``state`` under a rotor program: the momentum balance of ``flight_program``."""
        drive, s, beta = self.drive, self.drive.sign, self.drive.model.beta
        a, w_rotor, u = drive.kinematics(tau)
        a0, w0_rotor, _ = drive.kinematics(self.start)
        x, v, y, w = generated_hopping.flight_program(
            local, 0.0, s * self.x0, s * self.v0, self.y0, self.w0, a, w_rotor, a0, w0_rotor, beta
        )
        ax, ay = generated_hopping.flight_acceleration(a, w_rotor, u, beta)
        return s * x, s * v, y, w, s * ax, ay

    def __call__(self, tau):
        x, v, *_ = self.state(tau)
        shape = np.shape(tau)
        return np.broadcast_to(x, shape).astype(float), np.broadcast_to(v, shape).astype(float)

    def height(self, t: float) -> float:
        return float(self.state(t)[2])

    def climb(self, t: float) -> float:
        return float(self.state(t)[3])

    def vertical_acceleration(self, t: float) -> float:
        return float(self.state(t)[5])


@dataclass(frozen=True)
class FlightArc:
    """One flight on ``[start, stop]`` (mode ``FLIGHT``); ``landed``: it ends on the floor."""

    start: float
    stop: float
    x_start: float
    v_start: float
    y_start: float
    w_start: float
    x_stop: float
    v_stop: float
    y_stop: float
    w_stop: float
    evaluate: FlightState
    landed: bool
    mode: int = FLIGHT
    blocked: bool = False

    @property
    def duration(self) -> float:
        return self.stop - self.start


@dataclass(frozen=True)
class Impact:
    """A landing at ``tau``: the velocities before and after, the floor's normal impulse
    ``p`` (units of ``r omega0`` per unit of total mass), the energy lost and the work of the
    prescribed rotor during the impact (units of ``(M + 2m) g r``)."""

    tau: float
    v_minus: float
    w_minus: float
    v_plus: float
    w_plus: float
    impulse: float
    loss: float
    drive_work: float
    restitution: float  # the one applied (0 below rest_speed)


@dataclass(frozen=True)
class HoppingTrajectory(Trajectory):
    """``Trajectory`` with the vertical motion: heights at the period boundaries, flight."""

    boundary_Y: np.ndarray = field(default_factory=lambda: np.empty(0))
    boundary_W: np.ndarray = field(default_factory=lambda: np.empty(0))
    flight: float = 0.0  # fraction of the measured window in flight
    max_height: float = 0.0  # highest Y in the measured window (units of r)
    landing_loss: float = 0.0  # impacts' energy loss in the window, (M + 2m) g r
    landings: int = 0  # impacts in the window
    impacts: tuple = ()
    Y: np.ndarray = field(default_factory=lambda: np.empty(0))


def _split(f: Callable[[float], float], a: float, b: float) -> Iterator[tuple[float, float]]:
    """``[a, b]`` split at the zero of ``f`` when ``f`` (monotone on it) changes sign."""
    fa, fb = f(a), f(b)
    if fa * fb < 0.0:
        z = _root(f, a, b)
        if a < z < b:
            yield a, z
            yield z, b
            return
    yield a, b


def _smooth_pieces(
    f: Callable[[float], float], a: float, b: float
) -> Iterator[tuple[float, float]]:
    """``[a, b]`` split at the interior minimum and maximum of the smooth ``f``."""
    cuts = {_interior_extreme(f, a, b, largest=False), _interior_extreme(f, a, b, largest=True)}
    scale = 1e-12 * max(1.0, abs(b))
    ends = [a, *sorted(c for c in cuts if a + scale < c < b - scale), b]
    yield from itertools.pairwise(ends)


class HoppingSolver:
    """Event-driven stick-slip, flight and impacts of one ``Drive``: a constant rotor
    speed or a rotor program (module docstring)."""

    steady_tolerance = 1e-10
    fixed_point_tolerance = 1e-13

    def __init__(self, drive: Drive, options: HoppingOptions | None = None) -> None:
        self.drive = drive
        self.options = options or HoppingOptions()
        self.contact = ExactSolver(drive, self.options.exact)
        law = drive.model.law
        self._impact_friction = generated_hopping.FUNCTIONS[f"{law.name}__impact_friction"]
        self._law_values = tuple(np.float64(q) for q in drive.model.friction)

    # -- events -----------------------------------------------------------------------
    def normal_reaction(self, t: float) -> float:
        """``N`` (Eq. 9b with ``A''``, units of ``M g``) at ``tau = t`` on the floor."""
        return float(self.drive.forces(t)[1])

    def monotone_normal_pieces(self, start: float, stop: float) -> Iterator[tuple[float, float]]:
        """Pieces of ``[start, stop]`` on which ``N`` is monotone (up to a jump at an end).

        Constant speed: between extrema of ``FX`` (``N`` is affine in it). A rotor program:
        the drive's pieces split at their interior extremes of ``N``.
        """
        ends = [start, *self.drive.segment_ends(start, stop).tolist(), stop]
        for a, b in itertools.pairwise(ends):
            if self.drive.constant_speed:
                yield a, b
            else:
                yield from _smooth_pieces(self.normal_reaction, a, b)

    def next_takeoff(self, start: float, stop: float) -> float | None:
        """First ``tau`` in ``[start, stop]`` where the box leaves the floor, or None."""
        tol = self.options.takeoff_tolerance
        n = self.normal_reaction
        if n(start) < -tol:
            return start
        for a, b in self.monotone_normal_pieces(start, stop):
            if n(b) < -tol:  # N is monotone on the piece (a jump at b: the root is b)
                return a if n(a) <= 0.0 else max(_root(n, a, b), start)
        return None

    def monotone_height_pieces(
        self, flight: FlightState, start: float, stop: float
    ) -> Iterator[tuple[float, float]]:
        """Pieces of ``[start, stop]`` on which the flight's ``Y`` is monotone.

        ``Y'' = -N / (1 + 2 beta)`` is monotone on the pieces of ``monotone_normal_pieces``;
        split at its zero, ``W`` is monotone; split at the zero of ``W``, ``Y`` is.
        """
        for a, b in self.monotone_normal_pieces(start, stop):
            for c, d in _split(flight.vertical_acceleration, a, b):
                yield from _split(flight.climb, c, d)

    def flight_arc(
        self, start: float, x0: float, v0: float, y0: float, w0: float, stop: float
    ) -> FlightArc:
        """Flight from ``(start, x0, v0, y0, w0)`` until the landing ``Y = 0`` or ``stop``."""
        flight = FlightState(self.drive, start, x0, v0, y0, w0)
        end, landed = stop, False
        # A take-off from rest where N = 0 starts with Y'' = 0 up to rounding: the split
        # at that zero may leave a sliver of "descent" at the start, which is no landing.
        at_rest = y0 == 0.0 and w0 == 0.0
        guard = start + self.contact.options.start_guard if at_rest else start
        # Under a rotor program Y is a difference of O(1) terms (the momentum balance),
        # so just after a take-off from rest its sign is rounding noise: until Y or W
        # leaves HEIGHT_RESOLUTION of zero the box has neither risen nor fallen.
        noise = 0.0 if self.drive.constant_speed else HEIGHT_RESOLUTION
        risen = not at_rest
        for a, b in self.monotone_height_pieces(flight, start, stop):
            if b <= guard and b < stop:
                continue
            if not risen:
                yb, wb = flight.height(b), flight.climb(b)
                risen = yb > noise or yb < -noise or wb < -noise
                if not risen:
                    continue
            if flight.height(b) <= 0.0:
                landed = True
                # From the floor (y0 = 0) Y rises on the first piece; Y <= 0 at its end
                # means it could not rise at all: a flight of zero length.
                ya = flight.height(a)
                end = a if ya <= 0.0 else _root(flight.height, a, b)
                break
        x, v, y, w, _, _ = (float(q) for q in flight.state(end))
        if landed:
            y = 0.0
        return FlightArc(start, end, x0, v0, y0, w0, x, v, y, w, flight, landed)

    def impact(self, t: float, v_minus: float, w_minus: float) -> Impact:
        """The landing at ``t`` with ``(V-, W-)`` (module docstring; ``derivation.hopping``)."""
        opt = self.options
        w_minus = min(w_minus, 0.0)  # a grazing landing (W- ~ +0) has no impact
        e = opt.restitution if -w_minus >= opt.rest_speed else 0.0
        w_plus = -e * w_minus
        impulse = (1.0 + e) * -w_minus
        v_plus = self.friction_impulse(v_minus, impulse)
        drive = self.drive
        a, w, _ = (float(np.ravel(q)[0]) for q in drive.kinematics(np.array([t])))
        s = drive.sign
        work, loss = generated_hopping.impact(
            s * v_minus, w_minus, s * v_plus, w_plus, a, w, drive.model.beta, 0.0
        )
        return Impact(t, v_minus, w_minus, v_plus, w_plus, impulse, float(loss), float(work), e)

    def friction_impulse(self, v: float, impulse: float) -> float:
        """``V+`` after a normal impulse ``impulse`` with ``V-`` = ``v``: the slide's measure
        ``G(|V|)`` falls by the impulse (``derivation.hopping.impulse_measure``)."""
        if v == 0.0 or impulse <= 0.0 or self._friction(0.0)[0] == 0.0:
            return v  # no friction (mu = 0): the impulse leaves V as it is
        speed = abs(v)
        target = self._friction(speed)[1] - impulse
        if target <= 0.0:
            return 0.0
        return math.copysign(_root(lambda u: self._friction(u)[1] - target, 0.0, speed), v)

    def _friction(self, speed: float) -> tuple[float, float]:
        """The law's ``(k(speed), G(speed))``; ``G = inf`` where ``k`` vanishes."""
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio, measure = self._impact_friction(np.float64(speed), *self._law_values)
        return float(ratio), float(measure)

    # -- driver -----------------------------------------------------------------------
    def run(
        self, start: float, x0: float, v0: float, periods: int, y0: float = 0.0, w0: float = 0.0
    ):
        """Integrate ``periods`` periods; ``(arcs, impacts, boundary X, V, Y, W)``."""
        drive, contact, opt = self.drive, self.contact, self.options
        period = drive.period
        arcs: list = []
        impacts: list[Impact] = []
        boundary = [(x0, v0, y0, w0)]
        t, x, v, y, w = start, x0, v0, y0, w0
        flying = y > 0.0 or w > 0.0
        mode = FORWARD if v > 0 else BACKWARD if v < 0 else STICK
        search_from = t
        takeoff_after = -math.inf  # no take-off at or before this time (see below)
        for j in range(periods):
            t_end = start + (j + 1) * period
            count = 0
            while t < t_end:
                count += 1
                if count > opt.max_events_per_period:
                    raise SolverFailure(
                        f"more than {opt.max_events_per_period} phases in period {j} "
                        f"(chattering near tau={t:.6g}; raise rest_speed)"
                    )
                if flying:
                    arc = self.flight_arc(t, x, v, y, w, t_end)
                    if arc.landed and arc.stop == arc.start and y == 0.0 and w == 0.0:
                        # A take-off from rest where the box cannot rise (N touches zero
                        # and returns): no flight, and no take-off again at this instant,
                        # which would repeat this zero-length flight without end.
                        flying, takeoff_after = False, t
                        continue
                    arcs.append(arc)
                    t, x, v, y, w = arc.stop, arc.x_stop, arc.v_stop, arc.y_stop, arc.w_stop
                    if arc.landed:
                        hit = self.impact(t, v, w)
                        impacts.append(hit)
                        v, w = hit.v_plus, hit.w_plus
                        if w <= 0.0:
                            flying, y, w = False, 0.0, 0.0
                            mode = FORWARD if v > 0 else BACKWARD if v < 0 else STICK
                            search_from = t
                    continue
                takeoff = (
                    self.next_takeoff(t, t_end)
                    if t > takeoff_after
                    else self.next_takeoff(t + contact.options.start_guard, t_end)
                    if t + contact.options.start_guard < t_end
                    else None
                )
                stop = t_end if takeoff is None else takeoff
                while t < stop:
                    count += 1
                    if mode == STICK:
                        exit_time, next_mode = contact.stick_exit(max(search_from, t), stop)
                        arcs.append(_stick_arc(t, exit_time, x))
                        t, v, mode = exit_time, 0.0, next_mode
                        continue
                    arc = contact.slip_arc(mode, t, x, v, stop)
                    arcs.append(arc)
                    t, x, v = arc.stop, arc.x_stop, arc.v_stop
                    if arc.blocked:
                        mode, search_from = STICK, t + contact.options.start_guard
                    elif v == 0.0:
                        mode, search_from = STICK, t
                if takeoff is not None:
                    t, flying, y, w = takeoff, True, 0.0, 0.0
            t = t_end
            boundary.append((x, v, y, w))
            advance("{}/{} periods", j + 1, periods)
        bx, bv, by, bw = (np.array(q) for q in zip(*boundary, strict=True))
        return arcs, impacts, bx, bv, by, bw

    def trajectory(
        self,
        x0: float,
        v0: float,
        periods: int,
        window: tuple[float, float],
        record: bool = True,
        samples_per_period: int = 400,
    ) -> HoppingTrajectory:
        """``periods`` periods from ``(x0, v0)`` on the floor; figures over ``window``."""
        arcs, impacts, bx, bv, by, bw = self.run(0.0, x0, v0, periods)
        lo, hi = window
        times = {STICK: 0.0, FORWARD: 0.0, BACKWARD: 0.0, FLIGHT: 0.0}
        for arc in arcs:
            overlap = min(arc.stop, hi) - max(arc.start, lo)
            if overlap > 0:
                times[arc.mode] += overlap
        total = sum(times.values())
        stick, forward, backward, flight = (
            times[m] / total for m in (STICK, FORWARD, BACKWARD, FLIGHT)
        )
        height = self.max_height(arcs, lo, hi)
        hits = [h for h in impacts if lo <= h.tau < hi]
        samples = _sample(arcs, self.drive.period, samples_per_period) if record else ()
        return HoppingTrajectory(
            bx,
            bv,
            stick,
            forward,
            backward,
            *samples[:3],
            arcs=tuple(arcs),
            boundary_Y=by,
            boundary_W=bw,
            flight=flight,
            max_height=height,
            landing_loss=float(sum(h.loss for h in hits)),
            landings=len(hits),
            impacts=tuple(impacts),
            Y=samples[3] if record else np.empty(0),
        )

    def max_height(self, arcs, lo: float, hi: float) -> float:
        """The highest ``Y`` in ``[lo, hi]`` (0 if the box stays on the floor)."""
        best = 0.0
        for arc in arcs:
            if arc.mode != FLIGHT:
                continue
            a, b = max(arc.start, lo), min(arc.stop, hi)
            if b <= a:
                continue
            for c, d in self.monotone_height_pieces(arc.evaluate, a, b):
                best = max(best, arc.evaluate.height(c), arc.evaluate.height(d))
        return best

    def period_map(self, velocity: float) -> tuple[float, float]:
        """One period from ``V = velocity`` on the floor at phase 0: ``(V after, Xp)``."""
        _, _, bx, bv, _, _ = self.run(0.0, 0.0, velocity, 1)
        return float(bv[-1]), float(bx[-1] - bx[0])


def heights(arcs, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``Y, W`` at ``times`` from the phases of motion (0 on the floor)."""
    kept = [arc for arc in arcs if arc.duration > 0.0]
    starts = np.array([arc.start for arc in kept])
    index = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(kept) - 1)
    y, w = np.zeros(times.size), np.zeros(times.size)
    for i in np.unique(index):
        if isinstance(kept[i], FlightArc):
            where = index == i
            _, _, y[where], w[where], _, _ = kept[i].evaluate.state(times[where])
    return y, w


def _sample(arcs, period: float, per_period: int) -> tuple[np.ndarray, ...]:
    """``(tau, X, V, Y)`` at ~``per_period`` points per period plus the phase ends."""
    taus, xs, vs, ys = [], [], [], []
    for arc in arcs:
        if arc.duration <= 0.0:
            continue
        n = max(2, math.ceil(arc.duration / period * per_period) + 1)
        tau = np.linspace(arc.start, arc.stop, n)
        if isinstance(arc, FlightArc):
            x, v, y, *_ = arc.evaluate.state(tau)
        else:
            x, v = arc.evaluate(tau)
            y = 0.0
        taus.append(tau)
        xs.append(np.broadcast_to(x, tau.shape))
        vs.append(np.broadcast_to(v, tau.shape))
        ys.append(np.broadcast_to(y, tau.shape))
    if not taus:
        return np.empty(0), np.empty(0), np.empty(0), np.empty(0)
    return tuple(np.concatenate(q) for q in (taus, xs, vs, ys))


__all__ = [
    "FLIGHT",
    "REST_SPEED",
    "Arc",
    "FlightArc",
    "FlightState",
    "HoppingOptions",
    "HoppingSolver",
    "HoppingTrajectory",
    "Impact",
    "heights",
]
