"""Robust rotor programs: one program for a floor whose friction is known only to a range.

``solve_robust(RotorProblem(mu=(0.3, 0.5)))`` finds the rotor speed program that
maximises the worst case (``objective="worst"``, max-min) or the mean (``"mean"``) of
the displacement per period Xp over *scenarios*, values of the uncertain parameters
(``ocp.uncertain``). All scenarios share the one rotor program; each has its own
periodic box motion, with its own collocation states and contact-mode durations.

The scenario NLP (``ScenarioTranscription``). The period is cut into *segments* at
every contact switch of every scenario, so that each segment has one contact mode per
scenario (the segment table, e.g. ``(("+", "+"), ("0", "+"), ("0", "0"), ...)``); a
segment's duration is free (shared: the rotor program's switch times) and its
intervals carry the shared piecewise-constant control ``u``. Per scenario ``s`` the
collocation of ``ocp.transcription`` (the same interval functions, at that scenario's
physics): states ``(X_s, V_s, alpha_s, w_s)`` at the Radau points, the mode's slip
dynamics, sign and static-friction rows, the static-friction test where a slip
starts, ``V_s`` periodic. The rotor rows are the same for every scenario (they depend
on ``alpha, w, u`` only): the rotor's periodicity and ``N >= margin`` are stated once,
the copies ``alpha_s, w_s`` start from the shared ``alpha(0), w(0)`` and follow the
same ``u``, hence are equal. The worst case is an epigraph variable ``t``: maximise
``t`` subject to ``Xp_s >= t``; the mean maximises ``sum_s Xp_s / S``. With one
scenario both objectives are its Xp, and the NLP is that of
``ocp.sequence.solve_sequence`` (the same variables, rows and row order; a one-point
range starts it at the nominal optimum's primal-dual solution).

The segment table comes from the motion itself: the current program (first the
nominal optimum at the range's midpoint, ``ocp.sequence.solve_sequence``) is
re-simulated from rest at each scenario (the compiled exact stick-slip kernel of
``ocp.verify``), and the scenarios' switch times are merged (segments shorter than
``MIN_SEGMENT`` of the period are absorbed by a neighbour). A solve whose durations
shrink a segment to zero or whose re-simulated modes differ is rebuilt from its own
re-simulation, at most ``MAX_REBUILDS`` times per scenario set.

Scenarios (the solver's choice): the range's ends (every corner for several uncertain
parameters), then, while the worst case of the re-simulated Xp over the check grid
(``check_points`` evenly spaced values per parameter, at least 21) is more than
``tolerance`` (0.1 %) below the worst case over the scenarios, the check point of
that worst case is added (at most ``max_scenarios``). A list of values is its own
check grid and every value a scenario.

Everything reported is re-simulated from rest (exact stick-slip, as ``ocp.verify``),
never a collocation value: the curve ``Xp(mu)`` over the check grid of the robust
program, of the nominal optimum at the midpoint, and of the constant speed at the same
mean speed (the only constant speed with a fixed period), and the regret of the robust
program against each check point's own optimum (the nominal mode sequence and mesh,
warm-started along the grid).

Defaults (``RobustSettings``), chosen to keep the default robust problem (``mu`` in
``[0.3, 0.5]``, the basic dataset's bounds) small on one core (its cost against a
nominal solve: ``benchmarks/bench_robust.py``): the nominal optimum on 24 intervals (the coarse
screening mesh of ``ocp.SolverOptions``) with the sequence ``+0-`` (forward slip,
stick, backward slip: the basic dataset's optimum at the default bounds); each
scenario NLP on 24 intervals shared out by segment duration plus ``MIN_INTERVALS``
per segment, with ``N`` checked about ``T / 1000`` apart on its longest interval too;
IPOPT to ``1e-8`` (one retry of a failed scenario NLP with the toolkit's defaults);
21 check points, at most 6 scenarios, the 0.1 % tolerance.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi
import numpy as np

from ocp.guesses import contact_segments
from ocp.problem import Formulation, Mode, RotorProblem, parse_mode_sequence
from ocp.result import OcpResult, StageStats, Status
from ocp.settings import ipopt_options as ipopt_defaults
from ocp.transcription import (
    default_checks,
    interval_function,
    named_slices,
    split_intervals,
)
from ocp.uncertain import Interval, UncertaintyError

OBJECTIVES = ("worst", "mean")
AXIS_LABELS = {
    "mu": r"friction coefficient $\mu$",
    "delta": r"Stribeck decay $\delta$",
    "mu_static": r"static friction coefficient $\mu_s$",
}
DEFAULT_MODES = "+0-"
DETAILED_PHASE = 0.0  # first try: every contact phase of every scenario
DETAILED_MAX_ITER = 150  # its IPOPT iterations (the converging solves take far fewer)
MIN_PHASE = 2e-2  # of T: then a scenario's shorter contact phases are absorbed
MIN_SEGMENT = 2e-3  # of T: shorter merged segments are absorbed by a neighbour
MIN_INTERVALS = 3  # per segment of a scenario NLP with several scenarios
MAX_REBUILDS = 3
MAX_CHECKS = 400  # N checks per interval at most (ScenarioTranscription)
SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
FEASIBILITY_TOL = 1e-6


@dataclass(frozen=True)
class RobustSettings:
    """The robust solve's knobs (see the module docstring for what each does)."""

    mesh: int = 24
    modes: str = DEFAULT_MODES
    check_points: int = 21
    max_scenarios: int = 6
    tolerance: float = 1e-3
    max_iter: int = 600
    compare: bool = True  # the nominal program's and the constant speed's curves
    own_optima: bool = True  # with compare: each check point's own optimum (the regret)
    ipopt: tuple = (
        ("ipopt.tol", 1e-8),
        ("ipopt.acceptable_tol", 1e-6),
        ("ipopt.acceptable_iter", 5),
    )
    """IPOPT options of the scenario NLPs (``ocp.settings.IPOPT_DEFAULTS`` otherwise):
    the worst case is a nonsmooth maximum, whose endgame at ``1e-9`` costs many
    iterations for digits far below the check grid's 0.1 %."""

    def __post_init__(self) -> None:
        for name, low, high in (
            ("mesh", 8, 1000),
            ("check_points", 21, 1001),  # at least 21 verified points per parameter
            ("max_scenarios", 2, 50),
            ("max_iter", 1, 100_000),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise UncertaintyError(
                    f"{name} must be an integer in [{low}, {high}], got {value!r}"
                )
        if not 0.0 < self.tolerance < 1.0:
            raise UncertaintyError(f"tolerance must be in (0, 1), got {self.tolerance!r}")
        parse_mode_sequence(self.modes)


@dataclass
class Program:
    """A periodic piecewise-constant rotor program (``ocp.verify``'s replay input)."""

    knots: np.ndarray
    u: np.ndarray
    alpha0: float
    w0: float

    @classmethod
    def of(cls, result: OcpResult) -> Program:
        """The rotor program of an optimum (knots from 0, its ``alpha(0)``, ``w(0)``)."""
        return cls(
            np.asarray(result.knots, float) - float(result.knots[0]),
            np.asarray(result.u_intervals, float),
            float(result.alpha[0]),
            float(result.w[0]),
        )

    @property
    def T(self) -> float:
        """The period (the last knot)."""
        return float(self.knots[-1])


@dataclass
class Motion:
    """The periodic motion a program reaches from rest at one scenario (exact kernel)."""

    Xp: float
    settled: bool
    tau: np.ndarray
    X: np.ndarray
    V: np.ndarray


def motion_from_rest(problem: RotorProblem, program: Program, trace: bool = False) -> Motion:
    """Re-simulate ``program`` from ``X = V = 0`` until two periods agree (``ocp.verify``)."""
    from capsule.kernels.rotor_program import R_V_END, R_XP
    from ocp.verify import MAX_PERIODS, SETTLE_TOLERANCE, run_kernel

    ran, record, samples = run_kernel(
        problem,
        program.knots,
        program.u,
        program.alpha0,
        program.w0,
        0.0,
        MAX_PERIODS,
        SETTLE_TOLERANCE,
        trace=trace,
    )
    settled = ran >= 2 and (
        abs(record[-1, R_XP] - record[-2, R_XP]) <= SETTLE_TOLERANCE
        and abs(record[-1, R_V_END] - record[-2, R_V_END]) <= SETTLE_TOLERANCE
    )
    Xp = float(record[-1, R_XP]) if settled else math.nan
    return Motion(Xp, bool(settled), samples[:, 0], samples[:, 1], samples[:, 2])


def curve(problems: Sequence[RotorProblem], program: Program) -> np.ndarray:
    """Xp reached from rest by one program at each problem (NaN where it does not settle)."""
    return np.array([motion_from_rest(p, program).Xp for p in problems])


def lift_off(problem: RotorProblem, program: Program) -> bool:
    """``N`` below the margin on ``ocp.verify``'s dense grid (the rotor alone sets ``N``)."""
    from ocp.profiles import NORMAL_MARGIN_TOLERANCE
    from ocp.verify import dense_checks

    minimum, *_ = dense_checks(problem.beta, program.knots, program.u, program.alpha0, program.w0)
    return minimum < problem.normal_reaction_margin - NORMAL_MARGIN_TOLERANCE


# -- the scenario NLP -----------------------------------------------------------------


def segment_table(
    motions: Sequence[Motion], T: float, min_phase: float = 0.0
) -> tuple[list[tuple[Mode, ...]], np.ndarray]:
    """Segments with one mode per scenario, from each scenario's re-simulated motion.

    Each scenario's contact phases shorter than ``min_phase`` of the period (a slip
    blip where the program holds the force on the static limit of another scenario's
    friction) are absorbed by a neighbour first: the NLP then decides whether the
    phase exists. Returns the table (one tuple of modes per segment, in time order
    from ``tau = 0``) and the segment durations (summing to ``T``).
    """
    timelines = [_without_blips(contact_segments(m.tau, m.V), min_phase * T) for m in motions]
    cuts = {0.0, T}
    for segments in timelines:
        cuts.update(min(max(b, 0.0), T) for _, _, b in segments)
    cuts = sorted(cuts)
    # absorb short segments: drop the cut that ends each (the last: the one before it)
    floor = MIN_SEGMENT * T
    changed = True
    while changed and len(cuts) > 2:
        changed = False
        for i in range(1, len(cuts)):
            if cuts[i] - cuts[i - 1] < floor:
                del cuts[i if i < len(cuts) - 1 else i - 1]
                changed = True
                break

    def mode_at(segments, t):
        for mode, a, b in segments:
            if a <= t <= b:
                return mode
        return segments[-1][0]

    table, durations = [], []
    for a, b in itertools.pairwise(cuts):
        row = tuple(mode_at(s, 0.5 * (a + b)) for s in timelines)
        if table and table[-1] == row:
            durations[-1] += b - a
        else:
            table.append(row)
            durations.append(b - a)
    return table, np.asarray(durations, float)


def _without_blips(segments, floor: float) -> list[tuple[Mode, float, float]]:
    """``(mode, start, end)`` phases with those shorter than ``floor`` merged into a
    neighbour (the previous one; the next for the first), shortest first."""
    phases = [[m, float(a), float(b)] for m, a, b in segments]
    while len(phases) > 1:
        shortest = min(range(len(phases)), key=lambda i: phases[i][2] - phases[i][1])
        if phases[shortest][2] - phases[shortest][1] >= floor:
            break
        if shortest > 0:
            phases[shortest - 1][2] = phases[shortest][2]
        else:
            phases[1][1] = phases[0][1]
        del phases[shortest]
        merged = [phases[0]]
        for phase in phases[1:]:
            if phase[0] is merged[-1][0]:
                merged[-1][2] = phase[2]
            else:
                merged.append(phase)
        phases = merged
    return [(m, a, b) for m, a, b in phases]


class ScenarioTranscription:
    """The robust NLP: one control on shared segments, one box motion per scenario.

    ``problems``: one ``RotorProblem`` per scenario (same rotor bounds and period,
    its own friction values); ``table``: per segment the mode of each scenario;
    ``counts``: intervals per segment; ``objective``: ``worst`` or ``mean``.
    """

    def __init__(
        self,
        problems: Sequence[RotorProblem],
        table: Sequence[Sequence[Mode]],
        counts: Sequence[int],
        objective: str = "worst",
        degree: int = 3,
        ipopt_options: dict | None = None,
        durations: Sequence[float] | None = None,
    ) -> None:
        self.problems = tuple(problems)
        self.table = tuple(tuple(Mode(m) for m in row) for row in table)
        self.counts = tuple(int(c) for c in counts)
        self.objective = objective
        self.degree = int(degree)
        self.checks = default_checks(sum(self.counts))
        if durations is not None and len(self.problems) > 1:
            # N dips between check points by ~ (spacing)^2: keep the spacing about T / 1000
            # on the longest interval too (segments are uneven), with room to grow 2x.
            longest = float(np.max(np.asarray(durations, float) / self.counts))
            spacing = self.problems[0].T / 1000.0
            self.checks = min(MAX_CHECKS, max(self.checks, math.ceil(2 * longest / spacing) + 1))
        self._build()
        self.solver = casadi.nlpsol(
            "robust_ocp",
            "ipopt",
            {"x": self._x, "f": self._f, "g": self._g},
            ipopt_defaults(ipopt_options or {}),
        )

    @property
    def scenarios(self) -> int:
        """The number of scenarios (box motions) of the NLP."""
        return len(self.problems)

    @property
    def epigraph(self) -> bool:
        """The worst case of several scenarios (of one, it is its Xp: no ``t``)."""
        return self.objective == "worst" and self.scenarios > 1

    def _build(self) -> None:
        from derivation.numeric import casadi_functions

        pr = self.problems[0]
        S, d, n_seg = self.scenarios, self.degree, len(self.table)
        forces = casadi_functions()["forces"]
        tau_root = casadi.collocation_points(d, "radau")
        self.tau_root = np.array(tau_root)
        inf = np.inf
        sizes = [("h", n_seg)]
        if self.epigraph:
            sizes.append(("t", 1))
        sizes.append(("rotor0", 2))
        sizes += [(f"box0_{s}", 2) for s in range(S)]
        for p, n in enumerate(self.counts):
            sizes.append((f"u{p}", n))
            sizes += [(f"zc{s}_{p}", 4 * d * n) for s in range(S)]
        index = named_slices(sizes)
        offset = index["end"].stop
        x = casadi.MX.sym("x", offset)
        lbx, ubx = np.full(offset, -inf), np.full(offset, inf)
        gs, lbg, ubg = [], [], []

        def con(expr, lb, ub):
            gs.append(casadi.vec(expr))
            n = int(expr.numel())
            lbg.append(
                np.broadcast_to(lb, expr.shape).ravel(order="F") if np.ndim(lb) else np.full(n, lb)
            )
            ubg.append(
                np.broadcast_to(ub, expr.shape).ravel(order="F") if np.ndim(ub) else np.full(n, ub)
            )

        def state_bounds(mode):
            lb, ub = [-inf, -inf, -inf, 0.0], [inf, inf, inf, pr.w_max]
            if mode is Mode.STICK:
                lb[1] = ub[1] = 0.0
            elif mode is Mode.FORWARD:
                lb[1] = 0.0
            else:
                ub[1] = 0.0
            return lb, ub

        h = x[index["h"]]
        lbx[index["h"]], ubx[index["h"]] = 0.0, pr.T
        con(casadi.sum1(h) - pr.T, 0.0, 0.0)
        rotor0 = x[index["rotor0"]]
        lbx[index["rotor0"]] = [-inf if pr.alpha0 is None else pr.alpha0, 0.0]
        ubx[index["rotor0"]] = [inf if pr.alpha0 is None else pr.alpha0, pr.w_max]
        margin = pr.normal_reaction_margin + 1e-4  # Transcription's normal_reaction_backoff
        displacements = []
        for s, problem in enumerate(self.problems):
            law = problem.model.friction
            static_bound = problem.model.casadi("static_bound")
            modes = [row[s] for row in self.table]
            lb0, ub0 = state_bounds(modes[0])
            lbx[index[f"box0_{s}"]] = [0.0, lb0[1]]
            ubx[index[f"box0_{s}"]] = [0.0, ub0[1]]
            z0 = casadi.vertcat(x[index[f"box0_{s}"]], rotor0)
            z_prev, boundaries = z0, []
            for p, (mode, n) in enumerate(zip(modes, self.counts, strict=True)):
                fn, lower, upper = interval_function(
                    problem, mode, d, Formulation.EXACT, self.checks, margin
                )
                lb, ub = state_bounds(mode)
                lbx[index[f"u{p}"]], ubx[index[f"u{p}"]] = -pr.u_max, pr.u_max
                lbx[index[f"zc{s}_{p}"]] = np.tile(lb, d * n)
                ubx[index[f"zc{s}_{p}"]] = np.tile(ub, d * n)
                U = casadi.reshape(x[index[f"u{p}"]], 1, n)
                ZC = casadi.reshape(x[index[f"zc{s}_{p}"]], 4 * d, n)
                ends = ZC[4 * (d - 1) :, :]
                starts = casadi.horzcat(z_prev, ends[:, : n - 1]) if n > 1 else z_prev
                residual, path = fn.map(n)(starts, ZC, U, casadi.repmat(h[p] / n, 1, n))
                if mode is Mode.STICK:
                    # As ocp.transcription: V rows of intervals whose entering V is fixed
                    # too read 0 = 0; only an entering slip's rows stay.
                    entering = 1 if p > 0 and modes[p - 1] is not Mode.STICK else 0
                    if entering:
                        con(residual[:, 0], 0.0, 0.0)
                    if n > entering:
                        kept = [i for i in range(4 * d) if i % 4 != 1]
                        con(residual[kept, entering:], 0.0, 0.0)
                else:
                    con(residual, 0.0, 0.0)
                # N (rotor only) once; each scenario's static-friction rows.
                first = 0 if s == 0 else self.checks
                if path.shape[0] > first:
                    rows = path[first:, :]
                    con(
                        rows,
                        np.tile(lower[first:, None], (1, n)),
                        np.tile(upper[first:, None], (1, n)),
                    )
                z_prev = ends[:, n - 1]
                boundaries.append((p, z_prev))
            for p, z_b in boundaries:
                q = (p + 1) % n_seg
                mode, before = modes[q], modes[p]
                if mode is before or mode is Mode.STICK:
                    continue
                fx, normal = forces(z_b[2], z_b[3], x[index[f"u{q}"]][0], problem.beta)
                sign = 1.0 if mode is Mode.FORWARD else -1.0
                con(sign * fx - static_bound(normal, *law), 0.0, inf)
            if not modes[0] is modes[-1] is Mode.STICK:  # else both V are fixed at 0
                con(z_prev[1] - z0[1], 0.0, 0.0)
            if s == 0:
                con(z_prev[2] - z0[2] - 2.0 * np.pi, 0.0, 0.0)
                con(z_prev[3] - z0[3], 0.0, 0.0)
            displacements.append(z_prev[0] - z0[0])
        if self.epigraph:
            t = x[index["t"]]
            for xp in displacements:
                con(xp - t, 0.0, inf)
            self._f = -t
        else:
            self._f = -sum(displacements) / S
        self._displacements = casadi.Function("Xp", [x], [casadi.vertcat(*displacements)])
        self._x, self._g = x, casadi.vertcat(*gs)
        self._lbx, self._ubx = lbx, ubx
        self._lbg, self._ubg = np.concatenate(lbg), np.concatenate(ubg)
        self._index = index

    def initial_vector(
        self, program: Program, motions: Sequence[Motion], durations: np.ndarray
    ) -> np.ndarray:
        """The variable vector from a program and each scenario's re-simulated motion."""
        from ocp.verify import rotor_states

        ix, d = self._index, self.degree
        x = np.zeros(self._x.numel())
        durations = np.asarray(durations, float)
        x[ix["h"]] = durations
        x[ix["rotor0"]] = [program.alpha0, program.w0]
        knots = np.concatenate([[0.0], np.cumsum(np.repeat(durations / self.counts, self.counts))])
        col = knots[:-1, None] + np.diff(knots)[:, None] * self.tau_root[None, :]
        mids = 0.5 * (knots[:-1] + knots[1:])
        i = np.clip(np.searchsorted(program.knots, mids, "right") - 1, 0, len(program.u) - 1)
        u = program.u[i]
        alpha, w, _, _ = rotor_states(
            program.knots,
            program.u,
            program.alpha0,
            program.w0,
            np.clip(col.ravel(), 0.0, program.T),
        )
        if "t" in ix:
            x[ix["t"]] = min(m.Xp for m in motions)
        k = 0
        for p, n in enumerate(self.counts):
            x[ix[f"u{p}"]] = u[k : k + n]
            k += n
        for s, m in enumerate(motions):
            x[ix[f"box0_{s}"]] = [0.0, float(m.V[0])]
            X = np.interp(col.ravel(), m.tau, m.X)
            V = np.interp(col.ravel(), m.tau, m.V)
            states = np.stack([X, V, alpha, w])  # 4 x (intervals * d)
            k = 0
            for p, n in enumerate(self.counts):
                block = states[:, k * d : (k + n) * d]
                x[ix[f"zc{s}_{p}"]] = block.T.ravel()
                k += n
        return np.clip(x, self._lbx, self._ubx)

    def solve(self, x0, lam_x0=None, lam_g0=None) -> dict:
        """IPOPT from ``x0`` (and multipliers): solution, status, Xp of every scenario."""
        from ocp.transcription import interruptible

        args = dict(x0=x0, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        if lam_x0 is not None:
            args.update(lam_x0=lam_x0, lam_g0=lam_g0)
        with interruptible():
            sol = self.solver(**args)
        stats = self.solver.stats()
        xs = np.array(sol["x"]).ravel()
        g = np.array(sol["g"]).ravel()
        violation = max(
            float(np.max(np.maximum(self._lbg - g, 0.0), initial=0.0)),
            float(np.max(np.maximum(g - self._ubg, 0.0), initial=0.0)),
        )
        status = str(stats.get("return_status", "unknown"))
        return {
            "x": xs,
            "lam_x": np.array(sol["lam_x"]).ravel(),
            "lam_g": np.array(sol["lam_g"]).ravel(),
            "status": status,
            "iterations": int(stats.get("iter_count", 0)),
            "ok": status in SUCCESS and violation < FEASIBILITY_TOL,
            "objective": -float(sol["f"]),
            "Xp": np.asarray(self._displacements(xs), float).ravel(),
        }

    def program(self, xs: np.ndarray) -> Program:
        """The shared rotor program of a variable vector."""
        ix = self._index
        durations = np.maximum(xs[ix["h"]], 0.0)
        knots = np.concatenate([[0.0], np.cumsum(np.repeat(durations / self.counts, self.counts))])
        u = np.concatenate([xs[ix[f"u{p}"]] for p in range(len(self.counts))])
        from ocp.profiles import clean_knots

        knots, u = clean_knots(knots, u)
        a0, w0 = xs[ix["rotor0"]]
        return Program(np.asarray(knots, float), np.asarray(u, float), float(a0), float(w0))

    def durations(self, xs: np.ndarray) -> np.ndarray:
        """The segment durations of a variable vector."""
        return np.maximum(xs[self._index["h"]], 0.0)


# -- the robust solve -------------------------------------------------------------------


@dataclass
class RobustResult:
    """A robust rotor program, its scenarios and its verified curve over the range.

    ``check_values`` (one dict per check point), ``check_Xp``: the robust program's Xp
    re-simulated from rest there; ``worst_case_Xp`` their minimum (NaN when a point
    does not settle or lifts off) at ``worst_case_values``. ``scenarios``: the values
    the NLP used; ``robust``: ``"worst"`` or ``"mean"``. ``optimum``: the program as an
    ``OcpResult`` at the worst-case scenario (profiles, knots, verification).
    Comparisons (``compare``): ``nominal_Xp`` and ``constant_speed_Xp`` over the same
    grid, ``own_Xp`` each point's own optimum and ``regret = own_Xp - check_Xp``.
    """

    problem: RotorProblem
    robust: str
    status: Status
    message: str
    optimum: OcpResult
    nominal: OcpResult
    names: tuple[str, ...]
    scenarios: list[dict[str, float]]
    check_values: list[dict[str, float]]
    check_Xp: np.ndarray
    scenario_Xp: np.ndarray
    nominal_Xp: np.ndarray = field(default_factory=lambda: np.zeros(0))
    constant_speed_Xp: np.ndarray = field(default_factory=lambda: np.zeros(0))
    own_Xp: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stages: list[StageStats] = field(default_factory=list)
    lift_off: bool = False
    settings: RobustSettings = field(default_factory=RobustSettings)

    @property
    def converged(self) -> bool:
        """The last scenario NLP converged and the check grid met the tolerance."""
        return self.status is Status.CONVERGED

    @property
    def worst_index(self) -> int:
        """Index of the check point of the lowest re-simulated Xp."""
        values = np.where(np.isfinite(self.check_Xp), self.check_Xp, -np.inf)
        return int(np.argmin(values))

    @property
    def worst_case_Xp(self) -> float:
        """The lowest Xp re-simulated from rest over the check grid (units of ``r``);
        NaN when a point does not settle or the program lifts off."""
        if self.lift_off or not np.all(np.isfinite(self.check_Xp)):
            return math.nan
        return float(np.min(self.check_Xp))

    @property
    def worst_case_values(self) -> dict[str, float]:
        """The uncertain values of the worst case (``{"mu": 0.34}``)."""
        return dict(self.check_values[self.worst_index])

    @property
    def regret(self) -> np.ndarray:
        """``own_Xp - check_Xp``: what each check point's own optimum gains over the
        robust program there (empty without ``RobustSettings.own_optima``)."""
        if not self.own_Xp.size:
            return np.zeros(0)
        return self.own_Xp - self.check_Xp

    def check(self, name: str) -> list[float]:
        """The check grid's values of one uncertain parameter."""
        return [v[name] for v in self.check_values]

    def summary(self) -> dict[str, Any]:
        """The JSON keys of ``capsule ocp --robust`` (the usual ones with ``Xp`` the worst case)."""
        from ocp.sensitivity import sensitivity_keys

        base = self.optimum.summary()
        good = self.converged
        worst = self.worst_case_Xp if good else math.nan
        data = {
            **base,
            "status": int(self.status),
            "status_name": self.status.value,
            "success": good,
            "merit_valid": bool(good and math.isfinite(worst)),
            "message": self.message,
            "robust": self.robust,
            "Xp": worst if good else None,
            "Vp": worst / self.optimum.T if good else None,
            "objective": base.get("objective") if good else None,
            "worst_case_Xp": worst if good else None,
            "uncertain": {k: v.text() for k, v in self.problem.uncertain},
            "scenario_Xp_collocation": [float(v) for v in self.scenario_Xp],
            "lift_off": self.lift_off,
            "check_points": len(self.check_values),
        }
        for name in self.names:
            data[f"worst_case_{name}"] = self.worst_case_values[name]
            data[f"check_{name}"] = self.check(name)
            data[f"scenario_{name}"] = [v[name] for v in self.scenarios]
        data["check_Xp"] = [float(v) for v in self.check_Xp]
        if self.nominal_Xp.size:
            data["nominal_Xp"] = [float(v) for v in self.nominal_Xp]
            data["nominal_worst_case_Xp"] = float(np.min(self.nominal_Xp))
        if self.constant_speed_Xp.size:
            data["constant_speed_Xp"] = [float(v) for v in self.constant_speed_Xp]
            data["constant_speed_worst_case_Xp"] = float(np.min(self.constant_speed_Xp))
        if self.own_Xp.size:
            data["own_optimum_Xp"] = [float(v) for v in self.own_Xp]
            data["regret"] = [float(v) for v in self.regret]
            data["max_regret"] = float(np.nanmax(self.regret))  # NaN: own optimum failed
        middle = len(self.check_values) // 2
        if self.nominal_Xp.size:
            # The price of robustness: what the robust program gives up at the nominal
            # floor (the middle check point) against the nominal optimum there.
            data["price_of_robustness"] = float(self.nominal_Xp[middle] - self.check_Xp[middle])
        # The nominal optimum's sensitivities (envelope theorem): nominal_dXp_dmu, ...
        nominal = sensitivity_keys(self.nominal.sensitivities or {})
        data.update({f"nominal_{key}": value for key, value in nominal.items()})
        data["nominal_Xp_midpoint"] = (
            float(self.nominal.objective) if self.nominal.converged else None
        )
        data["stages"] = [s.as_dict() for s in self.stages]
        data["iterations"] = int(sum(s.iterations for s in self.stages))
        data["problem"] = self.problem.as_dict()
        return data

    def figure(self):
        """Xp against the uncertain parameter: the robust program, the nominal optimum,
        the constant speed and each point's own optimum (all re-simulated from rest)."""
        import matplotlib.pyplot as plt

        name = self.names[0]
        # One uncertain parameter: against its value; several: against the check point.
        one = len(self.names) == 1
        values = self.check(name) if one else list(range(len(self.check_values)))
        fig, ax = plt.subplots(figsize=(4.2, 3.2), layout="constrained")
        if self.own_Xp.size:
            ax.plot(values, self.own_Xp, ":", color="0.4", label="own optimum at each point")
        ax.plot(values, self.check_Xp, "-o", ms=3, label=f"robust ({self.robust} case)")
        if self.nominal_Xp.size:
            ax.plot(values, self.nominal_Xp, "--", label="nominal optimum (midpoint)")
        if self.constant_speed_Xp.size:
            ax.plot(values, self.constant_speed_Xp, "-.", label="constant speed")
        if one:
            ax.plot(
                [v[name] for v in self.scenarios],
                curve([at(self.problem, v) for v in self.scenarios], Program.of(self.optimum)),
                "k^",
                ms=5,
                label="scenarios",
            )
        ax.set_xlabel(AXIS_LABELS.get(name, name) if one else "check point")
        ax.set_ylabel("$X_p$ (units of $r$)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
        return fig

    def plot(self, *, path=None):
        """``figure()``, written to ``path`` (.png, .pdf, .svg) when given."""
        from capsule.results import finish_figure

        return finish_figure(self.figure(), path)

    def to_xarray(self):
        """The program as ``OcpResult.to_xarray`` plus the verified curve over ``check``."""
        ds = self.optimum.to_xarray()
        for name in self.names:
            ds[f"check_{name}"] = ("check", np.array(self.check(name)), {"units": "1"})
        ds["check_Xp"] = (
            "check",
            np.asarray(self.check_Xp, float),
            {"long_name": "Xp of the robust program re-simulated from rest", "units": "r"},
        )
        for key, values in (
            ("nominal_Xp", self.nominal_Xp),
            ("constant_speed_Xp", self.constant_speed_Xp),
            ("own_optimum_Xp", self.own_Xp),
        ):
            if values.size:
                ds[key] = ("check", np.asarray(values, float), {"units": "r"})
        for name in self.names:
            ds[f"scenario_{name}"] = ("scenario", np.array([v[name] for v in self.scenarios]))
        summary = self.summary()
        ds.attrs.update(
            {
                "title": "capsule robust rotor-speed program over an uncertain friction range",
                "robust": self.robust,
                "status": int(self.status),
                "status_name": self.status.value,
                "success": int(self.converged),
                "message": self.message,
                "uncertain": self.problem.as_dict().get("uncertain", ""),
                "worst_case_Xp": float(summary["worst_case_Xp"] or math.nan),
            }
        )
        profiles = self.optimum.problem
        for name in self.names:  # the scenario whose box motion the profiles show
            ds.attrs[f"profiles_{name}"] = float(getattr(profiles, name))
            ds.attrs[f"problem_{name}"] = float(getattr(self.problem, name))
        ds.attrs["problem_uncertain"] = ds.attrs["uncertain"]
        for key in ("Xp", "Vp", "Xp_collocation", "optimality_gap"):
            ds.attrs.pop(key, None)  # those of one scenario: replaced by the worst case
        if self.converged:
            ds.attrs["Xp"] = float(self.worst_case_Xp)
            ds.attrs["Vp"] = float(self.worst_case_Xp / self.optimum.T)
        return ds


def check_grid(problem: RotorProblem, points: int) -> tuple[tuple[str, ...], list[dict]]:
    """The uncertain names and the check points: every combination of their grids."""
    names = tuple(name for name, _ in problem.uncertain)
    grids = [spec.grid(points) for _, spec in problem.uncertain]
    return names, [dict(zip(names, combo, strict=True)) for combo in itertools.product(*grids)]


def first_scenarios(problem: RotorProblem) -> list[dict]:
    """The ends of every interval (all corners), every value of a list."""
    names = tuple(name for name, _ in problem.uncertain)
    grids = [
        spec.ends if isinstance(spec, Interval) else spec.values for _, spec in problem.uncertain
    ]
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*grids)]


def at(problem: RotorProblem, values: dict[str, float]) -> RotorProblem:
    """The exact problem at one scenario."""
    return problem.replace(uncertain=(), **values)


def solve_robust(
    problem: RotorProblem,
    robust: str = "worst",
    *,
    settings: RobustSettings | None = None,
    start: OcpResult | None = None,
) -> RobustResult:
    """The rotor program maximising the worst case (or mean) of Xp over the range.

    Args:
        problem: a ``RotorProblem`` with uncertain friction (``RotorProblem(mu=(0.3,
            0.5))``); fixed period, displacement objective, ideal drive.
        robust: ``"worst"`` (max-min, epigraph) or ``"mean"`` (over the scenarios).
        settings: ``RobustSettings`` (mesh, nominal mode sequence, check points, ...).
        start: the nominal optimum to start from (default: ``solve_sequence`` of the
            nominal problem at the midpoint, ``settings.modes`` on ``settings.mesh``).

    Returns:
        A ``RobustResult``: status ``converged`` when the last scenario NLP converged
        and the check grid's worst case is within ``settings.tolerance`` of the
        scenarios'; ``not_converged`` otherwise (the last iterate's curve is kept).
    """
    from ocp.sequence import solve_sequence

    settings = settings or RobustSettings()
    if robust not in OBJECTIVES:
        raise UncertaintyError(f"robust must be one of {', '.join(OBJECTIVES)}, got {robust!r}")
    if not problem.uncertain:
        raise UncertaintyError(
            "solve_robust needs an uncertain parameter: give mu (or delta, mu_static) as an "
            "interval (0.3, 0.5) or a list [0.3, 0.4]"
        )
    if problem.free_period or problem.uses_energy:
        raise UncertaintyError(
            "the robust problem needs a fixed period, the displacement objective and the "
            "ideal drive (free_period, objective, motor are not supported)"
        )
    nominal_problem = problem.replace(uncertain=())
    nominal = (
        start
        if start is not None
        else solve_sequence(nominal_problem, settings.modes, mesh=settings.mesh)
    )
    if nominal.converged and nominal.sensitivities is None:
        from ocp.sensitivity import with_sensitivities

        nominal = with_sensitivities(nominal)
    names, checks = check_grid(problem, settings.check_points)
    check_problems = [at(problem, v) for v in checks]
    stages = list(nominal.stages)
    if not nominal.tau.size:
        raise UncertaintyError(f"the nominal problem has no solution: {nominal.message}")
    program = Program.of(nominal)
    scenarios = first_scenarios(problem)
    single = len(scenarios) == 1
    status, message, scenario_Xp, solution = Status.NOT_CONVERGED, "not solved", np.zeros(0), None
    check_Xp = curve(check_problems, program)
    while True:
        problems = [at(problem, v) for v in scenarios]
        solution, transcription, program, tried = _solve_scenarios(
            problems, program, robust, settings, nominal if single else None
        )
        stages.extend(tried)
        scenario_Xp = solution["Xp"]
        if not solution["ok"]:
            status, message = Status.NOT_CONVERGED, f"scenario NLP: IPOPT {solution['status']}"
            check_Xp = curve(check_problems, program)
            break
        check_Xp = curve(check_problems, program)
        scenario_check = curve(problems, program)
        worst_scenarios = float(np.min(scenario_check))
        finite = np.where(np.isfinite(check_Xp), check_Xp, -np.inf)
        worst = float(np.min(finite))
        if worst >= worst_scenarios - settings.tolerance * abs(worst_scenarios):
            status = Status.CONVERGED
            message = (
                f"IPOPT: {solution['status']}; worst case over {len(checks)} check points "
                f"within {100 * settings.tolerance:g} % of the {len(scenarios)} scenarios'"
            )
            break
        added = checks[int(np.argmin(finite))]
        if added in scenarios or len(scenarios) >= settings.max_scenarios:
            status = Status.NOT_CONVERGED
            message = (
                f"worst case over the check grid {worst:.6g} is "
                f"{100 * (1 - worst / worst_scenarios):.3g} % below the scenarios' "
                f"{worst_scenarios:.6g} with {len(scenarios)} scenarios"
            )
            break
        scenarios = sorted([*scenarios, added], key=lambda v: tuple(v[n] for n in names))
    lifted = lift_off(nominal_problem, program)
    if lifted and status is Status.CONVERGED:
        status, message = Status.NOT_CONVERGED, "the robust program lifts off (N < margin)"
    worst_values = checks[int(np.argmin(np.where(np.isfinite(check_Xp), check_Xp, -np.inf)))]
    optimum = _as_result(
        at(problem, _nearest(scenarios, worst_values, names)),
        transcription,
        solution,
        scenarios.index(_nearest(scenarios, worst_values, names)),
        status,
        message,
    )
    result = RobustResult(
        problem=problem,
        robust=robust,
        status=status,
        message=message,
        optimum=optimum,
        nominal=nominal,
        names=names,
        scenarios=scenarios,
        check_values=checks,
        check_Xp=check_Xp,
        scenario_Xp=scenario_Xp,
        stages=stages,
        lift_off=lifted,
        settings=settings,
    )
    if settings.compare:
        result = _compared(result, check_problems, nominal, settings)
    return result


def _nearest(scenarios, values, names):
    return min(scenarios, key=lambda v: sum((v[n] - values[n]) ** 2 for n in names))


def _solve_scenarios(problems, program, robust, settings, nominal):
    """Solve the scenario NLP from ``program``; rebuild the segments if the modes moved.

    Each build tries, until one converges: the segments of every contact phase the
    scenarios' motions have (``DETAILED_PHASE``; the better optima, when IPOPT finds
    them within ``DETAILED_MAX_ITER``), then those without the short phases
    (``MIN_PHASE``), then the latter with the toolkit's own IPOPT options.
    """
    robust_ipopt = {**dict(settings.ipopt), "ipopt.max_iter": settings.max_iter}
    attempts = (
        (DETAILED_PHASE, {**robust_ipopt, "ipopt.max_iter": DETAILED_MAX_ITER}),
        (MIN_PHASE, robust_ipopt),
        (MIN_PHASE, {"ipopt.max_iter": settings.max_iter}),
    )
    best, tried = None, []
    for _ in range(MAX_REBUILDS):
        motions = [motion_from_rest(p, program, trace=True) for p in problems]
        if not all(m.settled for m in motions):
            break
        for min_phase, ipopt in attempts:
            table, durations = segment_table(motions, program.T, min_phase)
            best = _one_solve(
                problems, program, robust, settings, nominal, motions, table, durations, ipopt
            )
            tried.append(best[3])
            if best[0]["ok"]:
                break
        solution, transcription, new_program, _ = best
        if not solution["ok"]:
            break
        # The modes the new program produces: the same table, or rebuild from them.
        after = [motion_from_rest(p, new_program, trace=True) for p in problems]
        if not all(m.settled for m in after):
            break
        new_table, _ = segment_table(after, new_program.T, min_phase)
        shrunk = np.min(transcription.durations(solution["x"])) < MIN_SEGMENT * program.T
        if new_table == list(table) and not shrunk:
            break
        program = new_program
    if best is None:
        raise UncertaintyError("the nominal program does not settle on a periodic motion")
    return (*best[:3], tried)


def _one_solve(problems, program, robust, settings, nominal, motions, table, durations, ipopt):
    """One scenario NLP: ``(solution, transcription, its program, StageStats)``."""
    import time

    started = time.perf_counter()
    if nominal is not None and _nominal_fits(nominal, table):
        # One scenario: the nominal NLP itself, started at its primal-dual solution
        # with the toolkit's tolerance (ocp.sequence's warm start of the same NLP).
        from ocp.sequence import WARM_START_IPOPT

        counts = list(nominal.raw["counts"])
        transcription = ScenarioTranscription(
            problems,
            table,
            counts,
            robust,
            ipopt_options={**WARM_START_IPOPT, "ipopt.max_iter": settings.max_iter},
        )
        solution = transcription.solve(*_from_nominal(transcription, nominal))
    else:
        # the mesh's share by duration on top of the segments' minimum
        total = settings.mesh + MIN_INTERVALS * len(table)
        minimum = 4 if len(problems) == 1 else MIN_INTERVALS
        counts = split_intervals(durations, total, minimum)
        transcription = ScenarioTranscription(
            problems, table, counts, robust, ipopt_options=ipopt, durations=durations
        )
        solution = transcription.solve(transcription.initial_vector(program, motions, durations))
    stage = StageStats(
        f"scenario NLP ({len(problems)} scenarios, {len(table)} segments, {sum(counts)} intervals)",
        solution["iterations"],
        time.perf_counter() - started,
        solution["status"],
        solution["objective"],
    )
    return solution, transcription, transcription.program(solution["x"]), stage


def _nominal_fits(nominal: OcpResult, table) -> bool:
    raw = nominal.raw or {}
    return (
        raw.get("x") is not None
        and len(table) == len(nominal.modes)
        and all(row[0] is m for row, m in zip(table, nominal.modes, strict=True))
        and len(raw.get("counts", ())) == len(table)
    )


def _from_nominal(transcription: ScenarioTranscription, nominal: OcpResult):
    """One scenario: the nominal NLP's primal-dual solution in the scenario NLP's layout.

    ``(x, lam_x, lam_g)``; the rows are in the same order (the epigraph row of the worst
    case last, its multiplier -1: ``t`` takes the place of Xp in the objective), the
    multipliers ``None`` if the row counts differ.
    """
    from ocp.transcription import variable_layout

    raw = nominal.raw
    own = variable_layout(raw["counts"], transcription.degree, False, True)
    ix = transcription._index
    size = transcription._x.numel()

    def mapped(values, t_value):
        values = np.asarray(values, float)
        out = np.zeros(size)
        out[ix["h"]] = values[own["h"]]
        z0 = values[own["z0"]]
        out[ix["rotor0"]], out[ix["box0_0"]] = z0[2:], z0[:2]
        if "t" in ix:
            out[ix["t"]] = t_value
        for p in range(len(raw["counts"])):
            out[ix[f"u{p}"]] = values[own[f"u{p}"]]
            out[ix[f"zc0_{p}"]] = values[own[f"zc{p}"]]
        return out

    x = np.clip(mapped(raw["x"], float(nominal.objective)), transcription._lbx, transcription._ubx)
    lam_g = np.asarray(raw["lam_g"], float)
    if "t" in ix:
        lam_g = np.concatenate([lam_g, [-1.0]])
    if lam_g.size != transcription._lbg.size:
        return x, None, None
    return x, mapped(raw["lam_x"], 0.0), lam_g


def _as_result(problem, transcription, solution, s, status, message) -> OcpResult:
    """Scenario ``s`` of the solution as an ``OcpResult`` (the program with its box motion)."""
    from derivation.numeric import numpy_functions
    from ocp.profiles import clean_knots

    xs = solution["x"]
    ix, d = transcription._index, transcription.degree
    counts = transcription.counts
    durations = transcription.durations(xs)
    knots = np.concatenate([[0.0], np.cumsum(np.repeat(durations / counts, counts))])
    col = knots[:-1, None] + np.diff(knots)[:, None] * transcription.tau_root[None, :]
    z0 = np.concatenate([xs[ix[f"box0_{s}"]], xs[ix["rotor0"]]])
    cols = np.concatenate(
        [xs[ix[f"zc{s}_{p}"]].reshape(-1, 4).T for p in range(len(counts))], axis=1
    )
    u = np.concatenate([xs[ix[f"u{p}"]] for p in range(len(counts))])
    tau = np.concatenate([[0.0], col.ravel()])
    states = np.concatenate([z0.reshape(4, 1), cols], axis=1)
    u_grid = np.concatenate([[u[0]], np.repeat(u, d)])
    alive = np.diff(knots) > 1e-12 * problem.T
    keep = np.concatenate([[True], np.repeat(alive, d)])
    fx, normal = numpy_functions()["forces"](
        states[2][keep], states[3][keep], u_grid[keep], problem.beta
    )
    clean, u_clean = clean_knots(knots, u)
    modes = tuple(row[s] for row in transcription.table)
    result = OcpResult(
        problem=problem,
        status=status,
        message=message,
        objective=float(solution["objective"]),
        Xp=float(solution["Xp"][s]),
        T=problem.T,
        modes=modes,
        durations=durations,
        tau=tau[keep],
        X=states[0][keep],
        V=states[1][keep],
        alpha=states[2][keep],
        w=states[3][keep],
        u=u_grid[keep],
        FX=np.asarray(fx, float) * np.ones(int(keep.sum())),
        N=np.asarray(normal, float) * np.ones(int(keep.sum())),
        knots=clean,
        u_intervals=u_clean,
        degree=d,
        intervals=int(sum(counts)),
    )
    if result.converged:
        from ocp.verify import verify

        verification = verify(result)
        result = result.replace(verification=verification)
    return result


def _compared(result: RobustResult, problems, nominal: OcpResult, settings) -> RobustResult:
    """The nominal program's, the constant speed's and each point's own optimum's curves."""
    from ocp.sequence import solve_sequence

    nominal_Xp = curve(problems, Program.of(nominal))
    T = result.optimum.T
    constant = Program(np.array([0.0, T]), np.array([0.0]), 0.0, 2.0 * math.pi / T)
    constant_Xp = curve(problems, constant)
    # Each point's own optimum: the nominal sequence and mesh, warm-started outward
    # from the middle of the grid (neighbouring optima are close).
    # (one uncertain parameter only: a grid over several would need hundreds of solves)
    wanted = settings.own_optima and len(result.names) == 1
    own = np.full(len(problems) if wanted else 0, math.nan)
    middle = len(problems) // 2
    orders = (range(middle, len(problems)), range(middle - 1, -1, -1))
    for order in orders if wanted else ():
        previous = nominal
        for i in order:
            # Only the verified Xp is used: no energy, bound or sensitivities (figures),
            # which would cost more than the solve itself.
            solved = solve_sequence(
                problems[i], settings.modes, mesh=settings.mesh, start=previous, figures=False
            )
            if solved.converged:
                own[i] = solved.verification.Xp_from_rest if solved.verification else math.nan
                previous = solved
    return dataclasses.replace(
        result, nominal_Xp=nominal_Xp, constant_speed_Xp=constant_Xp, own_Xp=own
    )
