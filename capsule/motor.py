"""A DC motor with a gearbox driving the rotor: SI data, dimensionless groups, power flow.

The motor (armature current ``i``, shaft speed ``omega_m = n alpha'``) obeys::

    tau_m = k_t i,    U = R i + L di/dt + k_e omega_m

and drives the rotor through a gear of ratio ``n`` (motor turns per rotor turn) and
efficiency ``eta_g``: the rotor torque is ``Q = n eta_g tau_m`` while the motor drives
(``Q alpha' >= 0``) and ``Q = n tau_m / eta_g`` while the rotor back-drives it. The
current follows the torque (quasi-static armature: the electrical time constant ``L / R``
is far below the rotor period); the inductance enters the energy balance through its
stored energy ``L i^2 / 2``, which returns to its value over a periodic orbit.

Power flow, per unit time: battery ``U i`` = copper ``R i^2`` + magnetic ``d(L i^2/2)/dt``
+ back-EMF ``k_e omega_m i``; back-EMF = shaft ``k_t i omega_m`` + conversion loss
``(k_e - k_t) i omega_m`` (zero for an ideal motor, ``k_e = k_t`` in SI units); shaft =
rotor ``Q alpha'`` + gear loss. Without regeneration the driver cannot return power to the
battery: negative ``U i`` is dissipated (braking), and the battery supplies
``max(U i, 0)``.

Dimensionless groups (energies and torques in units of ``(M + 2m) g r``, the scaling of
``derivation.drive``; speeds in ``omega0 = sqrt(g / r)``): with ``Q_s = (M + 2m) g r`` and
the motor torque referred to the rotor ``q_m = n tau_m / Q_s``,

* copper-loss group ``rho = R Q_s / ((n k_t)^2 omega0)``: copper power ``rho q_m^2``;
* ``kappa = k_e / k_t``: back-EMF power ``kappa A' q_m``;
* magnetic group ``lam = L Q_s / (n k_t)^2``: stored energy ``lam q_m^2 / 2``;
* voltage ``U / (k_e n omega0) = A' + rho q_m / kappa``, limit
  ``u_lim = U_max / (k_e n omega0)``; current limit ``|q_m| <= q_lim = n k_t I_max / Q_s``;
* rotor inertia ratio ``iota = (J_rotor + n^2 J_motor) / ((M + 2m) r^2)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from capsule.parameters import STANDARD_GRAVITY, ParameterError, check_range

BACK_EMF_RATIO_MAX = 1.2
"""``k_e / k_t`` at most this: SI data of one motor agree to datasheet rounding (an
ideal motor has ``k_e = k_t``); ``k_e < k_t`` would make the motor create energy."""


@dataclass(frozen=True)
class DCMotor:
    """A brushed DC gear motor, SI units (validated at construction).

    Defaults: a plausible small-robot drive, of the class of a 22 mm coreless 24 V motor
    with a 30:1 planetary gearhead: ``k_t = 30 mN m/A``, ``R = 3 ohm``, ``L = 0.3 mH``,
    armature inertia ``1.5 g cm^2``, gear efficiency 0.8, supply 24 V, current limit 3 A.
    With the default robot (``capsule.design``: 1 kg box, two 0.3 kg particles on
    0.2 m arms) it turns the rotor at the paper's ``Omega = 1.7`` (114 rpm) drawing
    under 2 A and 16 V, and reaches about ``Omega = 3.8`` unloaded at 24 V.

    Attributes:
        torque_constant: ``k_t`` [N m/A], ``0 < k_t <= 10``.
        back_emf_constant: ``k_e`` [V s/rad]; ``None`` is ``k_t`` (ideal motor);
            ``k_t <= k_e <= 1.2 k_t``.
        resistance: winding resistance ``R`` [ohm], ``0 < R <= 1e4``.
        inductance: ``L`` [H], ``0 <= L <= 1``.
        gear_ratio: ``n`` motor turns per rotor turn, ``0 < n <= 1e4``.
        gear_efficiency: ``0 < eta_g <= 1``.
        voltage_limit: supply voltage ``U_max`` [V], ``0 < U_max <= 1e4``.
        current_limit: ``I_max`` [A], ``0 < I_max <= 1e4``.
        armature_inertia: ``J_motor`` [kg m^2], ``0 <= J_motor <= 1``.
        regeneration: the driver returns braking power to the battery.
    """

    torque_constant: float = 0.03
    back_emf_constant: float | None = None
    resistance: float = 3.0
    inductance: float = 3e-4
    gear_ratio: float = 30.0
    gear_efficiency: float = 0.8
    voltage_limit: float = 24.0
    current_limit: float = 3.0
    armature_inertia: float = 1.5e-7
    regeneration: bool = False

    def __post_init__(self) -> None:
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        kt = check_range(
            "torque_constant", self.torque_constant, low=0.0, high=10.0, low_inclusive=False
        )
        set_("torque_constant", kt)
        if self.back_emf_constant is None:
            set_("back_emf_constant", kt)
        else:
            ke = check_range(
                "back_emf_constant", self.back_emf_constant, low=0.0, low_inclusive=False
            )
            if not kt * (1.0 - 1e-12) <= ke <= BACK_EMF_RATIO_MAX * kt:
                raise ParameterError(
                    f"back_emf_constant must satisfy torque_constant <= back_emf_constant "
                    f"<= {BACK_EMF_RATIO_MAX} torque_constant ({kt} .. {BACK_EMF_RATIO_MAX * kt:.6g} "
                    f"V s/rad), got {ke}"
                )
            set_("back_emf_constant", ke)
        set_(
            "resistance",
            check_range("resistance", self.resistance, low=0.0, high=1e4, low_inclusive=False),
        )
        set_("inductance", check_range("inductance", self.inductance, low=0.0, high=1.0))
        set_(
            "gear_ratio",
            check_range("gear_ratio", self.gear_ratio, low=0.0, high=1e4, low_inclusive=False),
        )
        set_(
            "gear_efficiency",
            check_range(
                "gear_efficiency", self.gear_efficiency, low=0.0, high=1.0, low_inclusive=False
            ),
        )
        set_(
            "voltage_limit",
            check_range(
                "voltage_limit", self.voltage_limit, low=0.0, high=1e4, low_inclusive=False
            ),
        )
        set_(
            "current_limit",
            check_range(
                "current_limit", self.current_limit, low=0.0, high=1e4, low_inclusive=False
            ),
        )
        set_(
            "armature_inertia",
            check_range("armature_inertia", self.armature_inertia, low=0.0, high=1.0),
        )
        if not isinstance(self.regeneration, bool | np.bool_):
            raise ParameterError(f"regeneration must be true or false, got {self.regeneration!r}")
        set_("regeneration", bool(self.regeneration))

    def replace(self, **changes: Any) -> DCMotor:
        """A copy with some fields changed (SI units as the fields)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """The motor's data sheet by field name (SI units: V, A, ohm, N m / A, ...)."""
        return asdict(self)

    def groups(
        self,
        *,
        total_mass_kg: float,
        r: float,
        g: float = STANDARD_GRAVITY,
        rotor_inertia_kg_m2: float = 0.0,
    ) -> MotorGroups:
        """The dimensionless groups of this motor on a robot of total mass ``M + 2m``."""
        total = check_range("total_mass_kg", total_mass_kg, low=0.0, low_inclusive=False)
        r = check_range("r", r, low=0.0, low_inclusive=False)
        g = check_range("g", g, low=0.0, low_inclusive=False)
        rotor = check_range("rotor_inertia_kg_m2", rotor_inertia_kg_m2, low=0.0)
        omega0 = math.sqrt(g / r)
        torque_scale = total * g * r
        n, kt, ke = self.gear_ratio, self.torque_constant, self.back_emf_constant
        return MotorGroups(
            copper=self.resistance * torque_scale / ((n * kt) ** 2 * omega0),
            back_emf_ratio=ke / kt,
            magnetic=self.inductance * torque_scale / (n * kt) ** 2,
            gear_efficiency=self.gear_efficiency,
            voltage_limit=self.voltage_limit / (ke * n * omega0),
            current_limit=n * kt * self.current_limit / torque_scale,
            rotor_inertia=(rotor + n * n * self.armature_inertia) / (total * r * r),
            regeneration=self.regeneration,
            electrical_time_constant=self.inductance / self.resistance * omega0,
        )


@dataclass(frozen=True)
class MotorGroups:
    """A motor drive in dimensionless groups (module docstring); ``IDEAL_DRIVE`` is lossless.

    Attributes:
        copper: ``rho``, copper power ``rho q_m^2``, ``>= 0``.
        back_emf_ratio: ``kappa = k_e / k_t``, ``1 <= kappa <= 1.2``.
        magnetic: ``lam``, stored magnetic energy ``lam q_m^2 / 2``, ``>= 0``.
        gear_efficiency: ``0 < eta_g <= 1``.
        voltage_limit: ``U_max / (k_e n omega0)`` (``inf``: none), ``> 0``.
        current_limit: ``n k_t I_max / ((M + 2m) g r)`` (``inf``: none), ``> 0``.
        rotor_inertia: ``iota``, ``>= 0``.
        regeneration: braking power returns to the battery.
        electrical_time_constant: ``(L / R) omega0``, for the quasi-static check.
    """

    copper: float = 0.0
    back_emf_ratio: float = 1.0
    magnetic: float = 0.0
    gear_efficiency: float = 1.0
    voltage_limit: float = math.inf
    current_limit: float = math.inf
    rotor_inertia: float = 0.0
    regeneration: bool = True
    electrical_time_constant: float = 0.0

    def __post_init__(self) -> None:
        check_range("copper", self.copper, low=0.0)
        check_range("back_emf_ratio", self.back_emf_ratio, low=1.0 - 1e-12, high=BACK_EMF_RATIO_MAX)
        check_range("magnetic", self.magnetic, low=0.0)
        check_range("gear_efficiency", self.gear_efficiency, low=0.0, high=1.0, low_inclusive=False)
        for name in ("voltage_limit", "current_limit"):
            value = float(getattr(self, name))
            if not (value > 0.0) or math.isnan(value):
                raise ParameterError(f"{name} must satisfy {name} > 0 (inf for none), got {value}")
        check_range("rotor_inertia", self.rotor_inertia, low=0.0)
        check_range("electrical_time_constant", self.electrical_time_constant, low=0.0)

    @property
    def ideal(self) -> bool:
        """A lossless, regenerative drive: no copper loss, full back-EMF, a lossless gear."""
        return (
            self.copper == 0.0
            and self.back_emf_ratio == 1.0
            and self.gear_efficiency == 1.0
            and self.regeneration
        )

    @property
    def limited(self) -> bool:
        """A voltage or current limit is finite."""
        return math.isfinite(self.voltage_limit) or math.isfinite(self.current_limit)

    def as_dict(self) -> dict[str, Any]:
        """The dimensionless groups by field name."""
        return asdict(self)

    # -- power flow (numpy; elementwise) -----------------------------------------------
    def motor_torque(self, torque, speed):
        """``q_m``, the motor torque referred to the rotor, for rotor torque ``q`` at ``A'``."""
        q = np.asarray(torque, float)
        driving = q * np.asarray(speed, float) >= 0.0
        return np.where(driving, q / self.gear_efficiency, q * self.gear_efficiency)

    def voltage(self, torque, speed):
        """``U / (k_e n omega0) = A' + rho q_m / kappa`` (quasi-static armature)."""
        return (
            np.asarray(speed, float)
            + self.copper * self.motor_torque(torque, speed) / self.back_emf_ratio
        )

    def powers(self, torque, speed) -> dict[str, np.ndarray]:
        """Power terms at rotor torque ``q`` and speed ``A'`` (units of ``(M+2m) g r omega0``)."""
        q = np.asarray(torque, float)
        w = np.asarray(speed, float)
        qm = self.motor_torque(q, w)
        electrical = self.back_emf_ratio * self.voltage(q, w) * qm  # U i
        battery = electrical if self.regeneration else np.maximum(electrical, 0.0)
        return {
            "rotor": q * w,
            "shaft": qm * w,
            "gear_loss": (qm - q) * w,
            "conversion_loss": (self.back_emf_ratio - 1.0) * qm * w,
            "copper_loss": self.copper * qm * qm,
            "electrical": electrical,
            "battery": battery,
            "braking": battery - electrical,
        }

    def magnetic_energy(self, torque, speed):
        """``L i^2 / 2`` in units of ``(M + 2m) g r``."""
        qm = self.motor_torque(torque, speed)
        return 0.5 * self.magnetic * qm * qm


IDEAL_DRIVE = MotorGroups()
"""Lossless, regenerative, unlimited: electrical energy equals the drive's mechanical work."""
