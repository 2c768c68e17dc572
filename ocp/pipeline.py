"""The solve of the rotor OCP as one list of stages, each a named function of one state.

``PIPELINE`` lists the stages once, in the order ``run`` executes them:

==========================  ====================================================
``bounds``                  the mean speed within ``w_max`` (else ``infeasible``)
``rotor feasibility``       a periodic rotor profile meets N, w, u
                            (``ocp.baselines``; else ``infeasible``), and the
                            constant-speed reference
``warm start``              with a warm start: its sequence solved coarse,
                            refined and aligned from it; verified, the answer
                            (the stages up to ``align`` then do nothing)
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
                            constant-speed figures and the energy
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
    """A warm start's sequence solved from it first, the way the search solves its best
    candidate: on the coarse mesh, refined on the full mesh (intervals in proportion to
    the coarse durations), its switch times aligned (``ocp.align``), each solve an
    ``ocp.sequence.solve_sequence`` call. The coarse step puts the refinement on the mesh
    the search would give that optimum, so a verified answer is the search's own optimum
    of that sequence; it is then the answer and no candidate is searched. When the
    refinement fails to converge or to verify, the search runs as without it (the warm
    start is one of the refined candidates)."""
    from ocp.align import ALIGN_RETRIES, align_task, retry_task
    from ocp.verify import verify

    options, warm_start = state.options, state.warm_start
    if not (
        options.warm_first
        and options.verify
        and warm_start is not None
        and warm_start.converged
        and warm_start.tau.size
        and warm_start.formulation == Formulation.EXACT.value
    ):
        return
    problem, code = state.problem, code_of(warm_start.modes)
    step(f"ocp: solving {code} from the warm start")
    screen_build = task_builder(state, "screen")
    coarse_tasks = [
        screen_build(
            oriented(code, problem, trajectory_of(warm_start)),
            canonical(code),
            "warm start",
            trajectory_of(warm_start),
            tuple(float(h) for h in warm_start.durations),
        )
    ]
    # The named start the warm start's optimum came from: the coarse optimum it leads
    # to here is the one the search would refine, when it is the better of the two.
    origin = _origin_start(warm_start)
    if origin is not None:
        named = dict((label, traj) for label, traj, _ in _named_starts(state, origin))
        if origin in named:
            traj = named[origin]
            coarse_tasks.append(
                screen_build(oriented(code, problem, traj), canonical(code), origin, traj, None)
            )
    # In this process: a worker pool's fork costs more than two coarse solves share.
    tried = run_tasks(coarse_tasks, 1, state.deadline)
    coarse = min(tried, key=lambda o: _coarse_rank(o))
    outcomes = [*tried]
    if coarse.seeds:
        outcomes += run_tasks(
            [refine_task(coarse, task_builder(state, "refine"))], 1, state.deadline
        )
    refined = outcomes[-1] if len(outcomes) > len(tried) else coarse
    verification = verify(refined.result, periods=options.verify_periods) if refined.ok else None
    best = (refined, verification) if verification is not None and verification.passed else None
    if best is not None and options.align_switches:
        task = align_task(refined.result, refined.task.sequence, task_builder(state, "align"))
        if task is not None:
            [aligned] = run_tasks([task], 1, state.deadline)
            outcomes.append(aligned)
            for attempt, settings in enumerate(ALIGN_RETRIES, start=1):
                if aligned.ok:
                    break  # as the align stage: a failed solve retried more interior
                [aligned] = run_tasks([retry_task(task, settings, attempt)], 1, state.deadline)
                outcomes.append(aligned)
            if aligned.ok:
                checked = verify(aligned.result, periods=options.verify_periods)
                if checked.passed and checked.Xp_from_rest > verification.Xp_from_rest:
                    best = (aligned, checked)
    state.stages.extend(o.stage for o in outcomes)
    for outcome in outcomes:
        chosen = best is not None and outcome is best[0]
        status = "accepted" if chosen else ("converged" if outcome.ok else "not_converged")
        reason = "verified" if chosen else outcome.result.message
        v = best[1] if chosen else None
        if best is not None and not chosen and outcome is refined:
            status, reason, v = "verified", "passed; switch times aligned", verification
        state.extra.append(
            outcome.candidate(
                status,
                reason,
                v.Xp_from_rest if v else math.nan,
                v.floquet_multiplier if v else math.nan,
            )
        )
    if best is not None:
        outcome, checked = best
        state.answer = outcome.result.replace(verification=checked)
        state.warm_answer = True


def _origin_start(result: OcpResult) -> str | None:
    """The named screening start (constant speed, pumped, pumped twice) of the refined
    candidate a search's answer descends from; ``None`` when it came from another
    optimum (grow, a warm start) or is not recorded."""
    from ocp.sequence import STARTS

    for candidate in result.candidates:
        if candidate.status == "accepted" or candidate.reason == "passed; switch times aligned":
            name = candidate.start.removeprefix("refine: ").removesuffix(", refined")
            if candidate.start.startswith("refine: ") and name in STARTS:
                return name
    return None


def _named_starts(state: SearchState, name: str):
    if name == "constant speed":
        return [("constant speed", state.reference.trajectory, 0)]
    return screen_starts(state.problem, state.reference.trajectory, True)


def _coarse_rank(outcome: Outcome) -> tuple:
    value = outcome.result.objective if outcome.seeds else -math.inf
    return (-value, outcome.task.start)


def screen(state: SearchState) -> None:
    if state.warm_answer:
        return
    problem, options = state.problem, state.options
    sequences = options.sequences
    build = task_builder(state, "screen")
    starts = screen_starts(problem, state.reference.trajectory, options.pumped_start)
    at_rest = all(strokes for _, _, strokes in starts)
    tasks = [
        build(oriented(code, problem, traj), code, label, traj, None)
        for code in sequences
        for label, traj, strokes in starts
        if start_fits(code, strokes, at_rest)
    ]
    # The constant-speed start first; a sequence it brought to a coarse optimum (IPOPT
    # converged: a KKT point that ranks the sequence) is not screened again from a
    # pumped start, which serves the sequences the constant speed leaves far from their
    # basin (stopped at the iteration limit, or failed).
    first = [t for t in tasks if t.start == "constant speed" or at_rest]
    step(f"ocp: screening {len(first)} candidates ({len(sequences)} mode sequences)")
    state.outcomes += run_tasks(first, options.workers, state.deadline)
    settled = {o.task.label for o in state.outcomes if o.ok}
    again = [t for t in tasks if not (t.start == "constant speed" or at_rest)]
    again = [t for t in again if t.label not in settled]
    if again:
        step(f"ocp: screening {len(again)} of them from a pumped start")
        state.outcomes += run_tasks(again, options.workers, state.deadline)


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
    """The refined candidates re-simulated; while none passes, the next screened
    sequences are refined and checked (``ocp.policy.EXTRA_FINALISTS`` at most)."""
    from ocp.policy import choose_answer, verify_outcomes

    if state.warm_answer:
        return
    options = state.options
    verify_outcomes(state.refined, options, state.verifications, state.extra)
    tried = 0
    limit = state.settings.policy.extra_finalists
    while (
        options.verify
        and tried < limit
        and choose_answer(state.refined, state.verifications, options.verify)[0] is None
    ):
        batch = min(options.workers, limit - tried)
        extra = more_finalists(state, batch)
        if not extra:
            break
        tried += len(extra)
        state.outcomes.extend(extra)
        verify_outcomes(extra, options, state.verifications, state.extra)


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
    state.answer, state.extra = align_candidates(
        options,
        answer,
        state.refined,
        state.extra,
        state.deadline,
        task_builder(state, "align"),
        state.started,
    )


def report(state: SearchState) -> None:
    """The result: the answer, or a status saying why there is none; then the figures."""
    problem, options, outcomes = state.problem, state.options, state.outcomes
    stages = [*state.stages, *(o.stage for o in outcomes)]
    stages.extend(c for c in state.extra if isinstance(c, StageStats))
    candidates = tuple(c for c in state.extra if isinstance(c, Candidate))
    result = state.answer if state.answer is not None else _no_answer(state, candidates)
    result = _keep_warm_start(state, result, stages)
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
    refined = {o.task.label for o in outcomes if o.task.stage == "refine"}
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
