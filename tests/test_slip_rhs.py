"""The compiled slip acceleration of integrated arcs against ``Drive.slip_acceleration``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from capsule.parameters import Parameters
from capsule.rotor import ConstantSpeed, PiecewiseAcceleration
from capsule.simulation import simulate
from capsule.solvers.drive import Drive
from capsule.solvers.exact import ExactOptions, _compiled_slip_acceleration

PROGRAM = PiecewiseAcceleration(
    (0.0, 0.9, 1.7, 2.9, 3.7), (0.4, -0.25, 0.15, -0.425), alpha0=0.4, w0=1.6, speed_tolerance=1e-9
)


def _drives():
    stribeck = Parameters(friction="stribeck", delta=2.0, omega=1.9)
    coulomb = Parameters(mu=0.4, beta=0.3)
    for params, rotor in [
        (stribeck, ConstantSpeed(1.9, 0.3)),
        (stribeck, PROGRAM),
        (coulomb, PROGRAM),
    ]:
        for mirror in (False, True):
            yield Drive(params.model, rotor, mirror=mirror)


@pytest.mark.parametrize("drive", list(_drives()))
def test_compiled_slip_acceleration_matches_the_drive(drive):
    rng = np.random.default_rng(3)
    taus = rng.uniform(-2.0, 3.0 * drive.period, 60)
    velocities = rng.uniform(-0.5, 0.5, 60)
    for slip in (1, -1):
        compiled = _compiled_slip_acceleration(drive, slip)
        for tau, v in zip(taus, velocities, strict=True):
            reference = float(drive.slip_acceleration(float(tau), float(v), slip))
            assert compiled(float(tau), float(v)) == pytest.approx(reference, rel=1e-12, abs=1e-14)


@pytest.mark.slow
def test_a_rotor_program_replays_alike_with_the_compiled_slip_acceleration():
    params = Parameters(friction="stribeck", delta=2.0)
    options = ExactOptions(rtol=1e-10, atol=1e-12)
    runs = [
        simulate(
            params,
            rotor=PROGRAM,
            k=2,
            record=False,
            exact_options=dataclasses.replace(options, compiled_rhs=compiled),
        )
        for compiled in (False, True)
    ]
    plain, compiled = runs
    assert plain.success and compiled.success
    assert abs(plain.Xp) > 1e-3  # the box moves: the arcs were integrated
    assert compiled.Xp == pytest.approx(plain.Xp, rel=1e-9)
    assert compiled.energy.electrical_energy_per_period == pytest.approx(
        plain.energy.electrical_energy_per_period, rel=1e-9
    )
