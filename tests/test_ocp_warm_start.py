"""The warm start of ``ocp.solve``: the warm start's own NLP re-solved, then certified
(``ocp.pipeline.warm_certificate``: no other mode sequence can overtake it)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from capsule.modes import canonical
from capsule.parameters import ParameterError
from ocp import RotorProblem, pipeline, solve
from ocp.baselines import constant_speed_steady_state
from ocp.codes import code_of
from ocp.pipeline import SearchState, warm_certificate
from ocp.problem import Mode
from ocp.solver import SolverOptions

SEQUENCES = ("+0-", "+0-0", "+-0-0", "+-+0-")
OPTIONS = SolverOptions(mode_sequences=SEQUENCES)
SLOPES = {"mu": 1.0, "beta": 3.0}  # dXp/dmu, dXp/dbeta of the (stand-in) warm optimum
KEY = (
    min(OPTIONS.screen_intervals, OPTIONS.intervals),
    OPTIONS.degree,
    OPTIONS.screen_max_iter,
    OPTIONS.pumped_start,
)


def _outcome(label: str, value: float):
    task = SimpleNamespace(label=label, start="constant speed", stage="screen")
    return SimpleNamespace(
        task=task, result=SimpleNamespace(objective=value), ok=True, seeds=True,
        stage=SimpleNamespace(name=f"screen {label}"),
    )  # fmt: skip


def _state(entries: dict, fresh: dict, asked: list, problem=None, slopes=SLOPES, record=True):
    """A solve at mu = 0.42 warm-started from a ``+0-`` optimum at mu = 0.40 whose search
    left ``entries`` (sequence -> coarse value at mu 0.40); the coarse re-screens at
    mu 0.42 give ``fresh`` (their calls are appended to ``asked``)."""
    before = RotorProblem(mu=0.40)
    point = (("mu", 0.40), ("beta", before.beta))
    raw = {"screen_record": {"screen": KEY, "entries": tuple((s, (v, point)) for s, v in entries.items())}}  # fmt: skip
    warm_start = SimpleNamespace(
        problem=before,
        modes=(Mode.FORWARD, Mode.STICK, Mode.BACKWARD),
        raw=raw if record else {},
        sensitivities=slopes,
    )
    state = SearchState(problem or RotorProblem(mu=0.42), OPTIONS, warm_start, None)

    def rescreen(_state, sequences):
        asked.append(tuple(sequences))
        return [_outcome(s, fresh[s]) for s in sequences if s in fresh]

    return state, rescreen


def _certify(monkeypatch, entries, fresh, **kwargs):
    asked: list = []
    state, rescreen = _state(entries, fresh, asked, **kwargs)
    monkeypatch.setattr(pipeline, "_rescreen", rescreen)
    return warm_certificate(state), asked


def test_only_the_sequences_that_could_come_within_the_margin_are_screened_again(
    monkeypatch,
) -> None:
    """Fresh +0- 1.44 at mu 0.42: threshold (1 - 0.01) 1.44 = 1.4256; a record at mu 0.40
    may have gained G = |dXp/dmu| 0.02 = 0.02, so one recorded at 1.4057 (= 1.4256 - G
    + 1e-4) is screened again and one at 1.4055 (1e-4 below that line) is not."""
    threshold = 0.99 * 1.44
    gain = SLOPES["mu"] * 0.02
    entries = {"+0-": 1.42, "+0-0": threshold - gain + 1e-4, "+-0-0": threshold - gain - 1e-4}
    fresh = {"+0-": 1.44, "+0-0": 1.40, "+-+0-": 1.30}
    certificate, asked = _certify(monkeypatch, entries, fresh)
    # +-+0- has no record: screened again too.
    assert asked == [("+0-",), ("+0-0", "+-+0-")]
    assert certificate.passed, certificate.reason
    assert "2 of 3 other sequences screened again" in certificate.reason
    # The record it leaves: at mu 0.42 where screened again (the larger of the fresh
    # value and the lowest first-order prediction, 1.4057 - 0.02), the old one elsewhere.
    entries_after = dict(certificate.record["entries"])
    assert entries_after["+0-"] == (1.44, (("mu", 0.42), ("beta", 0.3)))
    assert entries_after["+0-0"] == (1.40, (("mu", 0.42), ("beta", 0.3)))
    assert entries_after["+-0-0"] == (entries["+-0-0"], (("mu", 0.40), ("beta", 0.3)))


def test_a_sequence_within_the_margin_at_the_new_parameters_fails_the_certificate(
    monkeypatch,
) -> None:
    entries = {"+0-": 1.42, "+0-0": 1.41, "+-0-0": 1.30, "+-+0-": 1.30}
    fresh = {"+0-": 1.44, "+0-0": 1.43}  # within 1 % of 1.44
    certificate, _ = _certify(monkeypatch, entries, fresh)
    assert not certificate.passed
    assert "+0-0 1.43" in certificate.reason and certificate.record is None
    # Its lowest first-order prediction alone fails it as well: recorded at 1.47 at
    # mu 0.40, at least 1.47 - 0.02 = 1.45 at 0.42 whatever its fresh coarse value.
    entries["+0-0"] = 1.47
    certificate, _ = _certify(monkeypatch, entries, {"+0-": 1.44, "+0-0": 1.30})
    assert not certificate.passed and "+0-0 1.45" in certificate.reason


@pytest.mark.parametrize(
    ("kwargs", "why"),
    [
        ({"record": False}, "no screening record"),
        ({"problem": RotorProblem(mu=0.42, w_max=2.5)}, "other than the physics"),
        ({"slopes": {"mu": math.nan, "beta": 3.0}}, "no sensitivities"),
    ],
)
def test_the_certificate_is_not_applicable_without_its_inputs(monkeypatch, kwargs, why) -> None:
    entries = {"+0-": 1.42}
    certificate, asked = _certify(monkeypatch, entries, {"+0-": 1.44}, **kwargs)
    assert not certificate.passed and why in certificate.reason and asked == []


def test_warm_first_is_the_default_and_its_margin_is_validated() -> None:
    assert SolverOptions().warm_first and SolverOptions().warm_margin == 0.01
    for bad in (0.0, 1.0, -0.1, math.nan, "x"):
        with pytest.raises(ParameterError, match="warm_margin"):
            SolverOptions(warm_margin=bad)


@pytest.mark.slow
def test_the_certificate_catches_the_change_of_mode_sequence_from_mu_040_to_042() -> None:
    """On 60 intervals (screen 20, grow 1, refine 1) the search's optimum is +-0-0 at
    mu 0.40 and +-+0- at 0.42 (Xp 1.4486, 1.4877). The warm start's re-solve at 0.42 (its
    own +-0-0 NLP, 1.457) would keep the old sequence; the certificate screens the close
    sequences again and +-+0- leads the coarse mesh there (1.4414 over 1.4350), so it
    fails; the solve then searches and reaches at least the cold search's optimum."""
    options = SolverOptions(intervals=60, screen_intervals=20, grow=1, refine=1)
    before = solve(RotorProblem(mu=0.40), options)
    assert canonical(code_of(before.modes)) == "+-0-0"
    rougher = RotorProblem(mu=0.42)
    state = SearchState(rougher, options, before, None)
    state.reference = constant_speed_steady_state(rougher)
    certificate = warm_certificate(state)
    assert not certificate.passed
    assert "+-+0- 1.4414" in certificate.reason
    cold = solve(rougher, options)
    warm = solve(rougher, options, warm_start=before)
    assert cold.verified and warm.verified
    assert warm.Xp >= cold.Xp - 1e-9 * cold.Xp
    assert any(s.name.startswith("screen") for s in warm.stages)  # it searched


@pytest.mark.slow
def test_warm_equals_cold_on_a_step_where_the_sequence_stays() -> None:
    """The basic problem on 60 intervals, mu 0.40 -> 0.42: +0- at both. The warm path
    re-solves +0-, the certificate passes, nothing else is refined, and its Xp is the
    cold search's or better (a re-solve on the warm start's aligned mesh)."""
    options = SolverOptions(intervals=60)
    before = solve(RotorProblem(mu=0.40), options)
    rougher = RotorProblem(mu=0.42)
    cold = solve(rougher, options)
    warm = solve(rougher, options, warm_start=before)
    assert cold.verified and warm.verified
    assert tuple(warm.modes) == tuple(cold.modes) == tuple(before.modes)
    certificate = [s for s in warm.stages if s.name.startswith("warm certificate")]
    assert len(certificate) == 1 and certificate[0].return_status == "passed"
    assert not any(s.name.startswith(("refine", "align", "grow")) for s in warm.stages)
    assert warm.Xp >= cold.Xp - 1e-6 * cold.Xp
    assert warm.Xp == warm.verification.Xp_from_rest
    # It leaves a record for the next step, at mu 0.42.
    entries = dict(warm.raw["screen_record"]["entries"])
    assert entries["+0-"][1][0] == ("mu", 0.42)
