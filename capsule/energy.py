"""Energy figures of a motion: drive work, friction dissipation, motor losses, balance.

Over one rotor period ``[tau_a, tau_b]`` (the measured period of a simulation, or the
periodic orbit of an optimum), in units of ``(M + 2m) g r`` (``derivation.drive``):

* ``mechanical_work_per_period``  ``W = int Q A' dtau``, the drive torque's work on the rotor;
* ``friction_dissipation_per_period``  ``D = int T V dtau / (1 + 2 beta)``;
* ``mechanical_energy_change``  ``dE = E(tau_b) - E(tau_a)`` (zero on a periodic orbit);
* the motor's terms (``capsule.motor``): copper, gear and conversion losses, braking
  (regeneration off), the change of stored magnetic energy, and the battery's energy
  ``electrical_energy_per_period``;
* ``cost_of_transport``  ``E_el / Xp``: the battery energy per distance travelled over the
  total weight, ``E / ((M + 2m) g d)``; ``null`` when the box does not advance;
* ``energy_balance_residual``  ``|W - D - dE|`` over the gross work ``int |Q A'|``, with the
  electrical chain's own residual (battery = losses + rotor work, summed term by term
  versus ``int U i``); the balance closes when it is below ``BALANCE_TOLERANCE``.

``W`` uses the torque of the rotor's own Lagrange equation, ``D`` the friction force of
the box's, and ``dE`` the state the integrator reached: the residual measures how well
the computed motion satisfies the equations, a check that fails on a bad integration.

Quadrature: Gauss-Legendre on every piece where the integrands are smooth (between arc
ends, rotor breakpoints and, inside, at most ``period / PIECES_PER_PERIOD`` long).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from capsule.motor import IDEAL_DRIVE, MotorGroups
from derivation.generated_numpy import numpy_functions

BALANCE_TOLERANCE = 1e-6
PIECES_PER_PERIOD = 32
GAUSS_POINTS = 10
JSON_KEYS = (
    "mechanical_work_per_period",
    "friction_dissipation_per_period",
    "electrical_energy_per_period",
    "cost_of_transport",
    "energy_balance_residual",
)


@dataclass(frozen=True)
class EnergyFigures:
    """Energy per period in units of ``(M + 2m) g r`` (module docstring)."""

    mechanical_work_per_period: float
    friction_dissipation_per_period: float
    mechanical_energy_change: float
    electrical_energy_per_period: float
    copper_loss_per_period: float
    gear_loss_per_period: float
    conversion_loss_per_period: float
    braking_loss_per_period: float
    magnetic_energy_change: float
    gross_work_per_period: float
    displacement_per_period: float
    period: float
    cost_of_transport: float
    energy_balance_residual: float
    electrical_balance_residual: float
    peak_current: float  # max |q_m| (units of the current limit's group)
    peak_voltage: float  # max |U| / (k_e n omega0)
    drive: str  # "ideal" or "dc_motor"

    @property
    def balance_closed(self) -> bool:
        """Both energy balances close to ``BALANCE_TOLERANCE`` (relative)."""
        return (
            self.energy_balance_residual <= BALANCE_TOLERANCE
            and self.electrical_balance_residual <= BALANCE_TOLERANCE
        )

    @property
    def mean_electrical_power(self) -> float:
        """Electrical energy per period over the period (units ``M g r omega0``)."""
        return self.electrical_energy_per_period / self.period

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready figures (units ``M g r`` per period), with the balance check."""
        data = asdict(self)
        data["energy_balance_closed"] = self.balance_closed
        data["balance_tolerance"] = BALANCE_TOLERANCE
        data["units"] = "(M + 2m) g r; cost_of_transport E / ((M + 2m) g d)"
        return data


def json_keys(figures: EnergyFigures | None) -> dict[str, Any]:
    """The five headline keys (``None`` without figures) and the full record as ``energy``."""
    if figures is None:
        return dict.fromkeys(JSON_KEYS) | {"energy": None}
    data = figures.as_dict()
    return {key: data[key] for key in JSON_KEYS} | {"energy": data}


_LEGENDRE = np.polynomial.legendre.leggauss(GAUSS_POINTS)


def _gauss(a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    nodes, weights = _LEGENDRE
    half = 0.5 * (b - a)
    return a + half * (nodes + 1.0), half * weights


def quadrature_pieces(cuts, start: float, stop: float, period: float) -> list[tuple[float, float]]:
    """Pieces of ``[start, stop]`` split at ``cuts`` and at most ``period / PIECES_PER_PERIOD``."""
    ends = np.unique(np.concatenate(([start, stop], [c for c in cuts if start < c < stop])))
    pieces = []
    longest = period / PIECES_PER_PERIOD
    for a, b in itertools.pairwise(ends):
        if b - a <= 1e-14 * max(1.0, abs(b)):
            continue
        count = max(1, math.ceil((b - a) / longest))
        edges = np.linspace(a, b, count + 1)
        pieces.extend(itertools.pairwise(edges))
    return pieces


RATE_NAMES = (
    "work",
    "dissipation",
    "gross",
    "battery",
    "copper_loss",
    "gear_loss",
    "conversion_loss",
    "braking",
)


def rates(beta, motor: MotorGroups, V, alpha, alpha_d, alpha_dd, acceleration, propelling_force):
    """Integrands of ``RATE_NAMES`` (rows) and the rotor torque, elementwise."""
    drive_energy = numpy_functions()["drive_energy"]
    friction = propelling_force - (1.0 + 2.0 * beta) * acceleration
    torque, work_rate, friction_rate, _ = drive_energy(
        V, alpha, alpha_d, alpha_dd, acceleration, friction, beta, motor.rotor_inertia
    )
    powers = motor.powers(torque, alpha_d)
    rows = np.broadcast_arrays(
        work_rate,
        friction_rate,
        np.abs(work_rate),
        powers["battery"],
        powers["copper_loss"],
        powers["gear_loss"],
        powers["conversion_loss"],
        powers["braking"],
    )
    return np.stack([np.asarray(r, float) for r in rows]), np.asarray(torque, float)


def assemble(
    *,
    beta: float,
    motor: MotorGroups,
    integrals: dict[str, float],
    ends: tuple[tuple, tuple],
    displacement: float,
    period: float,
    torque: np.ndarray,
    speed: np.ndarray,
) -> EnergyFigures:
    """Figures from the period integrals of ``RATE_NAMES`` and the end states.

    ``ends`` holds ``(V, alpha, alpha_d, alpha_dd, Xdd)`` at the period's start and end;
    ``torque``, ``speed`` sample the period for the peak current and voltage.
    """
    drive_energy = numpy_functions()["drive_energy"]
    state_energy, end_torque = [], []
    for v, a, w, u, xdd in ends:
        q, _, _, e = drive_energy(v, a, w, u, xdd, 0.0, beta, motor.rotor_inertia)
        state_energy.append(float(e))
        end_torque.append((float(q), float(w)))
    change = state_energy[1] - state_energy[0]
    magnetic = float(motor.magnetic_energy(*end_torque[1]) - motor.magnetic_energy(*end_torque[0]))
    work, dissipation, gross = integrals["work"], integrals["dissipation"], integrals["gross"]
    battery = integrals["battery"] + magnetic
    scale = max(gross, 1e-300)
    losses = (
        integrals["copper_loss"]
        + integrals["gear_loss"]
        + integrals["conversion_loss"]
        + integrals["braking"]
        + magnetic
    )
    qm = motor.motor_torque(torque, speed)
    return EnergyFigures(
        mechanical_work_per_period=work,
        friction_dissipation_per_period=dissipation,
        mechanical_energy_change=change,
        electrical_energy_per_period=battery,
        copper_loss_per_period=integrals["copper_loss"],
        gear_loss_per_period=integrals["gear_loss"],
        conversion_loss_per_period=integrals["conversion_loss"],
        braking_loss_per_period=integrals["braking"],
        magnetic_energy_change=magnetic,
        gross_work_per_period=gross,
        displacement_per_period=float(displacement),
        period=float(period),
        cost_of_transport=battery / displacement if displacement > 0.0 else math.nan,
        energy_balance_residual=abs(work - dissipation - change) / scale,
        electrical_balance_residual=abs(battery - (work + losses)) / max(scale, abs(battery)),
        peak_current=float(np.max(np.abs(qm))),
        peak_voltage=float(np.max(np.abs(motor.voltage(torque, speed)))),
        drive="ideal" if motor.ideal else "dc_motor",
    )


def simulation_energy(drive, arcs, k: int, motor: MotorGroups | None = None) -> EnergyFigures:
    """Energy figures of the measured period ``[k T, (k + 1) T]`` of an exact simulation.

    ``drive`` is the simulator's ``capsule.solvers.drive.Drive``, ``arcs`` its
    ``capsule.solvers.exact.Arc`` list. The mirror-image robot moves as the original
    with ``x -> -x``: its figures are the original's, evaluated with ``V -> -V``.
    """
    from capsule.solvers.drive import STICK

    motor = IDEAL_DRIVE if motor is None else motor
    period = drive.period
    start, stop = k * period, (k + 1) * period
    beta = drive.model.beta
    sign = drive.sign
    taus, weights, velocities, accelerations = [], [], [], []
    x_start = x_stop = None
    v_start = v_stop = None
    for arc in arcs:
        a, b = max(arc.start, start), min(arc.stop, stop)
        if arc.start <= start <= arc.stop and x_start is None and arc.stop > arc.start:
            x_start, v_start = (float(z) for z in np.ravel(arc.evaluate(np.array([start]))))
        if arc.start <= stop <= arc.stop and arc.stop > arc.start:
            x_stop, v_stop = (float(z) for z in np.ravel(arc.evaluate(np.array([stop]))))
        if b <= a:
            continue
        cuts = drive.rotor.breakpoints(a, b)
        pieces = quadrature_pieces(cuts, a, b, period)
        if not pieces:
            continue
        nodes, w = (
            np.concatenate(z) for z in zip(*(_gauss(lo, hi) for lo, hi in pieces), strict=True)
        )
        _, v = arc.evaluate(nodes)
        v = np.broadcast_to(np.asarray(v, float), nodes.shape)
        if arc.mode == STICK:
            acc = np.zeros_like(nodes)
        else:
            acc = np.asarray(drive.slip_acceleration(nodes, v, arc.mode), float)
        taus.append(nodes)
        weights.append(w)
        velocities.append(v)
        accelerations.append(acc)
    tau = np.concatenate(taus)
    velocity = sign * np.concatenate(velocities)
    acceleration = sign * np.concatenate(accelerations)
    fx, _ = drive.forces(tau)
    alpha, alpha_d, alpha_dd = (np.asarray(z, float) for z in drive.kinematics(tau))
    rows, torque = rates(
        beta, motor, velocity, alpha, alpha_d, alpha_dd, acceleration, sign * np.asarray(fx)
    )
    w = np.concatenate(weights)
    integrals = dict(zip(RATE_NAMES, (float(x) for x in rows @ w), strict=True))
    ends = (end_state(drive, start, v_start), end_state(drive, stop, v_stop))
    return assemble(
        beta=beta,
        motor=motor,
        integrals=integrals,
        ends=ends,
        displacement=sign * (x_stop - x_start),
        period=period,
        torque=torque,
        speed=alpha_d,
    )


def end_state(drive, t: float, v: float) -> tuple:
    """``(V, alpha, alpha_d, alpha_dd, Xdd)`` of the original robot at ``t`` (``X'' = 0`` at rest)."""
    a, w, u = (float(np.ravel(z)[0]) for z in drive.kinematics(np.array([t])))
    xdd = 0.0
    if v != 0.0:
        slip = 1 if v > 0 else -1
        xdd = float(np.ravel(drive.slip_acceleration(np.array([t]), np.array([v]), slip))[0])
    return (drive.sign * v, a, w, u, drive.sign * xdd)


def smoothed_energy(
    drive, x0: float, v0: float, k: int, motor: MotorGroups | None = None, rtol: float = 1e-11
) -> EnergyFigures:
    """Energy figures of the measured period of a smoothed-friction simulation (Eqs. 14-15).

    The period is integrated again from its start state ``(x0, v0)``, the integrals of
    ``RATE_NAMES`` carried as extra states of the ODE (LSODA, ``rtol``), so the balance
    measures the integration itself.
    """
    from scipy.integrate import solve_ivp

    motor = IDEAL_DRIVE if motor is None else motor
    period = drive.period
    start, stop = k * period, (k + 1) * period
    beta = drive.model.beta
    sign = drive.sign

    def rhs(t, y):
        acc = float(drive.smoothed_acceleration(t, y[1]))
        fx, _ = drive.forces(t)
        a, w, u = drive.kinematics(t)
        row, _ = rates(beta, motor, sign * y[1], a, w, u, sign * acc, sign * float(fx))
        return np.concatenate(([y[1], acc], row))

    y0 = np.concatenate(([x0, v0], np.zeros(len(RATE_NAMES))))
    cuts = np.concatenate(([start], drive.rotor.breakpoints(start, stop), [stop]))
    y = y0
    samples_t, samples_v = [], []
    for a, b in itertools.pairwise(cuts):
        sol = solve_ivp(rhs, (a, b), y, method="LSODA", rtol=rtol, atol=1e-13, dense_output=False)
        if sol.status < 0:
            raise ArithmeticError(f"energy integration failed: {sol.message}")
        y = sol.y[:, -1]
        samples_t.append(sol.t)
        samples_v.append(sol.y[1])
    integrals = dict(zip(RATE_NAMES, (float(x) for x in y[2:]), strict=True))
    tau = np.concatenate(samples_t)
    velocity = np.concatenate(samples_v)
    fx, _ = drive.forces(tau)
    alpha, alpha_d, alpha_dd = (np.asarray(z, float) for z in drive.kinematics(tau))
    acc = np.array(
        [float(drive.smoothed_acceleration(t, v)) for t, v in zip(tau, velocity, strict=True)]
    )
    _, torque = rates(beta, motor, sign * velocity, alpha, alpha_d, alpha_dd, sign * acc, sign * fx)

    def state(t, v):
        a, w, u = (float(np.ravel(z)[0]) for z in drive.kinematics(np.array([t])))
        xdd = float(drive.smoothed_acceleration(t, v))
        return (sign * v, a, w, u, sign * xdd)

    return assemble(
        beta=beta,
        motor=motor,
        integrals=integrals,
        ends=(state(start, v0), state(stop, float(y[1]))),
        displacement=sign * (float(y[0]) - x0),
        period=period,
        torque=torque,
        speed=alpha_d,
    )
