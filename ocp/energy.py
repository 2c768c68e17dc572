"""The drive's energy and limits inside the rotor NLP, and the energy figures of an optimum.

In the NLP (``CollocationEnergy``), at every Radau point of an interval, from the
collocated state and the mode's box acceleration:

* the rotor torque ``q`` of ``derivation.drive`` (generated ``drive_energy``);
* the motor torque referred to the rotor ``q_m`` through the gear efficiency, which
  switches with the sign of ``q`` (the rotor never reverses, ``w >= 0``): smoothed as
  ``q (1/eta + eta) / 2 + sqrt(q^2 + s^2) (1/eta - eta) / 2`` with ``s = SMOOTHING``;
* battery power ``kappa w q_m + rho q_m^2`` (``capsule.motor``), without regeneration
  its positive part, smoothed the same way;
* the voltage ``w + rho q_m / kappa`` and current ``q_m`` bounded by the motor's limits.

The battery energy per period is the Radau quadrature of that power. The smoothing only
shapes the NLP: the figures reported for an optimum (``optimum_energy``) come from the
exact re-simulation of its rotor program (``capsule.energy``, the balance included),
without smoothing.
"""

from __future__ import annotations

import math

import casadi
import numpy as np

from capsule.motor import IDEAL_DRIVE
from derivation.numeric import casadi_functions
from ocp.problem import RotorProblem
from ocp.profiles import limit_violations  # noqa: F401  (re-exported)

SMOOTHING = 1e-2  # torque / power width of the smoothed switches (units of (M + 2m) g r)
LIMIT_BACKOFF = 0.05
"""The NLP holds voltage and current this fraction inside the motor's limits: its switch
times differ from the exact re-simulation's by ~1e-3, and there the torque jumps with
the next interval's control (a few per cent above the collocated value)."""


def _smooth_abs(value):
    return casadi.sqrt(value * value + SMOOTHING * SMOOTHING)


class CollocationEnergy:
    """Battery power, voltage and current of a collocated interval (see the module)."""

    def __init__(self, problem: RotorProblem) -> None:
        self.problem = problem
        self.motor = problem.motor or IDEAL_DRIVE
        self._drive = casadi_functions()["drive_energy"]

    def point(self, z, u, acceleration):
        """``(battery power, voltage group, q_m)`` at one collocation point ``z``."""
        motor, beta = self.motor, self.problem.beta
        torque = self._drive(z[1], z[2], z[3], u, acceleration, 0.0, beta, motor.rotor_inertia)[0]
        eta = motor.gear_efficiency
        if eta == 1.0:
            q_m = torque
        else:
            q_m = 0.5 * (1.0 / eta + eta) * torque + 0.5 * (1.0 / eta - eta) * _smooth_abs(torque)
        power = motor.back_emf_ratio * z[3] * q_m + motor.copper * q_m * q_m
        battery = power if motor.regeneration else 0.5 * (power + _smooth_abs(power))
        voltage = z[3] + motor.copper * q_m / motor.back_emf_ratio
        return battery, voltage, q_m

    def interval(self, zs, zc, u, start_acceleration, accelerations, step, weights):
        """``(energy, limit rows, lower, upper)`` of one interval (Radau weights).

        The limits hold at the interval's start (with its control: the torque jumps
        with ``u``) and at its Radau points.
        """
        motor = self.motor
        energy = 0.0
        limits, lower, upper = [], [], []
        points = [(zs, start_acceleration, 0.0)] + [
            (zc[:, j], acc, float(weights[j])) for j, acc in enumerate(accelerations)
        ]
        for z, acc, weight in points:
            battery, voltage, q_m = self.point(z, u, acc)
            energy = energy + step * weight * battery
            if math.isfinite(motor.voltage_limit):
                limits.append(voltage)
                lower.append(-(1.0 - LIMIT_BACKOFF) * motor.voltage_limit)
                upper.append((1.0 - LIMIT_BACKOFF) * motor.voltage_limit)
            if math.isfinite(motor.current_limit):
                limits.append(q_m)
                lower.append(-(1.0 - LIMIT_BACKOFF) * motor.current_limit)
                upper.append((1.0 - LIMIT_BACKOFF) * motor.current_limit)
        rows = casadi.vertcat(*limits) if limits else casadi.SX(0, 1)
        return energy, rows, np.array(lower, float), np.array(upper, float)

    def objective(self, speed_objective, displacement, period, energy):
        """The quantity maximised: see ``ocp.problem.OBJECTIVES``."""
        pr = self.problem
        if pr.objective == "energy":
            return -energy / displacement  # the mean velocity is a constraint
        if pr.objective == "weighted":
            per = energy / period if pr.free_period else energy
            return speed_objective - pr.energy_weight * per
        return speed_objective


def optimum_energy(result):
    """``capsule.energy.EnergyFigures`` of an optimum's orbit, by exact re-simulation.

    One period of the rotor program from the optimum's initial state (its periodic
    orbit), with the problem's motor (ideal drive if none). ``None`` without profiles.
    """
    from ocp.verify import replay

    if not result.tau.size or not result.knots.size:
        return None
    problem = result.problem
    run = replay(
        problem,
        result.knots,
        result.u_intervals,
        float(result.alpha[0]),
        float(result.w[0]),
        x0=0.0,
        v0=float(result.V[0]),
        periods=1,
        motor=problem.motor,
    )
    return run.energy
