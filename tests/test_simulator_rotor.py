"""Rotor-angle profiles: exact piecewise-quadratic angle, periodic extension, validation."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import quad

from capsule.parameters import ParameterError
from capsule.rotor import ConstantSpeed, PiecewiseAcceleration, RotorProfile

KNOTS = (0.0, 1.0, 2.5, 4.0)


def profile():
    # u chosen so the speed returns to w0: 0.6 * 1 - 0.2 * 1.5 - 0.2 * 1.5 = 0.
    return PiecewiseAcceleration(KNOTS, (0.6, -0.2, -0.2), alpha0=0.3, w0=1.5)


def test_protocol():
    assert isinstance(ConstantSpeed(1.7), RotorProfile)
    assert isinstance(profile(), RotorProfile)


def test_speed_is_the_integral_of_acceleration_and_angle_of_speed():
    p = profile()
    for tau in (0.3, 1.7, 3.9, 5.2, 11.1):
        knots = [
            k
            for k in np.arange(0, 16, 0.5)
            if k < tau and any(math.isclose(math.fmod(k, 4.0), x) for x in KNOTS)
        ]
        edges = [0.0, *knots, tau]
        dw = sum(quad(p.acceleration, a, b)[0] for a, b in itertools.pairwise(edges))
        assert p.speed(tau) == pytest.approx(1.5 + dw, abs=1e-12)
        da = sum(quad(p.speed, a, b)[0] for a, b in itertools.pairwise(edges))
        assert p.angle(tau) == pytest.approx(0.3 + da, abs=1e-10)


def test_periodic_extension():
    p = profile()
    tau = np.linspace(0, 4, 17)
    shift = p.angle(4.0) - p.angle(0.0)
    assert np.allclose(p.angle(tau + 4.0), p.angle(tau) + shift, atol=1e-12)
    assert np.allclose(p.speed(tau + 8.0), p.speed(tau), atol=1e-12)
    assert p.angle_per_period == pytest.approx(shift)
    assert p.period == 4.0


def test_breakpoints():
    bp = profile().breakpoints(0.5, 9.0)
    assert np.allclose(bp, [1.0, 2.5, 4.0, 5.0, 6.5, 8.0])


def test_constant_speed_profile():
    c = ConstantSpeed(1.7, 0.2)
    assert c.period == pytest.approx(2 * math.pi / 1.7)
    assert c.angle(1.0) == pytest.approx(1.9)
    assert np.all(c.acceleration(np.ones(3)) == 0)
    pw = PiecewiseAcceleration.from_constant_speed(1.7, 0.2, intervals=4)
    t = np.linspace(0, 10, 41)
    assert np.allclose(pw.angle(t), c.angle(t), atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"tau_knots": (0.0,), "u": ()}, "at least 2"),
        ({"tau_knots": (0.0, 1.0), "u": (1.0, 2.0)}, "one value per interval"),
        ({"tau_knots": (0.0, 1.0, 1.0), "u": (0.0, 0.0)}, "strictly increasing"),
        ({"tau_knots": (0.0, 1.0), "u": (math.nan,)}, "finite"),
        ({"tau_knots": (0.0, 1.0), "u": (0.5,)}, "periodic"),
    ],
)
def test_validation(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        PiecewiseAcceleration(**kwargs)


def test_constant_speed_validation():
    with pytest.raises(ParameterError, match="omega"):
        ConstantSpeed(0.0)
