"""Physics checks of the simulator, each against an independent reference.

References: the paper's conditions for motion (Eqs. 11-12), a closed form derived here
for mu = 0, the mirror image of the robot, a generic event-driven integration of the
same exact law, and the eta -> infinity limit of the smoothed laws.
"""

from __future__ import annotations

import itertools
import math
from functools import cache

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

from capsule.limits import characteristic_limits
from capsule.parameters import Parameters
from capsule.results import Regime
from capsule.rotor import ConstantSpeed, PiecewiseAcceleration
from capsule.simulation import simulate
from capsule.solvers.drive import BACKWARD, Drive
from capsule.solvers.exact import ExactOptions

INTEGRATE = ExactOptions(arc_method="integrate")


def limits(mu=0.4, beta=0.3):
    return characteristic_limits(mu, beta)


# -- conditions for motion (Eqs. 11, 12) --------------------------------------------------
@pytest.mark.parametrize("fraction", [0.5, 0.9, 0.999])
def test_below_omega1_the_box_never_moves(fraction):
    omega = fraction * limits()["omega1"]
    result = simulate(Parameters(omega=omega))
    assert result.displacement_per_period == 0.0  # exactly: static friction holds throughout
    assert result.regime is Regime.REST
    assert result.stick_fraction == 1.0
    assert np.all(result.X == 0.0) and np.all(result.V == 0.0)


def test_at_omega1_the_touch_is_not_a_slip():
    # FX - mu N reaches 0 only tangentially at alpha = pi/4: no motion, no chattering.
    result = simulate(Parameters(omega=limits()["omega1"]), k=5)
    assert result.status == 0
    assert result.displacement_per_period == 0.0
    assert result.regime is Regime.REST


@pytest.mark.parametrize("omega", [1.1, 1.3, 1.5, 1.58])
def test_below_omega2_no_backward_motion(omega):
    assert omega < limits()["omega2"]
    result = simulate(Parameters(omega=omega), k=3)
    assert result.regime is Regime.FORWARD
    assert all(arc.mode != BACKWARD or arc.duration == 0.0 for arc in result.arcs)
    assert result.V.min() >= -1e-14  # rounding of the closed form at the arc ends
    assert result.displacement_per_period > 0


@pytest.mark.parametrize("omega", [1.6, 1.7, 1.9])
def test_above_omega2_backward_slip_appears(omega):
    result = simulate(Parameters(omega=omega), k=3)
    assert result.regime is Regime.FORWARD_BACKWARD
    assert result.backward_fraction > 0.0
    assert result.V.min() < 0.0


def test_lift_off_above_omega_max_but_not_at_it():
    omega_max = limits()["omega_max"]
    at = simulate(Parameters(omega=omega_max))
    assert abs(at.min_normal_reaction) < 1e-12  # N touches zero
    assert at.regime is Regime.FORWARD_BACKWARD and math.isfinite(at.displacement_per_period)
    above = simulate(Parameters(omega=omega_max * (1 + 1e-6)))
    assert above.regime is Regime.LIFT_OFF and above.status == 1
    assert math.isnan(above.displacement_per_period)
    smoothed = simulate(Parameters(omega=2.0), solver="smoothed")
    assert smoothed.regime is Regime.LIFT_OFF and math.isnan(smoothed.mean_velocity)


def test_min_normal_reaction_is_the_analytic_minimum():
    # N = 1 + 2b - FX and max FX = sqrt(2) b Omega^2 (paper, Sec. 3): independent formula.
    p = Parameters(omega=1.7)
    expected = 1 + 2 * p.beta - math.sqrt(2) * p.beta * p.omega**2
    assert simulate(p).min_normal_reaction == pytest.approx(expected, abs=1e-13)


def test_propelling_force_is_a_sinusoid_in_the_angle():
    # The exact solver brackets roots between extrema of FX located from FX = R sin(A + phi).
    drive = Drive(Parameters(omega=1.7).model, ConstantSpeed(1.7, 0.3))
    tau = np.linspace(0, 10, 101)
    fx, _ = drive.forces(tau)
    angle = drive.rotor.angle(tau)
    assert np.allclose(fx, drive.fx_amplitude * np.sin(angle + drive.fx_phase), atol=1e-14)


# -- mu = 0: closed form ---------------------------------------------------------------------
@cache
def frictionless_displacement_per_period():
    """Integrate the paper's Eq. 7 with mu = 0 symbolically: X'' = f(tau).

    f = c Omega^2 (sin(Omega tau + a0) + cos(Omega tau + a0)), c = beta / (1 + 2 beta)
    (the paper's Eq. 7). Returns a numeric function of (Omega, beta, alpha0, v0).
    """
    tau, s, a0, v0 = sp.symbols("tau s alpha0 v0", real=True)
    w, b = sp.symbols("Omega beta", positive=True)
    c = b / (1 + 2 * b)
    f = c * w**2 * (sp.sin(w * s + a0) + sp.cos(w * s + a0))
    velocity = v0 + sp.integrate(f, (s, 0, tau))
    position = sp.integrate(velocity.subs(tau, s), (s, 0, tau))
    period = 2 * sp.pi / w
    # Any period [k T, (k+1) T]: X((k+1)T) - X(kT); V has period T so this is X(T) - X(0).
    xp = sp.simplify(position.subs(tau, period))
    return sp.lambdify((w, b, a0, v0), xp), xp


@pytest.mark.slow
def test_frictionless_closed_form_is_two_pi_c_from_rest():
    _, xp = frictionless_displacement_per_period()
    b = sp.Symbol("beta", positive=True)
    from_rest = sp.simplify(
        xp.subs({sp.Symbol("alpha0", real=True): 0, sp.Symbol("v0", real=True): 0})
    )
    assert sp.simplify(from_rest - 2 * sp.pi * b / (1 + 2 * b)) == 0  # independent of Omega


@pytest.mark.slow
@pytest.mark.parametrize(
    ("omega", "beta", "alpha0", "v0"),
    [
        (0.8, 0.3, 0.0, 0.0),
        (1.3, 0.1, 0.0, 0.0),
        (1.7, 0.3, 1.0, 0.0),
        (2.0, 0.2, 2.5, -0.1),
        (1.1, 1.2, -0.7, 0.3),
    ],
)
def test_frictionless_solvers_match_the_closed_form(omega, beta, alpha0, v0):
    xp_of, _ = frictionless_displacement_per_period()
    expected = float(xp_of(omega, beta, alpha0, v0))
    p = Parameters(mu=0.0, omega=omega, beta=beta, alpha0=alpha0, v0=v0)
    exact = simulate(p, k=3)
    assert exact.displacement_per_period == pytest.approx(expected, abs=1e-12)
    integrated = simulate(p, k=3, exact_options=INTEGRATE)
    assert integrated.displacement_per_period == pytest.approx(expected, abs=1e-10)
    smoothed = simulate(p, k=3, solver="smoothed")  # mu = 0: smoothing is irrelevant
    assert smoothed.displacement_per_period == pytest.approx(expected, abs=1e-7)


@pytest.mark.slow
def test_frictionless_profile_matches_quadrature():
    # A speed-varying profile with mu = 0: V(tau) = int FX / (1 + 2 beta), by quadrature.
    knots = (0.0, 1.0, 2.0, 3.0, 4.0)
    profile = PiecewiseAcceleration(knots, (0.3, -0.3, -0.2, 0.2), alpha0=0.2, w0=1.6)
    p = Parameters(mu=0.0, beta=0.3)
    result = simulate(p, rotor=profile, k=1)
    drive = Drive(p.model, profile)

    def acceleration(t):
        return float(drive.forces(t)[0]) / (1 + 2 * p.beta)

    def velocity(t):
        return sum(quad(acceleration, a, b, epsabs=1e-14)[0] for a, b in _split(0.0, t, knots))

    t0, t1 = 4.0, 8.0
    xp = sum(quad(velocity, a, b, epsabs=1e-13)[0] for a, b in _split(t0, t1, (4, 5, 6, 7, 8)))
    assert result.displacement_per_period == pytest.approx(xp, abs=1e-9)


def _split(a, b, knots):
    points = sorted(
        {a, b, *[k for k in knots if a < k < b], *[k + 4 for k in knots if a < k + 4 < b]}
    )
    return list(itertools.pairwise(points))


# -- mirror symmetry --------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("omega", [1.3, 1.7, 1.9])
@pytest.mark.parametrize("solver", ["exact", "smoothed"])
def test_mirror_image_reverses_the_displacement(omega, solver):
    p = Parameters(omega=omega)
    original = simulate(p, solver=solver)
    mirrored = simulate(p, solver=solver, mirror=True)
    tol = 1e-10 if solver == "exact" else 1e-7
    assert mirrored.displacement_per_period == pytest.approx(
        -original.displacement_per_period, abs=tol
    )
    assert mirrored.forward_fraction == pytest.approx(original.backward_fraction, abs=1e-3)
    if original.regime is Regime.FORWARD:
        assert mirrored.regime is Regime.BACKWARD


# -- closed form against generic event-driven integration -------------------------------------
# (mu, beta, Omega / Omegamax(beta), alpha0, v0): speeds below lift-off, all regimes.
RANDOM_POINTS = np.random.default_rng(20250517).uniform(
    [0.02, 0.1, 0.45, -3.0, -0.3], [0.9, 1.0, 0.999, 3.0, 0.3], size=(12, 5)
)


@pytest.mark.slow
@pytest.mark.parametrize("point", RANDOM_POINTS.tolist())
def test_closed_form_and_event_driven_integration_agree(point):
    mu, beta, speed_ratio, alpha0, v0 = point
    omega = speed_ratio * characteristic_limits(mu, beta)["omega_max"]
    p = Parameters(mu=mu, beta=beta, omega=omega, alpha0=alpha0, v0=v0)
    closed = simulate(p, k=3)
    integrated = simulate(p, k=3, exact_options=INTEGRATE)
    assert closed.regime == integrated.regime != Regime.LIFT_OFF
    assert integrated.displacement_per_period == pytest.approx(
        closed.displacement_per_period, abs=1e-10
    )
    assert np.allclose(integrated.boundary_V, closed.boundary_V, atol=1e-10)


@pytest.mark.slow
def test_piecewise_constant_speed_profile_reproduces_constant_speed():
    p = Parameters(omega=1.7, alpha0=0.4)
    reference = simulate(p)
    profile = PiecewiseAcceleration.from_constant_speed(1.7, alpha0=0.4, intervals=5)
    assert simulate(p, rotor=profile).displacement_per_period == pytest.approx(
        reference.displacement_per_period, abs=1e-10
    )


# -- eta -> infinity ----------------------------------------------------------------------------
@pytest.mark.slow
def test_smoothed_converges_to_exact_as_eta_grows():
    exact = simulate(Parameters(omega=1.3)).displacement_per_period
    gaps = [
        abs(simulate(Parameters(omega=1.3, eta=eta), solver="smoothed", record=False).Xp - exact)
        for eta in (1e2, 1e3, 1e4, 1e5, 1e6)
    ]
    assert all(b < a for a, b in itertools.pairwise(gaps)), gaps
    assert gaps[-1] < 1e-3
    # Measured order: the gap falls by a factor > 3 per decade of eta.
    assert all(a / b > 3 for a, b in itertools.pairwise(gaps)), gaps


@pytest.mark.slow
def test_stribeck_exact_is_the_smoothed_limit():
    p = Parameters(friction="stribeck", delta=2.0, omega=1.7, eta=1e6)
    exact = simulate(p)
    smoothed = simulate(p, solver="smoothed")
    assert exact.regime is smoothed.regime is Regime.FORWARD_BACKWARD
    assert smoothed.displacement_per_period == pytest.approx(
        exact.displacement_per_period, abs=5e-4
    )
    # Stribeck lowers kinetic friction: more displacement than Coulomb (paper, Fig. 13).
    assert exact.displacement_per_period > simulate(Parameters(omega=1.7)).Xp


@pytest.mark.slow
def test_smoothed_tolerance_keeps_the_sixth_digit():
    p = Parameters(omega=1.7)
    from capsule.solvers.smoothed import SmoothedOptions

    default = simulate(p, solver="smoothed", k=2).displacement_per_period
    tight = simulate(
        p,
        solver="smoothed",
        k=2,
        smoothed_options=SmoothedOptions(method="Radau", rtol=1e-12, atol=1e-14),
    ).displacement_per_period
    assert abs(default - tight) < 5e-7 * abs(tight)


# -- speed-varying rotor profiles ----------------------------------------------------------------
def varying_profile(w0=1.7, a=0.4):
    """Four equal intervals with u = (a, -a, -a, a): the angle advances exactly 2 pi."""
    period = 2 * math.pi / w0
    return PiecewiseAcceleration(tuple(np.linspace(0, period, 5)), (a, -a, -a, a), w0=w0)


@pytest.mark.slow
@pytest.mark.parametrize(("w0", "a"), [(1.3, 0.3), (1.7, 0.4)])
def test_varying_profile_exact_is_the_smoothed_limit(w0, a):
    profile = varying_profile(w0, a)
    assert profile.angle_per_period == pytest.approx(2 * math.pi)
    p = Parameters(eta=1e6)
    exact = simulate(p, rotor=profile)
    assert exact.stick_fraction > 0  # the stick exits are bracketed on the profile grid
    tight = simulate(
        p,
        rotor=profile,
        exact_options=ExactOptions(rtol=1e-13, atol=1e-14, max_step_fraction=1 / 128),
    )
    assert exact.displacement_per_period == pytest.approx(tight.displacement_per_period, abs=1e-10)
    smoothed = simulate(p, rotor=profile, solver="smoothed")
    assert smoothed.displacement_per_period == pytest.approx(
        exact.displacement_per_period, abs=3e-4
    )


def test_varying_profile_lift_off_is_found_between_samples():
    # Speeds up to 1.7 + 0.6 * 0.92: N < 0 near the fastest point although Omega0 = 1.7 is safe.
    profile = varying_profile(1.7, 0.6)
    result = simulate(Parameters(), rotor=profile)
    drive = Drive(Parameters().model, profile)
    dense = np.linspace(0, 6 * profile.period, 200001)
    assert result.regime is Regime.LIFT_OFF
    assert result.min_normal_reaction == pytest.approx(drive.forces(dense)[1].min(), abs=1e-8)
