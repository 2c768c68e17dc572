"""Solving the optimal rotor-speed problem: options, the search, and the answer.

``solve(problem, options)`` returns a new ``OcpResult`` (never edits one); it runs the
stages of ``ocp.pipeline.PIPELINE`` in order. In outline:

1. bounds and **rotor feasibility** first (``ocp.baselines``): ``N``, ``w`` and ``u``
   depend on the rotor alone, so the OCP is feasible iff a periodic rotor profile
   meets them; otherwise ``infeasible`` with the reason; then, with a ``warm_start``
   (e.g. the optimum at a neighbouring ``mu``), its sequence solved from it (coarse,
   refined, aligned): when that verifies it is the answer and nothing is searched
   (``SolverOptions.warm_first``);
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

import dataclasses
import math
import numbers
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from capsule.parameters import ParameterError
from ocp.baselines import (  # noqa: F401  (re-exported: the public names of ocp.solver)
    COARSE_FEASIBILITY_MESH,
    ConstantSpeedSteadyState,
    best_constant_speed,
    constant_speed_reference,
    constant_speed_steady_state,
    decide_rotor_feasibility,
    rotor_feasibility,
)
from ocp.guesses import contact_segments, durations_for
from ocp.pipeline import SearchState, run, smoothed_polish
from ocp.problem import Formulation, Mode, RotorProblem, as_problem
from ocp.result import OcpResult
from ocp.search import canonical, code_of, cyclic_sequences
from ocp.sequence import solve_sequence
from ocp.settings import IPOPT_DEFAULTS, SETTINGS, StageSettings
from ocp.transcription import split_intervals

if TYPE_CHECKING:
    from capsule.model import Model
    from capsule.parameters import Parameters

MAX_INTERVALS = 1000  # above: allow_large_mesh (memory and time grow fast with the mesh)
WALL_CLOCK_IPOPT_OPTIONS = ("max_wall_time", "max_cpu_time")
_IPOPT = dict(IPOPT_DEFAULTS)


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
        warm_first: with a ``warm_start`` (``solve(..., warm_start=previous)``), solve
            its own sequence and mesh from it first (primal and dual); when that
            verifies it is the answer and no candidate is searched (the pipeline's
            ``warm start`` stage). Off: the warm start is only one refined candidate.
        max_iter, tol: IPOPT iteration limit and tolerance of the full-mesh solves (the
            refine and align solves stop at ``settings.candidate.tol`` if ``tol`` is smaller;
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
        settings: the engine's constants, per stage of the search, each with its reason
            (``ocp.settings.StageSettings``; default ``ocp.settings.SETTINGS``).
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
    warm_first: bool = True
    max_iter: int = _IPOPT["ipopt.max_iter"]
    tol: float = _IPOPT["ipopt.tol"]
    time_limit_s: float | None = None
    verify: bool = True
    verify_periods: int = 400
    keep_best_of_warm_start: bool = True
    allow_large_mesh: bool = False
    ipopt_options: dict = field(default_factory=dict)
    settings: StageSettings = SETTINGS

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
        if not isinstance(self.settings, StageSettings):
            raise ParameterError("settings must be an ocp.settings.StageSettings")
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
        """CasADi's IPOPT options: ``max_iter`` (default ``self.max_iter``), ``tol``, and
        ``ipopt_options`` on top."""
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
    deadline = None if options.time_limit_s is None else time.perf_counter() + options.time_limit_s
    return run(SearchState(problem, options, warm_start, deadline))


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
    result = solve_sequence(
        problem,
        sequence,
        mesh=split_intervals(durations, options.intervals),
        start=reference.shifted(shift),
        durations=durations,
        options=dataclasses.replace(options, verify=False),
        fixed_control=(0.0, omega),
        figures=False,
        name="fixed rotor " + "-".join(m.value for m in sequence),
    )
    stage = result.stages[0]
    stages = [stage]
    if options.formulation is Formulation.SMOOTHED and result.converged:
        result = smoothed_polish(problem, result, options, stages, fixed_control=(0.0, omega))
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
