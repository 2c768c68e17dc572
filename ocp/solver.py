"""Solving the optimal rotor-speed problem: options, the search, and the answer.

``solve(problem, options)`` returns a new ``OcpResult`` (never edits one); it runs the
stages of ``ocp.pipeline.PIPELINE`` in order. In outline:

1. bounds and **rotor feasibility** first (``ocp.baselines``): ``N``, ``w`` and ``u``
   depend on the rotor alone, so the OCP is feasible iff a periodic rotor profile
   meets them; otherwise ``infeasible`` with the reason; with a ``warm_start`` (e.g.
   the optimum at a neighbouring ``mu``) its own NLP re-solved from it first
   (``SolverOptions.warm_first``, the default): when that verifies and its certificate
   passes (no other mode sequence can come within ``warm_margin`` on the coarse mesh,
   ``ocp.pipeline.warm_certificate``) it is the answer and nothing is searched;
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
import time
from typing import TYPE_CHECKING, Any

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
from ocp.options import (  # noqa: F401  (re-exported: the public names of ocp.solver)
    MAX_INTERVALS,
    QUICK,
    WALL_CLOCK_IPOPT_OPTIONS,
    SolverOptions,
)
from ocp.pipeline import SearchState, run, smoothed_polish
from ocp.problem import Formulation, Mode, RotorProblem, as_problem
from ocp.result import OcpResult
from ocp.sequence import solve_sequence
from ocp.transcription import split_intervals

if TYPE_CHECKING:
    from capsule.model import Model
    from capsule.parameters import Parameters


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
    relaxation, valid whatever the mode sequence) and, when converged, the gap to it and
    its sensitivities (``dXp_dmu``, ``dXp_dbeta``, ...: ``ocp.sensitivity``). An answer
    of the ``QUICK`` settings says in its message that it is coarse.
    """
    from ocp.bound import upper_bound
    from ocp.sensitivity import with_sensitivities

    problem = as_problem(problem, **changes)

    result = _solve(problem, options, warm_start)
    result = result.replace(upper_bound=upper_bound(problem))
    if options is not None and dataclasses.replace(options, workers=QUICK.workers) == QUICK:
        result = result.marked_coarse()
    return with_sensitivities(result) if result.converged else result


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
