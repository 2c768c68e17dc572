"""Hopping under a rotor program: the event-driven engine (closed-form flight from the
momentum balance, events bracketed on the program's pieces) against an independent
``solve_ivp`` integration with event functions (``capsule.hopping.reference_hopping``
with ``rotor=``: numerical flight accelerations, its own event logic), to 1e-7."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from capsule.hopping import reference_hopping
from capsule.parameters import Parameters
from capsule.rotor import ConstantSpeed, PiecewiseAcceleration
from capsule.solvers.drive import Drive
from capsule.solvers.hopping import FLIGHT, HoppingOptions, HoppingSolver

MODEL = Parameters().model  # mu 0.4, beta 0.3, Coulomb (Eq. 8)
PERIOD = 2.0 * math.pi / 2.2
TOLERANCE = 1e-7


def program(u, w0, alpha0=0.3):
    """Four equal intervals of constant rotor acceleration ``u`` over ``PERIOD``."""
    knots = np.linspace(0.0, PERIOD, len(u) + 1)
    return PiecewiseAcceleration(tuple(knots), tuple(u), alpha0=alpha0, w0=w0)


def engine_run(rotor, periods, restitution=0.0):
    options = HoppingOptions(restitution=restitution)
    return HoppingSolver(Drive(MODEL, rotor), options).run(0.0, 0.0, 0.0, periods)


# (u per interval, w(0), alpha(0), restitution): a mild program that hops once per
# period; the same with bouncing landings (e = 0.5); a strong one whose flights cross the
# period ends; one whose N jumps from 2.38 to -1.00 at the first knot (a take-off there).
CASES = [
    ((1.5, -1.5, -1.0, 1.0), 2.1, 0.3, 0.0),
    ((1.5, -1.5, -1.0, 1.0), 2.1, 0.3, 0.5),
    ((3.0, -3.0, 2.5, -2.5), 1.9, 0.3, 0.0),
    ((4.0, -4.0, -4.0, 4.0), 2.0, math.pi, 0.0),
]


@pytest.mark.parametrize(("u", "w0", "alpha0", "restitution"), CASES)
def test_rotor_program_hopping_matches_solve_ivp_with_events(u, w0, alpha0, restitution) -> None:
    rotor = program(u, w0, alpha0)
    periods = 4
    arcs, impacts, bx, bv, by, bw = engine_run(rotor, periods, restitution)
    ref = reference_hopping(
        beta=MODEL.beta, mu=0.4, periods=periods, restitution=restitution, rotor=rotor
    )
    assert impacts and any(arc.mode == FLIGHT for arc in arcs)  # it does hop
    for ours, theirs in ((bx, ref.boundary_X), (bv, ref.boundary_V)):
        np.testing.assert_allclose(ours, theirs, rtol=0.0, atol=TOLERANCE)
    np.testing.assert_allclose(by, ref.boundary_Y, rtol=0.0, atol=TOLERANCE)
    np.testing.assert_allclose(bw, ref.boundary_W, rtol=0.0, atol=TOLERANCE)
    assert bx[-1] > 1.0  # the box moves forward (not a trivial agreement at rest)


def test_flight_across_period_ends_is_compared() -> None:
    """The strong program is in flight at some period ends (Y > 0 there), so the
    boundary heights compared above are not all zero."""
    _, _, _, _, by, _ = engine_run(program(*CASES[2][:3]), 4)
    assert np.max(by) > 1e-3


def test_take_off_at_a_knot_where_n_jumps_below_zero() -> None:
    """A jump of u makes N jump from positive to negative: the take-off is at the knot."""
    rotor = program(*CASES[3][:3])
    solver = HoppingSolver(Drive(MODEL, rotor))
    k = rotor.tau_knots[1]
    assert solver.normal_reaction(k - 1e-9) > 2.0 and solver.normal_reaction(k) < -0.9
    assert solver.next_takeoff(k - 0.05, k + 0.05) == pytest.approx(k, abs=1e-12)
    arcs = engine_run(rotor, 1)[0]
    assert any(arc.mode == FLIGHT and arc.start == pytest.approx(k, abs=1e-12) for arc in arcs)


def test_constant_program_is_the_constant_speed_engine() -> None:
    """u = 0 everywhere: the program path (momentum-balance flight, pieces split at the
    extremes of N) reproduces the constant-speed path (closed-form arc, extrema of FX)."""
    omega = 2.2
    constant = engine_run(ConstantSpeed(omega), 5)
    piecewise = engine_run(PiecewiseAcceleration.from_constant_speed(omega, intervals=3), 5)
    assert len(constant[1]) == len(piecewise[1]) == 5  # one landing per period
    for a, b in zip(constant[2:], piecewise[2:], strict=True):
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-11)


def test_flight_program_is_the_constant_speed_flight_arc() -> None:
    """The generated momentum-balance flight equals the constant-speed closed form."""
    from derivation import generated_hopping as g

    omega, a0, beta = 2.3, 0.4, 0.3
    t = np.linspace(0.0, 1.7, 9)
    arc = g.flight_arc(t, 0.0, 0.1, 0.2, 0.0, 0.3, omega, a0, beta)[:4]
    prog = g.flight_program(t, 0.0, 0.1, 0.2, 0.0, 0.3, a0 + omega * t, omega, a0, omega, beta)
    for a, b in zip(arc, prog, strict=True):
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-13)


def test_flight_program_integrates_the_generated_accelerations() -> None:
    """Under a varying rotor, the closed-form flight against DOP853 on the generated
    flight accelerations (the ``alpha''`` terms integrated numerically)."""
    from scipy.integrate import solve_ivp

    from derivation import generated_hopping as g

    rotor = program((2.0, -3.0, 1.0, 0.0), 2.0)
    beta, start = 0.3, 0.2
    a0, w0 = float(rotor.angle(start)), float(rotor.speed(start))
    knots = [start, *rotor.breakpoints(start, 2.5).tolist(), 2.5]
    state = np.array([0.1, -0.2, 0.05, 0.4])
    for lo, hi in itertools.pairwise(knots):
        u = float(rotor.acceleration(lo))  # constant on the piece

        def rhs(t, s, u=u):
            ax, ay = g.flight_acceleration(float(rotor.angle(t)), float(rotor.speed(t)), u, beta)
            return [s[1], ax, s[3], ay]

        state = solve_ivp(rhs, (lo, hi), state, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    tau = 2.5
    closed = g.flight_program(
        tau - start, 0.0, 0.1, -0.2, 0.05, 0.4, float(rotor.angle(tau)),
        float(rotor.speed(tau)), a0, w0, beta,
    )  # fmt: skip
    np.testing.assert_allclose(closed, state, rtol=0.0, atol=1e-10)


@pytest.mark.slow  # SymPy: the free body's Lagrange equations, several seconds
def test_flight_program_solves_the_flight_equations() -> None:
    """The closed form's derivatives along a symbolic ``a(tau)`` are the flight equations."""
    from derivation.hopping import flight_program_check

    assert all(residual == 0 for residual in flight_program_check())


def test_mirror_image_program_moves_the_other_way() -> None:
    """The mirrored robot (FX -> -FX, N unchanged) under the same program: X -> -X, the
    vertical motion unchanged (the flight's momentum balance in the mirrored frame)."""
    rotor = program(*CASES[2][:3])
    ahead = HoppingSolver(Drive(MODEL, rotor)).run(0.0, 0.0, 0.0, 3)
    mirrored = HoppingSolver(Drive(MODEL, rotor, mirror=True)).run(0.0, 0.0, 0.0, 3)
    for a, b, sign in zip(ahead[2:], mirrored[2:], (-1.0, -1.0, 1.0, 1.0), strict=True):
        np.testing.assert_allclose(b, sign * a, rtol=0.0, atol=1e-12)
    assert np.max(ahead[4]) > 0.0  # a flight crosses a period end: Y compared too
