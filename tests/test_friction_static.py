"""Static friction above kinetic (law ``static``): stick while |FX| <= mu_static N, slip
against mu N / (1 + delta |V|).

References: an independent fine Moreau time-stepper with set-valued static friction
(written here, sharing only the derived forces FX, N), and, at mu_static = mu, the
existing Coulomb and Stribeck laws to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from capsule import Parameters, simulate
from capsule.kernels import KernelOptions, compute_points
from capsule.parameters import ParameterError
from derivation.generated_numpy import forces

MU, MU_STATIC, BETA = 0.4, 0.55, 0.3


def moreau_xp(omega, mu, mu_static, beta, delta=0.0, k=5, steps_per_period=20000):
    """Xp of period k from rest by Moreau's midpoint time-stepping (first order in h).

    Each step solves the set-valued contact law for the new velocity: a resting box
    stays at rest while the impulse it needs is within ``h mu_static N``; a sliding box
    slides on against ``mu N / (1 + delta |V_n|)`` while its velocity keeps its sign.
    """
    period = 2.0 * math.pi / omega
    h = period / steps_per_period
    weight = 1.0 + 2.0 * beta
    n_steps = (k + 1) * steps_per_period
    mid = (np.arange(n_steps) + 0.5) * h
    fx, normal = forces(omega * mid, omega, 0.0, beta)
    x = v = 0.0
    x_k = 0.0
    for i in range(n_steps):
        if i == k * steps_per_period:
            x_k = x
        free = v + h * fx[i] / weight
        kinetic = h * mu * normal[i] / (weight * (1.0 + delta * abs(v)))
        static = h * mu_static * normal[i] / weight
        if v != 0.0 and free * v > 0.0 and abs(free) > kinetic:
            v_new = free - math.copysign(kinetic, free)  # slides on
        elif abs(free) <= static:
            v_new = 0.0  # static friction holds (or a slide ends)
        else:
            v_new = free - math.copysign(kinetic, free)  # breaks free
        x += 0.5 * h * (v + v_new)
        v = v_new
    return x - x_k


@pytest.mark.slow
@pytest.mark.parametrize(
    ("omega", "delta"),
    [(1.3, 0.0), (1.7, 0.0), (1.7, 2.0)],
    ids=["stick-fwd", "fwd-bwd", "stribeck"],
)
def test_exact_solver_and_kernel_match_a_moreau_time_stepper(omega: float, delta: float) -> None:
    """Xp of the exact simulator and of the map kernel against a fine Moreau scheme.

    Moreau is first order: at 20000 steps per period its Xp is within ~1e-4 of the limit
    (checked against 10000 steps: the gap halves); the event-driven solvers are exact to
    ~1e-10, so they must agree with it to 5e-4 and with each other to 1e-9.
    """
    params = Parameters(
        omega=omega, mu=MU, beta=BETA, friction="static", mu_static=MU_STATIC, delta=delta
    )
    exact = simulate(params)
    kernel = compute_points(
        MU,
        BETA,
        np.array([omega]),
        KernelOptions(friction="static"),
        mu_static=MU_STATIC,
        delta=delta,
    )
    reference = moreau_xp(omega, MU, MU_STATIC, BETA, delta)
    assert exact.success
    assert abs(exact.Xp - reference) < 5e-4
    assert abs(float(kernel["Xp"][0]) - exact.Xp) < 1e-9
    # Static friction above kinetic changes the motion: the reference differs from the
    # Coulomb (mu_static = mu) motion by far more than its own error.
    assert abs(moreau_xp(omega, MU, MU, BETA, delta) - reference) > 1e-3


def test_static_friction_holds_until_the_static_limit() -> None:
    """Below the static limit the box rests although kinetic friction alone would not hold it.

    At Omega = 1.15 the peak FX exceeds mu N (the Coulomb box slips) but not mu_static N.
    """
    omega = 1.15
    fx, normal = forces(np.linspace(0, 2 * math.pi, 4001), omega, 0.0, BETA)
    assert np.max(fx - MU * normal) > 0.0 > np.max(fx - MU_STATIC * normal)
    coulomb = simulate(Parameters(omega=omega, mu=MU, beta=BETA))
    static = simulate(
        Parameters(omega=omega, mu=MU, beta=BETA, friction="static", mu_static=MU_STATIC)
    )
    assert coulomb.Xp > 1e-3
    assert static.Xp == 0.0 and static.regime.value == "rest"


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["exact", "smoothed"])
@pytest.mark.parametrize(("friction", "delta"), [("coulomb", 0.0), ("stribeck", 2.0)])
def test_equal_coefficients_give_the_existing_law(solver: str, friction: str, delta: float) -> None:
    """mu_static = mu: the static law is the Coulomb (delta = 0) or Stribeck law, to 1e-12."""
    omega = 1.7
    base = simulate(Parameters(omega=omega, friction=friction, delta=delta), solver=solver, k=2)
    same = simulate(
        Parameters(omega=omega, friction="static", mu_static=0.4, delta=delta), solver=solver, k=2
    )
    assert abs(same.Xp - base.Xp) <= 1e-12
    points = {}
    for law, extra in ((friction, {}), ("static", {"mu_static": 0.4})):
        options = KernelOptions(friction=law, solver=solver, k=2)
        law_delta = {"delta": delta} if delta or law == "static" else {}
        points[law] = compute_points(0.4, 0.3, np.array([1.3, 1.7]), options, **law_delta, **extra)
    np.testing.assert_allclose(points["static"]["Xp"], points[friction]["Xp"], rtol=0, atol=1e-12)


def test_mu_static_below_mu_is_refused() -> None:
    with pytest.raises(ParameterError, match="mu_static >= mu"):
        Parameters(friction="static", mu=0.4, mu_static=0.3)
    with pytest.raises(ParameterError, match="mu_static"):
        Parameters(friction="coulomb", mu_static=0.5)
    with pytest.raises(ParameterError, match="mu_static >= mu"):
        compute_points(0.4, 0.3, np.array([1.7]), KernelOptions(friction="static"), mu_static=0.2)


def test_fixed_rotor_ocp_reproduces_the_static_friction_steady_state() -> None:
    """The OCP's periodic BVP at constant speed sticks on mu_static N and slides on mu N:
    its Xp is the exact simulator's steady state (collocation error ~1e-7 for Coulomb-type
    kinetic friction, tolerance 1e-5 relative), and differs from the Coulomb one."""
    from ocp.problem import RotorProblem
    from ocp.solver import SolverOptions, solve_fixed_rotor

    problem = RotorProblem(friction="static", mu_static=MU_STATIC, omega=1.3)
    result = solve_fixed_rotor(problem, options=SolverOptions(intervals=100))
    assert result.converged, result.message
    steady = simulate(
        Parameters(omega=1.3, friction="static", mu_static=MU_STATIC),
        k=6,
        periods=7,
        steady_state=True,
    )
    assert result.Xp == pytest.approx(steady.steady_displacement_per_period, rel=1e-5)
    assert abs(result.Xp - simulate(Parameters(omega=1.3)).Xp) > 1e-3


def test_sweep_of_the_static_law_is_the_kernel_and_the_simulator(tmp_path) -> None:
    """A map with mu_static as a value: each point is the simulator's Xp (to 1e-9) and the
    file records mu_static; an mu_static axis gives the same numbers."""
    from capsule.sweep import compute_chunk, dataset_attrs, grid_from_strings

    options = KernelOptions(friction="static")
    spec = grid_from_strings(
        mu="0.4", beta="0.3", omega="1.1:1.7:0.3", mu_static="0.55", options=options
    )
    chunk = compute_chunk(spec, 0)
    for omega, xp in zip(spec.axes["omega"], chunk["Xp"], strict=True):
        params = Parameters(omega=float(omega), friction="static", mu_static=0.55)
        assert abs(xp - simulate(params).Xp) < 1e-9
    assert dataset_attrs(spec)["mu_static"] == 0.55
    swept = grid_from_strings(
        mu="0.4", beta="0.3", omega="1.1:1.7:0.3", mu_static="0.4:0.55:0.15", options=options
    )
    assert swept.dims[-1] == "mu_static"
    values = compute_chunk(swept, 0)["Xp"].reshape(swept.shape)
    np.testing.assert_array_equal(values[..., 1].ravel(), chunk["Xp"])


def test_command_line_mu_static(capsys) -> None:
    """--mu-static defaults to --mu (then the static law is the Coulomb law); a value below
    --mu or with another law exits 2 naming the parameter."""
    import json

    from capsule.cli import main

    assert main(["simulate", "--friction", "static", "--omega", "1.3", "--json"]) == 0
    same = json.loads(capsys.readouterr().out)
    assert same["parameters"]["mu_static"] == 0.4
    assert main(["simulate", "--omega", "1.3", "--json"]) == 0
    assert abs(json.loads(capsys.readouterr().out)["Xp"] - same["Xp"]) <= 1e-12
    for argv in (["--friction", "static", "--mu-static", "0.3"], ["--mu-static", "0.5"]):
        assert main(["simulate", *argv]) == 2
        assert "mu_static" in capsys.readouterr().err


def test_registry_gives_every_command_its_friction_options(capsys) -> None:
    """simulate, sweep and ocp offer --friction with every registry law and one option per
    law parameter; a default left to --mu follows a later change of mu."""
    from capsule.cli import build_parser
    from capsule.model import all_law_parameters, friction_laws

    parser = build_parser()
    for command in ("simulate", "sweep", "ocp"):
        with pytest.raises(SystemExit):
            parser.parse_args([command, "--help"])
        text = capsys.readouterr().out
        assert all(p.flag in text for p in all_law_parameters().values()), command
        assert all(name in text for name in friction_laws()), command
    moved = Parameters(friction="static", mu=0.5).replace(mu=0.6)
    assert moved.model.friction_parameters["mu_static"] == 0.6
