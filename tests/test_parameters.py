"""Parameters: the paper's basic dataset, validation at the boundary, SI conversion."""

from __future__ import annotations

import math

import pytest

from capsule import BASIC_DATASET, FrictionLaw, ParameterError, Parameters


def test_defaults_are_basic_dataset_eq8() -> None:
    p = BASIC_DATASET
    assert (p.r, p.mu, p.beta, p.omega) == (0.2, 0.4, 0.3, 1.7)
    assert (p.x0, p.v0, p.alpha0) == (0.0, 0.0, 0.0)
    assert p.friction is FrictionLaw.COULOMB and p.eta == 1e4
    assert p.period == pytest.approx(2 * math.pi / 1.7, rel=1e-15)


@pytest.mark.parametrize(
    ("changes", "name", "allowed"),
    [
        ({"mu": -0.1}, "mu", "0.0 <= mu"),
        ({"beta": 0.0}, "beta", "0.0 < beta"),
        ({"beta": -1.0}, "beta", "0.0 < beta"),
        ({"omega": 0.0}, "omega", "0.0 < omega"),
        ({"omega": math.inf}, "omega", "finite"),
        ({"mu": math.nan}, "mu", "finite"),
        ({"eta": 0.0}, "eta", "0.0 < eta"),
        ({"delta": -1.0, "friction": "stribeck"}, "delta", "0.0 <= delta"),
        ({"friction": "viscous"}, "friction", "coulomb, stribeck"),
        ({"delta": 2.0}, "delta", "stribeck"),
        ({"r": -0.2}, "r", "0.0 < r"),
        ({"v0": "fast"}, "v0", "real number"),
    ],
)
def test_bad_input_names_parameter_and_range(changes: dict, name: str, allowed: str) -> None:
    with pytest.raises(ParameterError) as error:
        Parameters(**changes)
    message = str(error.value)
    assert message.startswith(name) or f" {name}" in message
    assert allowed in message


def test_frictionless_is_valid() -> None:
    assert Parameters(mu=0.0).mu == 0.0


def test_frozen_and_replace_revalidates() -> None:
    p = Parameters()
    with pytest.raises(AttributeError):
        p.mu = 0.5  # type: ignore[misc]
    assert p.replace(mu=0.5).mu == 0.5
    with pytest.raises(ParameterError, match="beta"):
        p.replace(beta=-1)


def test_si_round_trip() -> None:
    """omega0 = sqrt(g/r) (Eq. 6): basic dataset omega = 1.7 omega0 = 11.89 rad/s = 113.6 rpm."""
    p = Parameters()
    assert p.omega0 == pytest.approx(math.sqrt(9.81 / 0.2), rel=1e-15)
    assert p.omega_rad_s == pytest.approx(1.7 * math.sqrt(49.05), rel=1e-15)
    assert p.omega_rpm == pytest.approx(p.omega_rad_s * 60 / (2 * math.pi), rel=1e-15)
    back = Parameters.from_si(
        mu=0.4, box_mass_kg=1.0, particle_mass_kg=0.3, r_m=0.2, rpm=p.omega_rpm
    )
    assert back.omega == pytest.approx(1.7, rel=1e-14)
    assert back.beta == pytest.approx(0.3, rel=1e-15)
    assert p.position_m(2.0) == pytest.approx(0.4)
    assert p.velocity_m_s(1.0) == pytest.approx(0.2 * math.sqrt(49.05))
    assert p.time_s(p.omega0) == pytest.approx(1.0)
    moving = Parameters.from_si(
        mu=0.4, box_mass_kg=2.0, particle_mass_kg=0.6, r_m=0.1, omega_rad_s=10.0, v0_m_s=0.5
    )
    assert moving.velocity_m_s(moving.v0) == pytest.approx(0.5, rel=1e-15)


def test_from_si_needs_one_speed() -> None:
    with pytest.raises(ParameterError, match="exactly one"):
        Parameters.from_si(mu=0.4, box_mass_kg=1, particle_mass_kg=0.3, r_m=0.2)
    with pytest.raises(ParameterError, match="rpm"):
        Parameters.from_si(mu=0.4, box_mass_kg=1, particle_mass_kg=0.3, r_m=0.2, rpm=-5)
