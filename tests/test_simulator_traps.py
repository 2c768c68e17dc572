"""The three traps of event-driven stick-slip, one test (or more) each.

1. A slip starting tangentially after a stick: at the stick exit V = 0 *and* the slip
   acceleration is 0, so a naive root search finds the start itself (a zero-length arc,
   or an endless stick/slip loop).
2. A stick end computed a hair before the current time: a search that only looks *after*
   the current time skips it and silently loses a whole period of motion.
3. Two sign changes of V inside one integrator step: a plain ``solve_ivp`` event sees
   the same sign at both step ends and misses the stop.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from capsule.limits import characteristic_limits
from capsule.parameters import Parameters
from capsule.rotor import ConstantSpeed
from capsule.simulation import simulate
from capsule.solvers.drive import FORWARD, STICK, Drive
from capsule.solvers.exact import ExactOptions, ExactSolver

OMEGA = 1.3  # forward-only stick-slip: one stick phase and one forward arc per period


@pytest.fixture(scope="module")
def drive():
    return Drive(Parameters(omega=OMEGA).model, ConstantSpeed(OMEGA))


@pytest.fixture(scope="module")
def exit_time(drive):
    """The stick exit of the first full stick phase (tau ~ 4.76)."""
    tau, mode = ExactSolver(drive).stick_exit(3.0, 10.0)
    assert mode == FORWARD and 4.0 < tau < 5.0
    assert abs(drive.forward_margin(tau)) < 1e-14  # FX - mu N = 0: the slip starts tangentially
    return tau


# -- trap 1: tangential start ------------------------------------------------------------------
@pytest.mark.parametrize("arc_method", ["closed_form", "integrate"])
@pytest.mark.parametrize("offset_ulps", [-2, 0, 2])
def test_slip_after_stick_is_not_a_zero_length_arc(drive, exit_time, arc_method, offset_ulps):
    start = exit_time
    for _ in range(abs(offset_ulps)):  # a few rounding steps either side of the root
        start = np.nextafter(start, math.copysign(np.inf, offset_ulps))
    solver = ExactSolver(drive, ExactOptions(arc_method=arc_method))
    arc = solver.slip_arc(FORWARD, float(start), 0.0, 0.0, start + 10.0)
    assert not arc.blocked
    # The forward arc lasts about 2 time units (tau 4.76 -> 6.85 in the basic run at 1.3).
    assert 1.5 < arc.duration < 2.5
    assert arc.v_stop == 0.0 and arc.x_stop > 0.2


def test_slip_against_the_force_is_a_blocked_zero_length_arc(drive):
    # Deep in the stick phase forward slip cannot start: the arc is blocked, zero length.
    arc = ExactSolver(drive).slip_arc(FORWARD, 3.0, 0.5, 0.0, 10.0)
    assert arc.blocked and arc.duration == 0.0 and arc.x_stop == 0.5


def test_no_spurious_short_arcs_in_a_run():
    result = simulate(Parameters(omega=OMEGA), k=5)
    slips = [arc for arc in result.arcs if arc.mode != STICK]
    # One forward arc per period, split once more where it crosses a period boundary.
    assert all(not arc.blocked for arc in slips)
    assert all(arc.duration > 0.05 for arc in slips)
    assert len(slips) <= 2 * result.periods


def test_tangency_just_above_omega1_moves_a_little_without_chattering():
    omega1 = characteristic_limits(0.4, 0.3)["omega1"]  # Eq. 11
    result = simulate(Parameters(omega=omega1 * (1 + 1e-4)), k=3)
    assert result.status == 0
    assert 0.0 < result.displacement_per_period < 1e-4
    assert len(result.arcs) < 20


# -- trap 2: a stick end a hair before the current time ----------------------------------------
@pytest.mark.parametrize("delta", [-1e-13, -1e-15, 0.0, 1e-15, 1e-13])
def test_stick_exit_a_hair_from_now_is_now(drive, exit_time, delta):
    now = exit_time + delta
    tau, mode = ExactSolver(drive).stick_exit(now, now + 10.0)
    assert mode == FORWARD
    assert now <= tau <= exit_time + 1e-12  # never before now, never a period later


def test_starting_exactly_at_the_stick_exit_loses_no_period(drive, exit_time):
    # alpha0 at the exit angle puts every stick exit exactly on a period boundary.
    exit_angle = math.fmod(OMEGA * exit_time, 2 * math.pi)
    first_period = []
    for alpha0 in (exit_angle - 1e-9, exit_angle, exit_angle + 1e-9):
        result = simulate(Parameters(omega=OMEGA, alpha0=alpha0), k=2)
        first_period.append(result.boundary_X[1] - result.boundary_X[0])
        assert result.displacement_per_period == pytest.approx(0.2379666374, abs=1e-8)
    assert first_period[1] > 0.2  # the box moved in the first period
    assert max(first_period) - min(first_period) < 1e-7  # continuous in alpha0


# -- trap 3: two sign changes in one step --------------------------------------------------------
def dipping_arc(drive, exit_time, depth):
    """A forward arc whose V dips to -depth at the next zero of the acceleration and recovers.

    The zero of the forward slip acceleration is the stick exit time; starting 1.5 before
    it with V0 = -depth - (integral of the acceleration) puts the dip there.
    """
    start = exit_time - 1.5
    gain = float(drive.coulomb_arc(exit_time, start, 0.0, 0.0, FORWARD)[1])
    return start, -gain - depth


def test_naive_event_misses_a_shallow_dip(drive, exit_time):
    start, v0 = dipping_arc(drive, exit_time, 1e-6)

    def rhs(t, y):
        return [y[1], float(drive.slip_acceleration(t, y[1], FORWARD))]

    def stop(t, y):
        return y[1]

    stop.terminal, stop.direction = True, -1
    sol = solve_ivp(
        rhs,
        (start, start + 3.0),
        [0.0, v0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-13,
        events=stop,
        max_step=drive.period / 32,
    )
    assert sol.t_events[0].size == 0  # the trap is real: V < 0 only between two step ends
    assert sol.y[1].min() > 0


@pytest.mark.parametrize("depth", [1e-6, 1e-9])
def test_integrated_arc_catches_the_dip(drive, exit_time, depth):
    start, v0 = dipping_arc(drive, exit_time, depth)
    closed = ExactSolver(drive, ExactOptions(arc_method="closed_form"))
    integrated = ExactSolver(drive, ExactOptions(arc_method="integrate"))
    reference = closed.slip_arc(FORWARD, start, 0.0, v0, start + 3.0)
    arc = integrated.slip_arc(FORWARD, start, 0.0, v0, start + 3.0)
    assert reference.stop < exit_time  # it stops before the bottom of the dip
    # The root of a shallow dip is ill-conditioned: dt ~ dV / sqrt(2 a' depth).
    assert arc.stop == pytest.approx(reference.stop, abs=1e-9 if depth > 1e-8 else 1e-6)
    assert arc.x_stop == pytest.approx(reference.x_stop, abs=1e-10)
