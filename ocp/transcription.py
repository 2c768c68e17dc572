"""How the problem becomes an NLP: multi-phase Radau direct collocation.

The period is split into phases, each with one contact mode (``ocp.problem.Mode``)
and a free duration ``h_p >= 0`` (``sum h_p = T``); phase ``p`` holds ``n_p``
collocation intervals of equal length ``h_p / n_p`` and one piecewise-constant
control ``u`` per interval. States ``z = (X, V, alpha, w)`` are collocated at the
Radau points of degree ``d`` (coefficients from ``casadi.collocation_coeff``); the
last Radau point is the interval end, so states are continuous by construction.

Per mode, at every collocation point and at each interval's start (with that
interval's ``u``, since ``N`` jumps where ``u`` does):

* all: ``N >= margin`` (no lift-off), ``0 <= w <= w_max``, ``|u| <= u_max``;
* ``forward``/``backward`` slip: ``V' = slip_acceleration(..., slip = +-1)`` and
  ``V >= 0`` / ``V <= 0`` (variable bounds, kept strictly by IPOPT's interior point);
* ``stick``: ``V = 0`` (bounds) and ``|FX| <=`` the law's static bound (``mu N`` for
  Coulomb friction). The V rows of the first stick interval's collocation equations are
  redundant (they force the entering V to 0 d times); they stay, because one
  ``V_start = 0`` instead pins a variable at its bound ``V >= 0``, which MUMPS
  factorises far more slowly. Those of the later stick intervals (all their V fixed)
  are dropped (with energy terms only where they would outnumber the variables): the
  NLP of the search never has more equalities, fixed variables included, than
  variables. (The fixed-rotor BVP, ``fixed_control``, keeps every row: its stick
  durations are bounded by inequalities only, and with fewer rows IPOPT returns
  another point of that family, from which the smoothed polish fails.)
* at a slip start after another mode, ``FX >=`` bound (forward) or ``FX <= -`` bound
  (backward): static friction must fail where a slip starts or reverses.

Switch times are the free phase boundaries, so the non-smooth friction law is never
differentiated across a switch: every NLP function is smooth. The rotor's states are
integrated exactly (``alpha`` is quadratic in time on each interval, ``d >= 2``), so
the collocated profile is exactly the one ``capsule.rotor.PiecewiseAcceleration``
replays for verification.

``Formulation.SMOOTHED`` uses the same mesh with the arctan law (Eqs. 14-15) in every
phase, no sign or stick constraints, and phase durations fixed to those of a
reference (the exact solution): the switch times stay mesh points, which is what
makes eta = 1e4 tractable (the stiff layer sits at a mesh node, not inside an
interval).

Regularisation. The NLP's objective is Xp alone unless ``control_variation_weight``
is set. Its optimum is not piecewise smooth by structure: on singular arcs Xp is nearly
flat in ``u``, and on boundary arcs (``N`` at the margin) ``u`` is pinned only at the
``N`` check points of each interval, so IPOPT may return a control that jumps between
``+-u_max`` from interval to interval (chattering) at no measurable gain. The search's
candidates stop at a tolerance of 1e-6 (``ocp.settings.CandidateSettings``), before the
endgame iterations that chatter most; ``control_variation_weight`` subtracts
``weight * sum_k ((u_(k+1) - u_k) / (2 u_max))^2`` for a caller who wants a smoother
control (the search no longer polishes its answer with it: on the held-out set that
moved Xp by at most 2e-5; on the basic problem it took the control's direction
reversals from 8 to 6). The chattering measures are ``ocp.profiles.control_measures``.
The other regularisation is ``normal_reaction_backoff`` (``1e-4``): the NLP asks for
``N >= margin + 1e-4`` so that the dense re-simulation's ``N >= margin`` holds between
check points; it lowers Xp by less than 0.05 % (tested:
``tests/test_ocp_optimum.py``, re-solving with a backoff 100 times smaller).

Dynamics come only from ``derivation.model.casadi_functions()``. All NLP bookkeeping
(variable vector, bounds, constraint vector) stays inside ``Transcription``.
"""

from __future__ import annotations

import contextlib
import functools
import signal
import threading
import time
from collections.abc import Iterator, Sequence

import casadi
import numpy as np

from derivation.numeric import casadi_functions
from ocp.problem import Formulation, Mode, RotorProblem
from ocp.settings import ipopt_options as ipopt_defaults
from ocp.trajectory import Guess

STATE_NAMES = ("X", "V", "alpha", "w")


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """Let Ctrl-C stop an IPOPT run and raise ``KeyboardInterrupt`` after it returns.

    CasADi turns the ``KeyboardInterrupt`` raised inside its callbacks into an IPOPT
    return status (``NonIpopt_Exception_Thrown``) and returns normally, so the caller
    would carry on with a half-solved NLP. The handler records the signal, and the
    interrupt is raised again once the solver has returned. Only in the main thread
    (signal handlers cannot be set elsewhere); pool workers ignore SIGINT.
    """
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    ):
        yield
        return
    caught = []

    def handler(signum, frame):
        caught.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def default_checks(intervals: int) -> int:
    """N checks per interval of a mesh of ``intervals``: about T / 1000 apart."""
    return max(5, round(1000 / max(1, int(intervals))) + 1)


def split_intervals(durations: Sequence[float], total: int, minimum: int = 4) -> list[int]:
    """Intervals per phase, proportional to the guessed durations, at least ``minimum``."""
    durations = np.maximum(np.asarray(durations, float), 0.0)
    share = durations / max(durations.sum(), 1e-12)
    counts = np.maximum(minimum, np.floor(share * total)).astype(int)
    while counts.sum() > max(total, minimum * len(counts)):
        counts[np.argmax(counts)] -= 1
    while counts.sum() < total:
        counts[np.argmax(share * total - counts)] += 1
    return [int(c) for c in counts]


def variable_layout(
    counts: Sequence[int], degree: int, free_period: bool, free_durations: bool
) -> dict[str, slice]:
    """Slices of the NLP variable vector by name; ``"end"`` is the empty slice at its end.

    The order: the period ``T`` (free period only), the phase durations ``h`` (free
    durations only), the initial state ``z0``, then per phase ``p`` its controls ``u{p}``
    (one per interval) and collocation states ``zc{p}`` (``4 degree`` per interval, one
    column per interval, column-major).
    """
    sizes = []
    if free_period:
        sizes.append(("T", 1))
    if free_durations:
        sizes.append(("h", len(counts)))
    sizes.append(("z0", 4))
    for p, n in enumerate(counts):
        sizes.extend([(f"u{p}", int(n)), (f"zc{p}", 4 * degree * int(n))])
    return named_slices(sizes)


def named_slices(sizes: Sequence[tuple[str, int]]) -> dict[str, slice]:
    """Consecutive slices of one vector, one per ``(name, size)`` in order; ``"end"`` is
    the empty slice at its end (``index["end"].stop`` is the vector's length)."""
    index, offset = {}, 0
    for name, n in sizes:
        index[name] = slice(offset, offset + n)
        offset += n
    index["end"] = slice(offset, offset)
    return index


def control_variation(x: np.ndarray, index: dict[str, slice], u_max: float) -> float:
    """``sum_k ((u_(k+1) - u_k) / (2 u_max))^2`` over consecutive intervals, cyclic.

    The controls are ``x``'s ``u{p}`` entries (``variable_layout``) in phase order; the
    same quantity as ``Transcription.control_variation`` (the CasADi expression the
    objective's penalty uses), without building an NLP.
    """
    x = np.asarray(x, float)
    phases = 0
    while f"u{phases}" in index:
        phases += 1
    controls = np.concatenate([x[index[f"u{p}"]] for p in range(phases)])
    steps = (np.roll(controls, -1) - controls) / (2.0 * u_max)
    return float(np.sum(steps * steps))


@functools.lru_cache(maxsize=64)
def interval_function(
    problem: RotorProblem,
    mode: Mode,
    degree: int,
    formulation: Formulation,
    checks_per_interval: int,
    margin: float,
) -> tuple[casadi.Function, np.ndarray, np.ndarray]:
    """Collocation residuals and path constraints of one interval of ``mode``.

    Inputs ``(z_start, collocation states (4 degree), u, step)``. Outputs the collocation
    residuals (``4 degree``) and the path rows: ``N`` at ``checks_per_interval``
    equispaced points (``>= margin``), then, in a stick phase of the exact formulation,
    ``+-FX - static bound <= 0`` at the same points; for an energy problem, the motor's
    limits too and a third output, the interval's battery energy. Returns the function
    and the path rows' lower and upper bounds. Cached: the NLPs of one problem share
    these functions, so CasADi derives each one's Jacobian and Hessian once.
    """
    pr = problem
    model = pr.model
    forces = casadi_functions()["forces"]
    slip_acc = model.casadi("slip_acceleration")
    smooth_acc = model.casadi("smoothed_acceleration")
    static_bound = model.casadi("static_bound")
    law, beta = model.friction, pr.beta
    d = int(degree)
    exact = formulation is Formulation.EXACT
    C, _, B = casadi.collocation_coeff(casadi.collocation_points(d, "radau"))
    C, B = np.array(C), np.array(B).ravel()
    checks = np.linspace(0.0, 1.0, checks_per_interval)
    energy_terms = None
    if pr.uses_energy:
        from ocp.energy import CollocationEnergy

        energy_terms = CollocationEnergy(pr)
    inf = np.inf
    zs = casadi.SX.sym("zs", 4)
    zcf = casadi.SX.sym("zc", 4 * d)
    u = casadi.SX.sym("u")
    step = casadi.SX.sym("step")
    zc = casadi.reshape(zcf, 4, d)
    Z = casadi.horzcat(zs, zc)

    def acceleration(z):
        """The box's ``V'`` in this mode at the state ``z = (X, V, alpha, w)``."""
        if not exact:
            return smooth_acc(z[1], z[2], z[3], u, beta, pr.eta, *law)[0]
        if mode is Mode.STICK:
            return 0.0
        slip = 1.0 if mode is Mode.FORWARD else -1.0
        return slip_acc(z[1], z[2], z[3], u, beta, slip, *law)[0]

    residuals, accelerations = [], []
    for j in range(d):
        z = zc[:, j]
        acc = acceleration(z)
        residual = casadi.mtimes(Z, C[:, j]) - step * casadi.vertcat(z[1], acc, z[3], u)
        residuals.append(residual)
        accelerations.append(acc)
    # N (and static friction) on an equispaced grid of the interval, from the exact
    # rotor kinematics (alpha quadratic, w linear in time): N dips between
    # collocation points where the speed is high.
    normals, stick = [], []
    for s in checks:
        t = s * step
        fx, normal = forces(zs[2] + zs[3] * t + 0.5 * u * t * t, zs[3] + u * t, u, beta)
        normals.append(normal)
        if exact and mode is Mode.STICK:
            # One bound node per row, as the Hessian's summation order is then
            # the same for every law and formulation.
            stick.extend([fx - static_bound(normal, *law), -fx - static_bound(normal, *law)])
    path = casadi.vertcat(*normals, *stick)
    lower = np.concatenate([np.full(len(normals), margin), np.full(len(stick), -inf)])
    upper = np.concatenate([np.full(len(normals), inf), np.zeros(len(stick))])
    outputs = [casadi.vertcat(*residuals), path]
    if energy_terms is not None:
        energy, limits, limit_lower, limit_upper = energy_terms.interval(
            zs, zc, u, acceleration(zs), accelerations, step, B
        )
        outputs = [outputs[0], casadi.vertcat(path, limits), energy]
        lower = np.concatenate([lower, limit_lower])
        upper = np.concatenate([upper, limit_upper])
    fn = casadi.Function(f"interval_{mode.value}", [zs, zcf, u, step], outputs)
    return fn, lower, upper


class Transcription:
    """The NLP of one problem, mode sequence and mesh; solve it repeatedly with guesses.

    ``fixed_durations`` (smoothed formulation) fixes the phase durations;
    ``fixed_control`` (``(u, w0)``) fixes the rotor, turning the OCP into a periodic
    boundary-value problem (used to reproduce the constant-speed steady state).
    ``duration_bounds`` (lower, upper per phase) narrows the phase durations (a trust
    region around a previous solution whose phases keep their share of the mesh).
    ``control_variation_weight`` (default 0: none) subtracts
    ``weight * control_variation`` from the objective, ``control_variation`` being
    ``sum_k ((u_(k+1) - u_k) / (2 u_max))^2`` over consecutive intervals (cyclic, across
    phase boundaries too); ``solve`` reports the objective without it.
    """

    def __init__(
        self,
        problem: RotorProblem,
        modes: Sequence[Mode],
        counts: Sequence[int],
        degree: int = 3,
        formulation: Formulation = Formulation.EXACT,
        fixed_durations: Sequence[float] | None = None,
        fixed_control: tuple[float, float] | None = None,
        duration_bounds: tuple[Sequence[float], Sequence[float]] | None = None,
        ipopt_options: dict | None = None,
        checks_per_interval: int | None = None,
        normal_reaction_backoff: float = 1e-4,
        control_variation_weight: float = 0.0,
    ) -> None:
        self.problem = problem
        self.control_variation_weight = float(control_variation_weight)
        self.normal_reaction_backoff = float(normal_reaction_backoff)
        self.modes = tuple(Mode(m) for m in modes)
        self.counts = tuple(int(c) for c in counts)
        # N dips between check points by ~ (step / checks)^2: keep that spacing fixed
        # (about T / 1000) whatever the interval count.
        if checks_per_interval is None:
            checks_per_interval = default_checks(sum(self.counts))
        self.checks_per_interval = max(2, int(checks_per_interval))
        self.degree = int(degree)
        self.formulation = Formulation(formulation)
        self._fixed_durations = fixed_durations
        self._fixed_control = fixed_control
        self._duration_bounds = duration_bounds
        started = time.perf_counter()
        self._drop_stick_rows = False
        self._build()
        if self.problem.uses_energy and self.n_equalities > self.n_variables:
            # The energy formulation keeps the repeated V rows of its stick phases (see
            # _build), except where they make the equalities outnumber the variables (a
            # short mesh with long stick phases): there they are dropped.
            self._drop_stick_rows = True
            self._build()
        options = ipopt_defaults(ipopt_options or {})  # ocp.settings.IPOPT_DEFAULTS
        self.solver = casadi.nlpsol(
            "rotor_ocp", "ipopt", {"x": self._x, "f": self._f, "g": self._g}, options
        )
        self.build_time_s = time.perf_counter() - started

    # -- construction ---------------------------------------------------------------
    def _build(self) -> None:
        pr = self.problem
        model = pr.model
        forces = casadi_functions()["forces"]
        static_bound = model.casadi("static_bound")
        law, beta = model.friction, pr.beta
        d = self.degree
        tau_root = casadi.collocation_points(d, "radau")
        _, D, _ = casadi.collocation_coeff(tau_root)
        D = np.array(D).ravel()
        self.tau_root = np.array(tau_root)
        energy_terms = None
        if pr.uses_energy:
            from ocp.energy import CollocationEnergy

            energy_terms = CollocationEnergy(pr)
        inf = np.inf
        n_phase = len(self.modes)
        exact = self.formulation is Formulation.EXACT

        index = variable_layout(self.counts, d, pr.free_period, self._fixed_durations is None)
        offset = index["end"].start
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
            lb = [-inf, -inf, -inf, 0.0]
            ub = [inf, inf, inf, pr.w_max]
            if exact:
                if mode is Mode.STICK:
                    lb[1] = ub[1] = 0.0
                elif mode is Mode.FORWARD:
                    lb[1] = 0.0
                else:
                    ub[1] = 0.0
            return lb, ub

        if pr.free_period:
            period = x[index["T"]]
            lbx[index["T"]], ubx[index["T"]] = pr.period_min, pr.period_max
        else:
            period = pr.T
        if self._fixed_durations is None:
            h = x[index["h"]]
            lbx[index["h"]], ubx[index["h"]] = 0.0, (pr.period_max if pr.free_period else pr.T)
            if self._duration_bounds is not None:
                lbx[index["h"]] = np.maximum(lbx[index["h"]], self._duration_bounds[0])
                ubx[index["h"]] = np.minimum(ubx[index["h"]], self._duration_bounds[1])
            con(casadi.sum1(h) - period, 0.0, 0.0)
            durations = [h[p] for p in range(n_phase)]
        else:
            durations = [float(v) for v in self._fixed_durations]

        lb0, ub0 = state_bounds(self.modes[0])
        lb0[0] = ub0[0] = 0.0
        if pr.alpha0 is not None:
            lb0[2] = ub0[2] = pr.alpha0
        if self._fixed_control is not None:
            lb0[3] = ub0[3] = self._fixed_control[1]
        lbx[index["z0"]], ubx[index["z0"]] = lb0, ub0
        z0 = x[index["z0"]]
        if self._fixed_control is not None:
            u_lb = u_ub = self._fixed_control[0]
        else:
            u_lb, u_ub = -pr.u_max, pr.u_max

        margin = pr.normal_reaction_margin + self.normal_reaction_backoff

        boundaries = []
        z_prev = z0
        battery_energy = 0.0
        for p, (mode, n) in enumerate(zip(self.modes, self.counts, strict=True)):
            fn, lower, upper = interval_function(
                pr, mode, d, self.formulation, self.checks_per_interval, margin
            )
            lb, ub = state_bounds(mode)
            lbx[index[f"u{p}"]], ubx[index[f"u{p}"]] = u_lb, u_ub
            lbx[index[f"zc{p}"]] = np.tile(lb, d * n)
            ubx[index[f"zc{p}"]] = np.tile(ub, d * n)
            U = casadi.reshape(x[index[f"u{p}"]], 1, n)
            ZC = casadi.reshape(x[index[f"zc{p}"]], 4 * d, n)
            ends = ZC[4 * (d - 1) :, :] if np.allclose(D[:-1], 0.0) else None
            if ends is None:  # general collocation: end state from the D weights
                raise ValueError("Radau collocation expected (last point at the interval end)")
            starts = casadi.horzcat(z_prev, ends[:, : n - 1]) if n > 1 else z_prev
            steps = casadi.repmat(durations[p] / n, 1, n)
            mapped = fn.map(n)(starts, ZC, U, steps)
            residual, path = mapped[0], mapped[1]
            if energy_terms is not None:
                battery_energy = battery_energy + casadi.sum2(mapped[2])
            if exact and mode is Mode.STICK and (energy_terms is None or self._drop_stick_rows):
                # V is fixed at 0 at every collocation point of a stick phase, so the V
                # rows of an interval whose entering V is fixed as well (all but the
                # first; the first too when the period starts in this phase) read 0 = 0.
                # Left in, they count as equalities beside the fixed V, and a long stick
                # phase makes the NLP look overconstrained; only the entering rows stay.
                # (The energy formulation keeps them: its speed-energy continuation was
                # set up with them, and without them its slowest front point converges
                # to a profile whose re-simulated motor current exceeds the limit.)
                entering = 1 if p > 0 else 0
                if entering:
                    con(residual[:, 0], 0.0, 0.0)
                if n > entering:
                    kept = [i for i in range(4 * d) if i % 4 != 1]
                    con(residual[kept, entering:], 0.0, 0.0)
            else:
                con(residual, 0.0, 0.0)
            con(path, np.tile(lower[:, None], (1, n)), np.tile(upper[:, None], (1, n)))
            z_prev = ends[:, n - 1]
            boundaries.append((p, z_prev, U[0, n - 1]))
        z_end = z_prev
        if exact:
            # A slip can only start, or reverse, where static friction fails: at the start
            # of a forward (backward) phase that follows another mode, FX >= bound
            # (FX <= -bound), with the law's static bound (mu N for Coulomb). Without this a forward -> backward sequence could reverse
            # where the box must stick.
            u_first = {p: x[index[f"u{p}"]][0] for p in range(n_phase)}
            for p, z_b, _ in boundaries:
                q = (p + 1) % n_phase
                mode, before = self.modes[q], self.modes[p]
                if mode is before or mode is Mode.STICK:
                    continue
                fx, normal = forces(z_b[2], z_b[3], u_first[q], beta)
                sign = 1.0 if mode is Mode.FORWARD else -1.0
                con(sign * fx - static_bound(normal, *law), 0.0, inf)
        # Periodicity: one revolution per period; V and w periodic.
        con(z_end[1] - z0[1], 0.0, 0.0)
        con(z_end[2] - z0[2] - 2.0 * np.pi, 0.0, 0.0)
        con(z_end[3] - z0[3], 0.0, 0.0)
        displacement = z_end[0] - z0[0]
        objective = displacement / period if pr.free_period else displacement
        self.mean_velocity_row = None
        if energy_terms is not None:
            self.battery_energy = battery_energy
            if pr.objective == "energy":
                self.mean_velocity_row = sum(int(np.size(b)) for b in lbg)
                target = pr.target_mean_velocity
                con(displacement / period, target, target)
            objective = energy_terms.objective(objective, displacement, period, battery_energy)

        controls = casadi.vertcat(*(x[index[f"u{p}"]] for p in range(n_phase)))
        steps_u = (casadi.vertcat(controls[1:], controls[0]) - controls) / (2.0 * pr.u_max)
        variation = casadi.sumsqr(steps_u)
        self.control_variation = casadi.Function("control_variation", [x], [variation])
        if self.control_variation_weight > 0.0:
            objective = objective - self.control_variation_weight * variation

        self._x = x
        self._g = casadi.vertcat(*gs)
        self._f = -objective
        self._lbx, self._ubx = lbx, ubx
        self._lbg, self._ubg = np.concatenate(lbg), np.concatenate(ubg)
        self._index = index

    def set_mean_velocity(self, target: float) -> None:
        """Change the imposed mean velocity of the ``energy`` objective (no rebuild)."""
        if self.mean_velocity_row is None:
            raise ValueError("set_mean_velocity needs the 'energy' objective")
        self._lbg[self.mean_velocity_row] = self._ubg[self.mean_velocity_row] = float(target)

    # -- guesses and solving ----------------------------------------------------------
    @property
    def n_variables(self) -> int:
        return int(self._x.numel())

    @property
    def n_equalities(self) -> int:
        """Equality rows plus fixed variables: the count CasADi compares with the variables."""
        return int(np.sum(self._lbg == self._ubg) + np.sum(self._lbx == self._ubx))

    def grid(self, durations: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """Interval knots (``n + 1``) and collocation times (``n x d``) for given durations."""
        knots = [0.0]
        for h, n in zip(durations, self.counts, strict=True):
            start, step = knots[-1], h / n
            knots.extend([start + step * (k + 1) for k in range(n)])
        knots = np.array(knots)
        steps = np.diff(knots)
        col = knots[:-1, None] + steps[:, None] * self.tau_root[None, :]
        return knots, col

    def initial_vector(self, guess: Guess) -> np.ndarray:
        """The NLP variable vector from a guess (clipped into the bounds)."""
        durations = np.asarray(
            self._fixed_durations if self._fixed_durations is not None else guess.durations,
            float,
        )
        x = np.zeros(self.n_variables)
        T = float(np.sum(durations))
        knots, col = self.grid(durations)
        if "T" in self._index:
            x[self._index["T"]] = T
        if "h" in self._index:
            x[self._index["h"]] = durations

        def state(t):
            t = np.asarray(t, float)
            return np.stack([guess.X(t), guess.V(t), guess.alpha(t), guess.w(t)])

        x[self._index["z0"]] = state(0.0).ravel()
        k = 0
        for p, n in enumerate(self.counts):
            x[self._index[f"u{p}"]] = guess.u(0.5 * (knots[k : k + n] + knots[k + 1 : k + n + 1]))
            x[self._index[f"zc{p}"]] = state(col[k : k + n].ravel()).T.ravel()
            k += n
        return np.clip(x, self._lbx, self._ubx)

    def solve(self, x0: np.ndarray, lam_x0=None, lam_g0=None) -> dict:
        """Run IPOPT from ``x0``; returns the raw solution, stats and the unpacked profiles."""
        args = {
            "x0": x0,
            "lbx": self._lbx,
            "ubx": self._ubx,
            "lbg": self._lbg,
            "ubg": self._ubg,
        }
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        with interruptible():
            sol = self.solver(**args)
        stats = self.solver.stats()
        x = np.array(sol["x"]).ravel()
        out = {
            "x": x,
            "lam_x": np.array(sol["lam_x"]).ravel(),
            "lam_g": np.array(sol["lam_g"]).ravel(),
            "objective": self._speed_objective(x, float(sol["f"])),
            "stats": stats,
            "constraint_violation": self.constraint_violation(x, np.array(sol["g"]).ravel()),
        }
        out.update(self.profiles(x))
        return out

    def _speed_objective(self, x: np.ndarray, f: float) -> float:
        """The maximised objective without the control-variation penalty, at ``x``."""
        if not self.control_variation_weight:
            return -f
        return -f + self.control_variation_weight * self.variation_of(x)

    def variation_of(self, x: np.ndarray) -> float:
        """``control_variation`` (see the class docstring) of a variable vector."""
        return float(self.control_variation(x))

    def constraint_violation(self, x: np.ndarray, g: np.ndarray) -> float:
        viol = [
            np.maximum(self._lbg - g, 0.0),
            np.maximum(g - self._ubg, 0.0),
            np.maximum(self._lbx - x, 0.0),
            np.maximum(x - self._ubx, 0.0),
        ]
        return float(max(np.max(v) if v.size else 0.0 for v in viol))

    def profiles(self, x: np.ndarray) -> dict:
        """States on the solution grid ``[0] + collocation points`` (both period ends)."""
        ix = self._index
        z0 = x[ix["z0"]]
        cols = np.concatenate(
            [x[ix[f"zc{p}"]].reshape(-1, 4).T for p in range(len(self.counts))], axis=1
        )
        u = np.concatenate([x[ix[f"u{p}"]] for p in range(len(self.counts))])
        if "h" in ix:
            durations = np.maximum(x[ix["h"]], 0.0)
        else:
            durations = np.asarray(self._fixed_durations, float)
        period = float(x[ix["T"]][0]) if "T" in ix else self.problem.T
        displacement = float(cols[0, -1] - z0[0])
        knots, col = self.grid(durations)
        tau = np.concatenate([[0.0], col.ravel()])
        states = np.concatenate([z0.reshape(4, 1), cols], axis=1)
        u_grid = np.concatenate([[u[0]], np.repeat(u, self.degree)])
        phase_of_interval = np.repeat(np.arange(len(self.counts)), self.counts)
        return {
            "tau": tau,
            "X": states[0],
            "V": states[1],
            "alpha": states[2],
            "w": states[3],
            "u_grid": u_grid,
            "knots": knots,
            "u": u,
            "durations": durations,
            "period": period,
            "displacement": displacement,
            "phase_of_interval": phase_of_interval,
        }


def rotor_feasibility_nlp(problem: RotorProblem, intervals: int = 60, degree: int = 3):
    """A rotor-only NLP: periodic ``(alpha, w)`` with ``N >= margin`` and the bounds.

    Minimises the mean of ``u^2`` (any feasible point would do). Returns the IPOPT
    solver, its bound arguments and an initial vector (constant mean speed, or
    ``w_max / 2`` when the mean speed is out of bounds).
    """
    forces = casadi_functions()["forces"]
    tau_root = casadi.collocation_points(degree, "radau")
    C, D, _ = casadi.collocation_coeff(tau_root)
    C, D = np.array(C), np.array(D).ravel()
    T_guess = problem.T
    xs, lbx, ubx, x0, gs, lbg, ubg = [], [], [], [], [], [], []

    def var(n, lb, ub, init):
        sym = casadi.SX.sym("v", n)
        xs.append(sym)
        lbx.extend(np.broadcast_to(lb, (n,)).tolist())
        ubx.extend(np.broadcast_to(ub, (n,)).tolist())
        x0.extend(np.broadcast_to(init, (n,)).tolist())
        return sym

    def con(expr, lb, ub):
        gs.append(expr)
        lbg.extend([lb] * int(expr.numel()))
        ubg.extend([ub] * int(expr.numel()))

    if problem.free_period:
        T = var(1, problem.period_min, problem.period_max, T_guess)[0]
    else:
        T = T_guess
    w_init = min(problem.omega, 0.5 * problem.w_max)
    a_fixed = problem.alpha0
    z0 = var(
        2,
        [-np.inf if a_fixed is None else a_fixed, 0.0],
        [np.inf if a_fixed is None else a_fixed, problem.w_max],
        [0.0 if a_fixed is None else a_fixed, w_init],
    )
    u = var(intervals, -problem.u_max, problem.u_max, 0.0)
    step = T / intervals
    z = z0
    for i in range(intervals):
        init = np.array(
            [
                [z0_a + (i + float(c)) * T_guess / intervals * 2 * np.pi / T_guess, w_init]
                for c in np.array(tau_root).ravel()
                for z0_a in [0.0 if a_fixed is None else a_fixed]
            ]
        ).T.ravel(order="F")
        zc = casadi.reshape(
            var(2 * degree, [-np.inf, 0.0] * degree, [np.inf, problem.w_max] * degree, init),
            2,
            degree,
        )
        Z = casadi.horzcat(z, zc)
        for j in range(degree):
            con(casadi.mtimes(Z, C[:, j]) - step * casadi.vertcat(zc[1, j], u[i]), 0.0, 0.0)
        for k in range(degree + 1):
            con(
                forces(Z[0, k], Z[1, k], u[i], problem.beta)[1],
                problem.normal_reaction_margin,
                np.inf,
            )
        z = casadi.mtimes(Z, D)
    con(z[0] - z0[0] - 2 * np.pi, 0.0, 0.0)
    con(z[1] - z0[1], 0.0, 0.0)
    nlp = {"x": casadi.vertcat(*xs), "f": casadi.sumsqr(u) / intervals, "g": casadi.vertcat(*gs)}
    solver = casadi.nlpsol(
        "rotor_feasibility",
        "ipopt",
        nlp,
        # IPOPT's own tolerance and barrier rule: a feasibility question, not an optimum.
        ipopt_defaults({"ipopt.max_iter": 500, "ipopt.tol": 1e-8, "ipopt.mu_strategy": "monotone"}),
    )
    bounds = {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    return solver, bounds, np.array(x0)
