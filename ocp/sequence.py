"""One NLP per call: one mode sequence, on one mesh, from one start or warm start.

``solve_sequence(problem, "+0-")`` transcribes the rotor OCP for one cyclic mode
sequence (``+`` forward slip, ``0`` stick, ``-`` backward slip; each phase a free
duration, multi-phase Radau collocation, ``ocp.transcription``), solves it once with
IPOPT and returns an ordinary ``OcpResult``: converged or not, verified by the exact
re-simulation (``ocp.verify``), with the closed-form upper bound (``ocp.bound``) and
the constant-speed reference. It makes no choice of sequence or start: that is the
strategy of ``ocp.solve`` (the candidate search), or the caller's.

A start is the constant-speed steady state (default), a pumped rotor program, or a
previous ``OcpResult`` (a warm start, e.g. the optimum at a neighbouring ``mu``). A
warm start of the same sequence on the same mesh passes IPOPT the previous primal and
dual solution with a small barrier parameter (``WARM_START_IPOPT``), so a nearby
problem converges in a few iterations instead of re-centring the iterate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ocp.guesses import contact_segments, durations_for, pumped_trajectory, trajectory_of
from ocp.problem import Formulation, Mode, RotorProblem, as_problem, parse_mode_sequence
from ocp.result import OcpResult, Status
from ocp.transcription import Transcription, split_intervals

if TYPE_CHECKING:
    from capsule.model import Model
    from capsule.parameters import Parameters
    from ocp.solver import SolverOptions

STARTS = ("constant speed", "pumped", "pumped twice")
"""Named starts: the constant-speed steady state, the pumped rotor programs with one
and two speed oscillations per revolution (``ocp.guesses.pumped_trajectory``)."""

# Started at a neighbouring optimum (same sequence and mesh, primal and dual): the
# iterate and multipliers pushed only 1e-8 inside their bounds and a small initial
# barrier keep IPOPT near it instead of re-centring the iterate. On the basic problem
# at mu 0.42 from the optimum at 0.4 (200 intervals) this converges in 24 iterations;
# a monotone barrier from 1e-6 took 30, the primal point alone 82, a cold start 40
# (to a lower optimum).
WARM_START_IPOPT = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.mu_init": 1e-6,
    "ipopt.bound_push": 1e-8,
    "ipopt.bound_frac": 1e-8,
    "ipopt.warm_start_bound_push": 1e-8,
    "ipopt.warm_start_mult_bound_push": 1e-8,
}
SHORTEST_PHASE = 1e-3  # of T: a phase of the start shorter than this still gets intervals


def solve_sequence(
    problem: RotorProblem | Parameters | Model,
    modes: str | Sequence[Mode],
    *,
    mesh: int | Sequence[int] | None = None,
    start: str | OcpResult = "constant speed",
    options: SolverOptions | None = None,
    **changes: Any,
) -> OcpResult:
    """Solve the rotor OCP for one mode sequence, on one mesh, from one start.

    Args:
        problem: a ``RotorProblem``, or a ``capsule.Parameters`` or ``Model`` for its
            physics; ``changes`` sets problem fields on top (``w_max=2.0``).
        modes: the cyclic mode sequence in the phase order solved, letters ``+ 0 -``
            (``"+0-"``: forward slip, stick, backward slip) or mode names.
        mesh: collocation intervals, in total (split over the phases in proportion to
            the start's durations, at least 4 per phase) or per phase; ``None``:
            ``options.intervals``. The degree is ``options.degree``.
        start: ``"constant speed"`` (the steady state at the mean speed, its phases
            matched to ``modes``), ``"pumped"``, ``"pumped twice"``, or an ``OcpResult``
            (warm start: its profiles and phase durations; with the same sequence and
            mesh also its multipliers, ``WARM_START_IPOPT``).
        options: ``ocp.SolverOptions`` for ``degree``, ``intervals``, ``max_iter``,
            ``tol``, ``ipopt_options``, ``verify`` and ``verify_periods``; the search's
            fields are not used.

    Returns:
        A new ``OcpResult`` (``stages`` holds the one solve, its IPOPT iterations and
        status). Status ``converged`` and ``verification.passed`` when IPOPT converged
        and the exact re-simulation confirms the orbit; ``verification_failed`` when it
        converged but the check fails; ``not_converged`` with the last iterate
        otherwise. Xp is the collocation value; ``verification.Xp_from_rest`` the
        motion the box reaches from rest.

    >>> from ocp import RotorProblem, solve_sequence
    >>> coarse = solve_sequence(RotorProblem(), "+0-", mesh=24)
    >>> coarse.status.value, coarse.verified, len(coarse.stages)
    ('converged', True, 1)
    """
    from ocp.baselines import constant_speed_steady_state
    from ocp.bound import upper_bound
    from ocp.search import code_of, merged_phases, solve_to_result
    from ocp.solver import SolverOptions

    problem = as_problem(problem, **changes)
    options = options or SolverOptions()
    sequence = parse_mode_sequence(modes if isinstance(modes, str) else tuple(modes))
    if not (isinstance(start, OcpResult) or start in STARTS):
        raise _start_error(start)
    reference = constant_speed_steady_state(problem)
    trajectory, durations, warm = _start(problem, sequence, start, reference)
    counts = _counts(mesh, options, sequence, durations, problem, warm)
    ipopt = options.ipopt()
    same_nlp = warm is not None and _same_structure(warm, sequence, counts, options.degree)
    if same_nlp:
        ipopt = {**WARM_START_IPOPT, **ipopt}
    transcription = Transcription(
        problem, sequence, counts, options.degree, Formulation.EXACT, ipopt_options=ipopt
    )
    name = f"sequence {code_of(sequence)} from {_start_name(start)} ({sum(counts)} intervals)"
    if same_nlp:
        result, stage = _solve_from(problem, transcription, warm, name)
    else:
        result, stage, _, _ = solve_to_result(
            problem, transcription, trajectory.guess(durations), name
        )
    result = merged_phases(result).replace(stages=[stage], origin=_start_name(start))
    if result.converged and options.verify:
        from ocp.verify import verify

        verification = verify(result, periods=options.verify_periods)
        result = result.replace(verification=verification)
        if not verification.passed:
            result = result.replace(
                status=Status.VERIFICATION_FAILED,
                message=f"{result.message}; {verification.message}",
            )
    result = result.with_constant_speed(reference).replace(upper_bound=upper_bound(problem))
    if result.converged:
        from ocp.energy import optimum_energy

        result = result.replace(energy=optimum_energy(result))
    return result


def _start(problem, sequence, start, reference):
    """``(trajectory, durations per phase, warm-start result or None)`` of ``start``."""
    if isinstance(start, OcpResult):
        if start.tau.size == 0 or not np.all(np.isfinite(start.durations)):
            raise _start_error(start)
        trajectory = trajectory_of(start)
        if tuple(start.modes) == tuple(sequence):
            return trajectory, np.asarray(start.durations, float), start
        return (*_matched(problem, sequence, trajectory), None)
    if start == "constant speed":
        return (*_matched(problem, sequence, reference.trajectory), None)
    if start in ("pumped", "pumped twice"):
        harmonic = 1 if start == "pumped" else 2
        trajectory = pumped_trajectory(problem, harmonic, math.pi / harmonic)
        return (*_matched(problem, sequence, trajectory), None)
    raise _start_error(start)


def _matched(problem, sequence, trajectory):
    # The start's contact segments matched to the phases (ocp.guesses.durations_for);
    # the time origin moves to the first phase unless alpha(0) is fixed.
    durations, shift = durations_for(
        sequence, contact_segments(trajectory.tau, trajectory.V), problem.T
    )
    if problem.alpha0 is not None:
        shift = 0.0
    return trajectory.shifted(shift), np.asarray(durations, float)


def _start_error(start) -> Exception:
    from capsule.parameters import ParameterError

    return ParameterError(
        f"start must be one of {', '.join(STARTS)} or a converged OcpResult with profiles, "
        f"got {start!r}"
    )


def _start_name(start) -> str:
    return "warm start" if isinstance(start, OcpResult) else str(start)


def _counts(mesh, options, sequence, durations, problem, warm) -> list[int]:
    from capsule.parameters import ParameterError

    if mesh is None:
        mesh = options.intervals
    if isinstance(mesh, (int, np.integer)) and not isinstance(mesh, bool):
        own = tuple((warm.raw or {}).get("counts", ())) if warm is not None else ()
        if len(own) == len(sequence) and sum(own) == mesh:
            return list(own)  # a warm start's own mesh: its solution fits the NLP as it is
        if mesh < 4 * len(sequence):
            raise ParameterError(
                f"mesh must be at least 4 intervals per phase ({4 * len(sequence)}), got {mesh}"
            )
        return split_intervals(np.maximum(durations, SHORTEST_PHASE * problem.T), int(mesh))
    counts = [int(c) for c in mesh]
    if len(counts) != len(sequence) or min(counts) < 1:
        raise ParameterError(
            f"mesh per phase must give {len(sequence)} counts >= 1 (one per phase), got {mesh!r}"
        )
    return counts


def _same_structure(warm: OcpResult, sequence, counts, degree: int) -> bool:
    raw = warm.raw or {}
    return (
        raw.get("x") is not None
        and raw.get("uniform_phases") is not False
        and tuple(raw.get("counts", ())) == tuple(counts)
        and tuple(warm.modes) == tuple(sequence)
        and warm.degree == degree
        and warm.formulation == Formulation.EXACT.value
    )


def _solve_from(problem, transcription: Transcription, warm: OcpResult, name: str):
    """IPOPT from ``warm``'s primal and dual solution (same NLP structure)."""
    import time

    from ocp.result import StageStats
    from ocp.search import FEASIBILITY_TOL, SUCCESS, result_from

    raw = warm.raw
    x0 = np.clip(np.asarray(raw["x"], float), transcription._lbx, transcription._ubx)
    started = time.perf_counter()
    sol = transcription.solve(x0, lam_x0=raw["lam_x"], lam_g0=raw["lam_g"])
    wall = time.perf_counter() - started + transcription.build_time_s
    status = str(sol["stats"].get("return_status", "unknown"))
    iterations = int(sol["stats"].get("iter_count", 0))
    stage = StageStats(name, iterations, wall, status, sol["objective"])
    ok = status in SUCCESS and sol["constraint_violation"] < FEASIBILITY_TOL
    value = Status.CONVERGED if ok else Status.NOT_CONVERGED
    return result_from(problem, transcription, sol, value, f"IPOPT: {status}"), stage
