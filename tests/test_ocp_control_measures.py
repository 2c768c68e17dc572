"""The chattering measures of a piecewise-constant control tell a chattering control
from a clean one; the control-variation penalty of the transcription is the measure's."""

from __future__ import annotations

import numpy as np
import pytest

from ocp.problem import Mode, RotorProblem
from ocp.profiles import control_measures, reversals, total_variation
from ocp.result import OcpResult, Status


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
