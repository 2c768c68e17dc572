"""Hopping motion above Omegamax: energy figures and an independent reference scheme.

``capsule.solvers.hopping`` is the event-driven engine (closed-form flight, bracketed
events); ``simulate(..., allow_lift_off=True, restitution=e)`` runs it where the normal
reaction would become negative (Eq. 12). This module adds

* ``hopping_energy``: the energy figures of the measured period with the impacts, in
  units of ``(M + 2m) g r`` (``derivation.hopping``): the drive's work ``W`` (the rotor
  torque of the free box's Lagrange equation, ``Q A'``, integrated, plus ``A'`` times the
  rotor's impulse at each landing), the friction dissipation ``D`` in contact, the
  impacts' loss ``L`` and the change of mechanical energy ``dE`` (with the height and
  ``W^2 / 2``); the balance residual is ``|W - D - L - dE|`` over the gross work;
* ``reference_hopping``: the same motion by SciPy's ``solve_ivp`` (DOP853) with event
  functions, integrating the generated accelerations numerically and locating every
  event on the dense output, for Coulomb friction at constant speed. It shares the model's
  generated functions and the impact rule with the engine, nothing of its event logic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from capsule.energy import GAUSS_POINTS, EnergyFigures, quadrature_pieces
from capsule.motor import IDEAL_DRIVE, MotorGroups
from capsule.solvers.drive import STICK, Drive
from capsule.solvers.hopping import FLIGHT, REST_SPEED, FlightArc, Impact
from derivation import generated_hopping

_LEGENDRE = np.polynomial.legendre.leggauss(GAUSS_POINTS)


def _nodes(pieces):
    nodes, weights = _LEGENDRE
    taus, ws = [], []
    for a, b in pieces:
        half = 0.5 * (b - a)
        taus.append(a + half * (nodes + 1.0))
        ws.append(half * weights)
    return np.concatenate(taus), np.concatenate(ws)


def _state_at(drive: Drive, arcs, t: float) -> tuple[float, float, float, float]:
    """``(X, V, Y, W)`` at ``t`` from the phase holding it (the later one at a shared end)."""
    for arc in reversed(arcs):
        if arc.start <= t <= arc.stop and (arc.stop > arc.start or arc.start == t):
            if isinstance(arc, FlightArc):
                x, v, y, w, _, _ = (float(q) for q in arc.evaluate.state(t))
                return x, v, y, w
            x, v = (float(np.ravel(q)[0]) for q in arc.evaluate(np.array([t])))
            return x, v, 0.0, 0.0
    raise ValueError(f"no phase of motion holds tau={t}")


def hopping_energy(
    drive: Drive, arcs, impacts: tuple[Impact, ...], k: int, motor: MotorGroups | None = None
) -> EnergyFigures | None:
    """Energy figures of the measured period ``[k T, (k + 1) T]`` of a hopping motion.

    Only for the ideal drive (``motor`` None or lossless): a prescribed rotor speed through
    an impact takes an impulsive torque, whose copper loss in a real motor is unbounded.
    """
    motor = IDEAL_DRIVE if motor is None else motor
    if not motor.ideal:
        return None
    period = drive.period
    start, stop = k * period, (k + 1) * period
    beta, sign, inertia = drive.model.beta, drive.sign, motor.rotor_inertia
    energy_of = generated_hopping.hopping_drive_energy
    work = dissipation = gross = 0.0
    torques, speeds = [], []
    for arc in arcs:
        a, b = max(arc.start, start), min(arc.stop, stop)
        # Split at the rotor program's knots, where u (and so the torque) jumps.
        pieces = quadrature_pieces(drive.rotor.breakpoints(a, b), a, b, period) if b > a else []
        if not pieces:
            continue
        tau, weights = _nodes(pieces)
        alpha, alpha_d, alpha_dd = (
            np.broadcast_to(q, tau.shape).astype(float) for q in drive.kinematics(tau)
        )
        fx, _ = drive.forces(tau)
        if arc.mode == FLIGHT:
            _, v, y, w, xdd, ydd = (np.asarray(q, float) for q in arc.evaluate.state(tau))
            friction = np.zeros_like(tau)
        else:
            _, v = (np.broadcast_to(q, tau.shape).astype(float) for q in arc.evaluate(tau))
            y = w = ydd = np.zeros_like(tau)
            xdd = (
                np.zeros_like(tau)
                if arc.mode == STICK
                else np.asarray(drive.slip_acceleration(tau, v, arc.mode), float)
            )
            # Friction from the box's equation, (1 + 2 beta) X'' = FX - T, in the
            # original robot's frame (the mirror image has x -> -x).
            friction = sign * np.asarray(fx, float) - (1.0 + 2.0 * beta) * sign * xdd
        torque, power, friction_power, _ = energy_of(
            sign * v, w, y, alpha, alpha_d, alpha_dd, sign * xdd, ydd, friction, beta, inertia
        )
        work += float(np.asarray(power) @ weights)
        gross += float(np.abs(np.asarray(power)) @ weights)
        dissipation += float(np.asarray(friction_power) @ weights)
        torques.append(np.broadcast_to(torque, tau.shape))
        speeds.append(alpha_d)
    hits = [h for h in impacts if start <= h.tau < stop]
    loss = sum(h.loss for h in hits)
    work += sum(h.drive_work for h in hits)
    gross += sum(abs(h.drive_work) for h in hits)

    def energy(t: float) -> float:
        _, v, y, w = _state_at(drive, arcs, t)
        a, wd, u = (float(np.ravel(q)[0]) for q in drive.kinematics(np.array([t])))
        return float(energy_of(sign * v, w, y, a, wd, u, 0.0, 0.0, 0.0, beta, inertia)[3])

    change = energy(stop) - energy(start)
    displacement = _state_at(drive, arcs, stop)[0] - _state_at(drive, arcs, start)[0]
    displacement *= sign
    torque = np.concatenate(torques)
    speed = np.concatenate(speeds)
    qm = motor.motor_torque(torque, speed)
    return EnergyFigures(
        mechanical_work_per_period=work,
        friction_dissipation_per_period=dissipation,
        mechanical_energy_change=change,
        electrical_energy_per_period=work,
        copper_loss_per_period=0.0,
        gear_loss_per_period=0.0,
        conversion_loss_per_period=0.0,
        braking_loss_per_period=0.0,
        magnetic_energy_change=0.0,
        gross_work_per_period=gross,
        displacement_per_period=float(displacement),
        period=float(period),
        cost_of_transport=work / displacement if displacement > 0.0 else math.nan,
        energy_balance_residual=abs(work - dissipation - loss - change) / max(gross, 1e-300),
        electrical_balance_residual=0.0,
        peak_current=float(np.max(np.abs(qm))),
        peak_voltage=float(np.max(np.abs(motor.voltage(torque, speed)))),
        drive="ideal",
    )


@dataclass(frozen=True)
class HoppingFigures:
    """The vertical motion of a run with lift-off allowed (``simulate(allow_lift_off=True)``).

    ``flight_fraction``: share of the measured period in flight; ``max_hop_height``: the
    highest ``Y`` in it (units of ``r``); ``landing_loss_per_period``: the energy its
    impacts dissipate (units of ``(M + 2m) g r``); ``landings_per_period``: their number.
    Zero throughout when the box never leaves the floor (``Omega < Omegamax``).
    """

    restitution: float
    rest_speed: float = REST_SPEED
    flight_fraction: float = 0.0
    max_hop_height: float = 0.0
    landing_loss_per_period: float = 0.0
    landings_per_period: int = 0
    boundary_Y: np.ndarray | None = None  # Y at the period boundaries (None: on the floor)
    boundary_W: np.ndarray | None = None
    impacts: tuple[Impact, ...] = ()

    def json_keys(self) -> dict[str, float | int]:
        """The keys ``SimulationResult.as_dict`` adds beside the planar figures."""
        return {
            "restitution": float(self.restitution),
            "flight_fraction": float(self.flight_fraction),
            "max_hop_height": float(self.max_hop_height),
            "landing_loss_per_period": float(self.landing_loss_per_period),
            "landings_per_period": int(self.landings_per_period),
        }


# -- the independent reference scheme -------------------------------------------------
@dataclass(frozen=True)
class ReferenceRun:
    """States at the period boundaries and the last period's hopping figures."""

    boundary_X: np.ndarray
    boundary_V: np.ndarray
    boundary_Y: np.ndarray
    boundary_W: np.ndarray
    flight_fraction: float
    max_hop_height: float
    landing_loss: float
    landings: int


def reference_hopping(
    *,
    beta: float,
    mu: float,
    omega: float | None = None,
    periods: int,
    restitution: float = 0.0,
    rest_speed: float = REST_SPEED,
    alpha0: float = 0.0,
    delta: float = 0.0,
    rtol: float = 1e-12,
    atol: float = 1e-13,
    rotor=None,
) -> ReferenceRun:
    """Hopping under Coulomb (``delta = 0``) or Stribeck friction at constant speed by
    ``solve_ivp`` with events.

    ``rotor``: a rotor program (``capsule.rotor.RotorProfile``, e.g.
    ``PiecewiseAcceleration``) instead of the constant speed ``omega`` (then ignored, as
    ``alpha0``): the accelerations take its ``A, A', A''`` and every integration stops
    at its breakpoints (where ``A''`` and ``N`` jump), with steps of at most 1/64 period;
    at each breakpoint the mode is decided afresh (a stick may fail, ``N`` may jump below
    zero: a take-off there).

    From rest on the floor at ``tau = 0``; the figures are those of the last period.
    Modes: stick (events: ``FX -+ mu N`` reaching 0), slip (kinetic friction
    ``mu N / (1 + delta |V|)``; events ``V = 0``, ``N = 0``), flight (``Y = 0`` falling,
    terminal; ``W = 0``, the apex). Landing: ``W+ = -e W-``, plastic below ``rest_speed``;
    along the normal impulse ``p = (1 + e)|W-|`` the slide's ``|V| + delta V^2 / 2`` falls
    by ``mu p`` (``|V| - mu p`` for Coulomb), solved as a quadratic, clipped at rest.
    """
    from scipy.integrate import solve_ivp

    if rotor is None:
        from capsule.rotor import ConstantSpeed

        rotor = ConstantSpeed(omega, alpha0)
        options_extra = {}

        def next_stop(t, t_end):
            return t_end

    else:
        options_extra = {"max_step": rotor.period / 64.0}

        def next_stop(t, t_end):
            breaks = rotor.breakpoints(t, t_end)
            return float(breaks[0]) if breaks.size else t_end

    period = float(rotor.period)
    forces = generated_hopping.hopping_forces
    flight_acc = generated_hopping.flight_acceleration
    c = 1.0 + 2.0 * beta

    def kinematics(t):
        return float(rotor.angle(t)), float(rotor.speed(t)), float(rotor.acceleration(t))

    def fn(t):
        fx, fy, n = forces(*kinematics(t), beta)
        return float(fx), float(fy), float(n)

    def slip_rhs(slip):
        def rhs(t, y):
            fx, _, n = fn(t)
            return [y[1], (fx - mu * n * slip / (1.0 + delta * abs(y[1]))) / c]

        return rhs

    def flight_rhs(t, y):
        ax, ay = flight_acc(*kinematics(t), beta)
        return [y[1], float(ax), y[3], float(ay)]

    def event(f, direction, terminal=True):
        f.direction, f.terminal = direction, terminal
        return f

    def contact_mode(t, v):
        if v != 0.0:
            return 1 if v > 0 else -1
        fx, _, n = fn(t)
        if fx - mu * n > 0.0:
            return 1
        if fx + mu * n < 0.0:
            return -1
        return 0

    options = {"method": "DOP853", "rtol": rtol, "atol": atol, "dense_output": True}
    options.update(options_extra)
    t, x, v, y, w = 0.0, 0.0, 0.0, 0.0, 0.0
    flying = fn(t)[2] < 0.0  # the floor cannot hold the box at the start
    mode = contact_mode(t, v)
    bounds = [(x, v, y, w)]
    window = ((periods - 1) * period, periods * period)
    flight_time, heights, losses = 0.0, [0.0], []
    for j in range(periods):
        t_end = (j + 1) * period
        while t < t_end:
            t_stop = next_stop(t, t_end)
            if flying:
                start = t
                # From the floor, up to the apex (W = 0 falling) without the landing event:
                # Y starts at 0, where a sign test of Y would see a landing at once.
                parts, landed = [], False
                state, t_fall = [x, v, y, w], t
                if y == 0.0:
                    apex = [event(lambda t, s: s[3], -1.0)]
                    sol = solve_ivp(flight_rhs, (t, t_stop), state, events=apex, **options)
                    parts.append(sol)
                    state, t_fall = sol.y[:, -1], sol.t[-1]
                if t_fall < t_stop:
                    fall = [event(lambda t, s: s[2], -1.0), event(lambda t, s: s[3], -1.0, False)]
                    sol = solve_ivp(flight_rhs, (t_fall, t_stop), state, events=fall, **options)
                    parts.append(sol)
                    landed = sol.status == 1
                for part in parts:
                    for te, se in zip(part.t_events[-1], part.y_events[-1], strict=True):
                        if window[0] <= te <= window[1]:
                            heights.append(float(se[2]))
                    for edge in window:
                        if part.t[0] <= edge <= part.t[-1]:
                            heights.append(float(part.sol(edge)[2]))
                lo, hi = max(start, window[0]), min(sol.t[-1], window[1])
                flight_time += max(hi - lo, 0.0)
                t, (x, v, y, w) = float(sol.t[-1]), sol.y[:, -1]
                if landed:
                    e = restitution if -w >= rest_speed else 0.0
                    v_plus = math.copysign(_slide_after(abs(v), mu * (1.0 + e) * -w, delta), v)
                    w_plus = -e * w
                    if window[0] <= t < window[1]:
                        losses.append(0.5 * (v * v - v_plus * v_plus + w * w - w_plus * w_plus))
                    v, y, w = v_plus, 0.0, w_plus
                    if w <= 0.0:
                        flying, w = False, 0.0
                        mode = contact_mode(t, v)
                        if fn(t)[2] < 0.0:
                            flying = True
                continue
            if fn(t)[2] < 0.0:  # N jumped below zero (a breakpoint): the box leaves here
                flying, y, w = True, 0.0, 0.0
                continue
            if mode == 0:
                mode = contact_mode(t, 0.0)  # a stick may fail at a breakpoint
            takeoff = event(lambda t, s: fn(t)[2], -1.0)
            if mode == 0:
                exits = [
                    event(lambda t, s: fn(t)[0] - mu * fn(t)[2], 1.0),
                    event(lambda t, s: fn(t)[0] + mu * fn(t)[2], -1.0),
                ]
                sol = solve_ivp(lambda t, s: [0.0], (t, t_stop), [x], events=exits, **options)
                t = float(sol.t[-1])
                if sol.status == 1:
                    mode = 1 if sol.t_events[0].size else -1
                continue
            slip = mode
            stops = [event(lambda t, s: s[1], -float(slip)), takeoff]
            sol = solve_ivp(slip_rhs(slip), (t, t_stop), [x, v], events=stops, **options)
            t, (x, v) = float(sol.t[-1]), sol.y[:, -1]
            if sol.status == 1:
                if sol.t_events[1].size and (not sol.t_events[0].size):
                    flying, y, w = True, 0.0, 0.0
                else:
                    v = 0.0
                    mode = contact_mode(t, 0.0)
        t = t_end
        bounds.append((x, v, y, w))
    bx, bv, by, bw = (np.array(q, dtype=float) for q in zip(*bounds, strict=True))
    return ReferenceRun(
        bx,
        bv,
        by,
        bw,
        flight_fraction=flight_time / period,
        max_hop_height=max(heights),
        landing_loss=float(sum(losses)),
        landings=len(losses),
    )


def _slide_after(speed: float, friction_impulse: float, delta: float) -> float:
    """``|V+|`` from ``|V+| + delta |V+|^2 / 2 = |V-| + delta |V-|^2 / 2 - mu p`` (>= 0)."""
    measure = speed + 0.5 * delta * speed * speed - friction_impulse
    if measure <= 0.0:
        return 0.0
    # The positive root of delta u^2 / 2 + u - measure, in the form exact at delta = 0.
    return 2.0 * measure / (1.0 + math.sqrt(1.0 + 2.0 * delta * measure))


__all__ = ["HoppingFigures", "ReferenceRun", "hopping_energy", "reference_hopping"]
