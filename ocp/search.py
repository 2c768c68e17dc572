"""The candidate search of the rotor OCP: mode sequences x starts, screened, grown, refined.

A phase of the multi-phase transcription can shrink to zero duration but never appear,
and each NLP is solved to a local optimum: the answer depends on the mode sequence and
on the start. The search therefore runs many small NLPs and keeps the best:

1. **screen**: every cyclic mode sequence of up to ``max_phases`` phases (``+`` forward
   slip, ``0`` stick, ``-`` backward slip; 15 sequences for five phases, rotations
   identified) from the constant-speed steady state (aligned at its matching segment)
   and, for sequences of four or more phases that it leaves unconverged, from a
   "pumped" rotor program (the speed
   oscillating about its mean once per revolution for one forward phase, twice for
   two; the only start, for every sequence, where the constant speed leaves the box at
   rest), on a
   coarse mesh (``screen_intervals``, few ``N`` checks per interval: a fraction of the
   cost of the full mesh; a solve stopped by its iteration limit at a feasible point
   still ranks its sequence, ``Outcome.seeds``);
2. **grow**: from the best screened optima (``grow`` distinct sequences), every
   sequence with one more phase, started from that optimum with the new phase short
   (a phase that can appear only this way: continuation from a neighbouring solution),
   and every sequence with a slip inside one of its stick phases (two more phases: the
   stick phase cut in three equal parts, the middle one a slip; a second stroke that
   collapses on the coarse mesh from every screening start and from a short inserted
   phase);
3. **refine**: the best ``refine`` distinct sequences on the full mesh
   (``intervals``, warm-started from their coarse optimum, intervals in proportion to
   the coarse phase durations), and the first of them whose coarse solve stopped at
   its iteration limit from its next start too (``second_start``: such an iterate
   does not rank its sequence's starts); their verification decides the answer
   (``ocp.policy``);
4. **align** (``ocp.align``, run by ``ocp.pipeline`` on the best verified candidate): a candidate's largest control switches and its boundary arcs (``N``
   at the margin) become phase boundaries of their own (same mode, free durations
   within a trust region, the arcs' intervals halved), removing the first-order mesh
   loss of a switch between knots; started from the candidate itself (same intervals
   and control). The aligned optimum is reported when it verifies and reaches more
   from rest.

Each candidate is one ``ocp.sequence.solve_sequence`` call (``run_task``).
Candidates run on ``workers`` processes (fork); the result never depends on the
schedule: every candidate is an independent deterministic solve, and lists are sorted
by (value, sequence, start) with exact ties broken by name.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import signal
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from capsule.modes import canonical, rotations
from ocp.codes import (  # noqa: F401  (the codes of the search, re-exported)
    _RANK,
    CODES,
    LETTERS,
    code_of,
    cyclic_sequences,
    is_cyclic_sequence,
    modes_of,
)
from ocp.guesses import Trajectory, contact_segments, pumped_trajectory
from ocp.problem import RotorProblem
from ocp.result import Candidate, OcpResult, StageStats, Status
from ocp.sequence import (  # noqa: F401  (the one-NLP call and its pieces)
    FEASIBILITY_TOL,
    SUCCESS,
    merged_phases,
    result_from,
    solve_nlp,
    solve_sequence,
)
from ocp.settings import SETTINGS

INFEASIBLE = {"Infeasible_Problem_Detected"}
SEED_FEASIBILITY_TOL = SETTINGS.screen.seed_feasibility_tol
ITERATION_LIMIT = "Maximum_Iterations_Exceeded"
SECOND_START_FEASIBILITY_TOL = SETTINGS.candidate.second_start_feasibility_tol
COARSE_STAGES = ("screen", "grow")


NEW_PHASE_FRACTION = SETTINGS.screen.new_phase_fraction


class TimeLimitReached(Exception):
    """The optional wall-clock limit of the search ran out (status ``time_limit``)."""


def insertions(code: str, allowed: Sequence[str]) -> list[tuple[str, int, str]]:
    """Sequences of ``allowed`` made by inserting one phase into ``code``.

    Returns ``(new canonical code, position in code's own order, inserted letter)``,
    first hit per new code, in a deterministic order.
    """
    allowed = set(allowed)
    out, seen = [], set()
    for position in range(len(code)):
        for letter in "+0-":
            new = code[: position + 1] + letter + code[position + 1 :]
            if not is_cyclic_sequence(new):
                continue
            key = canonical(new)
            if key in allowed and key not in seen and key != canonical(code):
                seen.add(key)
                out.append((key, position + 1, letter))
    return out


@dataclass(frozen=True)
class Task:
    """One NLP of the search (picklable: it crosses to a worker process)."""

    problem: RotorProblem
    sequence: str  # the phase order solved (a rotation of a canonical code)
    label: str  # the canonical code, reported
    start: str
    trajectory: Trajectory
    durations: tuple[float, ...] | None  # None: matched from the trajectory's segments
    intervals: int
    degree: int
    checks_per_interval: int | None
    ipopt: tuple[tuple[str, object], ...]
    stage: str  # "screen", "grow", "refine", "align"
    # Per phase (lower, upper) duration bounds: the "align" stage's trust region.
    duration_bounds: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    # Intervals per phase, when given (align: those of the previous mesh); otherwise
    # ``intervals`` split in proportion to the durations.
    counts: tuple[int, ...] | None = None


@dataclass
class Outcome:
    task: Task
    result: OcpResult
    stage: StageStats
    ok: bool
    status: str
    violation: float = math.inf  # max constraint violation of the returned point

    def candidate(
        self, status: str, reason: str, Xp_from_rest: float = math.nan,
        floquet_multiplier: float = math.nan,
    ) -> Candidate:  # fmt: skip
        """This outcome as a listed ``Candidate`` (start ``"<stage>: <start>"``)."""
        return Candidate(
            sequence=self.task.label,
            start=f"{self.task.stage}: {self.task.start}",
            intervals=self.result.intervals,
            value=float(self.result.objective),
            status=status,
            reason=reason,
            iterations=self.stage.iterations,
            Xp_from_rest=float(Xp_from_rest),
            floquet_multiplier=float(floquet_multiplier),
        )

    @property
    def seeds(self) -> bool:
        """Whether it ranks its sequence and may seed a refinement (``best_distinct``)."""
        return self.ok or (
            self.task.stage in COARSE_STAGES
            and self.status == ITERATION_LIMIT
            and self.violation <= SEED_FEASIBILITY_TOL
        )


def run_task(task: Task) -> Outcome:
    """Solve one candidate NLP (in this process): ``ocp.sequence.solve_sequence``."""
    from ocp.options import SolverOptions

    name = f"{task.stage} {task.label} from {task.start}"
    result = solve_sequence(
        task.problem,
        task.sequence,
        # At least 4 intervals per phase (a coarse mesh of many phases grows to that).
        mesh=list(task.counts)
        if task.counts is not None
        else max(task.intervals, 4 * len(task.sequence)),
        start=task.trajectory,
        durations=task.durations,
        duration_bounds=task.duration_bounds,
        checks_per_interval=task.checks_per_interval,
        options=SolverOptions(degree=task.degree, verify=False),
        ipopt=dict(task.ipopt),
        figures=False,
    )
    stage = result.stages[0]
    stage.name = f"{name} ({result.intervals} intervals)"
    raw = result.raw or {}
    ok = result.status is Status.CONVERGED
    return Outcome(task, result, stage, ok, stage.return_status, raw["constraint_violation"])


def _worker_started() -> None:
    """Initializer of a pool worker: the parent alone handles Ctrl-C and SIGTERM.

    The parent terminates the workers (``Pool.terminate`` sends SIGTERM): a worker must
    not turn Ctrl-C into a failed IPOPT run, nor SIGTERM into ``Terminated`` (the
    parent's handler, inherited by the fork), which would print a traceback and break
    the pool's pipes; it ends at once (the default action). It also dies with its parent
    (``capsule.lifecycle.watch_parent``), even one killed by SIGKILL.
    """
    from capsule.lifecycle import watch_parent

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # Forked while the parent held both back (``_fork_pool``): let them through now.
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    watch_parent()


class SharedWorkers:
    """One pool of forked workers for every stage of a solve (``shared_workers``).

    Forking a process that holds CasADi and the compiled kernels, and joining it, costs
    about 0.1 s a pool: a solve runs four or more stages, so the pool is forked on the
    first stage with more than one task and kept until the solve ends (the workers keep
    their per-process caches, such as the model functions, across stages too).
    A task can also be started ahead of its stage (``start_task``), on a worker that
    would otherwise wait for the stage's last task.
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.pool = None
        self.started = []  # the jobs of ``start_task``

    def get(self):
        if self.pool is None:
            self.pool = _fork_pool(self.workers)
        return self.pool

    def terminate(self) -> None:
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()
            self.pool = None

    def close(self) -> None:
        if self.pool is not None and any(not job.ready() for job in self.started):
            self.terminate()  # a task started ahead that the solve did not need
        if self.pool is not None:
            self.pool.close()
            self.pool.join()
            self.pool = None


_SHARED: list[SharedWorkers] = []  # the pools of the solves in progress, innermost last


@contextlib.contextmanager
def shared_workers(workers: int) -> Iterator[SharedWorkers]:
    """``run_tasks`` inside this block uses one pool of ``workers`` processes."""
    shared = SharedWorkers(workers)
    _SHARED.append(shared)
    try:
        yield shared
    except BaseException:
        shared.terminate()
        raise
    finally:
        _SHARED.remove(shared)
        shared.close()


def _fork_pool(workers: int):
    context = multiprocessing.get_context("fork")
    # Held back while the workers are forked (raised here, once they exist, so that the
    # clean-up terminates them); the workers start with them blocked, then unblocked
    # after their initializer has set their own handlers.
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        return context.Pool(workers, initializer=_worker_started)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


class StartedTask:
    """A task running ahead on the shared pool (``start_task``); ``get`` its outcome."""

    def __init__(self, task: Task, job) -> None:
        self.task = task
        self._job = job

    def get(self, deadline: float | None) -> Outcome:
        return _outcome(self._job, deadline)


def _outcome(job, deadline: float | None) -> Outcome:
    """The outcome of a pool ``job``, waiting at most until ``deadline``."""
    timeout = None if deadline is None else max(deadline - time.perf_counter(), 0.0)
    try:
        return job.get(timeout=timeout)
    except multiprocessing.TimeoutError:
        raise TimeLimitReached from None


def _shared(workers: int) -> SharedWorkers | None:
    """The pool of the innermost ``shared_workers`` block, if it has ``workers`` processes."""
    return _SHARED[-1] if _SHARED and _SHARED[-1].workers == workers else None


def start_task(task: Task, workers: int) -> StartedTask | None:
    """``task`` queued on the pool of the enclosing ``shared_workers`` block (of
    ``workers`` processes), behind the tasks already queued; ``None`` where there is no
    such pool (one worker, or a daemon process), the caller then runs it in its turn.

    The outcome does not depend on when or where the task runs (a task is a pure
    function of its fields), so starting one early only changes when it is known.
    """
    shared = _shared(workers)
    if shared is None or workers < 2 or multiprocessing.current_process().daemon:
        return None
    job = shared.get().apply_async(run_task, (task,))
    shared.started.append(job)
    return StartedTask(task, job)


def run_tasks(
    tasks: Sequence[Task],
    workers: int,
    deadline: float | None,
    on_outcome: Callable[[int, Outcome], None] | None = None,
) -> list[Outcome]:
    """All tasks, in their order; on ``workers`` forked processes when more than one.

    ``on_outcome(index, outcome)`` is called with each outcome in task order, as soon as
    it and those before it are known (while later tasks still run).

    A ``multiprocessing.Pool``, not a ``ProcessPoolExecutor``: on Ctrl-C the pool must
    stop workers that hold half-sent tasks, and only ``Pool.terminate`` drains the task
    pipe while it does so (an executor whose workers were killed can block forever in
    its feeder thread). SIGINT is held back while the workers are forked, so that a
    Ctrl-C then is raised here, not lost in the fork handlers. Inside
    ``shared_workers`` (of as many workers) the pool is that block's; otherwise one is
    forked for these tasks.
    """
    tasks = list(tasks)
    parallel = (
        workers > 1
        and len(tasks) > 1
        and not multiprocessing.current_process().daemon
        and "fork" in multiprocessing.get_all_start_methods()
    )
    if not parallel:
        outcomes = []
        for index, task in enumerate(tasks):
            _check_deadline(deadline)
            outcomes.append(run_task(task))
            if on_outcome is not None:
                on_outcome(index, outcomes[-1])
        _check_deadline(deadline)
        return outcomes
    shared = _shared(workers)
    pool = shared.get() if shared is not None else _fork_pool(min(workers, len(tasks)))
    try:
        pending = [pool.apply_async(run_task, (task,)) for task in tasks]
        outcomes = []
        for index, job in enumerate(pending):
            outcomes.append(_outcome(job, deadline))
            if on_outcome is not None:
                on_outcome(index, outcomes[-1])
        if shared is None:
            pool.close()
        return outcomes
    except BaseException:
        if shared is None:
            pool.terminate()
        else:
            shared.terminate()
        raise
    finally:
        if shared is None:
            pool.join()


def _check_deadline(deadline: float | None) -> None:
    if deadline is not None and time.perf_counter() > deadline:
        raise TimeLimitReached


def _rank(outcome: Outcome) -> tuple:
    value = outcome.result.objective if outcome.seeds else -math.inf
    return (-value, outcome.task.label, outcome.task.start)


def best_distinct(outcomes: Sequence[Outcome], count: int) -> list[Outcome]:
    """The ``count`` best outcomes with distinct sequences (deterministic).

    Converged ones, and coarse ones stopped at the iteration limit at a feasible point
    (``Outcome.seeds``).
    """
    chosen, seen = [], set()
    for outcome in sorted((o for o in outcomes if o.seeds), key=_rank):
        if outcome.task.label not in seen:
            seen.add(outcome.task.label)
            chosen.append(outcome)
        if len(chosen) == count:
            break
    return chosen


def second_start(outcomes: Sequence[Outcome], finalists: Sequence[Outcome]) -> Outcome | None:
    """Another start of the best finalist whose coarse solve stopped at its iteration limit.

    A coarse value reached at the iteration limit is an iterate, not the optimum its
    start leads to on that mesh: it does not rank that sequence's starts against each
    other, and a lower iterate can refine to the better optimum (on the full mesh the
    starts of one sequence often reach different local optima). The first such
    finalist (in the order of ``finalists``) is therefore refined from its next start
    too: the best other coarse outcome of its sequence within
    ``SECOND_START_FEASIBILITY_TOL`` (the refinement restores feasibility on its own).
    ``None`` when every finalist converged on the coarse mesh or has no other start.
    """
    capped = [o for o in finalists if o.task.stage in COARSE_STAGES and o.status == ITERATION_LIMIT]
    if not capped:
        return None
    first = capped[0]
    others = [
        o
        for o in outcomes
        if o.task.stage in COARSE_STAGES
        and o.task.label == first.task.label
        and o.task.start != first.task.start
        and o.violation <= SECOND_START_FEASIBILITY_TOL
        and math.isfinite(o.result.objective)
    ]
    return min(others, key=lambda o: (-o.result.objective, o.task.start), default=None)


def oriented(code: str, problem: RotorProblem, trajectory: Trajectory) -> str:
    """With ``alpha(0)`` fixed the time origin is fixed too: start with its mode."""
    if problem.alpha0 is None:
        return code
    first = contact_segments(trajectory.tau, trajectory.V)[0][0]
    for rotation in rotations(code):
        if LETTERS[rotation[0]] is first:
            return rotation
    return code


def screen_starts(
    problem: RotorProblem, constant: Trajectory, pumped: bool = True
) -> list[tuple[str, Trajectory, int]]:
    """Starts of the screening: ``(label, trajectory, strokes)``.

    Constant speed (``strokes`` 0: every sequence) if the box moves there, and the
    pumped programs with one and two speed oscillations per revolution (``strokes``
    1 and 2: the sequences with that many forward phases, capped at 2). The pumped
    starts are always made when the box rests at constant speed (mean speed below the
    stick-exit speed): from rest the NLP would stay at rest.
    """
    starts = []
    if np.max(np.abs(constant.V)) > 1e-9:
        starts.append(("constant speed", constant, 0))
    if pumped or not starts:
        starts.append(("pumped", pumped_trajectory(problem, 1, math.pi), 1))
        starts.append(("pumped twice", pumped_trajectory(problem, 2, 0.5 * math.pi), 2))
    return starts


def start_fits(code: str, strokes: int, at_rest: bool) -> bool:
    """Whether a screening start of ``strokes`` pumped oscillations serves ``code``.

    Constant speed serves every sequence. A pumped start serves the sequences with as
    many forward phases (two or more: the two-stroke start), of four or more phases
    (two and three phases converge from constant speed), or every one when the box
    rests at constant speed.
    """
    if strokes == 0:
        return True
    return min(code.count("+"), 2) == strokes and (len(code) >= 4 or at_rest)


def splits(code: str, allowed: Sequence[str]) -> list[tuple[str, int, str]]:
    """Sequences of ``allowed`` made by a slip phase inside a stick phase of ``code``.

    The stick phase at ``position`` is cut in two around the new slip (two more
    phases). A stick phase is where static friction holds the box while the rotor
    program is free: a second stroke of the box starts there. Returns ``(new canonical
    code, position, inserted letter)``, in a deterministic order.
    """
    allowed = set(allowed)
    out = []
    for position, own in enumerate(code):
        for letter in "+-" if own == "0" else "":
            new = code[: position + 1] + letter + code[position:]
            if is_cyclic_sequence(new) and canonical(new) in allowed:
                out.append((canonical(new), position, letter))
    return out


def grown_tasks(outcome: Outcome, allowed: Sequence[str], make) -> list[Task]:
    """Tasks with one more phase in ``outcome``'s sequence, or one inside a phase, from its optimum.

    A phase inserted between two phases starts short (``NEW_PHASE_FRACTION``); a slip
    inside a stick phase (``splits``) takes the middle third of it. Such a slip needs
    the rotor program to change far from the optimum (the friction force is well below
    its static bound in the stick phase): started short it collapses back on the
    coarse mesh, the stick phase cut in three equal parts is a start that reaches its
    basin.
    """
    from ocp.guesses import trajectory_of

    result = outcome.result
    problem = result.problem
    own = outcome.task.sequence
    durations = np.asarray(result.durations, float)
    tasks = []
    for new_code, position, letter in insertions(own, allowed):
        new = list(durations)
        # The new phase takes its time from the longer neighbour.
        before = (position - 1) % len(own)
        after = position % len(own)
        donor = before if new[before] >= new[after] else after
        slot = min(NEW_PHASE_FRACTION * problem.T, 0.5 * new[donor])
        new[donor] -= slot
        new.insert(position, slot)
        sequence = own[:position] + letter + own[position:]
        tasks.append(
            make(
                sequence,
                new_code,
                f"{outcome.task.label} optimum, {letter} inserted",
                trajectory_of(result),
                tuple(new),
            )
        )
    for new_code, position, letter in splits(own, allowed):
        third = float(durations[position]) / 3.0
        new = [*durations[:position], third, third, third, *durations[position + 1 :]]
        sequence = own[: position + 1] + letter + own[position:]
        tasks.append(
            make(
                sequence,
                new_code,
                f"{outcome.task.label} optimum, {letter} inside 0",
                trajectory_of(result),
                tuple(new),
            )
        )
    return tasks


def refine_task(outcome: Outcome, make) -> Task:
    from ocp.guesses import trajectory_of

    result = outcome.result
    return make(
        outcome.task.sequence,
        outcome.task.label,
        f"{outcome.task.start}, refined",
        trajectory_of(result),
        tuple(float(h) for h in result.durations),
    )
