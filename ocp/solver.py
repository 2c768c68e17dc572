"""Solving the optimal rotor-speed problem: options, the search, and the answer.

``solve(problem, options)`` returns a new ``OcpResult`` (never edits one):

1. bounds and **rotor feasibility** first (``ocp.baselines``): ``N``, ``w`` and ``u``
   depend on the rotor alone, so the OCP is feasible iff a periodic rotor profile
   meets them; otherwise ``infeasible`` with the reason;
2. the **candidate search** (``ocp.search``): every cyclic mode sequence up to five
   phases from several starts on a coarse mesh, phases grown from the best, the best
   few refined on the full mesh, the best verified ones with their switch times
   aligned;
3. the **verification policy** (``ocp.policy``): the answer is the best refined
   candidate that the exact re-simulation confirms (reproduced, reached from rest,
   stable, certificates pass); every other candidate is listed with its reason;
4. the **upper bound** (``ocp.bound``, closed form) and the gap of the answer to it.

Determinism: IPOPT stops on iteration counts and tolerances only (no wall-clock
stopping rule); the optional ``time_limit_s`` aborts the whole solve with status
``time_limit`` and no result, never changes which iterate is reported.

``Formulation.SMOOTHED`` (the paper's arctan law at ``eta``) is solved on the exact
optimum's mode-adapted mesh (durations fixed, the switch times are mesh nodes) from the
exact solution with the stick velocity replaced by the creeping velocity.
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from capsule.parameters import ParameterError
from capsule.progress import step
from derivation.numeric import numpy_functions
from ocp.align import ALIGN_MAX_ITER, ALIGN_WARM_START, align_candidates, align_task
from ocp.baselines import (  # noqa: F401  (re-exported: the public names of ocp.solver)
    COARSE_FEASIBILITY_MESH,
    ConstantSpeedSteadyState,
    best_constant_speed,
    constant_speed_reference,
    constant_speed_steady_state,
    decide_rotor_feasibility,
    rotor_feasibility,
)
from ocp.guesses import (
    Trajectory,
    contact_segments,
    durations_for,
    trajectory_of,
)
from ocp.problem import Formulation, Mode, RotorProblem, as_problem
from ocp.result import Candidate, OcpResult, StageStats, Status
from ocp.search import (
    COARSE_STAGES,
    INFEASIBLE,
    Outcome,
    StartedTask,
    Task,
    TimeLimitReached,
    best_distinct,
    canonical,
    code_of,
    cyclic_sequences,
    grown_tasks,
    oriented,
    refine_task,
    run_tasks,
    screen_starts,
    second_start,
    shared_workers,
    solve_to_result,
    start_fits,
    start_task,
)
from ocp.transcription import Transcription, split_intervals

if TYPE_CHECKING:
    from capsule.model import Model
    from capsule.parameters import Parameters

MAX_INTERVALS = 1000  # above: allow_large_mesh (memory and time grow fast with the mesh)
SCREEN_CHECKS = 3  # N checks per interval on the coarse mesh (the full mesh has more)
WALL_CLOCK_IPOPT_OPTIONS = ("max_wall_time", "max_cpu_time")
# The coarse stages only rank sequences and seed the refinement: a looser tolerance
# (the refined solve converges to ``CANDIDATE_TOL``) saves the endgame iterations.
SCREEN_TOL = 1e-6
SCREEN_ACCEPTABLE_TOL = 1e-4
# The refined and aligned candidates are ranked against each other and re-simulated
# (verification to 0.5 %); the answer's last solve, the polish (``ocp.polish``), converges
# to ``tol``. At this optimality tolerance their Xp moves by a few 1e-6 of itself and the
# endgame iterations (a quarter of those solves' on the basic problem) are saved; the
# constraints are still met to CANDIDATE_CONSTRAINT_TOL, 10 times inside the
# certificate's periodicity bound (a tighter one changes IPOPT's path, not only its end).
CANDIDATE_TOL = 1e-6
CANDIDATE_CONSTRAINT_TOL = 1e-7
EXPANDED_STAGES = set(COARSE_STAGES)  # small NLPs, solved with CasADi's SX expansion


def _integer(name: str, value, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if not (isinstance(value, float) and value.is_integer()):
            allowed = f"[{low}, {high}]" if high is not None else f">= {low}"
            raise ParameterError(f"{name} must be an integer {allowed}, got {value!r}")
    value = int(value)
    if value < low or (high is not None and value > high):
        allowed = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise ParameterError(f"{name} must be an integer {allowed}, got {value}")
    return value


def _positive(name: str, value, high: float | None = None) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not (math.isfinite(number) and number > 0.0 and (high is None or number < high)):
        allowed = f"0 < {name} < {high:g}" if high is not None else f"{name} > 0 (finite)"
        raise ParameterError(f"{name} must satisfy {allowed}, got {value!r}")
    return number


@dataclass(frozen=True)
class SolverOptions:
    """How to solve (not what): transcription, search and verification settings.

    Attributes:
        formulation: ``exact`` (multi-phase stick/slip) or ``smoothed`` (arctan, eta).
        degree: Radau collocation degree (2..9).
        intervals: collocation intervals of the full mesh, 8..``MAX_INTERVALS``
            (more with ``allow_large_mesh``), split over the phases in proportion to
            their durations (at least 4 per phase).
        mode_sequences: sequences searched (codes such as ``"+0-0"`` or tuples of
            modes); ``None``: every cyclic sequence of up to ``max_phases`` phases.
        max_phases: longest sequence of the default search (2..6).
        screen_intervals: intervals of the coarse screening mesh (capped at ``intervals``).
        screen_max_iter: IPOPT iteration limit of a screening or grow solve (one
            stopped there at a feasible point still ranks its sequence).
        pumped_start: screen the sequences of four or more phases from the pumped
            rotor program with as many oscillations as forward phases too (every
            sequence when the box rests at constant speed; ``ocp.search.start_fits``).
        grow: best screened sequences a phase is inserted into, between two phases
            or inside one (``ocp.search.grown_tasks``; 0: no grow step).
        refine: best distinct sequences re-solved on the full mesh (at least 1), the
            first one stopped at ``screen_max_iter`` on the coarse mesh from its next
            start too (``ocp.search.second_start``); when none of them passes
            verification, the next ones are tried (``ocp.policy.EXTRA_FINALISTS`` more
            at most).
        workers: processes for the candidates (1: in this process).
        align_switches: re-solve the best verified candidates (``ALIGNED_CANDIDATES``,
            side by side) with their largest control jumps on free phase boundaries
            (``ocp.search.align_task``); an aligned optimum is reported when it
            verifies and reaches more from rest.
        polish_control: re-solve the verified answer with a small penalty on the
            control's variation (``ocp.polish``): it replaces the answer when it
            converges, verifies and keeps Xp within ``ocp.polish.MAX_RELATIVE_LOSS``.
        max_iter, tol: IPOPT iteration limit and tolerance of the full-mesh solves (the
            refine and align solves stop at ``CANDIDATE_TOL`` if ``tol`` is smaller;
            the polish of the answer and the fixed-rotor solves use ``tol``).
        time_limit_s: optional wall-clock limit of the whole solve; when it runs out
            the solve stops with status ``time_limit`` and no result (it never picks
            which iterate is reported). ``None``: no limit.
        verify: re-simulate the refined candidates exactly (without it no candidate
            is confirmed, so the figures of merit stay null).
        verify_periods: periods simulated from rest at most, to reach the orbit.
        keep_best_of_warm_start: never report worse than a warm start this problem relaxes.
        allow_large_mesh: accept ``intervals`` above ``MAX_INTERVALS``.
        ipopt_options: extra IPOPT options (no wall-clock limits: those would make the
            result depend on the machine's load).
    """

    formulation: Formulation = Formulation.EXACT
    degree: int = 3
    intervals: int = 200
    mode_sequences: tuple | None = None
    max_phases: int = 5
    screen_intervals: int = 24
    screen_max_iter: int = 60
    pumped_start: bool = True
    grow: int = 2
    refine: int = 3
    workers: int = 2
    align_switches: bool = True
    polish_control: bool = True
    max_iter: int = 1000
    tol: float = 1e-9
    time_limit_s: float | None = None
    verify: bool = True
    verify_periods: int = 400
    keep_best_of_warm_start: bool = True
    allow_large_mesh: bool = False
    ipopt_options: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        try:
            set_("formulation", Formulation(self.formulation))
        except ValueError:
            raise ParameterError(
                f"formulation must be 'exact' or 'smoothed', got {self.formulation!r}"
            ) from None
        set_("degree", _integer("degree", self.degree, 2, 9))
        high = None if self.allow_large_mesh else MAX_INTERVALS
        set_("intervals", _integer("intervals", self.intervals, 8, high))
        set_("max_phases", _integer("max_phases", self.max_phases, 2, 6))
        set_("screen_intervals", _integer("screen_intervals", self.screen_intervals, 8, high))
        set_("screen_max_iter", _integer("screen_max_iter", self.screen_max_iter, 1))
        set_("grow", _integer("grow", self.grow, 0))
        set_("refine", _integer("refine", self.refine, 1))
        set_("workers", _integer("workers", self.workers, 1, 64))
        set_("max_iter", _integer("max_iter", self.max_iter, 1))
        set_("tol", _positive("tol", self.tol, high=1.0))
        if self.time_limit_s is not None:
            set_("time_limit_s", _positive("time_limit_s", self.time_limit_s))
        set_("verify_periods", _integer("verify_periods", self.verify_periods, 2))
        for key in self.ipopt_options:
            if str(key).removeprefix("ipopt.") in WALL_CLOCK_IPOPT_OPTIONS:
                raise ParameterError(
                    f"ipopt_options may not set {key!r}: a wall-clock stopping rule makes "
                    "the result depend on the machine's load (use time_limit_s)"
                )
        if self.mode_sequences is not None:
            set_("mode_sequences", tuple(_sequence_code(s) for s in self.mode_sequences))
            if not self.mode_sequences:
                raise ParameterError("mode_sequences must list at least one sequence")

    @property
    def sequences(self) -> tuple[str, ...]:
        """Canonical codes searched (``+`` forward, ``0`` stick, ``-`` backward)."""
        if self.mode_sequences is None:
            return cyclic_sequences(self.max_phases)
        return tuple(dict.fromkeys(canonical(s) for s in self.mode_sequences))

    def ipopt(self, max_iter: int | None = None) -> dict:
        opts = {
            "ipopt.max_iter": int(self.max_iter if max_iter is None else max_iter),
            "ipopt.tol": float(self.tol),
        }
        opts.update(self.ipopt_options)
        return opts


def _sequence_code(sequence) -> str:
    from ocp.problem import parse_mode_sequence

    modes = parse_mode_sequence(sequence)
    return code_of(modes)


# A first look: a coarse full mesh, the whole search (all sequences) on fewer starts, and
# no align stage (it triples the time of a first look; on the basic problem the answer is
# then about 1% below the aligned one).
QUICK = SolverOptions(intervals=60, screen_intervals=20, grow=1, refine=1, align_switches=False)


def _failed(problem: RotorProblem, status: Status, message: str, stages=()) -> OcpResult:
    return OcpResult(problem, status, message, math.nan, math.nan, problem.T, stages=list(stages))


def solve(
    problem: RotorProblem | Parameters | Model,
    options: SolverOptions | None = None,
    *,
    warm_start: OcpResult | None = None,
    **changes: Any,
) -> OcpResult:
    """Maximise Xp (or Xp / T) over periodic rotor profiles; a new result every call.

    ``problem``: a ``RotorProblem``, or a ``capsule.Parameters`` or ``Model`` for its
    physics (``RotorProblem.from_parameters``); ``changes`` sets problem fields on top,
    e.g. ``solve(Parameters(mu=0.3), QUICK, w_max=2.0, u_max=3.0)``.

    Never raises for solver failures (they are statuses); raises ``KeyboardInterrupt``
    on Ctrl-C. Every result carries the closed-form upper bound of ``ocp.bound`` (a
    relaxation, valid whatever the mode sequence) and, when converged, the gap to it.
    """
    from ocp.bound import upper_bound

    problem = as_problem(problem, **changes)

    result = _solve(problem, options, warm_start)
    return result.replace(upper_bound=upper_bound(problem))


def _solve(
    problem: RotorProblem, options: SolverOptions | None, warm_start: OcpResult | None
) -> OcpResult:
    options = options or SolverOptions()
    started = time.perf_counter()
    deadline = None if options.time_limit_s is None else started + options.time_limit_s
    stages: list[StageStats] = []
    if not problem.free_period and problem.omega > problem.w_max:
        return _failed(
            problem,
            Status.INFEASIBLE,
            f"omega = {problem.omega} above w_max {problem.w_max}: w <= w_max bounds the mean",
        )
    feasible, message, feasibility_stages = decide_rotor_feasibility(
        problem, options.intervals, options.degree
    )
    stages.extend(feasibility_stages)
    const_ref = constant_speed_steady_state(problem)
    if not feasible:
        return _failed(
            problem,
            Status.INFEASIBLE,
            f"locally infeasible (IPOPT: {message}): no periodic rotor profile found "
            f"meeting N >= {problem.normal_reaction_margin}, w <= {problem.w_max}, "
            f"|u| <= {problem.u_max}",
            stages,
        ).with_constant_speed(const_ref)
    try:
        with shared_workers(options.workers):
            outcomes, answer, candidates, refined = _search_and_choose(
                problem, options, const_ref, warm_start, deadline
            )
    except TimeLimitReached:
        return _failed(
            problem,
            Status.TIME_LIMIT,
            f"wall-clock limit time_limit_s = {options.time_limit_s:g} s reached: no result",
            stages,
        ).with_constant_speed(const_ref)
    if answer is not None and options.polish_control and answer.verified:
        from ocp.polish import polish_answer

        answer, candidates = polish_answer(answer, options, candidates)
    stages.extend(o.stage for o in outcomes)
    stages.extend(c for c in candidates if isinstance(c, StageStats))
    candidate_list = tuple(c for c in candidates if isinstance(c, Candidate))
    if answer is None:
        best = min(refined or outcomes, key=lambda o: (-o.result.objective, o.task.label))
        converged = [o for o in outcomes if o.ok]
        if not converged and all(o.status in INFEASIBLE for o in outcomes):
            status, why = Status.INFEASIBLE, "every candidate: IPOPT infeasible"
        elif any(o.ok for o in refined):
            status = Status.VERIFICATION_FAILED
            why = "no converged candidate passed the exact re-simulation: " + "; ".join(
                f"{c.sequence} {c.reason}" for c in candidate_list if c.status == "rejected"
            )
        else:
            status, why = Status.NOT_CONVERGED, f"no candidate converged ({best.status})"
        result = best.result.replace(status=status, message=why)
    else:
        result = answer
    result = _keep_warm_start(problem, options, warm_start, result, stages)
    if options.formulation is Formulation.SMOOTHED and result.converged:
        result = _smoothed_polish(problem, result, options, stages)
        if options.verify and result.converged:
            from ocp.verify import verify

            verification = verify(result, periods=options.verify_periods)
            result = result.replace(verification=verification)
            if not verification.passed:
                result = result.replace(
                    status=Status.VERIFICATION_FAILED,
                    message=f"smoothed optimum: {verification.message}",
                )
    result = result.replace(stages=list(stages), candidates=candidate_list)
    result = result.with_constant_speed(const_ref)
    if problem.free_period:
        speed, vp = best_constant_speed(problem)
        result = result.replace(best_constant_speed=speed, Vp_best_constant_speed=vp)
    if result.converged:
        from ocp.energy import optimum_energy

        result = result.replace(energy=optimum_energy(result))
    return result


def _search_and_choose(problem, options, const_ref, warm_start, deadline):
    """The search, the verification policy and the align stage (on shared workers)."""
    from ocp.policy import choose

    started: dict[tuple[str, str], StartedTask] = {}
    build_align = _align_builder(problem, options)

    def align_ahead(index: int, outcome: Outcome) -> None:
        # The best screened sequence's refined optimum is most often the answer: its
        # align solve starts on the worker that the last refinements leave idle, and is
        # used if the policy chooses it (otherwise it is dropped and nothing changes).
        if index != 0 or not (options.align_switches and options.verify and outcome.ok):
            return
        from ocp.verify import verify

        if not verify(outcome.result, periods=options.verify_periods).passed:
            return
        task = align_task(outcome.result, outcome.task.sequence, build_align)
        if task is not None and (job := start_task(task, options.workers)) is not None:
            started[(outcome.task.label, outcome.task.start)] = job

    outcomes = _search(problem, options, const_ref.trajectory, warm_start, deadline, align_ahead)
    answer, candidates = choose(outcomes, options, deadline, more_finalists)
    refined = [o for o in outcomes if o.task.stage == "refine"]
    if answer is not None and options.align_switches and answer.verified:
        answer, candidates = align_candidates(
            options, answer, refined, candidates, deadline, build_align, started
        )
    return outcomes, answer, candidates, refined


def _align_builder(problem: RotorProblem, options: SolverOptions):
    limit = min(options.max_iter, ALIGN_MAX_ITER)
    return _task_builder(problem, options, "align", options.intervals, None, limit)


def _task_builder(
    problem: RotorProblem,
    options: SolverOptions,
    stage: str,
    intervals: int,
    checks: int | None,
    max_iter: int,
):
    """``build(sequence, label, start, trajectory, durations) -> Task`` for one stage."""
    ipopt = options.ipopt(max_iter)
    if stage == "align":
        ipopt.update(ALIGN_WARM_START)
    if stage in ("refine", "align"):
        ipopt["ipopt.tol"] = max(float(options.tol), CANDIDATE_TOL)
        ipopt.setdefault("ipopt.constr_viol_tol", CANDIDATE_CONSTRAINT_TOL)
    if stage in COARSE_STAGES:
        ipopt["ipopt.tol"] = max(float(options.tol), SCREEN_TOL)
        ipopt["ipopt.acceptable_tol"] = max(float(options.tol), SCREEN_ACCEPTABLE_TOL)
    if stage in EXPANDED_STAGES:
        # Small NLPs: CasADi's SX expansion doubles the build and makes each IPOPT
        # iteration cheaper; over the basic search's coarse NLPs the two about cancel
        # (benchmarks/bench_ocp.py prints the time per iteration, build included, both ways).
        ipopt["expand"] = True
    settings = tuple(sorted(ipopt.items()))

    def build(sequence, label, start, trajectory, durations):
        return Task(
            problem, sequence, label, start, trajectory, durations, intervals,
            options.degree, checks, settings, stage,
        )  # fmt: skip

    return build


def _search(
    problem: RotorProblem,
    options: SolverOptions,
    constant: Trajectory,
    warm_start: OcpResult | None,
    deadline: float | None,
    on_refined: Callable[[int, Outcome], None] | None = None,
) -> list[Outcome]:
    """Screen, grow and refine (``ocp.search``); all outcomes, in a deterministic order.

    ``on_refined(index, outcome)``: called with each refined outcome, best screened first,
    while the later refinements still run (not with the refined second start,
    ``ocp.search.second_start``, which comes last).
    """
    sequences = options.sequences
    screen_n = min(options.screen_intervals, options.intervals)

    screen = _task_builder(
        problem, options, "screen", screen_n, SCREEN_CHECKS, options.screen_max_iter
    )
    grow = _task_builder(problem, options, "grow", screen_n, SCREEN_CHECKS, options.screen_max_iter)
    refine = _task_builder(problem, options, "refine", options.intervals, None, options.max_iter)
    starts = screen_starts(problem, constant, options.pumped_start)
    at_rest = all(strokes for _, _, strokes in starts)
    tasks = [
        screen(oriented(code, problem, traj), code, label, traj, None)
        for code in sequences
        for label, traj, strokes in starts
        if start_fits(code, strokes, at_rest)
    ]
    step(f"ocp: screening {len(tasks)} candidates ({len(sequences)} mode sequences)")
    outcomes = run_tasks(tasks, options.workers, deadline)
    if options.grow:
        grown = [
            task
            for outcome in best_distinct(outcomes, options.grow)
            for task in grown_tasks(outcome, sequences, grow)
        ]
        step(f"ocp: {len(grown)} candidates with a phase inserted")
        outcomes += run_tasks(grown, options.workers, deadline)
    finalists = best_distinct(outcomes, options.refine)
    refine_tasks = [refine_task(o, refine) for o in finalists]
    second = second_start(outcomes, finalists)
    second_task = refine_task(second, refine) if second is not None else None
    if warm_start is not None and warm_start.converged and warm_start.tau.size:
        code = code_of(warm_start.modes)
        refine_tasks.append(
            refine(
                code,
                canonical(code),
                "warm start",
                trajectory_of(warm_start),
                tuple(float(h) for h in warm_start.durations),
            )
        )
    refinements = len(refine_tasks) + (second_task is not None)
    step(f"ocp: refining {refinements} candidates on {options.intervals} intervals")
    second_job: StartedTask | None = None

    def refined(index: int, outcome: Outcome) -> None:
        nonlocal second_job
        if on_refined is not None:
            on_refined(index, outcome)
        # The second start is queued behind what the first refinement starts ahead (the
        # answer's align solve, most often), so that it runs on the worker the other
        # refinements leave idle instead of delaying that solve.
        if index == 0 and second_task is not None:
            second_job = start_task(second_task, options.workers)

    outcomes += run_tasks(refine_tasks, options.workers, deadline, refined)
    if second_task is not None:
        outcomes += (
            [second_job.get(deadline)]
            if second_job is not None
            else run_tasks([second_task], options.workers, deadline)
        )
    return outcomes


def more_finalists(
    outcomes: list[Outcome], options: SolverOptions, deadline: float | None, count: int
) -> list[Outcome]:
    """Refine the next ``count`` screened sequences not refined yet (for the policy)."""
    refined = {o.task.label for o in outcomes if o.task.stage == "refine"}
    pool = [o for o in outcomes if o.task.stage != "refine" and o.task.label not in refined]
    finalists = best_distinct(pool, count)
    if not finalists:
        return []
    problem = finalists[0].result.problem
    build = _task_builder(problem, options, "refine", options.intervals, None, options.max_iter)
    return run_tasks([refine_task(o, build) for o in finalists], options.workers, deadline)


def _keep_warm_start(problem, options, warm_start, result, stages) -> OcpResult:
    """A warm start this problem relaxes is feasible here: never report less than it."""
    if (
        options.keep_best_of_warm_start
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


def _smoothed_polish(
    problem: RotorProblem,
    exact_result: OcpResult,
    options: SolverOptions,
    stages: list[StageStats],
    fixed_control: tuple[float, float] | None = None,
) -> OcpResult:
    """The smoothed (arctan, eta) optimum on the exact optimum's mode-adapted mesh."""
    raw = exact_result.raw
    counts = raw["counts"]
    # The solved phase structure (split phases of the align stage included).
    solved_durations = raw.get("durations", exact_result.durations)
    transcription = Transcription(
        problem,
        raw.get("modes", exact_result.modes),
        counts,
        options.degree,
        Formulation.SMOOTHED,
        fixed_durations=solved_durations,
        fixed_control=fixed_control,
        ipopt_options=options.ipopt(),
    )
    traj = trajectory_of(exact_result)
    guess = traj.guess(solved_durations)
    forces = numpy_functions()["forces"]
    exact_V, control = guess.V, guess.u

    def creeping_V(t):
        # Where the exact solution sticks, the smoothed law creeps at the velocity that
        # balances the force, FX = (2/pi) bound arctan(eta V) with the law's static bound
        # (mu N for Coulomb friction): a far better start for
        # Newton than V = 0, where arctan(eta V) is steepest.
        t = np.asarray(t, float)
        v = exact_V(t)
        fx, normal = forces(guess.alpha(t), guess.w(t), control(t), problem.beta)
        hold = problem.model.static_bound(normal)
        ratio = np.clip(fx / np.maximum(hold, 1e-12), -0.999, 0.999)
        creep = np.tan(0.5 * np.pi * ratio) / problem.eta
        return np.where(np.abs(v) < 1e-9, creep, v)

    guess.V = creeping_V
    result, stage, _, _ = solve_to_result(
        problem,
        transcription,
        guess,
        f"smoothed eta={problem.eta:g}",
        failed_note=" (smoothed solve; last iterate, not a result)",
    )
    stage.name = f"smoothed eta={problem.eta:g} on mode-adapted mesh"
    stages.append(stage)
    return result.replace(verification=exact_result.verification)


def solve_fixed_rotor(
    problem: RotorProblem,
    omega: float | None = None,
    options: SolverOptions | None = None,
) -> OcpResult:
    """The OCP with the control fixed, ``u = 0`` and ``w = omega`` (default ``problem.omega``).

    A periodic boundary-value problem for the box (switch times free): its Xp must be
    the constant-speed steady state of the simulator. ``problem.omega`` is set to
    ``omega`` so that one revolution takes the period.
    """
    options = options or SolverOptions()
    omega = problem.omega if omega is None else float(omega)
    problem = problem.replace(omega=omega, period=None, free_period=False)
    const_ref = constant_speed_steady_state(problem)
    reference = const_ref.trajectory
    segments = contact_segments(reference.tau, reference.V)
    sequence = tuple(m for m, _, _ in segments)
    if len(sequence) > 1 and sequence[0] is sequence[-1]:
        sequence = sequence[:-1]
    durations, shift = durations_for(sequence, segments, problem.T)
    if problem.alpha0 is not None:
        shift = 0.0
    counts = split_intervals(durations, options.intervals)
    transcription = Transcription(
        problem,
        sequence,
        counts,
        options.degree,
        Formulation.EXACT,
        fixed_control=(0.0, omega),
        ipopt_options=options.ipopt(),
    )
    guess = reference.shifted(shift).guess(durations)
    result, stage, _, _ = solve_to_result(
        problem, transcription, guess, "fixed rotor " + "-".join(m.value for m in sequence)
    )
    stages = [stage]
    if options.formulation is Formulation.SMOOTHED and result.converged:
        result = _smoothed_polish(problem, result, options, stages, fixed_control=(0.0, omega))
    return result.replace(stages=stages).with_constant_speed(const_ref)


__all__ = [
    "MAX_INTERVALS",
    "QUICK",
    "Mode",
    "SolverOptions",
    "best_constant_speed",
    "constant_speed_reference",
    "constant_speed_steady_state",
    "solve",
    "solve_fixed_rotor",
]
