"""SI design mode: a robot and its motor in SI units, results in m/s, rpm, W, J and J/m.

``RobotDesign`` holds the box and particle masses, the arm radius, the friction
coefficient and a ``capsule.motor.DCMotor``; it gives the dimensionless model
(``parameters``, ``motor_groups``: the paper's groups ``mu``, ``beta = m / M``,
``Omega = omega / omega0`` and the drive's ``iota``, ``rho``, ``kappa``, limits) and turns
dimensionless results back into SI (``si_figures``). Default: the paper's basic dataset
(``r = 0.2 m``, ``beta = 0.3``, ``mu = 0.4``) with a 1 kg box and the default motor.

Scales: time ``1 / omega0``, ``omega0 = sqrt(g / r)``; length ``r``; velocity
``r omega0``; energy ``(M + 2m) g r``; power ``(M + 2m) g r omega0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from capsule.motor import DCMotor, MotorGroups
from capsule.parameters import STANDARD_GRAVITY, ParameterError, Parameters, check_range
from capsule.results import CodedStatus

RADIUS_RANGE_M = (1e-6, 1e3)
"""Allowed arm radius ``r`` [m] of a ``RobotDesign``."""


class DesignStatus(CodedStatus):
    """How a design run ended: the simulation's statuses (``SimulationStatus``) and
    ``infeasible`` (-2): the motion was computed but the motor cannot drive it (its peak
    voltage or current exceeds the supply's limits). ``success`` is ``status >= 0``."""

    SUCCESS = (0, "success")
    LIFT_OFF = (1, "lift_off")
    FAILED = (-1, "failed")
    INFEASIBLE = (-2, "infeasible")


def drive_limits_exceeded(si: dict[str, Any], motor: DCMotor) -> list[str]:
    """What the gait asks of the motor beyond its limits, in words (empty: within them).

    ``si``: :meth:`RobotDesign.si_figures` of the run (``peak_voltage_v``,
    ``peak_current_a``), against ``motor.voltage_limit`` [V] and ``motor.current_limit`` [A].
    """
    exceeded = []
    for key, limit, unit, what, option in (
        ("peak_voltage_v", motor.voltage_limit, "V", "supply voltage", "--voltage"),
        ("peak_current_a", motor.current_limit, "A", "current limit", "--current"),
    ):
        peak = si.get(key)
        if peak is not None and math.isfinite(peak) and peak > limit:
            exceeded.append(
                f"the gait needs {peak:.3g} {unit} peak, above the {what} {limit:g} {unit} "
                f"({option})"
            )
    return exceeded


@dataclass(frozen=True)
class RobotDesign:
    """A capsule robot in SI units (validated).

    Attributes:
        box_mass_kg: box mass ``M`` [kg], ``> 0``.
        particle_mass_kg: mass ``m`` of each particle [kg], ``> 0``.
        radius_m: arm radius ``r`` [m], in ``RADIUS_RANGE_M`` (1 micrometre to 1 km).
        mu: friction coefficient, ``>= 0``.
        rotor_inertia_kg_m2: rotor inertia besides the particles and the armature, ``>= 0``.
        g: gravitational acceleration [m/s^2], ``> 0``.
        motor: the DC gear motor.
    """

    box_mass_kg: float = 1.0
    particle_mass_kg: float = 0.3
    radius_m: float = 0.2
    mu: float = 0.4
    rotor_inertia_kg_m2: float = 0.0
    g: float = STANDARD_GRAVITY
    motor: DCMotor = field(default_factory=DCMotor)

    def __post_init__(self) -> None:
        for name in ("box_mass_kg", "particle_mass_kg", "g"):
            check_range(name, getattr(self, name), low=0.0, low_inclusive=False)
        # A robot, not a molecule or a building: the SI scales (omega0 = sqrt(g / r), the
        # torque scale (M + 2m) g r) stay far from overflow and underflow in this range.
        check_range("radius_m", self.radius_m, low=RADIUS_RANGE_M[0], high=RADIUS_RANGE_M[1])
        check_range("mu", self.mu, low=0.0)
        check_range("rotor_inertia_kg_m2", self.rotor_inertia_kg_m2, low=0.0)
        if not isinstance(self.motor, DCMotor):
            raise ParameterError("motor must be a capsule.motor.DCMotor")

    @property
    def beta(self) -> float:
        """Mass ratio ``m / M`` of one particle to the box (dimensionless, Eq. 6)."""
        return self.particle_mass_kg / self.box_mass_kg

    @property
    def total_mass_kg(self) -> float:
        """Total mass ``M + 2 m`` [kg]."""
        return self.box_mass_kg + 2.0 * self.particle_mass_kg

    @property
    def omega0(self) -> float:
        """``sqrt(g / r)`` [rad/s] (paper, Eq. 6)."""
        return math.sqrt(self.g / self.radius_m)

    @property
    def energy_scale_j(self) -> float:
        """Energy unit ``(M + 2m) g r`` [J] of the dimensionless energies."""
        return self.total_mass_kg * self.g * self.radius_m

    @property
    def power_scale_w(self) -> float:
        """Power unit ``(M + 2m) g r omega0`` [W]."""
        return self.energy_scale_j * self.omega0

    @property
    def velocity_scale_m_s(self) -> float:
        """Velocity unit ``r omega0`` [m/s] (Eq. 6)."""
        return self.radius_m * self.omega0

    def motor_groups(self) -> MotorGroups:
        """The motor's dimensionless groups for this robot (``capsule.motor.MotorGroups``)."""
        return self.motor.groups(
            total_mass_kg=self.total_mass_kg,
            r=self.radius_m,
            g=self.g,
            rotor_inertia_kg_m2=self.rotor_inertia_kg_m2,
        )

    def parameters(self, rpm: float, **others: Any) -> Parameters:
        """The dimensionless parameters at rotor speed ``rpm`` [rev/min]."""
        return Parameters.from_si(
            mu=self.mu,
            box_mass_kg=self.box_mass_kg,
            particle_mass_kg=self.particle_mass_kg,
            r_m=self.radius_m,
            rpm=rpm,
            g=self.g,
            **others,
        )

    def groups(self, omega: float | None = None) -> dict[str, float]:
        """The dimensionless groups: the paper's and the drive's."""
        motor = self.motor_groups()
        data = {
            "mu": self.mu,
            "beta": self.beta,
            "c": self.beta / (1.0 + 2.0 * self.beta),
            "iota": motor.rotor_inertia,
            "rho": motor.copper,
            "kappa": motor.back_emf_ratio,
            "voltage_limit": motor.voltage_limit,
            "current_limit": motor.current_limit,
            "electrical_time_constant": motor.electrical_time_constant,
            "omega0_rad_s": self.omega0,
        }
        if omega is not None:
            data["Omega"] = omega
        return data

    def si_figures(self, energy, mean_velocity: float, period: float) -> dict[str, Any]:
        """A dimensionless result (``capsule.energy.EnergyFigures``, ``Vp``, ``tau_p``) in SI."""
        e = self.energy_scale_j
        period_s = period / self.omega0
        speed = mean_velocity * self.velocity_scale_m_s
        data: dict[str, Any] = {
            "mean_velocity_m_s": speed,
            "period_s": period_s,
            "rotor_rpm_mean": 2.0 * math.pi / period * self.omega0 * 60.0 / (2.0 * math.pi),
        }
        if energy is None:
            return data
        motor = self.motor
        current_scale = self.energy_scale_j / (motor.gear_ratio * motor.torque_constant)
        voltage_scale = motor.back_emf_constant * motor.gear_ratio * self.omega0
        data |= {
            "electrical_energy_per_period_j": energy.electrical_energy_per_period * e,
            "mechanical_work_per_period_j": energy.mechanical_work_per_period * e,
            "friction_dissipation_per_period_j": energy.friction_dissipation_per_period * e,
            "copper_loss_per_period_j": energy.copper_loss_per_period * e,
            "gear_loss_per_period_j": energy.gear_loss_per_period * e,
            "mean_electrical_power_w": energy.electrical_energy_per_period * e / period_s,
            "energy_per_distance_j_m": energy.electrical_energy_per_period
            * e
            / (energy.displacement_per_period * self.radius_m)
            if energy.displacement_per_period > 0
            else math.nan,
            "cost_of_transport": energy.cost_of_transport,
            "peak_current_a": energy.peak_current * current_scale,
            "peak_voltage_v": energy.peak_voltage * voltage_scale,
            "energy_balance_residual": energy.energy_balance_residual,
        }
        return data
