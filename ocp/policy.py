"""Which candidate is the answer: the verification policy of the rotor OCP.

The answer is, among the refined (full-mesh) candidates that converged and that the
exact re-simulation confirms (``ocp.verify.verify``: reproduced, reached from rest, a
stable orbit, certificates pass), the one whose orbit reached from rest has the largest
Xp (ties: by sequence and start). A converged orbit that is unstable or
not reached from rest is never the answer: it stays in the candidate list with the
reason. When no refined candidate passes, the next screened sequences (best first,
``workers`` at a time, up to ``EXTRA_FINALISTS``) are refined and checked before the
solve reports ``verification_failed``.

Every candidate of the search is listed (``ocp.result.Candidate``), sorted by stage
(screen, grow, refine) and then by (sequence, start): the list does not depend on the
order in which the worker processes finished.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ocp.result import OcpResult, StageStats
from ocp.settings import SETTINGS

EXTRA_FINALISTS = SETTINGS.policy.extra_finalists
_STAGE_ORDER = {"screen": 0, "grow": 1, "refine": 2}


def _sort_key(outcome) -> tuple:
    value = outcome.result.objective if outcome.ok else -math.inf
    return (-value, outcome.task.label, outcome.task.start)


def verify_outcomes(outcomes: Sequence, options, verifications: dict, stages: list) -> None:
    """Re-simulate the converged ``outcomes`` (best first; ``options.verify``), into
    ``verifications`` by ``id(outcome)``, each verification's ``StageStats`` onto
    ``stages``. A rejected outcome keeps its verification (a failed solve reports it)."""
    import time

    from ocp.verify import verify

    if not options.verify:
        return
    for outcome in sorted(outcomes, key=_sort_key):
        if not outcome.ok:
            continue
        start = time.perf_counter()
        verification = verify(outcome.result, periods=options.verify_periods)
        stages.append(
            StageStats(
                f"verify {outcome.task.label} from {outcome.task.start}",
                0,
                time.perf_counter() - start,
                "passed" if verification.passed else "failed",
                outcome.result.objective,
            )
        )
        verifications[id(outcome)] = verification
        if not verification.passed:
            outcome.result = outcome.result.replace(verification=verification)


def choose_answer(
    refined: Sequence, verifications: dict, verified: bool = True
) -> tuple[OcpResult | None, dict]:
    """``(answer or None, verdicts)``: a pure function of the refined candidates and
    their verifications (``verify_outcomes``); see the module docstring.

    ``verdicts``: ``id(outcome) -> (status, reason, Xp_from_rest, Floquet multiplier)``.
    Without verification (``verified`` False) the best converged candidate is the answer,
    its figures of merit withheld.
    """
    verdicts: dict[int, tuple[str, str, float, float]] = {}
    passed = []
    for outcome in sorted(refined, key=_sort_key):
        if not outcome.ok:
            verdicts[id(outcome)] = ("not_converged", f"IPOPT: {outcome.status}", *_nan2)
            continue
        if not verified:
            verdicts[id(outcome)] = ("accepted", "not verified (verify off)", *_nan2)
            answer = outcome.result.replace(
                message=f"{outcome.result.message}; not verified: figures of merit withheld"
            )
            return answer, verdicts
        verification = verifications[id(outcome)]
        extra = (verification.Xp_from_rest, verification.floquet_multiplier)
        if verification.passed:
            verdicts[id(outcome)] = ("verified", "passed; a larger reached Xp was chosen", *extra)
            passed.append((outcome, verification))
        else:
            verdicts[id(outcome)] = ("rejected", verification.message, *extra)
    if not passed:
        return None, verdicts
    # The value that counts is the one the box reaches from rest.
    outcome, verification = min(
        passed, key=lambda p: (-p[1].Xp_from_rest, p[0].task.label, p[0].task.start)
    )
    verdicts[id(outcome)] = (
        "accepted",
        "verified",
        verification.Xp_from_rest,
        verification.floquet_multiplier,
    )
    answer = outcome.result.replace(verification=verification)
    rejected = [
        f"{o.task.label} {o.result.objective:.5f} ({verdicts[id(o)][1]})"
        for o in refined
        if verdicts.get(id(o), ("",))[0] == "rejected" and o.result.objective > answer.objective
    ]
    if rejected:
        answer = answer.replace(
            message=f"{answer.message}; better orbits rejected: " + "; ".join(rejected)
        )
    return answer, verdicts


def candidate_list(outcomes: Sequence, verdicts: dict) -> list:
    """Every outcome as a ``Candidate``, by stage then (sequence, start), with its verdict."""
    best_refined = max(
        (o.result.objective for o in outcomes if o.ok and o.task.stage == "refine"),
        default=-math.inf,
    )
    refined_labels = {o.task.label for o in outcomes if o.task.stage == "refine"}
    candidates = []
    for outcome in sorted(
        outcomes, key=lambda o: (_STAGE_ORDER[o.task.stage], o.task.label, o.task.start)
    ):
        if id(outcome) in verdicts:
            status, reason, from_rest, multiplier = verdicts[id(outcome)]
        elif not outcome.ok:
            reason = f"IPOPT: {outcome.status}"
            if outcome.seeds:
                reason += " at a feasible point, ranked as a start"
            status, reason, from_rest, multiplier = ("not_converged", reason, *_nan2)
        elif outcome.task.stage == "refine":
            status, reason, from_rest, multiplier = (
                "converged",
                "not checked: a better candidate passed",
                *_nan2,
            )
        else:
            if outcome.task.label in refined_labels:
                why = "coarse mesh; this sequence was refined"
            elif outcome.result.objective <= best_refined:
                why = "coarse mesh; below the refined candidates"
            else:
                why = "coarse mesh; not among the best distinct sequences"
            status, reason, from_rest, multiplier = ("screened", why, *_nan2)
        candidates.append(outcome.candidate(status, reason, from_rest, multiplier))
    return candidates


_nan2 = (math.nan, math.nan)
