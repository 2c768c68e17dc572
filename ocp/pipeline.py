"""The solve of the rotor OCP as one list of stages, each a named function of one state.

``PIPELINE`` lists the stages once, in the order ``run`` executes them:

==========================  ====================================================
``bounds``                  the mean speed within ``w_max`` (else ``infeasible``)
``rotor feasibility``       a periodic rotor profile meets N, w, u
                            (``ocp.baselines``; else ``infeasible``), and the
                            constant-speed reference; with a warm start, left to the
                            warm path (its verified re-solve proves it)
``warm start``              with a warm start (``SolverOptions.warm_first``): its
                            own NLP re-solved from its primal and dual solution,
                            verified and certified (``warm_certificate``: no other
                            sequence can overtake it); then the answer (the stages
                            up to ``align`` do nothing), else the search runs
``screen``                  every mode sequence from the constant speed on the
                            coarse mesh; from pumped starts those it left
                            unconverged
``grow``                    one more phase in the best screened sequences
``refine``                  the best distinct sequences on the full mesh
``verify``                  the refined candidates re-simulated exactly; more
                            finalists while none passes (``ocp.policy``)
``choose``                  the answer: a pure function of the candidates and
                            their verifications (``ocp.policy.choose_answer``)
``align``                   the answer's switch times on free phase boundaries
                            (free element lengths at the switches, ``ocp.align``)
``report``                  the status when no candidate is the answer, the warm
                            start kept if better, the smoothed formulation, the
                            headline Xp (the verified motion from rest), the
                            constant-speed figures, the energy, and the coarse
                            values a warm start's certificate reads
                            (``raw["screen_record"]``, ``screen_record``)
==========================  ====================================================

Every NLP of every stage is one ``ocp.sequence.solve_sequence`` call (through
``ocp.search.run_task``): the stages are a strategy over that call.

A stage reads and writes ``SearchState`` and may end the solve (``state.result``
set). Which stages run on the shared worker pool is declared with them
(``Stage.uses_workers``); ``run`` opens the pool before the first such stage and
closes it after the last, so the parallel work (and the align solve started ahead, on
the worker the last refinements leave idle) lives in the pool, not in the stages. Every
solve is deterministic and its outcome independent of the schedule: the same floats
with one worker or several.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from capsule.progress import step
from ocp.align import align_candidates, align_task
from ocp.baselines import (
    best_constant_speed,
    constant_speed_steady_state,
    decide_rotor_feasibility,
)
from ocp.guesses import trajectory_of
from ocp.problem import Formulation, RotorProblem
from ocp.result import Candidate, OcpResult, StageStats, Status
from ocp.search import (
    INFEASIBLE,
    Outcome,
    StartedTask,
    Task,
    TimeLimitReached,
    best_distinct,
    canonical,
    code_of,
    grown_tasks,
    oriented,
    refine_task,
    run_tasks,
    screen_starts,
    second_start,
    shared_workers,
    start_fits,
    start_task,
)
from ocp.sequence import headline, solve_sequence
from ocp.settings import StageSettings

WARM_RESOLVE_MAX_ITER = 100
"""IPOPT iterations of the warm start's re-solve at most: from a neighbouring optimum it
converged in 19 to 94 on the steps of mu and beta measured (basic problem, 60 and 200
intervals); one that needs more has left the warm start's basin (a Stribeck step took
164), and the search runs instead."""


@dataclass
class SearchState:
    """What the stages share: the problem, its options, and what each stage found."""

    problem: RotorProblem
    options: Any  # ocp.solver.SolverOptions
    warm_start: OcpResult | None
    deadline: float | None
    stages: list[StageStats] = field(default_factory=list)  # feasibility, smoothed
    reference: Any = None  # ocp.baselines.ConstantSpeedSteadyState
    outcomes: list[Outcome] = field(default_factory=list)
    verifications: dict = field(default_factory=dict)  # id(outcome) -> Verification
    extra: list = field(default_factory=list)  # candidates and stages after the search
    answer: OcpResult | None = None
    warm_answer: bool = False  # the answer is the warm start's re-solve: no search
    started: dict = field(default_factory=dict)  # align solves started ahead
    screened: dict = field(default_factory=dict)  # (label, start) -> the certificate's
    feasibility_deferred: bool = False  # to the warm path: its verified re-solve proves it
    result: OcpResult | None = None  # set: the solve ends with it

    @property
    def settings(self) -> StageSettings:
        """The engine's settings of this solve (``SolverOptions.settings``)."""
        return self.options.settings

    @property
    def refined(self) -> list[Outcome]:
        return [o for o in self.outcomes if o.task.stage == "refine"]


@dataclass(frozen=True)
class Stage:
    """One named step of the solve; ``uses_workers``: it runs tasks on the shared pool."""

    name: str
    run: Callable[[SearchState], None]
    uses_workers: bool = False


def _failed(problem: RotorProblem, status: Status, message: str, stages=()) -> OcpResult:
    return OcpResult(problem, status, message, math.nan, math.nan, problem.T, stages=list(stages))


# -- the stages ---------------------------------------------------------------------------
def check_bounds(state: SearchState) -> None:
    problem = state.problem
    if not problem.free_period and problem.omega > problem.w_max:
        state.result = _failed(
            problem,
            Status.INFEASIBLE,
            f"omega = {problem.omega} above w_max {problem.w_max}: w <= w_max bounds the mean",
        )


def check_rotor_feasibility(state: SearchState) -> None:
    problem, options = state.problem, state.options
    if warm_applicable(state) and not state.feasibility_deferred and state.reference is None:
        # A verified re-solve of the warm start is a feasible rotor profile: the check
        # runs only if the warm path does not end the solve (``_decide_feasibility``).
        state.reference = constant_speed_steady_state(problem)
        state.feasibility_deferred = True
        return
    feasible, message, stages = decide_rotor_feasibility(problem, options.intervals, options.degree)
    state.stages.extend(stages)
    state.reference = constant_speed_steady_state(problem)
    if not feasible:
        state.result = _failed(
            problem,
            Status.INFEASIBLE,
            f"locally infeasible (IPOPT: {message}): no periodic rotor profile found "
            f"meeting N >= {problem.normal_reaction_margin}, w <= {problem.w_max}, "
            f"|u| <= {problem.u_max}",
            state.stages,
        ).with_constant_speed(state.reference)


def warm(state: SearchState) -> None:
    """A warm start from a neighbouring optimum solved first, then certified.

    1. **Certificate** (``warm_certificate``): no other mode sequence can overtake the
       warm start's at the new parameters. Only the sequences that could come within
       ``SolverOptions.warm_margin`` of it on the coarse mesh are screened again (the
       search's own screening NLPs).
    2. **Re-solve**: the warm start's own NLP (its solved phases, split ones too, and its
       intervals per phase) at the new parameters from its primal and dual solution
       (``ocp.sequence.solve_sequence``, at most ``WARM_RESOLVE_MAX_ITER`` iterations),
       the durations within the align stage's trust region (``ocp.align.ALIGN_TRUST``)
       and no interval longer than the warm mesh's longest one by more than that share;
       verified by the exact re-simulation.

    When both pass the re-solve is the answer and nothing is searched; otherwise the
    search runs as without it (the warm start one of its refined candidates, the
    screening solves of the certificate reused: the same tasks, the same floats; where
    the warm start's candidate is chosen, the candidate the search would have chosen
    without it is aligned too, ``align``).
    """
    if not warm_applicable(state):
        missing = _warm_inputs_missing(state)
        if missing and state.warm_start is not None and state.options.warm_first:
            state.extra.append(StageStats(f"warm certificate: not applicable ({missing})",
                                          0, 0.0, "failed"))  # fmt: skip
        return
    code = code_of(state.warm_start.modes)
    # The certificate first: when it fails, the re-solve would not be the answer.
    step(f"ocp: certifying {code}, the warm start's sequence")
    certificate = warm_certificate(state)
    state.extra.append(certificate.stage)
    if not certificate.passed:
        # The search's screen takes these solves (the same tasks) instead of repeating them.
        step(f"ocp: warm certificate failed ({certificate.reason}): searching")
        state.screened.update({(o.task.label, o.task.start): o for o in certificate.outcomes})
        _decide_feasibility(state)
        return
    step(f"ocp: re-solving {code} from the warm start")
    resolved = _resolve_warm_start(state)
    verification = resolved.verification
    if not (resolved.converged and verification is not None and verification.passed):
        # Its screening solves are the search's own: reused, and listed there.
        step("ocp: the warm start's re-solve did not verify: searching")
        state.stages.extend(resolved.stages)
        state.screened.update({(o.task.label, o.task.start): o for o in certificate.outcomes})
        _decide_feasibility(state)
        return
    state.stages.extend(resolved.stages)
    state.extra.extend(o.stage for o in certificate.outcomes)
    state.extra.extend(
        o.candidate("screened", "coarse mesh; screened again by the warm certificate")
        for o in certificate.outcomes
    )
    state.extra.append(
        Candidate(
            sequence=canonical(code),
            start="warm start: re-solved",
            intervals=resolved.intervals,
            value=float(resolved.objective),
            status="accepted",
            reason=f"verified; certified ({certificate.reason})",
            iterations=resolved.stages[0].iterations,
            Xp_from_rest=float(verification.Xp_from_rest),
            floquet_multiplier=float(verification.floquet_multiplier),
        )
    )
    raw = dict(resolved.raw or {})
    raw["screen_record"] = certificate.record
    state.answer = resolved.replace(raw=raw)
    state.warm_answer = True


def warm_applicable(state: SearchState) -> bool:
    """Whether the warm path runs: ``warm_first``, verification on, a converged exact
    warm start with its solved NLP (``raw``), and what its certificate reads
    (``warm_certificate``): the warm start's screening record on this coarse mesh, its
    sensitivities, and no problem field changed but the physics they differentiate."""
    options, warm_start = state.options, state.warm_start
    basic = bool(
        options.warm_first
        and options.verify
        and warm_start is not None
        and warm_start.converged
        and warm_start.tau.size
        and warm_start.formulation == Formulation.EXACT.value
        and (warm_start.raw or {}).get("x") is not None
        and (warm_start.raw or {}).get("counts") is not None
    )
    return basic and _warm_inputs_missing(state) is None


def _warm_inputs_missing(state: SearchState) -> str | None:
    """Why the certificate cannot be evaluated (``None``: it can)."""
    from ocp.sensitivity import parameter_names

    problem, warm_start = state.problem, state.warm_start
    if warm_start is None:
        return "no warm start"
    names = parameter_names(problem)
    record = (warm_start.raw or {}).get("screen_record")
    slopes = warm_start.sensitivities or {}
    if record is None:
        return "the warm start has no screening record"
    if record.get("screen") != _screen_key(state):
        return "the warm start was screened on another coarse mesh"
    if _other_fields(warm_start.problem, names) != _other_fields(problem, names):
        return "problem fields other than the physics changed"
    if not all(math.isfinite(slopes.get(n, math.nan)) for n in names):
        return "the warm start has no sensitivities"
    return None


def _resolve_warm_start(state: SearchState) -> OcpResult:
    """The warm start's own NLP at the new parameters, from its primal and dual solution."""
    import dataclasses

    import numpy as np

    from ocp.align import ALIGN_TRUST

    problem, options, warm_start = state.problem, state.options, state.warm_start
    raw = warm_start.raw
    counts = [int(c) for c in raw["counts"]]
    modes = raw.get("modes", warm_start.modes)
    knots = np.asarray(raw.get("knots", warm_start.knots), float)
    bounds = np.concatenate([[0], np.cumsum(counts)])
    durations = [float(knots[b] - knots[a]) for a, b in itertools.pairwise(bounds)]
    # The align stage's trust region: the switch times move, no interval grows much
    # longer than the warm mesh's longest one (a long interval is less accurate, and
    # the optimiser would exploit it).
    longest = (1.0 + ALIGN_TRUST) * float(np.max(np.diff(knots)))
    slack = [ALIGN_TRUST * h + 0.01 * problem.T for h in durations]
    lower = tuple(max(0.0, h - s) for h, s in zip(durations, slack, strict=True))
    upper = tuple(min(h + s, n * longest) for h, s, n in zip(durations, slack, counts, strict=True))
    build = task_builder(state, "refine")
    ipopt = dict(build(code_of(warm_start.modes), "", "", None, None).ipopt)
    ipopt["ipopt.max_iter"] = min(int(ipopt["ipopt.max_iter"]), WARM_RESOLVE_MAX_ITER)
    return solve_sequence(
        problem,
        modes,
        mesh=counts,
        start=warm_start,
        options=dataclasses.replace(options, verify=True),
        duration_bounds=(lower, upper),
        ipopt=ipopt,
        figures=False,
        name=f"warm start {code_of(warm_start.modes)} re-solved ({sum(counts)} intervals)",
    ).replace(origin="solved")


def _decide_feasibility(state: SearchState) -> None:
    """The rotor feasibility that ``check_rotor_feasibility`` left to the warm path (a
    verified re-solve proves it) when the search runs after all."""
    if state.feasibility_deferred:
        state.feasibility_deferred = False
        check_rotor_feasibility(state)


@dataclass
class WarmCertificate:
    """The verdict of ``warm_certificate``: passed, why, its screening solves, the
    coarse values it leaves for the next warm start (``record``) and its stage."""

    passed: bool
    reason: str
    outcomes: list
    record: dict | None
    stage: StageStats


def warm_certificate(state: SearchState) -> WarmCertificate:
    """No other mode sequence can overtake the warm start's at the new parameters.

    The previous search left its coarse screening values (``raw["screen_record"]``: the
    best ranked coarse value of every sequence, and the parameters it was screened at).
    The warm sequence ``w`` is screened again at the new parameters ``p`` (the search's
    own screening NLPs: constant speed, then the pumped starts that fit where it leaves
    a sequence unconverged): ``S(w)``. The lead of ``w`` over another sequence ``s``
    changes at first order by ``(dS_s/dp - dS_w/dp) . dp``; the certificate bounds that
    difference by the warm optimum's own sensitivities (``|dXp_w/dp_i|``, envelope
    theorem, ``ocp.sensitivity``), so ``s`` recorded at ``p_s`` may have gained at most
    ``G_s = sum_i |dXp_w/dp_i| |p_i - p_s,i|``. A sequence is screened again when its
    record ``S_s`` could come within the margin, ``S_s + G_s >= (1 - warm_margin) S(w)``
    (and when it has no ranked record); the certificate fails when one of them, its
    fresh value or its lowest first-order prediction ``S_s - G_s``, comes that close.

    ``warm_margin`` (1 % by default) stands for what the coarse rank leaves open: the
    refinement of a sequence close behind can gain more than ``w``'s (up to 1.5 % on
    the basic problem). Not applicable (failed) without a record, with other problem
    fields changed than the physics of ``ocp.sensitivity.parameter_names``, another
    screening mesh, or undefined sensitivities: the search then runs.
    """
    import time as _time

    from ocp.sensitivity import parameter_names

    started = _time.perf_counter()
    problem, options, warm_start = state.problem, state.options, state.warm_start
    names = parameter_names(problem)
    record = (warm_start.raw or {}).get("screen_record")
    here = _screen_key(state)
    slopes = warm_start.sensitivities or {}

    def verdict(passed: bool, reason: str, outcomes=(), new_record=None) -> WarmCertificate:
        stage = StageStats(
            f"warm certificate: {reason}",
            0,
            _time.perf_counter() - started,
            "passed" if passed else "failed",
        )
        return WarmCertificate(passed, reason, list(outcomes), new_record, stage)

    missing = _warm_inputs_missing(state)
    if missing is not None:
        return verdict(False, missing)
    point = _parameters(problem, names)
    w = canonical(code_of(warm_start.modes))
    entries = dict(record["entries"])
    sequences = tuple(dict.fromkeys((w, *options.sequences)))

    def gain(at: tuple) -> float:
        old = dict(at)
        return sum(abs(slopes[n]) * abs(point_dict[n] - old.get(n, point_dict[n])) for n in names)

    point_dict = dict(point)
    own = _rescreen(state, [w])
    fresh = _best_values(own)
    if not math.isfinite(fresh.get(w, -math.inf)):
        return verdict(False, f"{w} not ranked on the coarse mesh", own)
    threshold = (1.0 - options.warm_margin) * fresh[w]
    selected = []
    for s in sequences:
        if s == w:
            continue
        value, at = entries.get(s, (-math.inf, ()))
        if not math.isfinite(value) or not at or value + gain(at) >= threshold:
            selected.append(s)
    outcomes = own + _rescreen(state, selected)
    fresh = _best_values(outcomes)
    new_entries = dict(entries)
    rivals = []
    for s in sequences:
        if s == w:
            new_entries[s] = (fresh[w], point)
            continue
        if s not in selected:
            continue
        value, at = entries.get(s, (-math.inf, ()))
        lowest = value - gain(at) if math.isfinite(value) and at else -math.inf
        estimate = max(fresh.get(s, -math.inf), lowest)
        new_entries[s] = (estimate, point)
        if estimate >= threshold:
            rivals.append(f"{s} {estimate:.6g}")
    new_record = {"screen": here, "entries": tuple(sorted(new_entries.items()))}
    counts = f"{len(selected)} of {len(sequences) - 1} other sequences screened again"
    if rivals:
        return verdict(
            False,
            f"{counts}; within {options.warm_margin:g} of {w} {fresh[w]:.6g}: " + ", ".join(rivals),
            outcomes,
        )
    return verdict(True, f"{counts}; {w} {fresh[w]:.6g} leads by the margin", outcomes, new_record)


def _screen_key(state: SearchState) -> tuple:
    """What a coarse value depends on besides the problem: the screening mesh and limits."""
    options = state.options
    return (
        min(options.screen_intervals, options.intervals),
        options.degree,
        options.screen_max_iter,
        options.pumped_start,
    )


def _parameters(problem: RotorProblem, names) -> tuple:
    return tuple((n, float(getattr(problem, n))) for n in names)


def _other_fields(problem: RotorProblem, names) -> dict:
    data = problem.as_dict()
    return {k: v for k, v in data.items() if k not in names}


def _best_values(outcomes) -> dict:
    """Per sequence, its best coarse value that ranks it (``Outcome.seeds``)."""
    best: dict = {}
    for o in outcomes:
        if o.seeds and o.task.stage in ("screen", "grow"):
            best[o.task.label] = max(best.get(o.task.label, -math.inf), o.result.objective)
    return best


def screen_record(state: SearchState) -> dict:
    """The coarse values a search leaves for a warm start's certificate (``warm_certificate``)."""
    from ocp.sensitivity import parameter_names

    point = _parameters(state.problem, parameter_names(state.problem))
    values = _best_values(state.outcomes)
    entries = {s: (values.get(s, -math.inf), point) for s in state.options.sequences}
    return {"screen": _screen_key(state), "entries": tuple(sorted(entries.items()))}


def _rescreen(state: SearchState, sequences) -> list[Outcome]:
    """The search's own screening solves of ``sequences`` (``screen_tasks``), in this process."""
    if not sequences:
        return []
    first, again = screen_tasks(state, tuple(sequences))
    outcomes = run_tasks(first, 1, state.deadline)
    settled = {o.task.label for o in outcomes if o.ok}
    again = [t for t in again if t.label not in settled]
    return outcomes + run_tasks(again, 1, state.deadline)


def screen_tasks(state: SearchState, sequences) -> tuple[list[Task], list[Task]]:
    """The screening tasks of ``sequences``: those from the constant speed (every start
    when the box rests there), then those from a pumped start, run for the sequences
    the first ones leave unconverged."""
    problem, options = state.problem, state.options
    build = task_builder(state, "screen")
    starts = screen_starts(problem, state.reference.trajectory, options.pumped_start)
    at_rest = all(strokes for _, _, strokes in starts)
    tasks = [
        build(oriented(code, problem, traj), code, label, traj, None)
        for code in sequences
        for label, traj, strokes in starts
        if start_fits(code, strokes, at_rest)
    ]
    first = [t for t in tasks if t.start == "constant speed" or at_rest]
    again = [t for t in tasks if not (t.start == "constant speed" or at_rest)]
    return first, again


def _run_screening(state: SearchState, tasks: list[Task]) -> list[Outcome]:
    """``tasks`` run, those the warm certificate solved already taken from it."""
    todo = [t for t in tasks if (t.label, t.start) not in state.screened]
    solved = iter(run_tasks(todo, state.options.workers, state.deadline))
    return [
        state.screened[(t.label, t.start)] if (t.label, t.start) in state.screened else next(solved)
        for t in tasks
    ]


def screen(state: SearchState) -> None:
    if state.warm_answer:
        return
    sequences = state.options.sequences
    first, again = screen_tasks(state, sequences)
    # The constant-speed start first; a sequence it brought to a coarse optimum (IPOPT
    # converged: a KKT point that ranks the sequence) is not screened again from a
    # pumped start, which serves the sequences the constant speed leaves far from their
    # basin (stopped at the iteration limit, or failed).
    step(f"ocp: screening {len(first)} candidates ({len(sequences)} mode sequences)")
    state.outcomes += _run_screening(state, first)
    settled = {o.task.label for o in state.outcomes if o.ok}
    again = [t for t in again if t.label not in settled]
    if again:
        step(f"ocp: screening {len(again)} of them from a pumped start")
        state.outcomes += _run_screening(state, again)


def grow(state: SearchState) -> None:
    options = state.options
    if not options.grow or state.warm_answer:
        return
    build = task_builder(state, "grow")
    sequences = options.sequences
    grown = [
        task
        for outcome in best_distinct(state.outcomes, options.grow)
        for task in grown_tasks(outcome, sequences, build)
    ]
    step(f"ocp: {len(grown)} candidates with a phase inserted")
    state.outcomes += run_tasks(grown, options.workers, state.deadline)


def refine(state: SearchState) -> None:
    """The best distinct sequences on the full mesh, the first capped one's second start
    (``ocp.search.second_start``) and the warm start; the best screened sequence's align
    solve is started as soon as its refined optimum verifies (used if it is the answer)."""
    if state.warm_answer:
        return
    options, warm_start = state.options, state.warm_start
    build = task_builder(state, "refine")
    finalists = best_distinct(state.outcomes, options.refine)
    tasks = [refine_task(o, build) for o in finalists]
    second = second_start(state.outcomes, finalists)
    second_task = refine_task(second, build) if second is not None else None
    if warm_start is not None and warm_start.converged and warm_start.tau.size:
        code = code_of(warm_start.modes)
        tasks.append(
            build(
                code,
                canonical(code),
                "warm start",
                trajectory_of(warm_start),
                tuple(float(h) for h in warm_start.durations),
            )
        )
    step(
        f"ocp: refining {len(tasks) + (second_task is not None)} candidates on "
        f"{options.intervals} intervals"
    )
    second_job: StartedTask | None = None
    build_align = task_builder(state, "align")

    def refined(index: int, outcome: Outcome) -> None:
        nonlocal second_job
        if index != 0:
            return
        _align_ahead(state, outcome, build_align)
        # Queued behind the align solve started ahead, so that it runs on the worker the
        # other refinements leave idle instead of delaying that solve.
        if second_task is not None:
            second_job = start_task(second_task, options.workers)

    state.outcomes += run_tasks(tasks, options.workers, state.deadline, refined)
    if second_task is not None:
        state.outcomes += (
            [second_job.get(state.deadline)]
            if second_job is not None
            else run_tasks([second_task], options.workers, state.deadline)
        )


def _align_ahead(state: SearchState, outcome: Outcome, build_align) -> None:
    # The best screened sequence's refined optimum is most often the answer: its align
    # solve starts on the worker that the last refinements leave idle, and is used if
    # the policy chooses that candidate (otherwise it is dropped and nothing changes).
    options = state.options
    if not (options.align_switches and options.verify and outcome.ok):
        return
    from ocp.verify import verify

    if not verify(outcome.result, periods=options.verify_periods).passed:
        return
    task = align_task(outcome.result, outcome.task.sequence, build_align)
    if task is not None and (job := start_task(task, options.workers)) is not None:
        state.started[(outcome.task.label, outcome.task.start)] = job


def verify_candidates(state: SearchState) -> None:
    """The refined candidates re-simulated; while none passes (none of the search's own:
    the warm start's candidate does not stop it), the next screened sequences are
    refined and checked (``ocp.policy.EXTRA_FINALISTS`` at most)."""
    from ocp.policy import choose_answer, verify_outcomes

    if state.warm_answer:
        return
    options = state.options
    verify_outcomes(state.refined, options, state.verifications, state.extra)
    tried = 0
    limit = state.settings.policy.extra_finalists
    # Without the warm start's candidate: the search goes as far as it would without it
    # (which ``align`` then aligns too), so that a warm start never ends below it.
    while (
        options.verify
        and tried < limit
        and choose_answer(_searched(state.refined), state.verifications, options.verify)[0] is None
    ):
        batch = min(options.workers, limit - tried)
        extra = more_finalists(state, batch)
        if not extra:
            break
        tried += len(extra)
        state.outcomes.extend(extra)
        verify_outcomes(extra, options, state.verifications, state.extra)


def _searched(refined: list[Outcome]) -> list[Outcome]:
    """The refined candidates of the search itself (not the warm start's)."""
    return [o for o in refined if o.task.start != "warm start"]


def choose(state: SearchState) -> None:
    from ocp.policy import candidate_list, choose_answer

    if state.warm_answer:
        return
    answer, verdicts = choose_answer(state.refined, state.verifications, state.options.verify)
    state.answer = answer
    state.extra = [*candidate_list(state.outcomes, verdicts), *state.extra]


def align(state: SearchState) -> None:
    answer, options = state.answer, state.options
    if answer is None or state.warm_answer or not (options.align_switches and answer.verified):
        return
    build = task_builder(state, "align")
    state.answer, state.extra = align_candidates(
        options, answer, state.refined, state.extra, state.deadline, build, state.started
    )
    # The warm start's refined candidate, chosen, may align to less than the candidate
    # the search without it would have chosen aligns to: that one is aligned as well
    # (its solve often started ahead) and reported if it reaches more, so that a warm
    # start never ends below the cold search.
    from ocp.policy import choose_answer

    searched = _searched(state.refined)
    if len(searched) == len(state.refined):
        return
    cold, _ = choose_answer(searched, state.verifications, options.verify)
    if cold is not None and (cold.objective, cold.verification.Xp_from_rest) != (
        answer.objective,
        answer.verification.Xp_from_rest,
    ):
        state.answer, state.extra = align_candidates(
            options, state.answer, searched, state.extra, state.deadline, build, state.started
        )


def report(state: SearchState) -> None:
    """The result: the answer, or a status saying why there is none; then the figures."""
    problem, options, outcomes = state.problem, state.options, state.outcomes
    stages = [*state.stages, *(o.stage for o in outcomes)]
    stages.extend(c for c in state.extra if isinstance(c, StageStats))
    candidates = tuple(c for c in state.extra if isinstance(c, Candidate))
    result = state.answer if state.answer is not None else _no_answer(state, candidates)
    result = _keep_warm_start(state, result, stages)
    if result.converged and result.raw is not None and state.outcomes and not state.warm_answer:
        result = result.replace(raw={**result.raw, "screen_record": screen_record(state)})
    if options.formulation is Formulation.SMOOTHED and result.converged:
        result = smoothed_polish(problem, result, options, stages)
        if options.verify and result.converged:
            from ocp.verify import verify

            verification = verify(result, periods=options.verify_periods)
            result = result.replace(verification=verification)
            if not verification.passed:
                result = result.replace(
                    status=Status.VERIFICATION_FAILED,
                    message=f"smoothed optimum: {verification.message}",
                )
    result = headline(result.replace(stages=list(stages), candidates=candidates))
    result = result.with_constant_speed(state.reference)
    if problem.free_period:
        speed, vp = best_constant_speed(problem)
        result = result.replace(best_constant_speed=speed, Vp_best_constant_speed=vp)
    if result.converged:
        from ocp.energy import optimum_energy

        result = result.replace(energy=optimum_energy(result))
    state.result = result


PIPELINE: tuple[Stage, ...] = (
    Stage("bounds", check_bounds),
    Stage("rotor feasibility", check_rotor_feasibility),
    Stage("warm start", warm, uses_workers=True),
    Stage("screen", screen, uses_workers=True),
    Stage("grow", grow, uses_workers=True),
    Stage("refine", refine, uses_workers=True),
    Stage("verify", verify_candidates, uses_workers=True),
    Stage("choose", choose, uses_workers=True),
    Stage("align", align, uses_workers=True),
    Stage("report", report),
)
"""The stages of ``ocp.solve``, in order (module docstring)."""


def run(state: SearchState, pipeline: tuple[Stage, ...] = PIPELINE) -> OcpResult:
    """Run the stages in order until one sets ``state.result``; the shared worker pool
    is open from the first stage that ``uses_workers`` to the last.

    A ``TimeLimitReached`` of any stage ends the solve with status ``time_limit``; the
    pool is then terminated, as on Ctrl-C or SIGTERM (which propagate).
    """
    last = max((i for i, s in enumerate(pipeline) if s.uses_workers), default=-1)
    try:
        with contextlib.ExitStack() as pool:
            opened = False
            for index, stage in enumerate(pipeline):
                if stage.uses_workers and not opened:
                    pool.enter_context(shared_workers(state.options.workers))
                    opened = True
                stage.run(state)
                if index == last:
                    pool.close()
                if state.result is not None:
                    return state.result
    except TimeLimitReached:
        return _failed(
            state.problem,
            Status.TIME_LIMIT,
            f"wall-clock limit time_limit_s = {state.options.time_limit_s:g} s reached: no result",
            state.stages,
        ).with_constant_speed(state.reference)
    raise RuntimeError("the pipeline ended without a result")  # the last stage sets one


# -- what the stages share -------------------------------------------------------------------
def task_builder(state: SearchState, stage: str):
    """``build(sequence, label, start, trajectory, durations) -> Task`` for one stage,
    with the stage's mesh and IPOPT settings (``ocp.settings``)."""
    return stage_task_builder(state.problem, state.options, stage)


def stage_task_builder(problem: RotorProblem, options, stage: str):
    """The task builder of ``stage`` (screen, grow, refine, align) for ``problem``."""
    s = options.settings
    if stage in ("screen", "grow"):
        intervals = min(options.screen_intervals, options.intervals)
        checks, max_iter = s.screen.checks_per_interval, options.screen_max_iter
    elif stage == "refine":
        intervals, checks, max_iter = options.intervals, None, options.max_iter
    elif stage == "align":
        intervals, checks = options.intervals, None
        max_iter = min(options.max_iter, s.align.max_iter)
    else:
        raise ValueError(f"no task stage {stage!r}")
    ipopt = options.ipopt(max_iter)
    if stage == "align":
        ipopt.update(dict(s.align.warm_start_ipopt))
    if stage in ("refine", "align"):
        ipopt["ipopt.tol"] = max(float(options.tol), s.candidate.tol)
        ipopt.setdefault("ipopt.constr_viol_tol", s.candidate.constraint_tol)
    if stage in ("screen", "grow"):
        ipopt["ipopt.tol"] = max(float(options.tol), s.screen.tol)
        ipopt["ipopt.acceptable_tol"] = max(float(options.tol), s.screen.acceptable_tol)
        if s.screen.expand:
            ipopt["expand"] = True
    settings_items = tuple(sorted(ipopt.items()))

    def build(sequence, label, start, trajectory, durations):
        return Task(
            problem, sequence, label, start, trajectory, durations, intervals,
            options.degree, checks, settings_items, stage,
        )  # fmt: skip

    return build


def more_finalists(state: SearchState, count: int) -> list[Outcome]:
    """Refine the next ``count`` screened sequences not refined yet (for the policy)."""
    outcomes = state.outcomes
    # A sequence refined only from the warm start is still one the search would refine.
    refined = {o.task.label for o in _searched([o for o in outcomes if o.task.stage == "refine"])}
    pool = [o for o in outcomes if o.task.stage != "refine" and o.task.label not in refined]
    finalists = best_distinct(pool, count)
    if not finalists:
        return []
    build = task_builder(state, "refine")
    return run_tasks(
        [refine_task(o, build) for o in finalists], state.options.workers, state.deadline
    )


def _no_answer(state: SearchState, candidates) -> OcpResult:
    outcomes, refined = state.outcomes, state.refined
    best = min(refined or outcomes, key=lambda o: (-o.result.objective, o.task.label))
    converged = [o for o in outcomes if o.ok]
    if not converged and all(o.status in INFEASIBLE for o in outcomes):
        status, why = Status.INFEASIBLE, "every candidate: IPOPT infeasible"
    elif any(o.ok for o in refined):
        status = Status.VERIFICATION_FAILED
        why = "no converged candidate passed the exact re-simulation: " + "; ".join(
            f"{c.sequence} {c.reason}" for c in candidates if c.status == "rejected"
        )
    else:
        status, why = Status.NOT_CONVERGED, f"no candidate converged ({best.status})"
    return best.result.replace(status=status, message=why)


def _keep_warm_start(state: SearchState, result: OcpResult, stages) -> OcpResult:
    """A warm start this problem relaxes is feasible here: never report less than it."""
    problem, warm_start = state.problem, state.warm_start
    if (
        state.options.keep_best_of_warm_start
        and warm_start is not None
        and warm_start.converged
        and problem.relaxes(warm_start.problem)
        and (not result.converged or warm_start.objective > result.objective + 1e-9)
    ):
        stages.append(
            StageStats(
                "kept warm start (relaxed solve found less)", 0, 0.0, "kept", warm_start.objective
            )
        )
        return warm_start.replace(problem=problem, origin="kept_warm_start")
    return result


def smoothed_polish(
    problem: RotorProblem,
    exact_result: OcpResult,
    options,
    stages: list[StageStats],
    fixed_control: tuple[float, float] | None = None,
) -> OcpResult:
    """The smoothed (arctan, eta) optimum on the exact optimum's mode-adapted mesh: its
    solved phases (split ones too), intervals and durations (fixed, so the switch times
    are mesh nodes), from the exact solution with the creeping stick velocity."""
    import dataclasses

    raw = exact_result.raw
    result = solve_sequence(
        problem,
        raw.get("modes", exact_result.modes),
        mesh=list(raw["counts"]),
        start=exact_result,
        options=dataclasses.replace(options, verify=False),
        formulation=Formulation.SMOOTHED,
        fixed_durations=True,
        fixed_control=fixed_control,
        figures=False,
        name=f"smoothed eta={problem.eta:g} on mode-adapted mesh",
    )
    if not result.converged:
        result = result.replace(
            message=f"{result.message} (smoothed solve; last iterate, not a result)"
        )
    stages.extend(result.stages)
    return result.replace(verification=exact_result.verification)
