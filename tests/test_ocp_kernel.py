"""The compiled rotor-program kernel against the event-driven simulator, and the checks
of ``ocp.verify`` on profiles that must pass or fail them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocp.guesses import pumped_program
from ocp.problem import RotorProblem
from ocp.verify import dense_checks, replay, rotor_states, run_kernel


@pytest.mark.slow
@pytest.mark.parametrize(
    ("friction", "delta"), [("coulomb", 0.0), ("stribeck", 2.0)], ids=["coulomb", "stribeck"]
)
def test_kernel_matches_event_driven_simulator_on_the_settled_orbit(friction, delta):
    # Independent method: capsule.simulate (scipy DOP853 per interval, event location)
    # on the same piecewise-constant-acceleration rotor, from rest: every period agrees,
    # the transient too (its stick exits fall inside control intervals).
    problem = RotorProblem(friction=friction, delta=delta, w_max=2.2, u_max=3.0)
    knots, u, alpha0, w0 = pumped_program(problem, 1, math.pi, intervals=48)
    _, record, _ = run_kernel(problem, knots, u, alpha0, w0, 0.0, 4)
    reference = replay(problem, knots, u, alpha0, w0, x0=0.0, v0=0.0, periods=4)
    assert reference.success
    np.testing.assert_allclose(record[:, 0], np.diff(reference.boundary_X), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(record[:, 1], reference.boundary_V[1:], atol=1e-6)
    # Momentum balance of each period: friction impulse = FX impulse - (1 + 2 beta) dV.
    balance = record[:, 3] - record[:, 4] + (1 + 2 * problem.beta) * record[:, 5]
    assert np.max(np.abs(balance)) < 1e-9


def test_kernel_follows_the_static_friction_law():
    # On the traced period: at rest |FX| <= mu N, and where a forward slip starts from
    # rest FX - mu N has reached zero (derivation forces, independent of the kernel).
    from derivation.model import numpy_functions

    problem = RotorProblem(w_max=2.2, u_max=3.0)
    knots, u, alpha0, w0 = pumped_program(problem, 1, math.pi, intervals=48)
    _, _, trace = run_kernel(problem, knots, u, alpha0, w0, 0.0, 1, trace=True)
    tau, v = trace[:, 0], trace[:, 2]
    alpha, w, ui, _ = rotor_states(knots, u, alpha0, w0, tau)
    fx, normal = numpy_functions()["forces"](alpha, w, ui, problem.beta)
    at_rest = np.abs(v) == 0.0
    assert at_rest.sum() > 10 and (~at_rest).sum() > 10
    inside = at_rest[1:] & at_rest[:-1]  # samples between two resting ones
    assert np.all(np.abs(fx[1:][inside]) <= problem.mu * normal[1:][inside] + 1e-6)
    starts = np.flatnonzero(at_rest[:-1] & (v[1:] > 0))
    assert starts.size >= 1
    margin = fx[starts + 1] - problem.mu * normal[starts + 1]
    assert np.all(margin > -1e-3)  # one step after the exit the force still pushes


def test_rotor_states_and_dense_checks_of_a_periodic_program():
    problem = RotorProblem(w_max=2.2, u_max=3.0)
    knots, u, alpha0, w0 = pumped_program(problem, 2, 0.3, intervals=40)
    _, w, _, (a_end, w_end) = rotor_states(knots, u, alpha0, w0, knots)
    assert a_end - alpha0 == pytest.approx(2 * math.pi, abs=1e-12)  # one revolution
    assert w_end == pytest.approx(w0, abs=1e-12)
    np.testing.assert_allclose(np.diff(w[:-1]) / np.diff(knots[:-1]), u[:-1], rtol=1e-9)
    min_n, fx_mean, alpha_gap, w_gap = dense_checks(problem.beta, knots, u, alpha0, w0)
    # The period mean of FX of a periodic rotor is zero (FX is an exact derivative).
    assert abs(fx_mean) < 1e-8 and abs(alpha_gap) < 1e-12 and abs(w_gap) < 1e-12
    from derivation.model import numpy_functions

    tau = np.linspace(knots[0], knots[-1], 997)
    alpha, w_t, u_t, _ = rotor_states(knots, u, alpha0, w0, tau)
    coarse_min = float(np.min(numpy_functions()["forces"](alpha, w_t, u_t, problem.beta)[1]))
    assert min_n <= coarse_min + 1e-12 and min_n > coarse_min - 0.05
    # A program that does not return (w(T) != w(0)) has a nonzero mean FX.
    _, bad_mean, _, bad_gap = dense_checks(problem.beta, knots, u + 0.05, alpha0, w0)
    assert abs(bad_gap) > 0.1 and abs(bad_mean) > 1e-3
