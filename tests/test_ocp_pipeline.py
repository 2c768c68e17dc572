"""The solve as one list of named stages; the answer a pure function; settings defined once."""

from __future__ import annotations

import copy
import dataclasses
import re
from pathlib import Path
from types import SimpleNamespace

import pytest

from ocp.pipeline import PIPELINE
from ocp.policy import candidate_list, choose_answer
from ocp.settings import IPOPT_DEFAULTS, SETTINGS, StageSettings

ROOT = Path(__file__).resolve().parents[1]


def test_the_stages_are_listed_once_in_order() -> None:
    names = [stage.name for stage in PIPELINE]
    assert names == [
        "bounds", "rotor feasibility", "warm start", "screen", "grow", "refine", "verify",
        "choose", "align", "report",
    ]  # fmt: skip
    assert len(set(names)) == len(names)
    # The worker pool spans one contiguous run of stages: opened once, closed once.
    pooled = [i for i, stage in enumerate(PIPELINE) if stage.uses_workers]
    assert pooled == list(range(pooled[0], pooled[-1] + 1))


class _Result:
    def __init__(self, objective: float, message: str = "IPOPT: Solve_Succeeded") -> None:
        self.objective, self.message, self.verification = objective, message, None

    def replace(self, **changes):
        other = copy.copy(self)
        other.__dict__.update(changes)
        return other


def _outcome(label: str, objective: float, ok: bool = True):
    task = SimpleNamespace(label=label, start="constant speed, refined", stage="refine")
    return SimpleNamespace(
        task=task, result=_Result(objective), ok=ok, status="Solve_Succeeded", seeds=ok,
        candidate=lambda status, reason, rest, multiplier, label=label: (label, status, reason),
    )  # fmt: skip


def _verification(passed: bool, from_rest: float):
    return SimpleNamespace(
        passed=passed, Xp_from_rest=from_rest, floquet_multiplier=0.0,
        message="passed" if passed else "not reached from rest",
    )  # fmt: skip


def test_the_answer_is_a_pure_function_of_the_candidates_and_their_verifications() -> None:
    """The verified candidate reaching the most from rest is the answer (not the best
    collocation value); a better orbit that failed is named; the inputs are unchanged and
    a second call gives the same answer."""
    best, second, third, failed = (
        _outcome("+0-", 1.48), _outcome("+0-0-", 1.47), _outcome("+-+0", 1.50),
        _outcome("+0+0", 1.40, ok=False),
    )  # fmt: skip
    refined = [best, second, third, failed]
    verifications = {
        id(best): _verification(True, 1.479),
        id(second): _verification(True, 1.471),
        id(third): _verification(False, 1.2),
    }
    before = copy.deepcopy((verifications, [o.result.__dict__ for o in refined]))
    answer, verdicts = choose_answer(refined, verifications)
    again, verdicts_again = choose_answer(refined, verifications)
    assert answer.objective == 1.48 and answer.verification is verifications[id(best)]
    assert "better orbits rejected: +-+0 1.50000" in answer.message
    assert verdicts == verdicts_again and again.message == answer.message
    assert verdicts[id(best)][0] == "accepted" and verdicts[id(second)][0] == "verified"
    assert verdicts[id(third)][0] == "rejected" and verdicts[id(failed)][0] == "not_converged"
    assert before == copy.deepcopy((verifications, [o.result.__dict__ for o in refined]))
    listed = candidate_list(refined, verdicts)
    assert [c[0] for c in listed] == sorted(o.task.label for o in refined)
    # Nothing verified: no answer; verification off: the best converged one, unverified.
    assert choose_answer(refined, {**verifications, id(best): _verification(False, 0.0),
                                   id(second): _verification(False, 0.0)})[0] is None  # fmt: skip
    unverified, _ = choose_answer(refined, {}, verified=False)
    assert unverified.objective == 1.50 and "not verified" in unverified.message


def test_the_settings_are_frozen_values_per_stage() -> None:
    assert isinstance(SETTINGS, StageSettings)
    for stage in dataclasses.fields(SETTINGS):
        value = getattr(SETTINGS, stage.name)
        assert dataclasses.is_dataclass(value)
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(value, dataclasses.fields(value)[0].name, None)
    # The stage modules read their constants from the settings (one definition).
    import ocp.align
    import ocp.policy
    import ocp.search

    assert ocp.align.ALIGN_MAX_ITER == SETTINGS.align.max_iter
    assert ocp.policy.EXTRA_FINALISTS == SETTINGS.policy.extra_finalists
    assert ocp.search.SEED_FEASIBILITY_TOL == SETTINGS.screen.seed_feasibility_tol


def test_ipopt_defaults_are_defined_once() -> None:
    """Only ``ocp.settings`` names IPOPT's output, linear solver and default limits; the
    solver's defaults are the settings' (``SolverOptions.max_iter``, ``tol``)."""
    from ocp.solver import SolverOptions

    defaults = dict(IPOPT_DEFAULTS)
    assert SolverOptions().max_iter == defaults["ipopt.max_iter"]
    assert SolverOptions().tol == defaults["ipopt.tol"]
    pattern = re.compile(r"ipopt\.(print_level|linear_solver|sb)\b|[\"']print_time[\"']")
    offenders = [
        f"{path.name}:{number}"
        for path in sorted((ROOT / "ocp").glob("*.py"))
        if path.name != "settings.py"
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if pattern.search(line)
    ]
    assert offenders == []
