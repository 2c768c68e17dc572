"""A final polish of the optimal control: the answer re-solved with a small penalty on
the control's variation, and the chattering measures of a piecewise-constant control.

Why: on arcs where the objective is (nearly) flat in ``u`` (singular arcs) and on
boundary arcs (``N`` at the margin, where ``u`` is fixed by the state constraint only at
the ``N`` check points of each interval), the NLP's optimum is not unique in ``u`` to the
solver's tolerance, and IPOPT returns a control that jumps between ``+-u_max`` from one
interval to the next (chattering) at no measurable gain in Xp.

The polish is Tikhonov regularisation of the control increments: warm-started from the
verified answer (primal and dual), on its own mesh, mode sequence and phase durations
(fixed: with free durations the NLP of a Stribeck optimum on 200 intervals needs more
than ``POLISH_MAX_ITER`` iterations, with fixed ones a few dozen), it maximises

    Xp - weight * C(u),    C(u) = sum_k ((u_(k+1) - u_k) / (2 u_max))^2

(consecutive intervals, cyclic; ``ocp.transcription.Transcription``'s
``control_variation_weight``). The weight is set from the answer itself,
``weight = LOSS_BUDGET * |Xp_0| / C(u_0)``, so that the penalty of the unpolished
control is ``LOSS_BUDGET`` of its Xp: a polished optimum that is at least as good as
the start for the penalised objective then loses at most ``LOSS_BUDGET`` of Xp
(``Xp_0 - Xp_1 <= weight (C(u_0) - C(u_1)) <= LOSS_BUDGET |Xp_0|``). The polish is
iteration-limited (``POLISH_MAX_ITER``); the polished optimum replaces the answer only
when IPOPT converges, it passes the same exact re-simulation (``ocp.verify``) and its
Xp is within ``MAX_RELATIVE_LOSS`` of the answer's; otherwise the answer is kept and the
reason recorded.

Chattering measures (``control_measures``), on the control's live intervals (zero-width
intervals of vanished phases dropped), cyclic over the period:

* ``control_total_variation``: ``sum |u_(k+1) - u_k| / (2 u_max)``, in full swings
  between ``-u_max`` and ``u_max``; a bang-bang profile with one ``+u_max`` and one
  ``-u_max`` arc has 2 (one swing down, one back up);
* ``control_switches``: the number of reversals of the direction of ``u`` (its local
  extrema, cyclic) whose swing exceeds ``REVERSAL_THRESHOLD`` of ``2 u_max``. Every arc
  of a piecewise smooth profile (bang, singular, boundary) adds at most a few; a
  chattering control adds two per jump back and forth.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ocp.problem import Formulation
from ocp.profiles import (  # noqa: F401  (re-exported: the chattering measures)
    REVERSAL_THRESHOLD,
    control_measures,
    live_controls,
    reversals,
    total_variation,
)
from ocp.result import OcpResult, StageStats, Status
from ocp.settings import SETTINGS

# The polish's settings, each with its reason: ocp.settings.PolishSettings.
LOSS_BUDGET = SETTINGS.polish.loss_budget
MAX_RELATIVE_LOSS = SETTINGS.polish.max_relative_loss
POLISH_MAX_ITER = SETTINGS.polish.max_iter
FIXED_DURATIONS = SETTINGS.polish.fixed_durations
POLISH_IPOPT = dict(SETTINGS.polish.ipopt)


@dataclass(frozen=True)
class PolishReport:
    """What the polish did: its weight, cost, effect on Xp and on the chattering measures.

    ``status``: ``applied`` (the polished optimum is the answer), ``kept`` (it was
    rejected: ``reason``) or ``skipped``. ``relative_change``: ``(Xp_1 - Xp_0) / |Xp_0|``
    of the polished solve, whether applied or not.
    """

    status: str
    reason: str
    weight: float
    Xp_before: float
    Xp_after: float
    iterations: int
    wall_time_s: float
    before: dict
    after: dict

    @property
    def relative_change(self) -> float:
        if not (math.isfinite(self.Xp_after) and self.Xp_before):
            return math.nan
        return (self.Xp_after - self.Xp_before) / abs(self.Xp_before)

    def as_dict(self) -> dict[str, Any]:
        data = {k: getattr(self, k) for k in self.__dataclass_fields__}
        data["relative_change"] = self.relative_change
        return data


def polish(answer: OcpResult, options, verify_periods: int | None = None):
    """The verified ``answer`` re-solved with the control-variation penalty.

    Returns ``(result, report, stages)``: the polished optimum (verified) when it is
    accepted, else ``answer`` unchanged; a ``PolishReport``; and the ``StageStats`` of
    the polish solve and its verification.
    """
    from ocp.search import FEASIBILITY_TOL, SUCCESS, merged_phases, result_from
    from ocp.transcription import Transcription, control_variation, variable_layout
    from ocp.verify import verify

    problem = answer.problem
    before = control_measures(answer.knots, answer.u_intervals, problem.u_max)
    raw = answer.raw or {}

    def report(status, reason, weight=math.nan, xp=math.nan, iterations=0, wall=0.0, after=None):
        return PolishReport(
            status, reason, weight, float(answer.Xp), xp, iterations, wall, before, after or {}
        )

    if "x" not in raw or answer.formulation != Formulation.EXACT.value:
        return answer, report("skipped", "no exact NLP solution to start from"), []
    modes = raw.get("modes", answer.modes)
    transcription_args = (problem, modes, raw["counts"], answer.degree, Formulation.EXACT)
    started = time.perf_counter()
    # The layout of the answer's own (free-duration) NLP, which ``raw`` holds.
    layout = variable_layout(raw["counts"], answer.degree, problem.free_period, True)
    variation = control_variation(raw["x"], layout, problem.u_max)
    if variation <= 0.0 or not answer.objective:
        return answer, report("skipped", "the control does not vary"), []
    weight = LOSS_BUDGET * abs(float(answer.objective)) / variation
    ipopt = options.ipopt(POLISH_MAX_ITER)
    ipopt.update(POLISH_IPOPT)
    x0, lam_x, lam_g = raw["x"], raw.get("lam_x"), raw.get("lam_g")
    fixed = None
    # A free period stays free with its phase durations (their sum is the period).
    if FIXED_DURATIONS and not problem.free_period:
        # Without the durations: their entries of x and lam_x, and the first constraint
        # row (sum h = T) of lam_g.
        fixed = np.asarray(raw.get("durations", answer.durations), float)
        keep = np.ones(x0.size, bool)
        keep[layout["h"]] = False
        x0 = x0[keep]
        lam_x = None if lam_x is None else np.asarray(lam_x)[keep]
        lam_g = None if lam_g is None else np.asarray(lam_g)[1:]
    transcription = Transcription(
        *transcription_args,
        fixed_durations=fixed,
        ipopt_options=ipopt,
        control_variation_weight=weight,
    )
    if lam_g is not None and np.size(lam_g) != transcription._lbg.size:
        # Solved with more N checks per interval (a retried align stage): no row
        # multipliers to start from.
        lam_g = None
    sol = transcription.solve(x0, lam_x, lam_g)
    wall = time.perf_counter() - started
    status = str(sol["stats"].get("return_status", "unknown"))
    iterations = int(sol["stats"].get("iter_count", 0))
    stage = StageStats(
        f"polish (control variation weight {weight:.3g})", iterations, wall, status,
        sol["objective"],
    )  # fmt: skip
    stages = [stage]
    if fixed is not None:
        # ``raw`` warm-starts the free-duration transcription (``ocp.pareto``, the
        # search's warm start): the durations back in x, zero multipliers for them.
        keep = np.flatnonzero(keep)
        full_x = np.array(raw["x"], float)
        full_x[keep] = sol["x"]
        full_x[layout["h"]] = fixed
        full_lam_x = np.zeros_like(full_x)
        full_lam_x[keep] = sol["lam_x"]
        sol = dict(sol, x=full_x, lam_x=full_lam_x, lam_g=np.r_[0.0, sol["lam_g"]])
    polished = merged_phases(result_from(problem, transcription, sol, Status.CONVERGED, ""))
    polished = polished.replace(message=answer.message, origin=answer.origin)
    after = control_measures(polished.knots, polished.u_intervals, problem.u_max)

    def rejected(reason):
        return answer, report("kept", reason, weight, polished.Xp, iterations, wall, after), stages

    if status not in SUCCESS or sol["constraint_violation"] >= FEASIBILITY_TOL:
        return rejected(f"polish did not converge (IPOPT: {status})")
    loss = (answer.objective - polished.objective) / abs(answer.objective)
    if loss > MAX_RELATIVE_LOSS:
        return rejected(f"polish lowered the objective by {100 * loss:.3g} %")
    started = time.perf_counter()
    periods = verify_periods if verify_periods is not None else options.verify_periods
    verification = verify(polished, periods=periods)
    stages.append(
        StageStats(
            "verify polished optimum", 0, time.perf_counter() - started,
            "passed" if verification.passed else "failed", polished.objective,
        )
    )  # fmt: skip
    if not verification.passed:
        return rejected(f"polished optimum failed verification: {verification.message}")
    return (
        polished.replace(verification=verification),
        report("applied", "verified", weight, polished.Xp, iterations, wall, after),
        stages,
    )


def polish_answer(answer: OcpResult, options, candidates: list) -> tuple[OcpResult, list]:
    """``polish`` the search's answer; the answer (polished or not) records the report.

    The polish is listed among the candidates and its stages after them, like the
    other stages of the search.
    """
    import dataclasses

    from ocp.result import Candidate

    result, report, stages = polish(answer, options)
    applied = report.status == "applied"
    listed = []
    for c in candidates:
        if applied and isinstance(c, Candidate) and c.status == "accepted":
            c = dataclasses.replace(c, status="verified", reason="passed; control polished")
        listed.append(c)
    if report.status != "skipped":
        verification = result.verification if applied else None
        listed.append(
            Candidate(
                sequence=listed_sequence(answer),
                start="polish: the answer, control variation penalised",
                intervals=answer.intervals,
                value=float(report.Xp_after),
                status="accepted" if applied else "rejected",
                reason=report.reason,
                iterations=report.iterations,
                Xp_from_rest=verification.Xp_from_rest if verification else math.nan,
                floquet_multiplier=verification.floquet_multiplier if verification else math.nan,
            )
        )
    listed.extend(stages)
    return result.replace(polish=report), listed


def listed_sequence(result: OcpResult) -> str:
    from ocp.search import canonical, code_of

    return canonical(code_of(result.modes)) if result.modes else ""
