"""The rotor OCP with lift-off allowed (``ocp.hopping``): flight phases, landings, and
every optimum verified from rest by the hopping simulator (an independent check: the
event-driven engine locates take-off and landing itself and applies the impact rule of
``derivation.hopping``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from capsule.parameters import ParameterError
from ocp import RotorProblem, solve_sequence
from ocp.codes import FLIGHT_LETTER, is_hopping_sequence
from ocp.hopping import (
    VERIFY_TOLERANCE,
    HoppingTranscription,
    check_hopping_code,
    compare_with_no_lift_off,
    default_sequences,
    solve_hopping,
    solve_hopping_sequence,
)

# The no-lift-off optimum at w_max 3, u_max 3 (basic dataset): the brief's figure of
# the project's search, and the independent reference of tests/test_ocp_search.py.
NO_LIFT_OFF_W3_U3 = 1.4824
REFERENCE_W3_U3 = 1.4735


def test_flight_letter_in_the_codes() -> None:
    assert FLIGHT_LETTER == "^"
    assert is_hopping_sequence("+0-^") and is_hopping_sequence("+^+0-")
    assert not is_hopping_sequence("+^^0")  # a bounce is not a phase
    assert not is_hopping_sequence("^+^")  # cyclically adjacent flights
    assert not is_hopping_sequence("+x")
    with pytest.raises(ParameterError, match="start with a contact phase"):
        check_hopping_code("^+0-")
    with pytest.raises(ParameterError, match="hopping mode sequence"):
        check_hopping_code("+^^")


def test_problems_the_hopping_ocp_does_not_take() -> None:
    with pytest.raises(ParameterError, match="friction='coulomb'"):
        HoppingTranscription(RotorProblem(friction="stribeck"), "+0-^", [4, 4, 4, 4])
    with pytest.raises(ParameterError, match="free_period"):
        HoppingTranscription(RotorProblem(free_period=True), "+0-^", [4, 4, 4, 4])
    with pytest.raises(ParameterError, match="restitution"):
        HoppingTranscription(RotorProblem(), "+0-^", [4, 4, 4, 4], restitution=1.5)
    with pytest.raises(ParameterError, match="counts"):
        HoppingTranscription(RotorProblem(), "+0-^", [4, 4, 4])


@pytest.fixture(scope="module")
def w3_u3():
    """A coarse no-lift-off optimum (60 intervals, constant-speed start) and the hopping
    search from it on the same mesh."""
    problem = RotorProblem(w_max=3.0, u_max=3.0)
    base = solve_sequence(problem, "+0-", mesh=60, figures=False)
    search = solve_hopping(problem, base, mesh=60, refine_mesh=None)
    return problem, base, search


def test_hopping_optimum_is_verified_from_rest(w3_u3) -> None:
    problem, base, search = w3_u3
    assert base.verification.passed
    assert default_sequences(base, problem.beta) == ("+0-", "+^+0-")
    best = search.best
    assert best is not None and FLIGHT_LETTER in best.code
    v = best.verification
    assert v.passed and v.settled and v.landings == 1 and v.flight_fraction > 0.1
    assert v.max_height > 1e-3 and v.landing_speed > 1e-3  # a real hop, a real impact
    # The simulator's flight (its own take-off and landing events) lasts what the NLP's does.
    assert v.flight_fraction * problem.T == pytest.approx(best.flight_time, abs=1e-3)
    assert v.max_height == pytest.approx(np.max(best.Y), rel=1e-2)
    # The simulator's Xp from rest (flight and landing located by the engine) equals the
    # collocation value.
    assert abs(best.Xp - best.Xp_collocation) <= VERIFY_TOLERANCE
    # Flying beats the floor's limit: above both no-lift-off figures at these bounds.
    assert best.Xp > NO_LIFT_OFF_W3_U3 and best.Xp > base.Xp
    # The flight phase is off the floor: Y >= 0 (to IPOPT's bound relaxation, 1e-8),
    # positive inside.
    edges = np.concatenate([[0.0], np.cumsum(best.durations)])
    p = best.code.index(FLIGHT_LETTER)
    inside = (best.tau > edges[p] + 1e-9) & (best.tau < edges[p + 1] - 1e-9)
    assert np.all(best.Y >= -1e-7) and np.max(best.Y[inside]) > 1e-3


def test_the_contact_sequence_reproduces_the_no_lift_off_nlp(w3_u3) -> None:
    """The hopping NLP without a flight is the planar NLP (the same interval rows): its
    optimum from the planar one is that optimum (60 intervals both)."""
    _, base, search = w3_u3
    contact = next(c for c in search.candidates if c.code == "+0-")
    assert contact.verified
    assert contact.Xp_collocation == pytest.approx(base.Xp, rel=2e-3)


def test_bounds_that_forbid_lift_off_give_the_no_lift_off_optimum() -> None:
    """w_max 1.8, u_max 0.5: N >= 1 + 2 beta - beta sqrt(2) sqrt(w^4 + u^2) > 0.2, so no
    take-off can exist: a flight sequence is infeasible, and the search returns the
    no-lift-off optimum (its own sequence)."""
    problem = RotorProblem(w_max=1.8, u_max=0.5)
    base = solve_sequence(problem, "+0", mesh=60, figures=False)
    assert default_sequences(base, problem.beta) == ("+0",)  # no arc near N = 0
    flight = solve_hopping_sequence(problem, "+0^", base, mesh=60, max_iter=300)
    assert not flight.converged
    comparison = compare_with_no_lift_off(problem, no_lift_off=base, mesh=60, refine_mesh=None)
    assert comparison.code_hopping == "+0"
    assert comparison.Xp_hopping == pytest.approx(comparison.Xp_no_lift_off, rel=1e-3)


def test_restitution_lands_softly(w3_u3) -> None:
    """With e > 0 a landing into contact needs W- = 0 (no bounce phase): the optimum is
    verified from rest with bouncing landings in the simulator, and below the plastic one."""
    problem, base, search = w3_u3
    plastic = search.best
    assert plastic.code == "+^+0-"
    bouncy = solve_hopping_sequence(problem, "+^+0-", base, mesh=60, restitution=0.5)
    assert plastic.verified and bouncy.verified
    p = bouncy.code.index(FLIGHT_LETTER)
    edges = np.concatenate([[0.0], np.cumsum(bouncy.durations)])
    landing = np.argmin(np.abs(bouncy.tau - edges[p + 1]))
    assert abs(bouncy.W[landing]) < 1e-6
    assert abs(bouncy.Xp - bouncy.Xp_collocation) <= VERIFY_TOLERANCE
    assert bouncy.Xp < plastic.Xp


def test_cli_options(capsys) -> None:
    from capsule.cli import main

    assert main(["ocp", "--restitution", "0.5", "--json"]) == 2
    assert "--restitution needs --allow-lift-off" in capsys.readouterr().err
    assert main(["ocp", "--allow-lift-off", "--restitution", "2", "--json"]) == 2
    assert "--restitution must be in [0, 1]" in capsys.readouterr().err
    assert main(["ocp", "--allow-lift-off", "--free-period", "--json"]) == 2
    assert "fixed period" in capsys.readouterr().err


@pytest.mark.slow  # the full no-lift-off search and the hopping search, ~15 s of CPU
def test_hopping_beats_the_no_lift_off_optimum_at_w3_u3() -> None:
    comparison = compare_with_no_lift_off()  # w_max 3, u_max 3
    assert comparison.Xp_no_lift_off >= REFERENCE_W3_U3 * (1 - 0.003)
    best = comparison.hopping.best
    assert best.verified and FLIGHT_LETTER in best.code
    assert abs(best.Xp - best.Xp_collocation) <= VERIFY_TOLERANCE
    assert comparison.Xp_hopping >= max(NO_LIFT_OFF_W3_U3, comparison.Xp_no_lift_off)
    assert comparison.gain > 1.1
    data = comparison.as_dict()
    assert json.loads(json.dumps(data))["modes_hopping"] == best.code


@pytest.mark.slow  # the CLI runs the no-lift-off search first
def test_cli_allow_lift_off_prints_both_optima(capsys) -> None:
    from capsule.cli import main

    args = ["ocp", "--allow-lift-off", "--u-max", "3", "--quick", "--workers", "1", "--json"]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "verified" and FLIGHT_LETTER in data["modes"]
    assert data["Xp"] > data["Xp_no_lift_off"] > 1.4
    assert abs(data["Xp"] - data["Xp_collocation"]) <= VERIFY_TOLERANCE
    assert data["candidates"] and all("ipopt_status" in c for c in data["candidates"])
