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
        ({"delta": -1.0, "friction": "stribeck"}, "delta", "0 <= delta"),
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


# -- one default per law parameter: the registry's, for the API, the CLI and the files ------
LAWS = ("coulomb", "stribeck", "static")


def _registry_defaults(law: str) -> dict[str, float]:
    from capsule.model import friction_law

    named = friction_law(law)
    return dict(zip(named.parameter_names, named.values({}), strict=True))


def _changed_values(law: str) -> dict[str, float]:
    # Every parameter moved off its default, in range (mu_static stays >= mu).
    return {name: value + 0.25 for name, value in _registry_defaults(law).items()}


def _cli_parameters(capsys, law: str, values: dict[str, float]) -> dict:
    import json

    from capsule.cli import main

    flags = [f"--{n.replace('_', '-')}={v}" for n, v in values.items()]
    code = main(["simulate", "--friction", law, *flags, "--k", "1", "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    return json.loads(out)["parameters"]


def _ocp_problem(law: str, values: dict[str, float]):
    from capsule.cli import build_parser
    from ocp.cli import problem_from_args

    flags = [f"--{n.replace('_', '-')}={v}" for n, v in values.items()]
    return problem_from_args(build_parser().parse_args(["ocp", "--friction", law, *flags]))


@pytest.mark.slow
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("given", ["defaults", "changed"])
def test_one_default_for_api_cli_and_files(capsys, law: str, given: str) -> None:
    """API, ``capsule simulate``, ``capsule ocp`` and the result files agree on every law
    parameter, left to its default (the registry's) or given."""
    from capsule import simulate
    from ocp.problem import RotorProblem

    values = {} if given == "defaults" else _changed_values(law)
    expected = {**_registry_defaults(law), **values}
    params = Parameters(friction=law, **values)
    assert params.model.friction_parameters == expected
    result = simulate(params, k=1)
    assert {n: result.as_dict()["parameters"][n] for n in expected} == expected
    attrs = result.attributes()
    assert {n: attrs[f"parameter_{n}"] for n in expected} == expected
    cli = _cli_parameters(capsys, law, values)
    assert {n: cli[n] for n in expected} == expected
    assert set(cli) & set(_registry_defaults("static")) == set(expected)
    problem = RotorProblem(friction=law, **values)
    assert problem.model == params.model == _ocp_problem(law, values).model
    assert RotorProblem.from_parameters(params).model == params.model
    assert {n: problem.as_dict()[n] for n in expected} == expected


@pytest.mark.slow
def test_stribeck_default_is_the_registry_decay() -> None:
    """``Parameters(friction="stribeck")`` decays with the registry's delta = 2, as the CLI:
    the exact run at Omega = 1.7 gives the Stribeck Xp, not the Coulomb one (0.7559)."""
    from capsule import simulate

    stribeck = simulate(Parameters(friction="stribeck", omega=1.7)).Xp
    explicit = simulate(Parameters(friction="stribeck", delta=2.0, omega=1.7)).Xp
    coulomb = simulate(Parameters(omega=1.7)).Xp
    assert stribeck == explicit
    assert stribeck == pytest.approx(0.9679, abs=1e-4)
    assert coulomb == pytest.approx(0.7559, abs=1e-4)


def test_a_default_moves_with_its_law_and_source() -> None:
    """A field left to its default follows ``replace``: the law's own default after a
    change of law, ``mu`` for ``mu_static``; a given value stays given."""
    p = Parameters(friction="stribeck")
    assert p.replace(friction="coulomb").model.friction_parameters == {"mu": 0.4}
    assert Parameters().replace(friction="stribeck").model.friction_parameters["delta"] == 2.0
    static = Parameters(friction="static", mu=0.5).replace(mu=0.6)
    assert static.model.friction_parameters["mu_static"] == 0.6
    with pytest.raises(ParameterError, match="delta"):
        Parameters(friction="stribeck", delta=1.0).replace(friction="coulomb")


def test_rotor_problem_has_no_friction_fields() -> None:
    """The problem's physics is its ``model``; ``mu``, ``delta``, ... read it."""
    import dataclasses

    from capsule.model import all_law_parameters
    from ocp.problem import RotorProblem

    names = {f.name for f in dataclasses.fields(RotorProblem)}
    assert not names & {"beta", "friction", "eta", *all_law_parameters()}
    problem = RotorProblem(friction="stribeck", mu=0.3, w_max=2.0)
    assert (problem.mu, problem.delta, problem.mu_static) == (0.3, 2.0, None)
    moved = problem.replace(mu=0.5)
    assert moved.model == Parameters(friction="stribeck", mu=0.5).model and moved.w_max == 2.0
    with pytest.raises(AttributeError):
        problem.mu = 0.5  # type: ignore[misc]
    with pytest.raises(ParameterError, match="delta must be 0"):
        RotorProblem(delta=1.0)
