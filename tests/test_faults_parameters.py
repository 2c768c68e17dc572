"""Parameter validation edges: booleans, huge integers, SI units in messages, overflow."""

from __future__ import annotations

import json
import math

import pytest

from capsule.cli import main
from capsule.parameters import ParameterError, Parameters


@pytest.mark.parametrize("name", ["mu", "beta", "omega", "eta", "v0", "alpha0"])
def test_a_boolean_is_not_a_number(name: str) -> None:
    with pytest.raises(ParameterError, match=name):
        Parameters(**{name: True})


@pytest.mark.parametrize("name", ["mu", "beta", "v0"])
def test_an_integer_too_large_for_a_float_is_a_parameter_error(name: str) -> None:
    with pytest.raises(ParameterError) as error:
        Parameters(**{name: 10**400})
    assert str(error.value).startswith(name) and "finite" in str(error.value)


def test_from_si_rpm_error_shows_the_rpm_given() -> None:
    with pytest.raises(ParameterError) as error:
        Parameters.from_si(mu=0.4, box_mass_kg=1.0, particle_mass_kg=0.3, r_m=0.2, rpm=-5.0)
    assert "rpm" in str(error.value) and "-5" in str(error.value)
    assert "0.52" not in str(error.value)  # not the value converted to rad/s


def test_an_overflowing_run_is_a_failure_not_a_success() -> None:
    # Through the API: the command line refuses --v0 1e308 when it reads it.
    from capsule.simulation import simulate

    result = simulate(Parameters(v0=1e308), k=1)
    assert math.isnan(result.Xp) and not result.success
    assert int(result.status) == -1 and result.message != "success"
    assert "finite" in result.message


def test_a_large_but_finite_run_still_succeeds(capsys) -> None:
    assert main(["simulate", "--v0", "3", "--k", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == 0 and math.isfinite(data["Xp"])
