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

EXTRA_FINALISTS = 8
_STAGE_ORDER = {"screen": 0, "grow": 1, "refine": 2}


def _sort_key(outcome) -> tuple:
    value = outcome.result.objective if outcome.ok else -math.inf
    return (-value, outcome.task.label, outcome.task.start)


def choose(
    outcomes: list, options, deadline: float | None, more_finalists
) -> tuple[OcpResult | None, list]:
    """``(answer or None, candidates and verification stages)``; see the module docstring.

    ``outcomes`` (``ocp.search.Outcome``) may grow: extra finalists are appended, refined
    by ``more_finalists(outcomes, options, deadline, count)`` (``ocp.solver``).
    """
    import time

    from ocp.verify import verify

    verdicts: dict[int, tuple[str, str, float, float]] = {}
    stages: list[StageStats] = []
    answer = None

    def judge(refined: Sequence) -> OcpResult | None:
        passed = []
        for outcome in sorted(refined, key=_sort_key):
            if not outcome.ok:
                verdicts[id(outcome)] = ("not_converged", f"IPOPT: {outcome.status}", *_nan2)
                continue
            if not options.verify:
                verdicts[id(outcome)] = ("accepted", "not verified (verify off)", *_nan2)
                return outcome.result.replace(
                    message=f"{outcome.result.message}; not verified: figures of merit withheld"
                )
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
            extra = (verification.Xp_from_rest, verification.floquet_multiplier)
            if verification.passed:
                verdicts[id(outcome)] = (
                    "verified",
                    "passed; a larger reached Xp was chosen",
                    *extra,
                )
                passed.append((outcome, verification))
            else:
                verdicts[id(outcome)] = ("rejected", verification.message, *extra)
                # Kept with the outcome (search-internal), so a failed solve reports it.
                outcome.result = outcome.result.replace(verification=verification)
        if not passed:
            return None
        # The value that counts is the one the box reaches from rest.
        outcome, verification = min(
            passed,
            key=lambda p: (-p[1].Xp_from_rest, p[0].task.label, p[0].task.start),
        )
        verdicts[id(outcome)] = (
            "accepted",
            "verified",
            verification.Xp_from_rest,
            verification.floquet_multiplier,
        )
        return outcome.result.replace(verification=verification)

    refined = [o for o in outcomes if o.task.stage == "refine"]
    answer = judge(refined)
    tried = 0
    while answer is None and options.verify and tried < EXTRA_FINALISTS:
        batch = min(options.workers, EXTRA_FINALISTS - tried)
        extra = more_finalists(outcomes, options, deadline, batch)
        if not extra:
            break
        tried += len(extra)
        outcomes.extend(extra)
        answer = judge(extra)
    if answer is not None:
        rejected = [
            f"{o.task.label} {o.result.objective:.5f} ({verdicts[id(o)][1]})"
            for o in outcomes
            if verdicts.get(id(o), ("",))[0] == "rejected" and o.result.objective > answer.objective
        ]
        if rejected:
            answer = answer.replace(
                message=f"{answer.message}; better orbits rejected: " + "; ".join(rejected)
            )

    best_refined = max(
        (o.result.objective for o in outcomes if o.ok and o.task.stage == "refine"),
        default=-math.inf,
    )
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
            refined_labels = {o.task.label for o in outcomes if o.task.stage == "refine"}
            if outcome.task.label in refined_labels:
                why = "coarse mesh; this sequence was refined"
            elif outcome.result.objective <= best_refined:
                why = "coarse mesh; below the refined candidates"
            else:
                why = "coarse mesh; not among the best distinct sequences"
            status, reason, from_rest, multiplier = ("screened", why, *_nan2)
        candidates.append(outcome.candidate(status, reason, from_rest, multiplier))
    return answer, [*candidates, *stages]


_nan2 = (math.nan, math.nan)
