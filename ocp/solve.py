"""Solving the optimal rotor-speed problem: mode-sequence search, warm starts, checks.

What converged, and why (basic dataset, 200 intervals, Radau degree 3, 2 shared cores):

* **Exact multi-phase formulation** (``Formulation.EXACT``, the default and the one that
  converges reliably): stick / forward slip / stick / backward slip phases with free
  durations; in each phase the non-smooth friction law is replaced by its smooth branch
  (kinetic ``+-mu N / (1 + delta |V|)`` with a sign bound on ``V``, or ``V = 0`` with
  ``|FX| <= mu N``), so every NLP function is smooth, no ``eta`` is needed and the
  switch times are exact (free phase boundaries). Measured (``capsule ocp --friction
  F --w-max W --u-max U --json``): all 12 cases (Coulomb and Stribeck delta = 2,
  w_max in {2, 3}, u_max in {1, 3, 10}) converged, the whole search in 2.7 to 7.8 s
  (one sequence: 0.5 to 3 s, 30 to 150 IPOPT iterations); the optima are monotone in
  both bounds; the fixed-rotor problem reproduces the simulator's constant-speed Xp to
  5e-8 (Coulomb).
* **The mode sequence is searched**, not guessed: a phase can shrink to zero duration
  but cannot appear, so each cyclic sequence of ``DEFAULT_MODE_SEQUENCES`` is solved from
  the constant-speed steady state (time origin at the start of the matching phase;
  alpha(0) free) and, given ``warm_start``, from that solution; the best converged
  candidate is re-meshed (intervals in proportion to the optimal phase durations) and
  re-solved. Optima of different sequences differ by up to 2 % (local optima), which is
  why a single sequence is not enough.
* **Smoothed formulation** (``Formulation.SMOOTHED``, eta = 1e4) is experimental: it is
  solved on the exact optimum's mode-adapted mesh (durations fixed, switch times are
  mesh nodes) from the exact solution with the stick velocity replaced by the creeping
  velocity ``tan(pi FX / (2 mu N)) / eta``. Measured on the fixed-rotor problem, Coulomb
  (``tests/test_ocp_constant_speed.py``), against the smoothed simulator's 0.7559434
  (a stiff scipy Radau integration of the same ODE agrees to 3e-10): relative error
  1.5e-4 at 200 intervals / degree 3 (13 iterations), 5.6e-5 at 400 / degree 3 (183),
  5.7e-5 at 200 / degree 5 (13); it shrinks with refinement (the creep layers at the
  stick/slip transitions, time scale ~3e-4, are under-resolved). Not robust: 100 /
  degree 3 and 50 / degree 5 did not converge (522 / 744 iterations, wall-time limit).
  Stribeck did not converge. The steepness
  ``eta |dV|`` ~ 1e4 makes the Newton steps of IPOPT unreliable, as the prototype's
  eta-continuation showed; the exact limit avoids the stiffness altogether.
* **Rotor feasibility first**: ``N``, ``w`` and ``u`` depend on the rotor alone, so the
  OCP is feasible if and only if a periodic rotor profile meets ``N >= margin``,
  ``0 <= w <= w_max``, ``|u| <= u_max`` (the box then moves in some mode sequence). A
  small rotor-only NLP decides this first, on a 60-interval mesh; a failure there is
  retried on the OCP's own mesh (IPOPT's infeasibility detection is local) before
  settings return ``Status.INFEASIBLE`` with the message "locally infeasible (IPOPT:
  ...)" (in ~1 s, not after a failed search).
* **Monotone in the bounds**: given ``warm_start`` from a problem this one relaxes, its
  solution is feasible here; the relaxed solve starts from it as well as from the
  constant-speed guesses and the result is never worse than it (if IPOPT lands on a
  worse local optimum, the warm start is kept, a stage says so and the result's
  ``origin`` is ``kept_warm_start`` instead of ``solved``).
  ``solve_bounds_path`` runs a chain of relaxations this way; ``solve_family`` continues
  in ``mu``, ``beta`` or any field; ``solve_grid`` / ``grid_dataset`` run independent
  OCPs on a ``dask.distributed`` client (``capsule.sweep`` is specific to the simulation
  kernels, so it is not used here).
* **Verification** (``ocp.verify``) re-simulates every optimum exactly. Periodic orbits
  without stick (forward-backward) can fail it from rest: measured for Stribeck,
  w_max = 3, u_max = 10, the best orbit (Xp = 1.944, stick-forward-backward with a
  vanished stick) is not the motion reached from rest (1.677 after 12 periods);
  ``prefer_verified`` then reports the best candidate that passes (Xp = 1.928,
  stick-forward-stick-backward; u_max = 3: 1.922 rejected, 1.908 verified).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from derivation.model import numpy_functions
from ocp.problem import DEFAULT_MODE_SEQUENCES, Formulation, Mode, RotorProblem
from ocp.result import OcpResult, StageStats, Status
from ocp.transcription import Guess, Transcription, rotor_feasibility_nlp, split_intervals

SUCCESS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
INFEASIBLE = {"Infeasible_Problem_Detected"}
FEASIBILITY_TOL = 1e-6


@dataclass(frozen=True)
class SolverOptions:
    """How to solve (not what): transcription, search and verification settings.

    Attributes:
        formulation: ``exact`` (multi-phase stick/slip) or ``smoothed`` (arctan, eta).
        degree: Radau collocation degree (2..9).
        intervals: total collocation intervals over the period (split over phases in
            proportion to the guessed durations, at least 4 per phase).
        mode_sequences: cyclic mode sequences searched; ``None`` uses the defaults.
        max_iter, tol: IPOPT iteration limit and tolerance.
        max_wall_time_s: wall-time limit of one IPOPT run (a candidate that stalls,
            measured once at 650 iterations / 440 s on a loaded machine, is cut off and
            counts as not converged).
        verify: re-simulate the optimum with the exact simulator.
        verify_periods: periods simulated for verification.
        keep_best_of_warm_start: never report worse than a warm start this problem relaxes.
        prefer_verified: when the best candidate fails verification, report the best one
            that passes (the message names the rejected one).
    """

    formulation: Formulation = Formulation.EXACT
    degree: int = 3
    intervals: int = 200
    mode_sequences: tuple[tuple[Mode, ...], ...] | None = None
    max_iter: int = 1000
    max_wall_time_s: float = 15.0
    tol: float = 1e-9
    verify: bool = True
    verify_periods: int = 3
    keep_best_of_warm_start: bool = True
    prefer_verified: bool = False
    ipopt_options: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "formulation", Formulation(self.formulation))
        if not 2 <= int(self.degree) <= 9:
            raise ValueError(f"degree must satisfy 2 <= degree <= 9, got {self.degree}")
        if int(self.intervals) < 8:
            raise ValueError(f"intervals must be >= 8, got {self.intervals}")
        if int(self.verify_periods) < 2:
            raise ValueError(f"verify_periods must be >= 2, got {self.verify_periods}")

    @property
    def sequences(self) -> tuple[tuple[Mode, ...], ...]:
        seqs = self.mode_sequences if self.mode_sequences is not None else DEFAULT_MODE_SEQUENCES
        return tuple(tuple(Mode(m) for m in s) for s in seqs)

    def ipopt(self) -> dict:
        opts = {
            "ipopt.max_iter": int(self.max_iter),
            "ipopt.tol": float(self.tol),
            "ipopt.max_wall_time": float(self.max_wall_time_s),
        }
        opts.update(self.ipopt_options)
        return opts


# A few seconds: 60 intervals, the general four-phase sequence only (phases may vanish).
QUICK = SolverOptions(
    intervals=60,
    degree=3,
    verify_periods=2,
    mode_sequences=DEFAULT_MODE_SEQUENCES[:1],
)


# -- guesses ----------------------------------------------------------------------------
@dataclass
class Trajectory:
    """A periodic trajectory sampled on one period, with a piecewise-constant control."""

    tau: np.ndarray
    X: np.ndarray
    V: np.ndarray
    alpha: np.ndarray
    w: np.ndarray
    knots: np.ndarray
    u: np.ndarray
    T: float

    def shifted(self, start: float) -> Trajectory:
        """The same periodic motion with the time origin moved to ``start``."""
        T = self.T
        n = len(self.tau)
        base = self.tau[:-1] if np.isclose(self.tau[-1] - self.tau[0], T) else self.tau
        k = len(base)
        tau = np.concatenate([base, base + T])
        Xp = self.X[-1] - self.X[0] if n > 1 else 0.0
        X = np.concatenate([self.X[:k], self.X[:k] + Xp])
        V = np.concatenate([self.V[:k], self.V[:k]])
        alpha = np.concatenate([self.alpha[:k], self.alpha[:k] + 2 * np.pi])
        w = np.concatenate([self.w[:k], self.w[:k]])
        s = start % T
        keep = (tau >= s - 1e-12) & (tau <= s + T + 1e-12)
        tau, X, V, alpha, w = tau[keep] - s, X[keep], V[keep], alpha[keep], w[keep]
        X = X - np.interp(0.0, tau, X)
        knots = np.concatenate([self.knots[:-1], self.knots[:-1] + T, [self.knots[-1] + T]])
        u = np.concatenate([self.u, self.u])
        kk = (knots >= s - 1e-12) & (knots <= s + T + 1e-12)
        knots_s = np.unique(np.concatenate([[s], knots[kk], [s + T]]))
        u_s = np.array(
            [
                u[min(np.searchsorted(knots, 0.5 * (a + b), "right") - 1, len(u) - 1)]
                for a, b in itertools.pairwise(knots_s)
            ]
        )
        return Trajectory(tau, X, V, alpha, w, knots_s - s, u_s, T)

    def guess(self, durations: Sequence[float]) -> Guess:
        tau = self.tau

        def interp(values):
            return lambda t: np.interp(np.asarray(t, float), tau, values)

        def control(t):
            t = np.asarray(t, float)
            i = np.clip(np.searchsorted(self.knots, t, "right") - 1, 0, len(self.u) - 1)
            return self.u[i]

        return Guess(
            np.asarray(durations, float),
            interp(self.X),
            interp(self.V),
            interp(self.alpha),
            interp(self.w),
            control,
        )


def contact_segments(
    tau: np.ndarray, V: np.ndarray, tol: float = 1e-9
) -> list[tuple[Mode, float, float]]:
    """Run-length encode a sampled velocity into (mode, start, end) segments."""
    modes = np.where(V > tol, 1, np.where(V < -tol, -1, 0))
    segments = []
    start = tau[0]
    for i in range(1, len(tau)):
        if modes[i] != modes[i - 1]:
            if modes[i] == 0:  # slip ends at the first sample at rest
                boundary = tau[i]
            elif modes[i - 1] == 0:  # slip starts at the last sample at rest
                boundary = tau[i - 1]
            else:  # direct reversal between two samples
                boundary = 0.5 * (tau[i - 1] + tau[i])
            segments.append((modes[i - 1], start, boundary))
            start = boundary
    segments.append((modes[-1], start, tau[-1]))
    names = {1: Mode.FORWARD, -1: Mode.BACKWARD, 0: Mode.STICK}
    merged: list[list] = []
    for m, a, b in segments:
        if merged and merged[-1][0] is names[m]:
            merged[-1][2] = b
        else:
            merged.append([names[m], a, b])
    return [(m, a, b) for m, a, b in merged if b - a > 0 or m is not Mode.STICK]


def durations_for(sequence: Sequence[Mode], segments, T: float) -> tuple[np.ndarray, float]:
    """Phase durations for ``sequence`` from a reference's segments, and a time shift.

    The shift puts the time origin at the start of the reference segment matching the
    first phase; phases with no match get a small duration (they may grow or vanish).
    """
    ref = [(m, b - a, a) for m, a, b in segments if b - a > 1e-9]
    if not ref:
        return np.full(len(sequence), T / len(sequence)), 0.0
    # cyclic merge of first and last segment of the same mode
    if len(ref) > 1 and ref[0][0] is ref[-1][0]:
        m, h, a = ref[-1]
        ref = [(m, h + ref[0][1], a), *ref[1:-1]]
    best = None
    for start in range(len(ref)):
        order = ref[start:] + ref[:start]
        durations = np.zeros(len(sequence))
        j = 0
        matched = 0.0
        for i, mode in enumerate(sequence):
            if j < len(order) and order[j][0] is mode:
                durations[i] = order[j][1]
                matched += order[j][1]
                j += 1
        score = matched
        if best is None or score > best[0] + 1e-12:
            best = (score, durations, order[0][2])
    _, durations, shift = best
    small = 0.04 * T
    durations = np.where(durations > 0, durations, small)
    durations *= T / durations.sum()
    return durations, shift


# -- problem-level helpers ---------------------------------------------------------------
def _ipopt_status(stats: dict) -> str:
    return str(stats.get("return_status", "unknown"))


def rotor_feasibility(
    problem: RotorProblem, intervals: int = 60, degree: int = 3
) -> tuple[bool, str, StageStats]:
    """Is there a periodic rotor profile meeting N >= margin, 0 <= w <= w_max, |u| <= u_max?

    The box's motion does not enter these constraints, so this decides feasibility of the
    whole OCP (up to IPOPT's local infeasibility detection). See ``rotor_feasibility_nlp``.
    """
    solver, bounds, x0 = rotor_feasibility_nlp(problem, intervals, degree)
    start = time.perf_counter()
    solver(x0=x0, **bounds)
    stats = solver.stats()
    status = _ipopt_status(stats)
    stage = StageStats(
        f"rotor_feasibility ({intervals} intervals, degree {degree})",
        int(stats.get("iter_count", 0)),
        time.perf_counter() - start,
        status,
    )
    return status in SUCCESS, status, stage


COARSE_FEASIBILITY_MESH = (60, 3)  # intervals, degree of the first (cheap) feasibility check


def decide_rotor_feasibility(
    problem: RotorProblem, intervals: int, degree: int
) -> tuple[bool, str, list[StageStats]]:
    """``rotor_feasibility`` on the coarse mesh, retried on the problem's own mesh.

    IPOPT's infeasibility detection is local and mesh dependent: a failure on the coarse
    60-interval mesh is confirmed on ``intervals`` / ``degree`` (the mesh of the OCP)
    before the problem is declared infeasible. Returns (feasible, IPOPT statuses joined
    by "; ", stages).
    """
    feasible, status, stage = rotor_feasibility(problem, *COARSE_FEASIBILITY_MESH)
    stages = [stage]
    statuses = [f"{status} at {COARSE_FEASIBILITY_MESH[0]} intervals"]
    if not feasible and (int(intervals), int(degree)) != COARSE_FEASIBILITY_MESH:
        feasible, status, stage = rotor_feasibility(problem, int(intervals), int(degree))
        stages.append(stage)
        statuses.append(f"{status} at {intervals} intervals, degree {degree}")
    return feasible, "; ".join(statuses), stages


@dataclass(frozen=True)
class ConstantSpeedSteadyState:
    """Steady periodic motion at constant speed ``mean_speed`` (exact simulator).

    Attributes:
        trajectory: the last simulated period (used as an initial guess even when the
            constant speed lifts off: the planar model past its validity still gives a
            useful starting motion).
        Xp: displacement per period; NaN when the constant speed lifts off
            (``regime == "lift_off"``, Omega above Omegamax, Eq. 12): the planar model
            does not hold there, so no number is reported.
        feasible: admissible in the OCP (``w <= w_max`` and ``N >= margin``).
        regime: the simulator's regime (``rest``, ``forward``, ..., ``lift_off``), or
            ``"unknown"`` when the simulation failed.
    """

    trajectory: Trajectory
    Xp: float
    feasible: bool
    regime: str


def constant_speed_steady_state(
    problem: RotorProblem, periods: int = 8, speed: float | None = None
) -> ConstantSpeedSteadyState:
    """Steady periodic motion at constant ``speed`` (default ``mean_speed``), exact simulator."""
    from capsule.rotor import ConstantSpeed
    from capsule.simulate import simulate
    from ocp.verify import LIFT_OFF_TOLERANCE, parameters_for

    w = problem.mean_speed if speed is None else float(speed)
    T = 2.0 * math.pi / w if speed is not None else problem.T
    alpha0 = 0.0 if problem.alpha0 is None else problem.alpha0
    params = parameters_for(problem, alpha0, w, 0.0, 0.0)
    run = simulate(
        params,
        solver="exact",
        rotor=ConstantSpeed(w, alpha0),
        k=periods - 1,
        periods=periods,
        ignore_lift_off=True,  # a guess is still useful when constant speed lifts off
        liftoff_tolerance=LIFT_OFF_TOLERANCE,
    )
    if not run.success or run.tau.size < 2:
        t = np.linspace(0.0, T, 50)
        traj = Trajectory(
            t, 0 * t, 0 * t, alpha0 + w * t, np.full_like(t, w), np.array([0.0, T]), np.zeros(1), T
        )
        return ConstantSpeedSteadyState(traj, math.nan, False, "unknown")
    tau = np.asarray(run.tau, float)
    last = tau >= (periods - 1) * T - 1e-9
    t = tau[last] - (periods - 1) * T
    X = np.asarray(run.X, float)[last]
    traj = Trajectory(
        t,
        X - X[0],
        np.asarray(run.V, float)[last],
        alpha0 + w * t,
        np.full_like(t, w),
        np.array([0.0, T]),
        np.array([0.0]),
        T,
    )
    lifts_off = run.min_normal_reaction < problem.normal_reaction_margin - LIFT_OFF_TOLERANCE
    planar_lift_off = run.min_normal_reaction < -LIFT_OFF_TOLERANCE
    # Past lift-off (N < 0) the planar model is invalid: no Xp. Above a positive margin
    # only, the motion is valid but not admissible: Xp is reported, feasible is False.
    Xp = math.nan if planar_lift_off else float(run.displacement_per_period)
    regime = "lift_off" if planar_lift_off else run.regime.value
    feasible = w <= problem.w_max and not lifts_off
    return ConstantSpeedSteadyState(traj, Xp, feasible, regime)


def best_constant_speed(
    problem: RotorProblem, samples: int = 120, periods: int = 8
) -> tuple[float, float]:
    """The admissible constant speed of largest mean velocity Vp, and that Vp (simulator).

    Admissible: ``Omega <= min(w_max, Omegamax)`` (Eq. 12; lift-off above it), the
    period ``2 pi / Omega`` within ``[period_min, period_max]`` and ``N >= margin``.
    Vp = Xp(Omega) * Omega / (2 pi) from the exact steady state on ``samples`` speeds
    (the upper end included, where Vp is typically largest), refined by a bounded
    scalar search between the best sample's neighbours. ``(nan, nan)`` if none is
    admissible.
    """
    from scipy.optimize import minimize_scalar

    from capsule.limits import characteristic_limits

    omega_max = characteristic_limits(problem.mu, problem.beta).get("omega_max")
    upper = problem.w_max if omega_max is None else min(problem.w_max, float(omega_max))
    upper = min(upper, 2.0 * math.pi / problem.period_min)
    lower = 2.0 * math.pi / problem.period_max
    if not upper > lower:
        return math.nan, math.nan

    def vp(speed: float) -> float:
        ref = constant_speed_steady_state(problem, periods, speed=speed)
        if not ref.feasible or not math.isfinite(ref.Xp):
            return -math.inf
        return ref.Xp * speed / (2.0 * math.pi)

    speeds = np.linspace(lower, upper, samples)
    values = np.array([vp(float(w)) for w in speeds])
    i = int(np.argmax(values))
    if not np.isfinite(values[i]):
        return math.nan, math.nan
    best_speed, best_vp = float(speeds[i]), float(values[i])
    a, b = speeds[max(i - 1, 0)], speeds[min(i + 1, samples - 1)]
    if b > a:
        found = minimize_scalar(
            lambda w: -vp(w), bounds=(a, b), method="bounded", options={"xatol": 1e-6}
        )
        if found.success and -found.fun > best_vp:
            best_speed, best_vp = float(found.x), float(-found.fun)
    return best_speed, best_vp


def constant_speed_reference(
    problem: RotorProblem, periods: int = 8
) -> tuple[Trajectory, float, bool]:
    """``(trajectory, Xp, feasible)`` of ``constant_speed_steady_state`` (Xp NaN at lift-off)."""
    ref = constant_speed_steady_state(problem, periods)
    return ref.trajectory, ref.Xp, ref.feasible


def trajectory_of(result: OcpResult) -> Trajectory:
    return Trajectory(
        result.tau,
        result.X,
        result.V,
        result.alpha,
        result.w,
        result.knots,
        result.u_intervals,
        result.T,
    )


def _fill_result(
    problem, transcription: Transcription, sol: dict, status: Status, message: str
) -> OcpResult:
    from derivation.model import numpy_functions as npf
    from ocp.verify import clean_knots

    forces = npf()["forces"]
    # Points of vanished (zero-duration) intervals repeat a time: drop them, so that
    # tau increases strictly from 0 to T.
    widths = np.diff(sol["knots"])
    alive = widths > 1e-12 * max(1.0, sol["period"])
    keep = np.concatenate([[True], np.repeat(alive, transcription.degree)])
    pick = {k: np.asarray(sol[k])[keep] for k in ("tau", "X", "V", "alpha", "w", "u_grid")}
    knots, u_intervals = clean_knots(sol["knots"], sol["u"])
    fx, normal = forces(pick["alpha"], pick["w"], pick["u_grid"], problem.beta)
    T = sol["period"]
    return OcpResult(
        problem=problem,
        status=status,
        message=message,
        objective=sol["objective"],
        Xp=sol["displacement"],
        T=T,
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
        raw={
            "x": sol["x"],
            "lam_x": sol["lam_x"],
            "lam_g": sol["lam_g"],
            "counts": transcription.counts,
        },
    )


def _run(transcription: Transcription, guess: Guess, name: str, warm: dict | None = None):
    x0 = transcription.initial_vector(guess)
    start = time.perf_counter()
    if warm is not None:
        sol = transcription.solve(warm["x"], warm.get("lam_x"), warm.get("lam_g"))
    else:
        sol = transcription.solve(x0)
    wall = time.perf_counter() - start + transcription.build_time_s
    status = _ipopt_status(sol["stats"])
    stage = StageStats(name, int(sol["stats"].get("iter_count", 0)), wall, status, sol["objective"])
    ok = status in SUCCESS and sol["constraint_violation"] < FEASIBILITY_TOL
    return sol, stage, ok, status


def solve(
    problem: RotorProblem,
    options: SolverOptions | None = None,
    *,
    warm_start: OcpResult | None = None,
) -> OcpResult:
    """Maximise Xp (or Xp / T) over periodic rotor profiles; never raises for solver failures."""
    options = options or SolverOptions()
    stages: list[StageStats] = []
    if not problem.free_period and problem.mean_speed > problem.w_max:
        return OcpResult(
            problem,
            Status.INFEASIBLE,
            f"mean speed {problem.mean_speed} above w_max {problem.w_max}: w <= w_max bounds the mean",
            math.nan,
            math.nan,
            problem.T,
        )
    feasible, message, feasibility_stages = decide_rotor_feasibility(
        problem, options.intervals, options.degree
    )
    stages.extend(feasibility_stages)
    const_ref = constant_speed_steady_state(problem)
    reference = const_ref.trajectory
    if not feasible:
        result = OcpResult(
            problem,
            Status.INFEASIBLE,
            f"locally infeasible (IPOPT: {message}): no periodic rotor profile found "
            f"meeting N >= {problem.normal_reaction_margin}, w <= {problem.w_max}, "
            f"|u| <= {problem.u_max}",
            math.nan,
            math.nan,
            problem.T,
        )
        result.stages = stages
        result.set_constant_speed(const_ref)
        return result

    exact = Formulation.EXACT
    ref_segments = contact_segments(reference.tau, reference.V)
    candidates: list[tuple[OcpResult, bool, str]] = []
    sequences = list(options.sequences)
    warm_traj = None
    if warm_start is not None and warm_start.tau.size:
        warm_traj = trajectory_of(warm_start)
        if warm_start.modes and tuple(warm_start.modes) in sequences:
            sequences.remove(tuple(warm_start.modes))
        if warm_start.modes:
            sequences.insert(0, tuple(warm_start.modes))

    for seq in sequences:
        # Rotations of the sequence matter only when alpha(0) is fixed.
        rotations = (
            [seq] if problem.alpha0 is None else [seq[k:] + seq[:k] for k in range(len(seq))]
        )
        for rot in rotations:
            starts = []
            if warm_traj is not None and warm_start.modes and tuple(rot) == tuple(warm_start.modes):
                starts.append(("warm", warm_traj, np.asarray(warm_start.durations, float)))
            durations, shift = durations_for(rot, ref_segments, problem.T)
            if problem.alpha0 is not None:
                shift = 0.0
            starts.append(("constant_speed", reference.shifted(shift), durations))
            for label, traj, dur in starts:
                counts = split_intervals(dur, options.intervals)
                transcription = Transcription(
                    problem, rot, counts, options.degree, exact, ipopt_options=options.ipopt()
                )
                name = f"{'-'.join(m.value for m in rot)} from {label}"
                sol, stage, ok, status = _run(transcription, traj.guess(dur), name)
                stages.append(stage)
                res = _fill_result(
                    problem,
                    transcription,
                    sol,
                    Status.CONVERGED if ok else Status.NOT_CONVERGED,
                    status,
                )
                candidates.append((res, ok, status))
    converged = [c[0] for c in candidates if c[1]]
    if converged:
        best = max(converged, key=lambda r: r.objective)
        # Re-mesh: intervals in proportion to the optimal phase durations (vanished
        # phases keep the minimum), warm-started by interpolation of the optimum.
        counts = split_intervals(np.maximum(best.durations, 1e-3 * problem.T), options.intervals)
        if tuple(counts) != tuple(best.raw["counts"]):
            transcription = Transcription(
                problem, best.modes, counts, options.degree, exact, ipopt_options=options.ipopt()
            )
            traj = trajectory_of(best)
            name = f"{'-'.join(m.value for m in best.modes)} re-meshed"
            sol, stage, ok, status = _run(transcription, traj.guess(best.durations), name)
            stages.append(stage)
            if ok and sol["objective"] >= best.objective - 1e-6 * max(1.0, abs(best.objective)):
                best = _fill_result(problem, transcription, sol, Status.CONVERGED, status)
    else:
        best = min((c[0] for c in candidates), key=lambda r: -r.objective)
        if all(c[2] in INFEASIBLE for c in candidates):
            best.status = Status.INFEASIBLE

    if (
        options.keep_best_of_warm_start
        and warm_start is not None
        and warm_start.converged
        and problem.relaxes(warm_start.problem)
        and (not best.converged or warm_start.objective > best.objective + 1e-9)
    ):
        kept = _relabel(warm_start, problem)
        stages.append(
            StageStats("kept warm start (relaxed solve found less)", 0, 0.0, "kept", kept.objective)
        )
        best = kept

    if options.formulation is Formulation.SMOOTHED and best.converged:
        best = _smoothed_polish(problem, best, options, stages)
    best.stages = stages
    best.set_constant_speed(const_ref)
    if options.verify and best.tau.size:
        from ocp.verify import verify

        start = time.perf_counter()
        best.verification = verify(best, periods=options.verify_periods)
        stages.append(
            StageStats(
                "verify",
                0,
                time.perf_counter() - start,
                "passed" if best.verification.passed else "failed",
            )
        )
        if options.prefer_verified and not best.verification.passed and best.converged:
            # The best periodic orbit fails verification (typically: it is not the motion
            # reached from rest). Try the next converged candidates in objective order;
            # the stage list keeps the record of the rejected one.
            others = sorted((r for r in converged if r is not best), key=lambda r: -r.objective)
            for other in others[:3]:
                start = time.perf_counter()
                other.verification = verify(other, periods=options.verify_periods)
                name = f"verify next: {'-'.join(m.value for m in other.modes)} Xp={other.Xp:.5f}"
                stages.append(
                    StageStats(
                        name,
                        0,
                        time.perf_counter() - start,
                        "passed" if other.verification.passed else "failed",
                        other.objective,
                    )
                )
                if other.verification.passed:
                    rejected = best
                    best = other
                    best.message = (
                        f"{best.message}; best orbit Xp={rejected.Xp:.5f} "
                        f"({'-'.join(m.value for m in rejected.modes)}) failed verification: "
                        f"{rejected.verification.message}"
                    )
                    break
        best.stages = stages
        best.set_constant_speed(const_ref)
    if problem.free_period:
        best.best_constant_speed, best.Vp_best_constant_speed = best_constant_speed(problem)
    return best


def _relabel(result: OcpResult, problem: RotorProblem) -> OcpResult:
    import copy

    kept = copy.copy(result)
    kept.problem = problem
    kept.verification = None
    kept.origin = "kept_warm_start"
    return kept


def _smoothed_polish(
    problem: RotorProblem,
    exact_result: OcpResult,
    options: SolverOptions,
    stages,
    fixed_control: tuple[float, float] | None = None,
) -> OcpResult:
    """The smoothed (arctan, eta) optimum on the exact optimum's mode-adapted mesh."""
    counts = exact_result.raw["counts"]
    transcription = Transcription(
        problem,
        exact_result.modes,
        counts,
        options.degree,
        Formulation.SMOOTHED,
        fixed_durations=exact_result.durations,
        fixed_control=fixed_control,
        ipopt_options=options.ipopt(),
    )
    traj = trajectory_of(exact_result)
    guess = traj.guess(exact_result.durations)
    forces = numpy_functions()["forces"]
    exact_V, control = guess.V, guess.u

    def creeping_V(t):
        # Where the exact solution sticks, the smoothed law creeps at the velocity that
        # balances the force, FX = (2/pi) mu N arctan(eta V): a far better start for
        # Newton than V = 0, where arctan(eta V) is steepest.
        t = np.asarray(t, float)
        v = exact_V(t)
        fx, normal = forces(guess.alpha(t), guess.w(t), control(t), problem.beta)
        ratio = np.clip(fx / np.maximum(problem.mu * normal, 1e-12), -0.999, 0.999)
        creep = np.tan(0.5 * np.pi * ratio) / problem.eta
        return np.where(np.abs(v) < 1e-9, creep, v)

    guess.V = creeping_V
    sol, stage, ok, status = _run(transcription, guess, f"smoothed eta={problem.eta:g}")
    stage.name = f"smoothed eta={problem.eta:g} on mode-adapted mesh"
    stages.append(stage)
    res = _fill_result(
        problem, transcription, sol, Status.CONVERGED if ok else Status.NOT_CONVERGED, status
    )
    return res


def solve_fixed_rotor(
    problem: RotorProblem,
    speed: float | None = None,
    options: SolverOptions | None = None,
) -> OcpResult:
    """The OCP with the control fixed, ``u = 0`` and ``w = speed`` (default the mean speed).

    A periodic boundary-value problem for the box (switch times free): its Xp must be
    the constant-speed steady state of the simulator. ``problem.mean_speed`` is set to
    ``speed`` so that one revolution takes the period.
    """
    options = options or SolverOptions()
    speed = problem.mean_speed if speed is None else float(speed)
    problem = problem.replace(mean_speed=speed, period=None, free_period=False)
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
        fixed_control=(0.0, speed),
        ipopt_options=options.ipopt(),
    )
    guess = reference.shifted(shift).guess(durations)
    sol, stage, ok, status = _run(
        transcription, guess, "fixed rotor " + "-".join(m.value for m in sequence)
    )
    result = _fill_result(
        problem, transcription, sol, Status.CONVERGED if ok else Status.NOT_CONVERGED, status
    )
    stages = [stage]
    if options.formulation is Formulation.SMOOTHED and result.converged:
        result = _smoothed_polish(problem, result, options, stages, fixed_control=(0.0, speed))
    result.stages = stages
    result.set_constant_speed(const_ref)
    return result


# -- families ------------------------------------------------------------------------------
def solve_family(
    problem: RotorProblem,
    name: str,
    values: Iterable[float],
    options: SolverOptions | None = None,
    progress: Callable[[OcpResult], None] | None = None,
) -> list[OcpResult]:
    """The optimum along one parameter (``mu``, ``beta``, ``w_max``, ...), by continuation.

    Each solve is warm-started from the previous solution (its mode sequence first, its
    profile as the guess); the constant-speed guesses are still tried.
    """
    results = []
    previous = None
    for value in values:
        result = solve(problem.replace(**{name: float(value)}), options, warm_start=previous)
        results.append(result)
        if progress:
            progress(result)
        if result.converged:
            previous = result
    return results


def solve_bounds_path(
    problems: Sequence[RotorProblem], options: SolverOptions | None = None
) -> list[OcpResult]:
    """Solve problems ordered from tight to relaxed, each warm-started from the previous.

    With ``keep_best_of_warm_start`` the optima are then non-decreasing along the path
    wherever each problem relaxes its predecessor.
    """
    return solve_family_list(problems, options)


def solve_family_list(
    problems: Sequence[RotorProblem], options: SolverOptions | None = None
) -> list[OcpResult]:
    results = []
    previous = None
    for problem in problems:
        result = solve(problem, options, warm_start=previous)
        results.append(result)
        if result.converged:
            previous = result
    return results


def solve_grid(
    problems: Sequence[RotorProblem],
    options: SolverOptions | None = None,
    client=None,
) -> list[dict]:
    """Independent OCPs (e.g. a (mu, beta) grid), optionally on a ``dask.distributed`` client.

    Returns ``summary()`` dicts (picklable, small). Without a client a plain loop is used.
    """
    if client is None:
        return [_solve_summary(p, options) for p in problems]
    futures = client.map(_solve_summary, list(problems), options=options, pure=False)
    return client.gather(futures)


def _solve_summary(problem: RotorProblem, options: SolverOptions | None = None) -> dict:
    return solve(problem, options).summary()


def grid_dataset(
    base: RotorProblem,
    axes: dict[str, Sequence[float]],
    options: SolverOptions | None = None,
    client=None,
):
    """A Cartesian grid of OCPs (e.g. ``{"mu": [...], "beta": [...]}``) as an ``xarray.Dataset``.

    Points are independent solves (``solve_grid``; on ``client`` with Dask). Variables:
    ``Xp``, ``Xp_verified``, ``Xp_constant_speed`` (NaN where the constant speed lifts
    off: ``constant_speed_lifts_off`` = 1), ``gain`` (``gain_over_constant_speed``, in
    Xp, or in Vp with a free period: attribute ``gain_measure``),
    ``gain_over_best_constant_speed`` (free period only), ``converged`` and
    ``verification_passed`` (1/0), ``iterations`` (IPOPT, all stages): all
    deterministic for the same inputs and commit. ``wall_time_s`` is the one
    machine-dependent variable (wall time of the solve stages, excluding verification):
    ignore it when comparing files. Attributes: ``problem_*`` (the base problem),
    ``solver_*`` (options) and the ``capsule.provenance.provenance()`` keys (package,
    version, commit, dirty, model).
    """
    import dataclasses
    import itertools

    import xarray as xr

    from ocp.result import provenance_attributes

    options = options or SolverOptions()
    names = list(axes)
    values = [np.asarray(axes[n], float) for n in names]
    points = list(itertools.product(*values))
    problems = [base.replace(**dict(zip(names, map(float, p), strict=True))) for p in points]
    summaries = solve_grid(problems, options, client)
    shape = tuple(len(v) for v in values)

    def field(key, cast=float):
        data = np.array([np.nan if s.get(key) is None else cast(s[key]) for s in summaries], float)
        return (names, data.reshape(shape))

    def flag(test):
        return (names, np.array([test(s) for s in summaries], float).reshape(shape))

    ds = xr.Dataset(
        {
            "Xp": field("Xp"),
            "Xp_verified": field("Xp_verified"),
            "Xp_constant_speed": field("Xp_constant_speed"),
            "constant_speed_lifts_off": flag(
                lambda s: s.get("constant_speed_regime") == "lift_off"
            ),
            "gain": field("gain_over_constant_speed"),
            "gain_over_best_constant_speed": field("gain_over_best_constant_speed"),
            "converged": flag(lambda s: s["status"] == "converged"),
            "verification_passed": field("verification_passed", lambda v: float(bool(v))),
            "iterations": field("iterations"),
            "wall_time_s": field("solve_time_s"),
        },
        coords=dict(zip(names, values, strict=True)),
    )
    ds["Xp_constant_speed"].attrs["meaning"] = "NaN where the constant mean speed lifts off"
    ds["gain"].attrs["meaning"] = "gain_over_constant_speed (measure: attribute gain_measure)"
    ds["wall_time_s"].attrs.update(
        {
            "units": "s",
            "meaning": "wall time of the solve stages (verification excluded)",
            "deterministic": "no: machine and load dependent; ignore when comparing files",
        }
    )
    ds.attrs.update({f"problem_{k}": str(v) for k, v in base.as_dict().items()})
    ds.attrs.update(
        {
            f"solver_{f.name}": str(getattr(options, f.name))
            for f in dataclasses.fields(options)
            if f.name != "ipopt_options"
        }
    )
    ds.attrs["gain_measure"] = "Vp" if base.free_period else "Xp"
    ds.attrs.update(provenance_attributes())
    return ds
