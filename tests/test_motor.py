"""The DC motor model (capsule.motor): bad data named with its range; groups by hand."""

from __future__ import annotations

import math

import pytest

from capsule.motor import DCMotor, MotorGroups
from capsule.parameters import ParameterError


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("torque_constant", 0.0, "0.0 < torque_constant <= 10.0"),
        ("resistance", -1.0, "0.0 < resistance"),
        ("inductance", -1e-3, "0.0 <= inductance <= 1.0"),
        ("gear_ratio", math.inf, "gear_ratio must be finite"),
        ("gear_efficiency", 1.2, "0.0 < gear_efficiency <= 1.0"),
        ("voltage_limit", 0.0, "0.0 < voltage_limit"),
        ("current_limit", "3 A", "current_limit must be a real number"),
        ("armature_inertia", -1.0, "0.0 <= armature_inertia"),
        ("back_emf_constant", 0.02, "torque_constant <= back_emf_constant"),
        ("regeneration", "yes", "regeneration must be true or false"),
    ],
)
def test_bad_motor_data_is_rejected_naming_the_parameter_and_range(field, value, words) -> None:
    with pytest.raises(ParameterError) as caught:
        DCMotor(**{field: value})
    message = str(caught.value)
    assert words in message and "\n" not in message


def test_groups_match_the_definitions() -> None:
    motor = DCMotor()
    total, r, g = 1.6, 0.2, 9.81
    groups = motor.groups(total_mass_kg=total, r=r, g=g, rotor_inertia_kg_m2=1e-4)
    omega0 = math.sqrt(g / r)
    torque_scale = total * g * r
    nk = motor.gear_ratio * motor.torque_constant
    assert groups.copper == pytest.approx(motor.resistance * torque_scale / (nk**2 * omega0))
    assert groups.voltage_limit == pytest.approx(motor.voltage_limit / (nk * omega0))
    assert groups.current_limit == pytest.approx(nk * motor.current_limit / torque_scale)
    assert groups.rotor_inertia == pytest.approx((1e-4 + 900 * 1.5e-7) / (total * r * r))
    # SI check of the voltage group: at stall-free speed w and torque q the dimensionless
    # voltage times k_e n omega0 is R i + k_e omega_m with i = tau_m / k_t.
    w, q = 1.7, 0.3
    i = q / motor.gear_efficiency * torque_scale / nk
    volts = motor.resistance * i + motor.back_emf_constant * motor.gear_ratio * w * omega0
    assert float(groups.voltage(q, w)) * nk * omega0 == pytest.approx(volts)
    assert float(groups.powers(q, w)["copper_loss"]) * torque_scale * omega0 == pytest.approx(
        motor.resistance * i**2
    )


def test_gear_efficiency_direction() -> None:
    groups = MotorGroups(gear_efficiency=0.5)
    assert float(groups.motor_torque(1.0, 1.0)) == 2.0  # driving: the motor gives more
    assert float(groups.motor_torque(-1.0, 1.0)) == -0.5  # back-driven: it receives less
    assert float(groups.powers(-1.0, 1.0)["gear_loss"]) == pytest.approx(0.5)


def test_bad_group_data() -> None:
    with pytest.raises(ParameterError, match="gear_efficiency"):
        MotorGroups(gear_efficiency=0.0)
    with pytest.raises(ParameterError, match="voltage_limit must satisfy voltage_limit > 0"):
        MotorGroups(voltage_limit=-1.0)
    with pytest.raises(ParameterError, match="total_mass_kg"):
        DCMotor().groups(total_mass_kg=0.0, r=0.2)
