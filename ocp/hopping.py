"""The rotor OCP with lift-off allowed: flight phases in the mode sequence.

The no-lift-off problem (``ocp.problem``) keeps ``N >= 0`` everywhere. Here the box may
leave the floor: a phase of the sequence may be a flight (letter ``^``,
``ocp.codes.FLIGHT_LETTER``) between contact phases (``+`` forward slip, ``0`` stick,
``-`` backward slip). The NLP is a multi-phase Radau collocation like
``ocp.transcription`` (free phase durations summing to ``T``, piecewise-constant
``u = alpha''`` per interval, the rotor integrated exactly), with:

* contact phases: the states ``(X, V, alpha, w)`` and the rows of
  ``ocp.transcription.interval_function`` (the slip/stick dynamics of the model,
  ``N >= margin`` at the check points, static friction in stick);
* flight phases: the states ``(X, V, Y, W, alpha, w)`` with ``N = T = 0``:
  ``V' = X''``, ``W' = Y''`` of the derivation's flight accelerations
  (``derivation.generated_hopping.casadi_functions()["flight_acceleration"]``:
  ``X'' = FX / (1 + 2 beta)``, ``Y'' = FY / (1 + 2 beta) - 1``), ``Y >= 0`` at every
  collocation point, ``N`` not constrained;
* take-off (contact -> flight): ``Y = W = 0`` at the flight's start, the other states
  continuous, and ``N <= 0`` there (with the flight's first control: a take-off at
  ``N = 0``, or where a jump of ``u`` takes ``N`` below zero);
* landing (flight -> contact): ``Y = 0`` and ``W- <= 0`` at the flight's end, ``X``,
  ``alpha``, ``w`` continuous, and the impact of ``derivation.hopping``: normal impulse
  ``p = (1 + e) |W-|``, ``W+ = -e W-`` and, for Coulomb friction,
  ``V+ = sgn(V-) max(|V-| - mu p, 0)``. The ``max`` is resolved by the phase after the
  landing: a slip ``+`` (``-``) has ``V+ = V- -+ mu p`` with ``V+ >= 0`` (``<= 0``) by its
  bounds, a stick has ``V+ = 0`` and ``|V-| <= mu p`` (two smooth inequalities). With
  ``e > 0`` a landing into contact needs ``W+ = 0``, i.e. ``W- = 0`` (a bounce would be a
  second flight, which the alphabet has not: no two flights in a row).

The period starts with a contact phase (a sequence may not begin with ``^``); periodicity
as in the planar problem (``alpha(T) = alpha(0) + 2 pi``, ``w``, and ``V`` through the
boundary rule of the last phase into the first). Every optimum is verified by the
hopping simulator (``capsule.solvers.hopping``, the exact engine with flight and impacts
under the rotor program) from rest: the headline ``Xp`` is the verified one.

Only Coulomb friction and a fixed period (the impulse rule above is Coulomb's; other laws
raise ``ParameterError``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi
import numpy as np

from capsule.parameters import ParameterError
from ocp.codes import FLIGHT_LETTER, is_hopping_sequence
from ocp.problem import Formulation, Mode, RotorProblem
from ocp.settings import ipopt_options as ipopt_defaults
from ocp.transcription import (
    default_checks,
    interval_function,
    named_slices,
    split_intervals,
)

CONTACT_STATES = ("X", "V", "alpha", "w")
FLIGHT_STATES = ("X", "V", "Y", "W", "alpha", "w")
CONTACT_MODES = {"+": Mode.FORWARD, "0": Mode.STICK, "-": Mode.BACKWARD}

CANDIDATE_SEQUENCES = ("+0-", "+^0-", "+0-^", "+^+0-", "+^-", "+^0", "+0^", "+^")
"""The sequences ``solve_hopping`` tries by default: the no-lift-off optimum's ``+0-``
and flights inserted into it (before, inside and after its forward slip), and the short
gaits with one flight."""

VERIFY_TOLERANCE = 1e-3
"""The verified ``Xp`` (from rest) must equal the collocation ``Xp`` within this
(absolute, units of ``r``) for the verification to pass."""

# Two consecutive periods from rest agree in Xp and the boundary V, Y, W to this: the
# no-lift-off verification's periodicity tolerance (ocp.verify). The replayed program's
# angle per period is 2 pi only to the NLP's tolerance, so the forces drift by ~1e-8 per
# period and a motion with a flight at a period end (no friction to damp V) follows.
SETTLE_TOLERANCE = 1e-6
MAX_VERIFY_PERIODS = 60
DEFAULT_MESH = 120
DEFAULT_MAX_ITER = 3000


# -- codes ------------------------------------------------------------------------------
def check_hopping_code(code: str) -> str:
    """``code`` if it is a hopping sequence the NLP can take, else ``ParameterError``."""
    if not isinstance(code, str) or not is_hopping_sequence(code):
        raise ParameterError(
            f"hopping mode sequence must be letters + 0 - {FLIGHT_LETTER} with a slip phase, "
            f"no two equal letters in a row (cyclically), got {code!r}"
        )
    if code[0] == FLIGHT_LETTER:
        raise ParameterError(
            f"hopping mode sequence must start with a contact phase (+ 0 -), got {code!r}"
        )
    return code


# -- the NLP ----------------------------------------------------------------------------
@dataclass(frozen=True)
class HoppingGuess:
    """An initial guess: durations per phase and callables ``tau -> value``."""

    durations: np.ndarray
    X: object
    V: object
    Y: object
    W: object
    alpha: object
    w: object
    u: object


def _flight_interval(problem: RotorProblem, degree: int) -> casadi.Function:
    """Collocation residuals of one flight interval: ``(z_start, zc (6 d), u, step)``."""
    from derivation.generated_hopping import casadi_functions as hopping_casadi

    acceleration = hopping_casadi()["flight_acceleration"]
    d, beta = int(degree), problem.beta
    C, _, _ = casadi.collocation_coeff(casadi.collocation_points(d, "radau"))
    C = np.array(C)
    zs = casadi.SX.sym("zs", 6)
    zcf = casadi.SX.sym("zc", 6 * d)
    u = casadi.SX.sym("u")
    step = casadi.SX.sym("step")
    zc = casadi.reshape(zcf, 6, d)
    Z = casadi.horzcat(zs, zc)
    residuals = []
    for j in range(d):
        z = zc[:, j]
        ax, ay = acceleration(z[4], z[5], u, beta)
        rate = casadi.vertcat(z[1], ax, z[3], ay, z[5], u)
        residuals.append(casadi.mtimes(Z, C[:, j]) - step * rate)
    return casadi.Function("flight_interval", [zs, zcf, u, step], [casadi.vertcat(*residuals)])


class HoppingTranscription:
    """The NLP of one problem, hopping sequence and mesh (module docstring).

    ``counts``: collocation intervals per phase; ``restitution``: ``e`` in ``[0, 1]``;
    ``ipopt_options`` over ``ocp.settings.IPOPT_DEFAULTS``.
    """

    def __init__(
        self,
        problem: RotorProblem,
        code: str,
        counts: Sequence[int],
        *,
        degree: int = 3,
        restitution: float = 0.0,
        ipopt_options: dict | None = None,
        normal_reaction_backoff: float = 1e-4,
    ) -> None:
        check_hopping_problem(problem)
        self.problem = problem
        self.code = check_hopping_code(code)
        self.counts = tuple(int(c) for c in counts)
        if len(self.counts) != len(code) or min(self.counts) < 1:
            raise ParameterError(
                f"counts needs one interval count >= 1 per phase of {code!r}, got {counts!r}"
            )
        self.degree = int(degree)
        self.restitution = _check_restitution(restitution)
        self.normal_reaction_backoff = float(normal_reaction_backoff)
        self.checks_per_interval = default_checks(sum(self.counts))
        started = time.perf_counter()
        self._build()
        options = ipopt_defaults(ipopt_options or {})
        self.solver = casadi.nlpsol(
            "hopping_ocp", "ipopt", {"x": self._x, "f": self._f, "g": self._g}, options
        )
        self.build_time_s = time.perf_counter() - started

    def dimension(self, p: int) -> int:
        """States per collocation point of phase ``p``: 6 in flight, 4 in contact."""
        return 6 if self.code[p] == FLIGHT_LETTER else 4

    def _build(self) -> None:
        from derivation.numeric import casadi_functions

        pr, d, code = self.problem, self.degree, self.code
        forces = casadi_functions()["forces"]
        static_bound = pr.model.casadi("static_bound")
        law, beta, mu = pr.model.friction, pr.beta, pr.model.friction[0]
        e = self.restitution
        tau_root = np.array(casadi.collocation_points(d, "radau")).ravel()
        self.tau_root = tau_root
        margin = pr.normal_reaction_margin + self.normal_reaction_backoff
        inf = np.inf
        n_phase = len(code)

        # Layout: durations h, then per phase its start state, controls, collocation states.
        sizes = [("h", n_phase)]
        for p, n in enumerate(self.counts):
            k = self.dimension(p)
            sizes += [(f"zs{p}", k), (f"u{p}", n), (f"zc{p}", k * d * n)]
        index = named_slices(sizes)
        offset = index["end"].stop
        x = casadi.MX.sym("x", offset)
        lbx, ubx = np.full(offset, -inf), np.full(offset, inf)
        gs, lbg, ubg = [], [], []

        def con(expr, lb, ub):
            # Bounds broadcast to the expression's shape, flattened as casadi.vec does
            # (column-major).
            shape = expr.shape
            gs.append(casadi.vec(expr))
            for store, bound in ((lbg, lb), (ubg, ub)):
                store.append(np.broadcast_to(np.asarray(bound, float), shape).ravel(order="F"))

        def bounds(p):
            letter = code[p]
            if letter == FLIGHT_LETTER:
                return [-inf, -inf, 0.0, -inf, -inf, 0.0], [inf, inf, inf, inf, inf, pr.w_max]
            lb, ub = [-inf, -inf, -inf, 0.0], [inf, inf, inf, pr.w_max]
            if letter == "0":
                lb[1] = ub[1] = 0.0
            elif letter == "+":
                lb[1] = 0.0
            else:
                ub[1] = 0.0
            return lb, ub

        T = pr.T
        h = x[index["h"]]
        lbx[index["h"]], ubx[index["h"]] = 0.0, T
        con(casadi.sum1(h) - T, 0.0, 0.0)
        flight_fn = _flight_interval(pr, d) if FLIGHT_LETTER in code else None
        starts, ends, first_u = [], [], []
        for p, n in enumerate(self.counts):
            k = self.dimension(p)
            lb, ub = bounds(p)
            lbx[index[f"zs{p}"]], ubx[index[f"zs{p}"]] = lb, ub
            lbx[index[f"u{p}"]], ubx[index[f"u{p}"]] = -pr.u_max, pr.u_max
            lbx[index[f"zc{p}"]] = np.tile(lb, d * n)
            ubx[index[f"zc{p}"]] = np.tile(ub, d * n)
            zs = x[index[f"zs{p}"]]
            U = casadi.reshape(x[index[f"u{p}"]], 1, n)
            ZC = casadi.reshape(x[index[f"zc{p}"]], k * d, n)
            last = ZC[k * (d - 1) :, :]  # Radau: the last point is the interval end
            entering = casadi.horzcat(zs, last[:, : n - 1]) if n > 1 else zs
            steps = casadi.repmat(h[p] / n, 1, n)
            if code[p] == FLIGHT_LETTER:
                con(flight_fn.map(n)(entering, ZC, U, steps), 0.0, 0.0)
            else:
                mode = CONTACT_MODES[code[p]]
                fn, lower, upper = interval_function(
                    pr, mode, d, Formulation.EXACT, self.checks_per_interval, margin
                )
                residual, path = fn.map(n)(entering, ZC, U, steps)[:2]
                if mode is Mode.STICK:
                    # V is fixed at 0 at the phase start and at every collocation point:
                    # its rows read 0 = 0 (the entering V is tied by the boundary rule).
                    kept = [i for i in range(4 * d) if i % 4 != 1]
                    residual = residual[kept, :]
                con(residual, 0.0, 0.0)
                con(path, np.tile(lower[:, None], (1, n)), np.tile(upper[:, None], (1, n)))
            starts.append(zs)
            ends.append(last[:, n - 1])
            first_u.append(U[0, 0])

        # Phase boundaries p -> q (cyclic; into phase 0 the angle is 2 pi on and X free).
        for p in range(n_phase):
            q = (p + 1) % n_phase
            end, start = ends[p], starts[q]
            wrap = q == 0
            before, after = code[p], code[q]
            fb, fa = before == FLIGHT_LETTER, after == FLIGHT_LETTER
            x_end, v_end = end[0], end[1]
            a_end, w_end = (end[4], end[5]) if fb else (end[2], end[3])
            x_st, v_st = start[0], start[1]
            a_st, w_st = (start[4], start[5]) if fa else (start[2], start[3])
            if not wrap:
                con(x_st - x_end, 0.0, 0.0)
            con(a_st + (2.0 * np.pi if wrap else 0.0) - a_end, 0.0, 0.0)
            con(w_st - w_end, 0.0, 0.0)
            if fa:  # take-off: Y = W = 0 at the start, N <= 0 with the flight's control
                con(v_st - v_end, 0.0, 0.0)
                con(start[2], 0.0, 0.0)
                con(start[3], 0.0, 0.0)
                _, normal = forces(a_st, w_st, first_u[q], beta)
                con(normal, -inf, 0.0)
                continue
            if fb:  # landing: Y = 0, W- <= 0, the impact
                y_minus, w_minus = end[2], end[3]
                con(y_minus, 0.0, 0.0)
                con(w_minus, -inf, 0.0)
                if e > 0.0:
                    con(w_minus, 0.0, 0.0)  # W+ = -e W- must vanish on the floor
                impulse = (1.0 + e) * (-w_minus)
                if after == "+":
                    con(v_st - (v_end - mu * impulse), 0.0, 0.0)
                elif after == "-":
                    con(v_st - (v_end + mu * impulse), 0.0, 0.0)
                else:
                    con(mu * impulse - v_end, 0.0, inf)
                    con(mu * impulse + v_end, 0.0, inf)
                continue
            con(v_st - v_end, 0.0, 0.0)
            if after != before and after != "0":
                # A slip starts (or reverses) only where static friction fails.
                fx, normal = forces(a_st, w_st, first_u[q], beta)
                sign = 1.0 if after == "+" else -1.0
                con(sign * fx - static_bound(normal, *law), 0.0, inf)

        lbx[index["zs0"].start] = ubx[index["zs0"].start] = 0.0  # X(0) = 0
        if pr.alpha0 is not None:
            a_index = index["zs0"].start + 2
            lbx[a_index] = ubx[a_index] = pr.alpha0
        displacement = ends[-1][0] - starts[0][0]
        self._x, self._f, self._g = x, -displacement, casadi.vertcat(*gs)
        self._lbx, self._ubx = lbx, ubx
        self._lbg, self._ubg = np.concatenate(lbg), np.concatenate(ubg)
        self._index = index

    @property
    def n_variables(self) -> int:
        """Entries of the NLP's variable vector."""
        return int(self._x.numel())

    def grid(self, durations: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """Interval knots (``sum counts + 1``) and collocation times for ``durations``."""
        knots = [0.0]
        for hp, n in zip(durations, self.counts, strict=True):
            start = knots[-1]
            knots.extend(start + hp * (k + 1) / n for k in range(n))
        knots = np.array(knots)
        col = knots[:-1, None] + np.diff(knots)[:, None] * self.tau_root[None, :]
        return knots, col

    def initial_vector(self, guess: HoppingGuess) -> np.ndarray:
        """The NLP's variable vector from ``guess`` (clipped into the bounds)."""
        durations = np.asarray(guess.durations, float)
        durations = durations * self.problem.T / durations.sum()
        knots, col = self.grid(durations)
        x = np.zeros(self.n_variables)
        x[self._index["h"]] = durations

        def state(p, t):
            t = np.asarray(t, float)
            names = FLIGHT_STATES if self.dimension(p) == 6 else CONTACT_STATES
            return np.stack([np.broadcast_to(getattr(guess, q)(t), t.shape) for q in names])

        k = 0
        for p, n in enumerate(self.counts):
            x[self._index[f"zs{p}"]] = state(p, np.array([knots[k]])).ravel()
            mid = 0.5 * (knots[k : k + n] + knots[k + 1 : k + n + 1])
            x[self._index[f"u{p}"]] = np.broadcast_to(guess.u(mid), mid.shape)
            x[self._index[f"zc{p}"]] = state(p, col[k : k + n].ravel()).T.ravel()
            k += n
        return np.clip(x, self._lbx, self._ubx)

    def solve(self, x0: np.ndarray) -> dict:
        """IPOPT from ``x0``: the raw solution, its status and the unpacked profiles."""
        sol = self.solver(x0=x0, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        stats = self.solver.stats()
        xs = np.array(sol["x"]).ravel()
        g = np.array(sol["g"]).ravel()
        violation = max(
            float(np.max(np.maximum(self._lbg - g, 0.0), initial=0.0)),
            float(np.max(np.maximum(g - self._ubg, 0.0), initial=0.0)),
        )
        out = {
            "x": xs,
            "status": str(stats.get("return_status", "unknown")),
            "iterations": int(stats.get("iter_count", 0)),
            "constraint_violation": violation,
            "Xp": -float(sol["f"]),
        }
        out.update(self.profiles(xs))
        return out

    def profiles(self, xs: np.ndarray) -> dict:
        """States on ``[phase start] + collocation points`` per phase, and the program."""
        ix = self._index
        durations = np.maximum(xs[ix["h"]], 0.0)
        knots, col = self.grid(durations)
        taus, rows, us = [], [], []
        k = 0
        for p, n in enumerate(self.counts):
            dim = self.dimension(p)
            zs = xs[ix[f"zs{p}"]].reshape(dim, 1)
            zc = xs[ix[f"zc{p}"]].reshape(-1, dim).T
            z = np.concatenate([zs, zc], axis=1)
            full = np.zeros((6, z.shape[1]))
            where = [0, 1, 2, 3, 4, 5] if dim == 6 else [0, 1, 4, 5]
            full[where] = z
            taus.append(np.concatenate([[knots[k]], col[k : k + n].ravel()]))
            rows.append(full)
            us.append(xs[ix[f"u{p}"]])
            k += n
        states = np.concatenate(rows, axis=1)
        return {
            "tau": np.concatenate(taus),
            **{name: states[i] for i, name in enumerate(FLIGHT_STATES)},
            "knots": knots,
            "u": np.concatenate(us),
            "durations": durations,
            "alpha0": float(xs[ix["zs0"]][2]),
            "w0": float(xs[ix["zs0"]][3]),
        }


def _check_restitution(e) -> float:
    if isinstance(e, bool) or not isinstance(e, int | float) or not 0.0 <= e <= 1.0:
        raise ParameterError(f"restitution must be a number in [0, 1], got {e!r}")
    return float(e)


def check_hopping_problem(problem: RotorProblem) -> RotorProblem:
    """``problem`` if the hopping OCP covers it: Coulomb friction, a fixed period, the
    displacement objective; ``ParameterError`` naming the field otherwise."""
    if not isinstance(problem, RotorProblem):
        raise ParameterError(f"problem must be a RotorProblem, got {type(problem).__name__}")
    if problem.model.law.name != "coulomb":
        raise ParameterError(
            f"allow_lift_off needs friction='coulomb' (its impact rule), got "
            f"{problem.model.law.name!r}"
        )
    if problem.free_period:
        raise ParameterError("allow_lift_off needs free_period=False (a fixed period T)")
    if problem.objective != "displacement":
        raise ParameterError(
            f"allow_lift_off needs objective='displacement', got {problem.objective!r}"
        )
    return problem


# -- verification -----------------------------------------------------------------------
@dataclass(frozen=True)
class HoppingVerification:
    """The optimum's rotor program run by the hopping simulator from rest.

    ``Xp_from_rest``: displacement of the last period simulated (units of ``r``);
    ``periods``: periods simulated; ``settled``: two consecutive periods agreed in ``Xp``
    and the boundary ``V, Y, W`` to ``SETTLE_TOLERANCE``; ``gap``: ``|Xp_from_rest -
    Xp_collocation|``; ``passed``: settled and ``gap <= VERIFY_TOLERANCE``;
    ``flight_fraction``, ``landings``: of the last period; ``max_height``: its highest
    ``Y`` (units of ``r``); ``landing_speed``: ``|W-|`` of its last landing (units of
    ``r omega0``; 0 without one); ``message``: why not passed.
    """

    Xp_from_rest: float
    periods: int
    settled: bool
    gap: float
    passed: bool
    flight_fraction: float = 0.0
    landings: int = 0
    message: str = ""
    max_height: float = 0.0
    landing_speed: float = 0.0


def hopping_program(knots, u, alpha0: float, w0: float):
    """The ``capsule.rotor.PiecewiseAcceleration`` of an optimum (vanished intervals out)."""
    from capsule.rotor import PiecewiseAcceleration
    from ocp.profiles import clean_knots

    knots, u = clean_knots(knots, u)
    return PiecewiseAcceleration(
        tuple(knots - knots[0]), tuple(u), alpha0=alpha0, w0=w0, speed_tolerance=1e-6
    )


def verify_hopping(
    problem: RotorProblem,
    knots,
    u,
    alpha0: float,
    w0: float,
    Xp_collocation: float,
    *,
    restitution: float = 0.0,
    max_periods: int = MAX_VERIFY_PERIODS,
) -> HoppingVerification:
    """Run the program from rest (``X = V = Y = W = 0`` at ``tau = 0``) with the hopping
    engine until two periods agree (at most ``max_periods``); compare with the NLP."""
    from capsule.solvers.drive import Drive
    from capsule.solvers.exact import ExactOptions, SolverFailure
    from capsule.solvers.hopping import FLIGHT, HoppingOptions, HoppingSolver

    rotor = hopping_program(knots, u, alpha0, w0)
    from ocp.verify import STATIC_TOLERANCE

    # An optimum holds FX on the static limit in stick to the NLP's tolerance: that must
    # count as stick (as in ocp.verify), or the stick phase chatters with slips of V ~ 1e-8.
    exact = ExactOptions(
        rtol=1e-11,
        atol=1e-13,
        max_step_fraction=0.5,
        compiled_rhs=True,
        margin_tolerance=STATIC_TOLERANCE,
    )
    engine = HoppingSolver(
        Drive(problem.model, rotor), HoppingOptions(restitution=restitution, exact=exact)
    )
    period = rotor.period
    state = (0.0, 0.0, 0.0, 0.0)
    previous = None
    xp, settled, periods, flight, landings = math.nan, False, 0, 0.0, 0
    height, landing_speed = 0.0, 0.0
    try:
        for j in range(max_periods):
            x0, v0, y0, w0_ = state
            arcs, impacts, bx, bv, by, bw = engine.run(j * period, x0, v0, 1, y0, w0_)
            state = (float(bx[-1]), float(bv[-1]), float(by[-1]), float(bw[-1]))
            xp = state[0] - x0
            periods = j + 1
            flight = sum(a.stop - a.start for a in arcs if a.mode == FLIGHT) / period
            landings = len(impacts)
            height = engine.max_height(arcs, j * period, (j + 1) * period)
            landing_speed = -impacts[-1].w_minus if impacts else 0.0
            figures = np.array([xp, *state[1:]])
            if previous is not None and np.max(np.abs(figures - previous)) < SETTLE_TOLERANCE:
                settled = True
                break
            previous = figures
    except SolverFailure as failure:
        return HoppingVerification(math.nan, periods, False, math.inf, False, message=str(failure))
    gap = abs(xp - Xp_collocation)
    passed = settled and gap <= VERIFY_TOLERANCE
    message = (
        ""
        if passed
        else f"not settled within {max_periods} periods"
        if not settled
        else f"Xp from rest {xp:.6g} differs from the collocation {Xp_collocation:.6g} by {gap:.2g}"
    )
    return HoppingVerification(
        xp, periods, settled, gap, passed, flight, landings, message, height, landing_speed
    )


# -- one sequence -----------------------------------------------------------------------
@dataclass(frozen=True)
class HoppingResult:
    """One hopping optimum (or failure) of ``solve_hopping_sequence``.

    ``Xp``: the headline, the verified ``Xp`` from rest when the verification passed,
    NaN otherwise; ``Xp_collocation``: the NLP's objective (units of ``r``);
    ``code``: its mode sequence (``^`` flight); ``converged``: IPOPT succeeded;
    ``durations``: per phase; ``knots``, ``u``, ``alpha0``, ``w0``: the rotor program
    (``hopping_program``); ``tau`` and the states on the solution grid (``Y = W = 0`` in
    contact); ``flight_time``: the total duration of the flight phases.
    """

    problem: RotorProblem
    code: str
    restitution: float
    converged: bool
    ipopt_status: str
    Xp: float
    Xp_collocation: float
    iterations: int = 0
    constraint_violation: float = math.nan
    durations: np.ndarray = field(default_factory=lambda: np.zeros(0))
    knots: np.ndarray = field(default_factory=lambda: np.zeros(0))
    u: np.ndarray = field(default_factory=lambda: np.zeros(0))
    alpha0: float = 0.0
    w0: float = 0.0
    tau: np.ndarray = field(default_factory=lambda: np.zeros(0))
    X: np.ndarray = field(default_factory=lambda: np.zeros(0))
    V: np.ndarray = field(default_factory=lambda: np.zeros(0))
    Y: np.ndarray = field(default_factory=lambda: np.zeros(0))
    W: np.ndarray = field(default_factory=lambda: np.zeros(0))
    alpha: np.ndarray = field(default_factory=lambda: np.zeros(0))
    w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    verification: HoppingVerification | None = None

    @property
    def verified(self) -> bool:
        """The verification from rest passed."""
        return self.verification is not None and self.verification.passed

    @property
    def flight_time(self) -> float:
        """Total duration of the flight phases (units of ``1 / omega0``)."""
        return float(
            sum(h for c, h in zip(self.code, self.durations, strict=False) if c == FLIGHT_LETTER)
        )

    def guess(self) -> HoppingGuess:
        """This optimum as the initial guess of another solve (same or other mesh)."""
        return _profile_guess(
            self.durations,
            self.tau,
            self.X,
            self.V,
            self.Y,
            self.W,
            self.alpha,
            self.w,
            self.knots,
            self.u,
            self.problem.T,
        )


SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def _profile_guess(durations, tau, X, V, Y, W, alpha, w, knots, u, T) -> HoppingGuess:
    """A guess from sampled profiles (``tau`` sorted) and a piecewise-constant ``u``."""
    tau = np.asarray(tau, float)
    order = np.argsort(tau, kind="stable")
    tau = tau[order]

    def interp(values):
        values = np.asarray(values, float)[order]
        return lambda t: np.interp(np.asarray(t, float), tau, values)

    knots, u = np.asarray(knots, float), np.asarray(u, float)

    def control(t):
        i = np.clip(np.searchsorted(knots, np.asarray(t, float), "right") - 1, 0, u.size - 1)
        return u[i]

    return HoppingGuess(
        np.asarray(durations, float),
        interp(X),
        interp(V),
        interp(Y),
        interp(W),
        interp(alpha),
        interp(w),
        control,
    )


LOW_NORMAL_REACTION = 0.05
"""``N`` below this (units of ``M g``) marks the no-lift-off optimum's arc on the floor's
limit, where ``guess_from_contact`` puts the flight."""


def _contact_profile(start):
    """``(code, durations, Trajectory)`` of a no-lift-off optimum (``ocp.OcpResult``)."""
    from ocp.codes import code_of
    from ocp.trajectory import Trajectory

    code = getattr(start, "code", None) or code_of(start.modes)
    u = getattr(start, "u_intervals", None)
    if u is None or np.size(u) == 0:
        u = start.u
    durations = np.asarray(start.durations, float)
    T = float(durations.sum())
    tau = np.asarray(start.tau, float)
    order = np.argsort(tau, kind="stable")
    trajectory = Trajectory(
        tau[order],
        np.asarray(start.X, float)[order],
        np.asarray(start.V, float)[order],
        np.asarray(start.alpha, float)[order],
        np.asarray(start.w, float)[order],
        np.asarray(start.knots, float),
        np.asarray(u, float),
        T,
    )
    return code, durations, trajectory


def low_normal_window(trajectory, beta: float) -> tuple[float, float]:
    """The longest stretch of ``trajectory`` with ``N < LOW_NORMAL_REACTION``: ``(a, b)``."""
    from derivation.numeric import numpy_functions

    tau = trajectory.tau
    i = np.clip(np.searchsorted(trajectory.knots, tau, "right") - 1, 0, trajectory.u.size - 1)
    _, normal = numpy_functions()["forces"](trajectory.alpha, trajectory.w, trajectory.u[i], beta)
    low = np.asarray(normal) < LOW_NORMAL_REACTION
    best, run_start, found = (0.0, 0.0), None, 0.0
    for j, flag in enumerate([*low, False]):
        if flag and run_start is None:
            run_start = j
        elif not flag and run_start is not None:
            a, b = tau[run_start], tau[j - 1]
            if b - a > found:
                best, found = (float(a), float(b)), b - a
            run_start = None
    return best


def natural_flight_phases(start, beta: float, minimum: float = 1e-6) -> list[tuple[str, float]]:
    """The no-lift-off optimum's phases with its low-``N`` arc turned into a flight.

    ``(letter, duration)`` in time order from ``tau = 0`` (cyclic); phases shorter than
    ``minimum`` dropped (so a window at a phase's start leaves no empty phase before it).
    """
    code, durations, trajectory = _contact_profile(start)
    a, b = low_normal_window(trajectory, beta)
    edges = np.concatenate([[0.0], np.cumsum(durations)])
    pieces = []
    for letter, lo, hi in zip(code, edges[:-1], edges[1:], strict=True):
        for c, d in ((lo, min(hi, a)), (max(lo, a), min(hi, b)), (max(lo, b), hi)):
            if d - c > 0.0:
                flying = c >= a and d <= b and b > a
                pieces.append((FLIGHT_LETTER if flying else letter, d - c))
    merged: list[tuple[str, float]] = []
    for letter, length in pieces:
        if merged and merged[-1][0] == letter:
            merged[-1] = (letter, merged[-1][1] + length)
        else:
            merged.append((letter, length))
    return [(c, h) for c, h in merged if h >= minimum]


def guess_from_contact(start, code: str, beta: float | None = None) -> HoppingGuess:
    """A guess for the hopping ``code`` from a no-lift-off optimum ``start``.

    ``start`` has ``tau, X, V, alpha, w, knots, u_intervals`` (or ``u``), ``durations`` and
    ``modes`` (or ``code``): an ``ocp.OcpResult``. Where ``code`` is a rotation of
    ``natural_flight_phases`` (the flight over the arc where the start holds ``N`` at the
    floor's limit), the guess is that motion with its time origin at the rotation's
    first phase; otherwise the phases share the period equally. ``Y = W = 0`` throughout
    (the start's ``N ~ 0`` there: the flight's dynamics almost hold).
    """
    base_code, durations, trajectory = _contact_profile(start)
    T = trajectory.T
    beta = 0.3 if beta is None else beta
    phases = natural_flight_phases(start, beta) if FLIGHT_LETTER in code else None
    shift, lengths = 0.0, [T / len(code)] * len(code)
    if code == base_code:
        lengths = list(durations)
    elif phases is not None:
        letters = "".join(c for c, _ in phases)
        n = len(letters)
        for r in range(n):
            if letters[r:] + letters[:r] == code:
                shift = float(sum(h for _, h in phases[:r]))
                lengths = [h for _, h in phases[r:] + phases[:r]]
                break
    moved = trajectory.shifted(shift) if shift > 0.0 else trajectory
    zero = np.zeros_like(moved.tau)
    return _profile_guess(
        lengths,
        moved.tau,
        moved.X,
        moved.V,
        zero,
        zero,
        moved.alpha,
        moved.w,
        moved.knots,
        moved.u,
        T,
    )


def solve_hopping_sequence(
    problem: RotorProblem,
    code: str,
    start,
    *,
    mesh: int | Sequence[int] = DEFAULT_MESH,
    restitution: float = 0.0,
    degree: int = 3,
    max_iter: int = DEFAULT_MAX_ITER,
    verify: bool = True,
) -> HoppingResult:
    """Solve the hopping OCP for one sequence from one start, and verify it from rest.

    ``start``: a ``HoppingGuess``, a ``HoppingResult`` or a no-lift-off ``OcpResult``
    (``guess_from_contact``); ``mesh``: intervals in total (split over the phases in
    proportion to the guess's durations, at least 4 each) or per phase. Deterministic
    (IPOPT iteration limit ``max_iter``, no time limit).
    """
    check_hopping_code(code)
    if isinstance(start, HoppingResult):
        guess = start.guess()
        if len(guess.durations) != len(code):
            raise ParameterError(
                f"start has {len(guess.durations)} phases, the sequence {code!r} {len(code)}"
            )
    elif isinstance(start, HoppingGuess):
        guess = start
    else:
        guess = guess_from_contact(start, code, problem.beta)
    if isinstance(mesh, int):
        counts = split_intervals(guess.durations, int(mesh))
    else:
        counts = [int(c) for c in mesh]
    nlp = HoppingTranscription(
        problem,
        code,
        counts,
        degree=degree,
        restitution=restitution,
        ipopt_options={"ipopt.max_iter": int(max_iter)},
    )
    out = nlp.solve(nlp.initial_vector(guess))
    converged = out["status"] in SUCCESS
    verification = None
    if converged and verify:
        verification = verify_hopping(
            problem,
            out["knots"],
            out["u"],
            out["alpha0"],
            out["w0"],
            out["Xp"],
            restitution=restitution,
        )
    headline = verification.Xp_from_rest if verification and verification.passed else math.nan
    return HoppingResult(
        problem=problem,
        code=code,
        restitution=float(restitution),
        converged=converged,
        ipopt_status=out["status"],
        Xp=headline,
        Xp_collocation=out["Xp"],
        iterations=out["iterations"],
        constraint_violation=out["constraint_violation"],
        durations=out["durations"],
        knots=out["knots"],
        u=out["u"],
        alpha0=out["alpha0"],
        w0=out["w0"],
        tau=out["tau"],
        X=out["X"],
        V=out["V"],
        Y=out["Y"],
        W=out["W"],
        alpha=out["alpha"],
        w=out["w"],
        verification=verification,
    )


# -- the search and the comparison ------------------------------------------------------
REFINE_MESH = 200  # the best screened sequence is re-solved on this mesh (the search's)


@dataclass(frozen=True)
class HoppingSearch:
    """``solve_hopping``'s answer: the best verified candidate and every candidate.

    ``best``: the candidate of largest verified ``Xp`` (None when none verified);
    ``candidates``: every solve, screening then refinement; ``Xp``: ``best.Xp`` (NaN
    without one); ``code``: its sequence (``""`` without one).
    """

    best: HoppingResult | None
    candidates: tuple[HoppingResult, ...]

    @property
    def Xp(self) -> float:
        """The best verified displacement per period (units of ``r``), NaN if none."""
        return self.best.Xp if self.best is not None else math.nan

    @property
    def code(self) -> str:
        """The best candidate's mode sequence (``^``: flight)."""
        return self.best.code if self.best is not None else ""


def default_sequences(no_lift_off, beta: float) -> tuple[str, ...]:
    """The no-lift-off optimum's own sequence and the one with its low-``N`` arc flown
    (``natural_flight_phases``), rotated to start with its first contact phase."""
    from ocp.codes import code_of

    base = getattr(no_lift_off, "code", None) or code_of(no_lift_off.modes)
    letters = "".join(c for c, _ in natural_flight_phases(no_lift_off, beta))
    if FLIGHT_LETTER not in letters:
        return (base,)
    r = next(i for i, c in enumerate(letters) if c != FLIGHT_LETTER)
    flown = letters[r:] + letters[:r]
    return (base, flown) if is_hopping_sequence(flown) else (base,)


def solve_hopping(
    problem: RotorProblem,
    no_lift_off,
    *,
    sequences: Sequence[str] | None = None,
    mesh: int = DEFAULT_MESH,
    refine_mesh: int | None = REFINE_MESH,
    restitution: float = 0.0,
    max_iter: int = DEFAULT_MAX_ITER,
) -> HoppingSearch:
    """The hopping OCP over ``sequences`` from the no-lift-off optimum ``no_lift_off``.

    ``no_lift_off``: the ``ocp.OcpResult`` of the same problem (``ocp.solve``), the start
    of every candidate (``guess_from_contact``). ``sequences``: hopping codes (default
    ``default_sequences``: its own sequence, so the answer is never below it on this
    mesh, and its floor-limited arc flown). Each is solved on ``mesh`` intervals and
    verified from rest; the best verified one is re-solved on ``refine_mesh`` (from
    itself) and kept if that verifies higher. Deterministic (iteration limits only).
    """
    check_hopping_problem(problem)
    codes = tuple(sequences) if sequences else default_sequences(no_lift_off, problem.beta)
    candidates = []
    for code in codes:
        candidates.append(
            solve_hopping_sequence(
                problem,
                check_hopping_code(code),
                no_lift_off,
                mesh=mesh,
                restitution=restitution,
                max_iter=max_iter,
            )
        )
    verified = [c for c in candidates if c.verified]
    best = max(verified, key=lambda c: c.Xp, default=None)
    if best is not None and refine_mesh and refine_mesh != mesh:
        finer = solve_hopping_sequence(
            problem,
            best.code,
            best,
            mesh=refine_mesh,
            restitution=restitution,
            max_iter=max_iter,
        )
        candidates.append(finer)
        if finer.verified and finer.Xp >= best.Xp - VERIFY_TOLERANCE:
            best = finer
    return HoppingSearch(best, tuple(candidates))


@dataclass(frozen=True)
class HoppingComparison:
    """The hopping optimum beside the no-lift-off optimum of the same problem.

    ``Xp_hopping``: the verified ``Xp`` with lift-off allowed (``hopping.best``);
    ``Xp_no_lift_off``: the verified ``Xp`` of ``ocp.solve`` (``N >= 0``); both in units
    of ``r`` per period; ``gain``: their ratio; ``code_hopping``, ``code_no_lift_off``:
    the mode sequences (``^`` flight); ``flight_time``: the hopping optimum's flight
    duration (units of ``1 / omega0``) and ``flight_share`` of the period.
    """

    problem: RotorProblem
    restitution: float
    hopping: HoppingSearch
    no_lift_off: object  # ocp.OcpResult
    Xp_hopping: float
    Xp_no_lift_off: float
    code_hopping: str
    code_no_lift_off: str
    flight_time: float
    flight_share: float

    @property
    def gain(self) -> float:
        """``Xp_hopping / Xp_no_lift_off``."""
        return self.Xp_hopping / self.Xp_no_lift_off

    def as_dict(self) -> dict:
        """Plain numbers and strings (JSON-ready)."""
        best = self.hopping.best
        return {
            "w_max": self.problem.w_max,
            "u_max": self.problem.u_max,
            "restitution": self.restitution,
            "Xp_hopping": self.Xp_hopping,
            "Xp_hopping_collocation": best.Xp_collocation if best else math.nan,
            "Xp_no_lift_off": self.Xp_no_lift_off,
            "gain": self.gain,
            "modes_hopping": self.code_hopping,
            "modes_no_lift_off": self.code_no_lift_off,
            "durations_hopping": [float(h) for h in best.durations] if best else [],
            "flight_time": self.flight_time,
            "flight_share": self.flight_share,
        }


def compare_with_no_lift_off(
    problem: RotorProblem | None = None,
    *,
    no_lift_off=None,
    restitution: float = 0.0,
    sequences: Sequence[str] | None = None,
    mesh: int = DEFAULT_MESH,
    refine_mesh: int | None = REFINE_MESH,
) -> HoppingComparison:
    """The hopping optimum and the no-lift-off optimum at the same bounds.

    ``problem``: default the basic problem at ``w_max = 3``, ``u_max = 3`` (mu 0.4,
    beta 0.3, mean speed 1.7, Coulomb). ``no_lift_off``: its ``ocp.OcpResult`` if already
    solved; otherwise ``ocp.solve(problem, SolverOptions(workers=1))`` runs here (the
    full no-lift-off search: 10-14 s of CPU on the shared 2-core development machine).
    The hopping part (two sequences on 120 intervals, one refinement on 200, each
    verified from rest over 3 periods; 87 IPOPT iterations in all at w_max 3, u_max 3)
    takes 5-9 s of CPU more. Every ``Xp`` is verified from rest (the exact simulator for
    the no-lift-off one, the hopping simulator for the other).

    At w_max 3, u_max 3: ``Xp_hopping`` 1.74531 (``+0-^``, flight 1.678 of the period
    3.696; collocation 1.74532) against ``Xp_no_lift_off`` 1.47825 (``+0-``): gain 1.181.
    """
    from ocp.codes import code_of

    if problem is None:
        problem = RotorProblem(w_max=3.0, u_max=3.0)
    check_hopping_problem(problem)
    if no_lift_off is None:
        from ocp.solver import SolverOptions, solve

        no_lift_off = solve(problem, SolverOptions(workers=1))
    search = solve_hopping(
        problem,
        no_lift_off,
        sequences=sequences,
        mesh=mesh,
        refine_mesh=refine_mesh,
        restitution=restitution,
    )
    best = search.best
    verification = getattr(no_lift_off, "verification", None)
    planar = (
        verification.Xp_from_rest
        if verification is not None and verification.passed
        else getattr(no_lift_off, "Xp", math.nan)
    )
    flight = best.flight_time if best else math.nan
    return HoppingComparison(
        problem=problem,
        restitution=float(restitution),
        hopping=search,
        no_lift_off=no_lift_off,
        Xp_hopping=search.Xp,
        Xp_no_lift_off=float(planar),
        code_hopping=search.code,
        code_no_lift_off=code_of(no_lift_off.modes),
        flight_time=flight,
        flight_share=flight / problem.T,
    )
