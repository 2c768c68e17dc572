"""One NLP per call: one mode sequence, on one mesh, from one start or warm start.

``solve_sequence(problem, "+0-")`` transcribes the rotor OCP for one cyclic mode
sequence (``+`` forward slip, ``0`` stick, ``-`` backward slip; each phase a free
duration, multi-phase Radau collocation, ``ocp.transcription``), solves it once with
IPOPT and returns an ordinary ``OcpResult``: converged or not, verified by the exact
re-simulation (``ocp.verify``), with the closed-form upper bound (``ocp.bound``) and
the constant-speed reference. It makes no choice of sequence or start: that is the
strategy of ``ocp.solve`` (the candidate search), or the caller's. It is the one place
of ``ocp.solve`` that builds and solves an NLP: the search's screen, grow, refine and
align solves, the warm start's, the smoothed and the fixed-rotor solves all call it
(options: a trajectory start with given phase durations, a duration trust region, fixed
durations or rotor, the smoothed formulation, N checks, IPOPT settings, no figures).

The headline ``Xp`` of a verified result is the motion the box reaches from rest (the
exact simulator's periodic orbit from ``X = V = 0``), the NLP's value beside it as
``Xp_collocation`` (``headline``).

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

from ocp.codes import code_of
from ocp.guesses import contact_segments, durations_for, pumped_trajectory, trajectory_of
from ocp.problem import Formulation, Mode, RotorProblem, as_problem, parse_mode_sequence
from ocp.result import OcpResult, Status
from ocp.trajectory import Trajectory
from ocp.transcription import Transcription, default_checks, split_intervals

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
SUCCESS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
FEASIBILITY_TOL = 1e-6  # largest constraint violation of a converged solve


def solve_sequence(
    problem: RotorProblem | Parameters | Model,
    modes: str | Sequence[Mode],
    *,
    mesh: int | Sequence[int] | None = None,
    start: str | OcpResult | Trajectory = "constant speed",
    options: SolverOptions | None = None,
    durations: Sequence[float] | None = None,
    duration_bounds: tuple[Sequence[float], Sequence[float]] | None = None,
    fixed_durations: bool = False,
    fixed_control: tuple[float, float] | None = None,
    formulation: Formulation | str = Formulation.EXACT,
    checks_per_interval: int | None = None,
    ipopt: dict | None = None,
    figures: bool = True,
    name: str | None = None,
    **changes: Any,
) -> OcpResult:
    """Solve the rotor OCP for one mode sequence, on one mesh, from one start.

    This is the one call that solves an NLP of the rotor OCP: the candidate search of
    ``ocp.solve`` (screen, grow, refine, align, the warm start) and the smoothed and
    fixed-rotor solves are strategies over it.

    Args:
        problem: a ``RotorProblem``, or a ``capsule.Parameters`` or ``Model`` for its
            physics; ``changes`` sets problem fields on top (``w_max=2.0``).
        modes: the cyclic mode sequence in the phase order solved, letters ``+ 0 -``
            (``"+0-"``: forward slip, stick, backward slip) or mode names. Consecutive
            phases of one mode are allowed (a phase split at a switch time: its parts
            have durations of their own, free element lengths of the mesh).
        mesh: collocation intervals, in total (split over the phases in proportion to
            the start's durations, at least 4 per phase) or per phase; ``None``:
            ``options.intervals``. The degree is ``options.degree``.
        start: ``"constant speed"`` (the steady state at the mean speed, its phases
            matched to ``modes``), ``"pumped"``, ``"pumped twice"``, an
            ``ocp.trajectory.Trajectory`` (a sampled periodic motion, its phases matched
            the same way unless ``durations`` are given), or an ``OcpResult`` (warm
            start: its profiles and phase durations; with the same sequence and mesh
            also its multipliers, ``WARM_START_IPOPT``).
        options: ``ocp.SolverOptions`` for ``degree``, ``intervals``, ``max_iter``,
            ``tol``, ``ipopt_options``, ``verify`` and ``verify_periods``; the search's
            fields are not used.
        durations: the start's phase durations (dimensionless time, summing to ``T``),
            used as they are (no phase matching, no shift of the time origin).
        duration_bounds: ``(lower, upper)`` per phase: a trust region of the durations.
        fixed_durations: the durations fixed at the start's (``durations``, or those of
            the ``OcpResult`` start): the switch times are mesh nodes.
        fixed_control: ``(u, w0)``: the rotor fixed (``u`` constant, ``w(0) = w0``), a
            periodic boundary-value problem of the box.
        formulation: ``exact`` (multi-phase stick/slip) or ``smoothed`` (arctan law at
            ``problem.eta``; from an exact ``OcpResult`` the stick velocity of the start
            is replaced by the creeping velocity that balances the force).
        checks_per_interval: ``N`` checks per interval (default: about ``T / 1000``
            apart, ``ocp.transcription.default_checks``).
        ipopt: IPOPT options over ``options.ipopt()`` (no wall-clock limits).
        figures: also the constant-speed reference, the closed-form upper bound, the
            energy and the sensitivities (``dXp_dmu``, ...: ``ocp.sensitivity``) of a
            converged optimum (off for the candidates of a search).
        name: the stage's name in ``stages`` (default from sequence, start and mesh).

    Returns:
        A new ``OcpResult`` (``stages`` holds the one solve, its IPOPT iterations and
        status). Status ``converged`` and ``verification.passed`` when IPOPT converged
        and the exact re-simulation confirms the orbit; ``verification_failed`` when it
        converged but the check fails; ``not_converged`` with the last iterate
        otherwise. A verified result's ``Xp`` is the motion the box reaches from rest
        (``verification.Xp_from_rest``), ``Xp_collocation`` the NLP's value beside it;
        otherwise both are the NLP's value.

    >>> from ocp import RotorProblem, solve_sequence
    >>> coarse = solve_sequence(RotorProblem(), "+0-", mesh=24)
    >>> coarse.status.value, coarse.verified, len(coarse.stages)
    ('converged', True, 1)
    """
    from ocp.options import SolverOptions

    problem = as_problem(problem, **changes)
    options = options or SolverOptions()
    formulation = Formulation(formulation)
    if fixed_control is not None and not isinstance(modes, str):
        sequence = tuple(Mode(m) for m in modes)  # a box at rest: one stick phase
    else:
        sequence = parse_mode_sequence(modes if isinstance(modes, str) else tuple(modes))
    if not (isinstance(start, (OcpResult, Trajectory)) or start in STARTS):
        raise _start_error(start)
    reference = None
    if figures or (isinstance(start, str) and start == "constant speed"):
        from ocp.baselines import constant_speed_steady_state

        reference = constant_speed_steady_state(problem)
    trajectory, start_durations, warm = _start(problem, sequence, start, reference, durations)
    counts = _counts(mesh, options, sequence, start_durations, problem, warm)
    settings = options.ipopt()
    settings.update(ipopt or {})
    same_nlp = (
        warm is not None
        and formulation is Formulation.EXACT
        and not fixed_durations
        and fixed_control is None
        and _same_structure(warm, sequence, counts, options.degree, checks_per_interval)
    )
    if same_nlp:
        settings = {**WARM_START_IPOPT, **settings}
    transcription = Transcription(
        problem,
        sequence,
        counts,
        options.degree,
        formulation,
        fixed_durations=start_durations if fixed_durations else None,
        fixed_control=fixed_control,
        duration_bounds=duration_bounds,
        ipopt_options=settings,
        checks_per_interval=checks_per_interval,
    )
    name = name or (
        f"sequence {code_of(sequence)} from {_start_name(start)} ({sum(counts)} intervals)"
    )
    if same_nlp:
        raw = warm.raw
        x0 = np.clip(np.asarray(raw["x"], float), transcription._lbx, transcription._ubx)
        sol, stage, ok, status = solve_nlp(
            transcription, x0, name, lam_x0=raw["lam_x"], lam_g0=raw["lam_g"]
        )
    else:
        guess = trajectory.guess(start_durations)
        if formulation is Formulation.SMOOTHED:
            guess.V = _creeping_velocity(problem, guess)
        sol, stage, ok, status = solve_nlp(transcription, transcription.initial_vector(guess), name)
    value = Status.CONVERGED if ok else Status.NOT_CONVERGED
    result = result_from(problem, transcription, sol, value, f"IPOPT: {status}")
    result = merged_phases(result).replace(stages=[stage])
    if not isinstance(start, Trajectory):  # a search's candidate (a trajectory): "solved"
        result = result.replace(origin=_start_name(start))
    if result.converged and options.verify:
        from ocp.verify import verify

        verification = verify(result, periods=options.verify_periods)
        result = result.replace(verification=verification)
        if not verification.passed:
            result = result.replace(
                status=Status.VERIFICATION_FAILED,
                message=f"{result.message}; {verification.message}",
            )
    result = headline(result)
    if figures:
        from ocp.bound import upper_bound

        result = result.with_constant_speed(reference).replace(upper_bound=upper_bound(problem))
        if result.converged:
            from ocp.energy import optimum_energy
            from ocp.sensitivity import with_sensitivities

            result = with_sensitivities(result.replace(energy=optimum_energy(result)))
    return result


def headline(result: OcpResult) -> OcpResult:
    """``Xp`` the motion the box reaches from rest when verified, the NLP's value as
    ``Xp_collocation`` (both the NLP's value otherwise); idempotent."""
    collocation = result.Xp_collocation if math.isfinite(result.Xp_collocation) else result.Xp
    v = result.verification
    reached = v is not None and v.passed and math.isfinite(v.Xp_from_rest)
    return result.replace(Xp=float(v.Xp_from_rest) if reached else collocation,
                          Xp_collocation=float(collocation))  # fmt: skip


def solve_nlp(transcription: Transcription, x0: np.ndarray, name: str, lam_x0=None, lam_g0=None):
    """IPOPT from ``x0`` (and multipliers): ``(solution, StageStats, converged, status)``."""
    import time

    from ocp.result import StageStats

    started = time.perf_counter()
    sol = transcription.solve(x0, lam_x0=lam_x0, lam_g0=lam_g0)
    wall = time.perf_counter() - started + transcription.build_time_s
    status = str(sol["stats"].get("return_status", "unknown"))
    iterations = int(sol["stats"].get("iter_count", 0))
    stage = StageStats(name, iterations, wall, status, sol["objective"])
    ok = status in SUCCESS and sol["constraint_violation"] < FEASIBILITY_TOL
    return sol, stage, ok, status


def result_from(
    problem: RotorProblem, transcription: Transcription, sol: dict, status: Status, message: str
) -> OcpResult:
    """An ``OcpResult`` from one NLP solution (profiles without vanished intervals)."""
    from derivation.numeric import numpy_functions
    from ocp.verify import clean_knots

    forces = numpy_functions()["forces"]
    # Points of vanished (zero-duration) intervals repeat a time: drop them, so that
    # tau increases strictly from 0 to T.
    widths = np.diff(sol["knots"])
    alive = widths > 1e-12 * max(1.0, sol["period"])
    keep = np.concatenate([[True], np.repeat(alive, transcription.degree)])
    pick = {k: np.asarray(sol[k])[keep] for k in ("tau", "X", "V", "alpha", "w", "u_grid")}
    knots, u_intervals = clean_knots(sol["knots"], sol["u"])
    fx, normal = forces(pick["alpha"], pick["w"], pick["u_grid"], problem.beta)
    return OcpResult(
        problem=problem,
        status=status,
        message=message,
        objective=sol["objective"],
        Xp=sol["displacement"],
        T=sol["period"],
        modes=transcription.modes,
        durations=sol["durations"],
        tau=pick["tau"],
        X=pick["X"],
        V=pick["V"],
        alpha=pick["alpha"],
        w=pick["w"],
        u=pick["u_grid"],
        FX=np.asarray(fx, float) * np.ones_like(pick["tau"]),
        N=np.asarray(normal, float) * np.ones_like(pick["tau"]),
        knots=knots,
        u_intervals=u_intervals,
        formulation=transcription.formulation.value,
        degree=transcription.degree,
        intervals=int(sum(transcription.counts)),
        Xp_collocation=float(sol["displacement"]),
        raw={
            "x": sol["x"],
            "lam_x": sol["lam_x"],
            "lam_g": sol["lam_g"],
            "counts": transcription.counts,
            "checks_per_interval": transcription.checks_per_interval,
            "knots": np.asarray(sol["knots"], float),  # with vanished intervals
            "u": np.asarray(sol["u"], float),
            "constraint_violation": float(sol["constraint_violation"]),
            "status": str(sol["stats"].get("return_status", "unknown")),
        },
    )


def merged_phases(result: OcpResult) -> OcpResult:
    """Consecutive phases of one mode (a phase split at a switch time) as one phase.

    ``raw`` keeps the solved structure (``modes``, ``counts``, ``durations`` of the
    split phases), so that ``raw["x"]`` still warm-starts a transcription built from
    ``raw["modes"]`` and ``raw["counts"]``.
    """
    modes, durations = [], []
    for mode, h in zip(result.modes, result.durations, strict=True):
        if modes and modes[-1] is mode:
            durations[-1] += float(h)
        else:
            modes.append(mode)
            durations.append(float(h))
    if len(modes) == len(result.modes):
        return result
    raw = dict(
        result.raw or {},
        modes=tuple(result.modes),
        durations=np.asarray(result.durations, float),
        uniform_phases=False,
    )
    return result.replace(modes=tuple(modes), durations=np.array(durations), raw=raw)


def _creeping_velocity(problem: RotorProblem, guess):
    """The smoothed law's start from an exact motion: where it sticks, the velocity that
    balances the force, ``FX = (2/pi) bound arctan(eta V)`` with the law's static bound
    (``mu N`` for Coulomb friction), a far better start for Newton than ``V = 0``, where
    ``arctan(eta V)`` is steepest."""
    from derivation.numeric import numpy_functions

    forces = numpy_functions()["forces"]
    exact_V, control = guess.V, guess.u

    def creeping_V(t):
        t = np.asarray(t, float)
        v = exact_V(t)
        fx, normal = forces(guess.alpha(t), guess.w(t), control(t), problem.beta)
        hold = problem.model.static_bound(normal)
        ratio = np.clip(fx / np.maximum(hold, 1e-12), -0.999, 0.999)
        creep = np.tan(0.5 * np.pi * ratio) / problem.eta
        return np.where(np.abs(v) < 1e-9, creep, v)

    return creeping_V


def _start(problem, sequence, start, reference, durations=None):
    """``(trajectory, durations per phase, warm-start result or None)`` of ``start``."""
    if isinstance(start, OcpResult):
        if start.tau.size == 0 or not np.all(np.isfinite(start.durations)):
            raise _start_error(start)
        trajectory = trajectory_of(start)
        raw = start.raw or {}
        own_modes = tuple(raw.get("modes", start.modes))
        own = np.asarray(raw.get("durations", start.durations), float)
        if durations is not None:
            return trajectory, _given(durations, sequence), start
        if own_modes == tuple(sequence):
            return trajectory, own, start
        if tuple(start.modes) == tuple(sequence):
            return trajectory, np.asarray(start.durations, float), None
        return (*_matched(problem, sequence, trajectory), None)
    if isinstance(start, Trajectory):
        trajectory = start
    elif start == "constant speed":
        trajectory = reference.trajectory
    elif start in ("pumped", "pumped twice"):
        harmonic = 1 if start == "pumped" else 2
        trajectory = pumped_trajectory(problem, harmonic, math.pi / harmonic)
    else:
        raise _start_error(start)
    if durations is not None:
        return trajectory, _given(durations, sequence), None
    return (*_matched(problem, sequence, trajectory), None)


def _given(durations, sequence) -> np.ndarray:
    from capsule.parameters import ParameterError

    durations = np.asarray(durations, float)
    if durations.shape != (len(sequence),) or not np.all(np.isfinite(durations)):
        raise ParameterError(
            f"durations must give {len(sequence)} finite phase durations, got {durations!r}"
        )
    return durations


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


def _same_structure(warm: OcpResult, sequence, counts, degree: int, checks) -> bool:
    raw = warm.raw or {}
    own_checks = raw.get("checks_per_interval")
    return (
        raw.get("x") is not None
        and raw.get("lam_g") is not None
        and tuple(raw.get("counts", ())) == tuple(counts)
        and tuple(raw.get("modes", warm.modes)) == tuple(sequence)
        and warm.degree == degree
        and warm.formulation == Formulation.EXACT.value
        and (checks is None or own_checks is None or int(checks) == int(own_checks))
        and (checks is not None or own_checks is None or own_checks == default_checks(sum(counts)))
    )
