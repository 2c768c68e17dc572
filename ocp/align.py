"""The align stage: a verified candidate with its switch times on free phase boundaries.

Inside a phase of the multi-phase transcription the intervals are equal, so a switch of
the control falls on the nearest knot and the optimum loses O(h), an O(1/n) mesh error;
on a boundary arc (``N`` at the margin) a piecewise-constant control cannot follow the
arc's control, and ``N`` stays above the margin by O(h). The align stage removes both
first-order losses: the candidate's largest control switches and its boundary arcs
become phase boundaries of their own (same mode, free durations within a trust region,
the arcs' intervals halved), and the candidate itself (same intervals and control) is
the start. ``ocp.solver`` runs it on the best verified refined candidates, side by side
(``align_candidates``); the aligned optimum is reported when it verifies and reaches
more from rest.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time

import numpy as np

from capsule.progress import step
from ocp.result import Candidate, OcpResult, StageStats
from ocp.search import Task, canonical, run_tasks
from ocp.settings import SETTINGS
from ocp.transcription import default_checks

# The align stage's settings, each with its reason: ocp.settings.AlignSettings.
_ALIGN = SETTINGS.align
ALIGNED_CANDIDATES = _ALIGN.candidates
ALIGN_MAX_ITER = _ALIGN.max_iter
ALIGN_WARM_START = dict(_ALIGN.warm_start_ipopt)
ALIGN_RETRIES = tuple(dict(retry) for retry in _ALIGN.retries)
ALIGN_RETRY_EXTRA_CHECKS = _ALIGN.retry_extra_checks
SWITCH_JUMP = _ALIGN.switch_jump
MAX_ALIGNED_SWITCHES = _ALIGN.max_switches
ALIGN_TRUST = _ALIGN.trust
BOUNDARY_ARC_SLACK = _ALIGN.boundary_arc_slack
BOUNDARY_ARC_INTERVALS = _ALIGN.boundary_arc_intervals
BOUNDARY_ARC_SPLIT = _ALIGN.boundary_arc_split


def align_task(result: OcpResult, code: str, make) -> Task | None:
    """Re-solve ``result`` with its largest control switches on free phase boundaries.

    Inside a phase the intervals are equal, so a switch of ``u`` falls on the nearest
    knot and the optimum loses O(h) (an O(1/n) mesh error). Splitting the phase at the
    ``MAX_ALIGNED_SWITCHES`` largest jumps into phases of the same mode with free
    durations (a trust region of ``ALIGN_TRUST``) lets every switch time move freely.
    The split phases keep the intervals of ``result`` (boundary arcs: each one split
    in ``BOUNDARY_ARC_SPLIT``), so that ``result`` itself is the start: feasible, with
    the same control, and IPOPT only moves the switch times (no re-centring on an
    interpolated guess). ``None`` when there is no jump to align.
    """
    from ocp.guesses import trajectory_of

    raw = result.raw or {}
    counts, u, knots = raw.get("counts"), raw.get("u"), raw.get("knots")
    if counts is None or u is None or raw.get("uniform_phases") is False:
        return None
    bounds = np.concatenate([[0], np.cumsum(counts)])
    jumps = []
    for p in range(len(counts)):
        du = np.abs(np.diff(u[bounds[p] : bounds[p + 1]]))
        jumps.extend((float(d), int(bounds[p] + i + 1)) for i, d in enumerate(du))
    threshold = SWITCH_JUMP * 2.0 * result.problem.u_max
    cuts = sorted(k for d, k in sorted(jumps, reverse=True)[:MAX_ALIGNED_SWITCHES] if d > threshold)
    if not cuts:
        return None
    arc = _on_boundary_arc(result, knots)
    arc_cuts = []
    for p in range(len(counts)):
        inside = arc[bounds[p] : bounds[p + 1]].astype(int)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], inside, [0]])))
        for start, stop in zip(edges[::2], edges[1::2], strict=True):
            if stop - start >= BOUNDARY_ARC_INTERVALS:
                arc_cuts.extend([int(bounds[p] + start), int(bounds[p] + stop)])
    points = sorted(set(bounds.tolist()) | set(cuts) | set(arc_cuts))
    letters, durations, split_counts = [], [], []
    for a, b in itertools.pairwise(points):
        phase = int(np.searchsorted(bounds, a, side="right") - 1)
        letters.append(code[phase])
        durations.append(float(knots[b] - knots[a]))
        split_counts.append((BOUNDARY_ARC_SPLIT if arc[a:b].all() else 1) * (b - a))
    slack = [ALIGN_TRUST * h + 0.01 * result.T for h in durations]
    task = make(
        "".join(letters),
        canonical(code),
        f"{len(cuts)} switch times aligned",
        trajectory_of(result),
        tuple(durations),
    )
    # No interval may grow longer than the previous mesh's longest one by more than the
    # trust share: a long interval is less accurate (and N is checked at fewer points
    # per unit time), which the optimiser would exploit.
    longest = (1.0 + ALIGN_TRUST) * float(np.max(np.diff(knots)))
    lower = tuple(max(0.0, h - s) for h, s in zip(durations, slack, strict=True))
    upper = tuple(
        min(h + s, n * longest) for h, s, n in zip(durations, slack, split_counts, strict=True)
    )
    return dataclasses.replace(task, duration_bounds=(lower, upper), counts=tuple(split_counts))


def _on_boundary_arc(result: OcpResult, knots: np.ndarray) -> np.ndarray:
    """Per interval: ``N`` touches the margin (within ``BOUNDARY_ARC_SLACK``) in it."""
    tau, normal = np.asarray(result.tau, float), np.asarray(result.N, float)
    level = result.problem.normal_reaction_margin + BOUNDARY_ARC_SLACK
    arc = np.zeros(len(knots) - 1, bool)
    for k in range(len(knots) - 1):
        if knots[k + 1] - knots[k] <= 0.0:
            continue
        lo, hi = np.searchsorted(tau, [knots[k], knots[k + 1]])
        arc[k] = hi > lo and bool(np.min(normal[lo : hi + 1]) <= level)
    return arc


def align_candidates(options, answer, refined, candidates, deadline, build, started=None):
    """The best verified candidates re-solved with their switches on free phase boundaries.

    The ``ALIGNED_CANDIDATES`` verified refined candidates that reach the most from rest
    are aligned (``align_task``, its tasks made by ``build``) side by side, one per
    worker; one whose align solve was started ahead (``started``, by (sequence, start)
    of the refined candidate: ``ocp.search.start_task``) is not solved again. An aligned
    optimum is reported instead of the answer when it converges, passes the same
    verification and reaches a larger Xp from rest than the answer and the other
    aligned ones; each is listed as a candidate either way.
    """
    from ocp.verify import verify

    verified = {
        (c.sequence, c.start): c
        for c in candidates
        if isinstance(c, Candidate) and c.status in ("accepted", "verified")
    }
    chosen = sorted(
        (
            (verified[key], o)
            for o in refined
            if (key := (o.task.label, f"refine: {o.task.start}")) in verified
        ),
        key=lambda pair: (-pair[0].Xp_from_rest, pair[1].task.label, pair[1].task.start),
    )[:ALIGNED_CANDIDATES]
    started = started or {}
    tasks, ahead = [], {}
    for _, outcome in chosen:
        key = (outcome.task.label, outcome.task.start)
        if key in started:
            ahead[len(tasks)] = started[key]
            tasks.append(started[key].task)
        elif (task := align_task(outcome.result, outcome.task.sequence, build)) is not None:
            tasks.append(task)
    if not tasks:
        return answer, candidates
    step(f"ocp: aligning the switch times of {len(tasks)} verified candidates")
    to_run = [t for i, t in enumerate(tasks) if i not in ahead]
    solved = iter(run_tasks(to_run, options.workers, deadline))
    outcomes = [ahead[i].get(deadline) if i in ahead else next(solved) for i in range(len(tasks))]
    failed = [t for t, o in zip(tasks, outcomes, strict=True) if not o.ok]
    for attempt, settings in enumerate(ALIGN_RETRIES, start=1):
        if not failed:
            break
        retries = [retry_task(t, settings, attempt) for t in failed]
        step(f"ocp: {len(retries)} align solves failed; retried from a more interior start")
        again = run_tasks(retries, options.workers, deadline)
        tasks, outcomes = tasks + retries, outcomes + again
        failed = [t for t, o in zip(failed, again, strict=True) if not o.ok]
    best_rest = answer.verification.Xp_from_rest
    best, listed, extra = None, [], []
    for task, outcome in zip(tasks, outcomes, strict=True):
        started = time.perf_counter()
        verification = (
            verify(outcome.result, periods=options.verify_periods) if outcome.ok else None
        )
        passed = verification is not None and verification.passed
        extra.append(outcome.stage)
        if verification is not None:
            extra.append(
                StageStats(
                    f"verify {task.label} from {task.start}",
                    0,
                    time.perf_counter() - started,
                    "passed" if passed else "failed",
                    outcome.result.objective,
                )
            )
        if not outcome.ok:
            status, reason = "not_converged", f"IPOPT: {outcome.status}"
        elif not passed:
            status, reason = "rejected", verification.message
        else:
            status, reason = "verified", "passed; the answer reached as much"
            if verification.Xp_from_rest > best_rest:
                best_rest, best = verification.Xp_from_rest, (len(listed), outcome, verification)
        listed.append(
            outcome.candidate(
                status,
                reason,
                verification.Xp_from_rest if verification else math.nan,
                verification.floquet_multiplier if verification else math.nan,
            )
        )
    if best is None:
        return answer, [*candidates, *listed, *extra]
    index, outcome, verification = best
    listed[index] = dataclasses.replace(listed[index], status="accepted", reason="verified")
    kept = [
        dataclasses.replace(c, status="verified", reason="passed; switch times aligned")
        if isinstance(c, Candidate) and c.status == "accepted"
        else c
        for c in candidates
    ]
    return outcome.result.replace(verification=verification), [*kept, *listed, *extra]


def retry_task(task: Task, settings: dict, attempt: int) -> Task:
    """``task`` again with the IPOPT ``settings`` of a retry, ``N`` checked more densely.

    IPOPT can fail from the tight start of ``ALIGN_WARM_START`` (an error in the step
    computation); a retry only runs after such a failure, so an align stage that
    converged is never changed by it.
    """
    ipopt = dict(task.ipopt)
    ipopt.update(settings)
    checks = default_checks(sum(task.counts or ())) + ALIGN_RETRY_EXTRA_CHECKS
    return dataclasses.replace(
        task,
        ipopt=tuple(sorted(ipopt.items())),
        checks_per_interval=checks,
        start=f"{task.start}, retry {attempt}",
    )
