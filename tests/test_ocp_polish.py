"""The control polish: it removes chattering, changes Xp by less than 0.05 %, and the
chattering measures tell a chattering control from a clean one."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ocp.polish import (
    MAX_RELATIVE_LOSS,
    control_measures,
    polish_answer,
    reversals,
    total_variation,
)
from ocp.problem import Mode, RotorProblem
from ocp.result import OcpResult, Status
from ocp.solver import QUICK, SolverOptions, solve

# A piecewise smooth optimum (bang, singular and boundary arcs, a few switches) reverses
# the direction of u a few times per arc; chattering reverses it at every jump.
CLEAN_SWITCHES = 8
CLEAN_TOTAL_VARIATION = 3.5  # full swings -u_max -> u_max per period


def test_measures_of_known_profiles():
    u_max = 10.0
    bang = np.r_[np.full(20, u_max), np.full(20, -u_max)]
    # One full swing down and one back up (cyclic): total variation 2, two extrema.
    assert total_variation(bang, u_max) == pytest.approx(2.0)
    assert reversals(bang, u_max) == 2
    # A smooth sine: one maximum, one minimum, total variation 2 * amplitude / range.
    sine = 4.0 * np.sin(np.linspace(0, 2 * np.pi, 60, endpoint=False))
    assert reversals(sine, u_max) == 2
    assert total_variation(sine, u_max) == pytest.approx(0.8, rel=0.01)
    # Chattering: every jump back and forth is two reversals.
    chatter = np.r_[np.full(10, 2.0), np.tile([u_max, -u_max], 6), np.full(10, 2.0)]
    assert reversals(chatter, u_max) == 12
    # Wiggles below the threshold (5 % of the range) are not reversals.
    assert reversals(sine + 0.4 * (-1.0) ** np.arange(60), u_max) == 2
    # Zero-width intervals (vanished phases) do not count.
    knots = np.r_[0.0, np.cumsum(np.r_[np.ones(40), 0.0])]
    assert control_measures(knots, np.r_[bang, 0.0], u_max)["control_switches"] == 2


def test_effective_sequence_drops_vanished_phases_and_merges():
    problem = RotorProblem()
    modes = (Mode.FORWARD, Mode.BACKWARD, Mode.STICK, Mode.BACKWARD, Mode.STICK)
    result = OcpResult(
        problem, Status.CONVERGED, "", 1.0, 1.0, problem.T, modes=modes,
        durations=np.array([2.587, 0.453, 0.0, 0.656, 0.0]),
    )  # fmt: skip
    phases = result.effective_phases
    assert [m for m, _ in phases] == [Mode.FORWARD, Mode.BACKWARD]
    assert [h for _, h in phases] == pytest.approx([2.587, 1.109])
    summary = result.summary()
    assert summary["effective_modes"] == ["forward", "backward"]
    # A period that ends in the mode it starts with: one phase around tau = T.
    wrapped = result.replace(
        modes=(Mode.STICK, Mode.FORWARD, Mode.STICK), durations=np.array([1.0, 2.0, 0.7])
    )
    assert wrapped.effective_phases == [(Mode.STICK, pytest.approx(1.7)), (Mode.FORWARD, 2.0)]


def _pair(
    problem: RotorProblem, options: SolverOptions, through_solve: bool
) -> tuple[OcpResult, OcpResult]:
    """The answer without and with the polish: by ``solve`` twice, or polished directly."""
    plain = solve(problem, dataclasses.replace(options, polish_control=False))
    if through_solve:
        return plain, solve(problem, options)
    polished, _ = polish_answer(plain, options, [])
    return plain, polished


def _check(plain: OcpResult, polished: OcpResult, must_chatter: bool) -> None:
    assert plain.converged and polished.converged
    report = polished.polish
    assert report.status == "applied", report.reason
    # The polish starts from the answer of the unpolished search (deterministic solves).
    assert report.Xp_before == plain.Xp
    assert report.before == plain.control_measures
    # Its Xp: the penalty is not part of the reported objective, and the change is small.
    assert polished.objective == pytest.approx(polished.Xp, rel=1e-12)
    assert abs(polished.Xp - plain.Xp) / plain.Xp < MAX_RELATIVE_LOSS
    # The exact simulator reproduces the polished Xp (verification within 0.5 %).
    assert polished.verified
    assert polished.verification.Xp_from_rest == pytest.approx(polished.Xp, rel=0.005)
    after = polished.control_measures
    assert after == report.after
    assert after["control_switches"] <= CLEAN_SWITCHES
    assert after["control_total_variation"] <= CLEAN_TOTAL_VARIATION
    assert after["control_total_variation"] < plain.control_measures["control_total_variation"]
    if must_chatter:  # the measure fails on the unpolished control
        assert plain.control_measures["control_switches"] > CLEAN_SWITCHES
    summary = polished.summary()
    assert summary["control_switches"] == after["control_switches"]
    assert summary["polish"]["status"] == "applied"


QUICK_ONE_START = dataclasses.replace(QUICK, pumped_start=False, max_iter=400)


@pytest.mark.slow
def test_polish_basic_problem_quick():
    # Refined to the full tolerance the control chatters: the endgame iterations move u
    # on the singular and boundary arcs at no gain in Xp (the search's candidates stop
    # earlier, at settings.candidate.tol, and chatter less).
    from ocp.settings import SETTINGS

    candidate = dataclasses.replace(SETTINGS.candidate, tol=QUICK_ONE_START.tol)
    full_tolerance = dataclasses.replace(
        QUICK_ONE_START, settings=dataclasses.replace(SETTINGS, candidate=candidate)
    )
    plain, polished = _pair(RotorProblem(), full_tolerance, through_solve=True)
    _check(plain, polished, must_chatter=True)
    # Its raw solution still warm-starts the free-duration transcription of its mesh.
    from ocp.transcription import Transcription

    raw = polished.raw
    free = Transcription(
        polished.problem, raw.get("modes", polished.modes), raw["counts"], polished.degree
    )
    assert raw["x"].size == free.n_variables == raw["lam_x"].size
    assert free.profiles(raw["x"])["displacement"] == pytest.approx(polished.Xp, rel=1e-12)
    assert np.sum(free.profiles(raw["x"])["durations"]) == pytest.approx(polished.T)


@pytest.mark.slow
def test_polish_stribeck_quick():
    problem = RotorProblem(friction="stribeck", delta=2.0)
    plain, polished = _pair(problem, QUICK_ONE_START, through_solve=False)
    _check(plain, polished, must_chatter=False)


@pytest.mark.slow
def test_polish_basic_problem_default_options():
    # The default options (200 intervals, align stage) on the optimum's mode sequence.
    options = SolverOptions(mode_sequences=("+0-",), grow=0, refine=1, workers=1)
    plain, polished = _pair(RotorProblem(), options, through_solve=False)
    _check(plain, polished, must_chatter=False)


@pytest.mark.slow
@pytest.mark.parametrize("free_period", [False, True])
def test_the_variation_without_an_nlp_is_the_transcriptions(free_period):
    # ``control_variation`` (numpy, on ``variable_layout``) against the CasADi expression
    # the polish's penalty uses, on a random variable vector of a three-phase NLP.
    from ocp.transcription import Transcription, control_variation, variable_layout

    problem = RotorProblem(free_period=free_period)
    counts = (7, 4, 5)
    nlp = Transcription(problem, (Mode.FORWARD, Mode.STICK, Mode.BACKWARD), counts, 3)
    layout = variable_layout(counts, 3, problem.free_period, True)
    assert layout == nlp._index
    assert layout["end"].start == nlp.n_variables
    x = np.random.default_rng(3).uniform(-10.0, 10.0, nlp.n_variables)
    assert control_variation(x, layout, problem.u_max) == pytest.approx(
        nlp.variation_of(x), rel=1e-13
    )
