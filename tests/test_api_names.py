"""One name per function, one ``Parameters`` for every analysis, one-line errors for wrong
names, and text (non-JSON) command output with 6 significant digits and no ``None``."""

from __future__ import annotations

import json
import re

import pytest

import capsule
import derivation
from capsule import ParameterError, Parameters, continue_steady_state, steady_orbit


def test_the_symbolic_and_the_numeric_limits_have_different_names() -> None:
    assert "characteristic_limits" in capsule.__all__
    assert "limit_expressions" in derivation.__all__
    assert "characteristic_limits" not in derivation.__all__
    with pytest.raises(AttributeError):
        derivation.characteristic_limits  # noqa: B018


@pytest.mark.slow
def test_the_numeric_limits_evaluate_the_symbolic_ones() -> None:
    import sympy as sp

    from derivation.mechanics import Omega, beta, mu

    symbolic = derivation.limit_expressions()
    numeric = capsule.characteristic_limits(0.4, 0.3, 1.7)
    at = {mu: sp.Rational(2, 5), beta: sp.Rational(3, 10), Omega: sp.Rational(17, 10)}
    for name in ("omega1", "omega2", "omega_max", "beta1", "beta2", "beta_max"):
        assert numeric[name] == pytest.approx(float(getattr(symbolic, name).subs(at)), rel=1e-12)


def test_steady_orbit_reads_omega_from_the_parameters() -> None:
    params = Parameters(omega=1.3)
    held = steady_orbit(params)
    assert held.omega == 1.3
    assert held.Xp == steady_orbit(params.model, 1.3).Xp
    assert steady_orbit(params, 1.7).Xp == steady_orbit(params.model, 1.7).Xp  # an override
    with pytest.raises(ParameterError, match="omega"):
        steady_orbit(params.model)  # a Model holds no speed


def test_continuation_reads_omega_from_the_parameters() -> None:
    params = Parameters(omega=1.3)
    held = continue_steady_state(params, "mu", 0.40, 0.42, max_step=0.01)
    given = continue_steady_state(params.model, "mu", 0.40, 0.42, omega=1.3, max_step=0.01)
    assert held.Xp == given.Xp and held.fixed["omega"] == 1.3
    # Its first point is the steady orbit of the same Parameters.
    assert held.Xp[0] == pytest.approx(steady_orbit(params).Xp, abs=1e-12)


def _one_line_error(call, *allowed: str) -> str:
    with pytest.raises(ParameterError) as info:
        call()
    text = str(info.value)
    assert "\n" not in text and "Mu" in text, text
    for name in allowed:
        assert name in text, (name, text)
    return text


def test_a_wrong_parameter_name_lists_the_allowed_names() -> None:
    from capsule import sweep_dataset, sweep_line
    from ocp import RotorProblem, solve_family

    params = Parameters()
    _one_line_error(lambda: params.replace(Mu=1), "mu", "beta", "omega", "delta")
    _one_line_error(lambda: Parameters(Mu=1), "mu", "beta")
    _one_line_error(lambda: continue_steady_state(params, "Mu", 0.3, 0.5), "omega", "beta", "mu")
    _one_line_error(lambda: sweep_line(params, "Mu", [0.1]), "mu", "beta", "omega")
    _one_line_error(lambda: sweep_dataset(params, Mu="0.1:0.2:0.1"), "mu", "beta", "omega")
    # The family refuses the name before any solve.
    _one_line_error(lambda: solve_family(RotorProblem(), "Mu", [0.3]), "mu", "beta", "w_max")


NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?(?![\w.])")


def _text_output(capsys, *argv: str) -> str:
    from capsule.cli import main

    main(["--quiet", *argv])
    return capsys.readouterr().out


def _significant_digits(token: str) -> int:
    mantissa = token.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    return len(mantissa)


@pytest.mark.parametrize(
    "argv",
    [
        ("limits", "--mu", "0.4", "--beta", "0.3", "--omega", "1.7"),
        ("limits", "--mu", "1.2", "--beta", "0.3", "--omega", "1.0"),  # no Omega2: reasons
        ("simulate", "--omega", "1.3"),
        ("simulate", "--omega", "2.2"),  # lift-off: no numbers
        ("design", "--rpm", "114"),
    ],
)
def test_text_output_has_six_significant_digits_and_no_none(capsys, argv) -> None:
    out = _text_output(capsys, *argv)
    assert out.strip(), argv
    assert "None" not in out and "{" not in out and "}" not in out, out
    for token in NUMBER.findall(out):
        assert _significant_digits(token) <= 6, (token, out)


def test_json_output_keeps_every_digit(capsys) -> None:
    data = json.loads(_text_output(capsys, "limits", "--mu", "0.4", "--beta", "0.3", "--json"))
    assert data == json.loads(json.dumps(capsule.characteristic_limits(0.4, 0.3)))
    assert _significant_digits(repr(data["omega1"])) > 6
