"""Simulate the capsule: ``simulate(params, solver="exact" | "smoothed", ...)``.

One entry point, two interchangeable solvers, one result type:

* ``exact`` -- true stick-slip (Filippov), the ``eta -> infinity`` limit of the paper's
  smoothed laws: closed-form Coulomb arcs at constant speed, event-driven DOP853 arcs
  otherwise (``capsule.solvers.exact``).
* ``smoothed`` -- the paper's method: arctan-smoothed Coulomb (Eq. 14) or Stribeck
  (Eq. 15) with ``params.eta``, integrated by a stiff method (``capsule.solvers.smoothed``).

Measures (Eq. 16): ``tau_p`` is the rotor period, ``Xp = X((k+1) tau_p) - X(k tau_p)``,
``Vp = Xp / tau_p``. Lift-off (``min N < -liftoff_tolerance`` anywhere, Eq. 12) is a
regime, with ``Xp = Vp = NaN`` (``null`` in JSON), never a valid-looking number.

Status contract (as scipy's ``OdeResult``): ``status = 0`` success, ``1`` stopped by
lift-off (the planar model does not hold), ``-1`` solver failure; ``success`` is
``status >= 0``; ``message`` says what happened.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from capsule.parameters import (
    PERIOD_LIMIT,
    ParameterError,
    Parameters,
    check_periods,
    check_range,
    count_text,
)
from capsule.results import Regime
from capsule.rotor import ConstantSpeed, RotorProfile
from capsule.solvers.drive import BACKWARD, FORWARD, LIFT_OFF_TOLERANCE, STICK, Drive
from capsule.solvers.exact import (
    ExactOptions,
    ExactSolver,
    SolverFailure,
    arc_time_in,
    sample_arcs,
)
from capsule.solvers.smoothed import SmoothedFailure, SmoothedOptions, SmoothedSolver

SOLVERS = ("exact", "smoothed")
MODEL_NAME = "capsule: box with two counter-rotating particles, Starosta & Fritzkowski 2025"


@dataclass(frozen=True)
class SimulationResult:
    """Outcome of one simulation (dimensionless; paper, Eq. 16)."""

    parameters: Parameters
    solver: str
    k: int
    periods: int
    period: float  # tau_p
    displacement_per_period: float  # Xp; NaN at lift-off or failure
    mean_velocity: float  # Vp = Xp / tau_p
    regime: Regime | None
    steady: bool  # the measured period equals the periodic steady state (to tolerance)
    min_normal_reaction: float  # min N over the run (N / (M g))
    min_normal_reaction_tau: float
    stick_fraction: float  # fractions of the measured period
    forward_fraction: float
    backward_fraction: float
    status: int
    message: str
    previous_displacement_per_period: float = math.nan  # Xp of period k - 1
    steady_displacement_per_period: float | None = None
    steady_mean_velocity: float | None = None
    steady_velocity: float | None = None  # V at the start of a period on the periodic orbit
    steady_periods: int | None = None  # period maps evaluated to find it
    boundary_X: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    boundary_V: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    tau: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    X: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    V: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    arcs: tuple = field(default=(), repr=False)  # exact solver: the phases of motion
    rotor: RotorProfile | None = field(default=None, repr=False)

    @classmethod
    def without_measures(
        cls, *, regime: Regime | None, status: int, message: str, **common: Any
    ) -> SimulationResult:
        """A result with NaN measures (lift-off, ``status = 1``; failure, ``status = -1``)."""
        nan = math.nan
        return cls(
            **common,
            displacement_per_period=nan,
            mean_velocity=nan,
            regime=regime,
            steady=False,
            stick_fraction=nan,
            forward_fraction=nan,
            backward_fraction=nan,
            status=status,
            message=message,
        )

    @property
    def success(self) -> bool:
        return self.status >= 0

    # Short aliases in the paper's notation.
    @property
    def Xp(self) -> float:
        return self.displacement_per_period

    @property
    def Vp(self) -> float:
        return self.mean_velocity

    @property
    def tau_p(self) -> float:
        return self.period

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary; NaN becomes ``None``."""

        def num(value):
            if value is None:
                return None
            value = float(value)
            return value if math.isfinite(value) else None

        return {
            "Xp": num(self.displacement_per_period),
            "Vp": num(self.mean_velocity),
            "tau_p": num(self.period),
            "regime": None if self.regime is None else self.regime.value,
            "steady": bool(self.steady),
            "min_normal_reaction": num(self.min_normal_reaction),
            "stick_fraction": num(self.stick_fraction),
            "forward_fraction": num(self.forward_fraction),
            "backward_fraction": num(self.backward_fraction),
            "steady_Xp": num(self.steady_displacement_per_period),
            "steady_Vp": num(self.steady_mean_velocity),
            "previous_Xp": num(self.previous_displacement_per_period),
            "solver": self.solver,
            "k": self.k,
            "periods": self.periods,
            "status": self.status,
            "message": self.message,
            "parameters": self.parameters.as_dict(),
        }


def simulate(
    params: Parameters,
    *,
    solver: str = "exact",
    k: int = 5,
    rotor: RotorProfile | None = None,
    periods: int | None = None,
    steady_state: bool = False,
    record: bool = True,
    liftoff_tolerance: float = LIFT_OFF_TOLERANCE,
    samples_per_period: int = 400,
    exact_options: ExactOptions | None = None,
    smoothed_options: SmoothedOptions | None = None,
    steady_tolerance: float | None = None,
    max_steady_periods: int = 5000,
    ignore_lift_off: bool = False,
    mirror: bool = False,
    max_periods: int = PERIOD_LIMIT,
) -> SimulationResult:
    """Simulate ``periods`` rotor periods from ``(params.x0, params.v0)`` at ``tau = 0``.

    Args:
        params: model parameters (friction law, eta, delta, initial conditions).
        solver: ``"exact"`` (stick-slip) or ``"smoothed"`` (the paper's Eqs. 14-15).
        k: the measured period is the ``(k+1)``-th, ``[k tau_p, (k+1) tau_p]`` (Eq. 16).
        rotor: rotor-angle profile; ``None`` is ``ConstantSpeed(params.omega, params.alpha0)``.
        periods: periods integrated, ``>= k + 1`` (default ``k + 1``).
        steady_state: also find the periodic steady state (fixed point of the period map).
        record: keep time histories ``tau, X, V`` (``samples_per_period`` per period).
        liftoff_tolerance: ``min N < -liftoff_tolerance`` is lift-off; touching zero
            (as at ``Omega = Omegamax``) is not.
        steady_tolerance: ``|Xp - Xp(previous or steady)|`` below which the measured period
            counts as steady; default 1e-10 (exact) or 1e-7 (smoothed).
        ignore_lift_off: integrate the planar model even where ``N < 0`` (for reproducing
            published numbers computed that way). The regime stays ``lift_off`` and the
            message says the numbers are outside the model's validity.
        mirror: simulate the mirror-image robot (propelling force reversed, normal
            reaction unchanged); its motion is the original's with ``X -> -X``.
        max_periods: refuse (``ParameterError``) more than this many periods, so a huge
            ``k`` fails at once instead of running for hours (``PERIOD_LIMIT`` by default).
    """
    if solver not in SOLVERS:
        raise ParameterError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 0:
        raise ParameterError(f"k must be an integer >= 0, got {k!r}")
    k = int(k)
    periods = k + 1 if periods is None else periods
    if isinstance(periods, bool) or not isinstance(periods, int | np.integer) or periods < k + 1:
        shown = count_text(periods) if isinstance(periods, int) else repr(periods)
        raise ParameterError(
            f"periods must be an integer >= k + 1 = {count_text(k + 1)}, got {shown}"
        )
    periods = int(periods)
    check_periods(k, periods, max_periods)
    check_range("liftoff_tolerance", liftoff_tolerance, low=0.0)
    if rotor is None:
        rotor = ConstantSpeed(params.omega, params.alpha0)
    elif not isinstance(rotor, RotorProfile):
        raise ParameterError("rotor must be a RotorProfile (ConstantSpeed, PiecewiseAcceleration)")
    if steady_tolerance is None:
        steady_tolerance = 1e-10 if solver == "exact" else 1e-7
    drive = Drive(params, rotor, mirror=bool(mirror))
    period = drive.period
    horizon = periods * period
    min_n, min_n_tau = drive.normal_reaction_min(0.0, horizon)
    common = {
        "parameters": params,
        "solver": solver,
        "k": k,
        "periods": periods,
        "period": period,
        "min_normal_reaction": min_n,
        "min_normal_reaction_tau": min_n_tau,
        "rotor": rotor,
    }
    nan = math.nan
    lifts_off = min_n < -liftoff_tolerance
    if lifts_off and not ignore_lift_off:
        return SimulationResult.without_measures(
            **common,
            regime=Regime.LIFT_OFF,
            status=1,
            message=(
                f"lift-off: the normal reaction reaches {min_n:.6g} < 0 at tau={min_n_tau:.6g} "
                + ("(Omega > Omegamax, Eq. 12)" if drive.constant_speed else "(Eq. 9b)")
                + "; the planar model does not hold"
            ),
        )

    # Overflow (huge x0, v0) is detected below from the non-finite boundary values and
    # reported as a failure; numpy's warnings about it would only repeat that.
    with np.errstate(over="ignore", invalid="ignore"):
        outcome = _integrate(
            drive, solver, params, k, period, periods, record, samples_per_period,
            exact_options, smoothed_options,
        )  # fmt: skip
    if isinstance(outcome, str):
        return SimulationResult.without_measures(
            **common, regime=None, status=-1, message=f"{solver} solver failed: {outcome}"
        )
    engine, arcs, bx, bv, tau, x, v, stick, forward, backward, fractions_exact = outcome
    if not (np.all(np.isfinite(bx)) and np.all(np.isfinite(bv))):
        # Floating-point overflow (e.g. V(0) near 1e308): no number to report.
        return SimulationResult.without_measures(
            **common,
            regime=None,
            status=-1,
            message=(
                f"{solver} solver failed: X or V is not finite by the end of the run "
                "(floating-point overflow; reduce x0, v0 or the number of periods)"
            ),
        )
    xp = float(bx[k + 1] - bx[k])
    previous = float(bx[k] - bx[k - 1]) if k >= 1 else nan
    regime = Regime.LIFT_OFF if lifts_off else _regime(forward, backward, exact=fractions_exact)
    steady = (
        k >= 1
        and abs(xp - previous) <= steady_tolerance
        and abs(bv[k + 1] - bv[k]) <= steady_tolerance
    )
    extra: dict[str, Any] = {}
    message = "success"
    if lifts_off:
        message = (
            f"lift-off ignored on request: N reaches {min_n:.6g} < 0 at tau={min_n_tau:.6g}; "
            "Xp is the planar model extrapolated beyond its validity"
        )
    if steady_state:
        if not drive.forces_periodic:
            message = "no steady state: the rotor angle does not advance by a multiple of 2 pi"
        else:
            found = _steady_state(engine, solver, period, float(bv[-1]), max_steady_periods)
            if found is None:
                message = "steady state not found within max_steady_periods"
            else:
                v_star, xp_star, evaluations = found
                extra = {
                    "steady_displacement_per_period": xp_star,
                    "steady_mean_velocity": xp_star / period,
                    "steady_velocity": v_star,
                    "steady_periods": evaluations,
                }
                steady = abs(xp - xp_star) <= steady_tolerance
    return SimulationResult(
        **common,
        displacement_per_period=xp,
        mean_velocity=xp / period,
        regime=regime,
        steady=bool(steady),
        stick_fraction=float(stick),
        forward_fraction=float(forward),
        backward_fraction=float(backward),
        status=0,
        message=message,
        previous_displacement_per_period=previous,
        boundary_X=bx,
        boundary_V=bv,
        tau=tau,
        X=x,
        V=v,
        arcs=tuple(arcs),
        **extra,
    )


def _integrate(
    drive, solver, params, k, period, periods, record, samples_per_period,
    exact_options, smoothed_options,
):  # fmt: skip
    """Run the chosen solver; the boundary values and fractions, or the failure message."""
    try:
        if solver == "exact":
            engine = ExactSolver(drive, exact_options)
            arcs, bx, bv = engine.run(0.0, params.x0, params.v0, periods)
            times = arc_time_in(arcs, k * period, (k + 1) * period)
            total = sum(times.values())  # = tau_p up to rounding of the period ends
            stick, forward, backward = (times[m] / total for m in (STICK, FORWARD, BACKWARD))
            if record:
                tau, x, v = sample_arcs(arcs, period, samples_per_period)
            else:
                tau = x = v = np.empty(0)
            fractions_exact = True
        else:
            engine = SmoothedSolver(drive, smoothed_options)
            (tau, x, v), (bx, bv) = engine.run(0.0, params.x0, params.v0, periods)
            stick, forward, backward = engine.fractions(tau, v, k * period, (k + 1) * period)
            arcs = []
            if record:
                step = max(1, engine.options.samples_per_period // samples_per_period)
                tau, x, v = tau[::step], x[::step], v[::step]
            else:
                tau = x = v = np.empty(0)
            fractions_exact = False
    except (SolverFailure, SmoothedFailure) as failure:
        return str(failure)
    return engine, arcs, bx, bv, tau, x, v, stick, forward, backward, fractions_exact


def _regime(forward: float, backward: float, *, exact: bool) -> Regime:
    if forward > 0.0 and backward > 0.0:
        return Regime.FORWARD_BACKWARD
    if forward > 0.0:
        return Regime.FORWARD
    if backward > 0.0:
        return Regime.BACKWARD
    return Regime.REST


def period_map(engine, solver: str, period: float, velocity: float) -> tuple[float, float]:
    """One period from ``V = velocity`` at phase 0: ``(V after, displacement)``."""
    if solver == "exact":
        _, bx, bv = engine.run(0.0, 0.0, velocity, 1)
    else:
        _, (bx, bv) = engine.run(0.0, 0.0, velocity, 1, record=False)
    return float(bv[-1]), float(bx[-1] - bx[0])


def _steady_state(engine, solver: str, period: float, v_start: float, max_periods: int):
    """Fixed point ``V* = P(V*)`` of the period map; ``(V*, Xp*, evaluations)`` or None.

    Plain iteration first (exact whenever the box sticks: the map is then constant
    near the orbit), then secant steps on ``P(V) - V`` for slowly contracting maps
    (small mu, no stick), then plain iteration again as the fallback.
    """
    from scipy.optimize import root_scalar

    tol = 1e-13 if solver == "exact" else 1e-10
    count = 0
    v = v_start
    v_next, xp = period_map(engine, solver, period, v)
    count += 1
    for _ in range(6):
        if abs(v_next - v) <= tol * (1.0 + abs(v)):
            return v_next, xp, count
        v = v_next
        v_next, xp = period_map(engine, solver, period, v)
        count += 1

    def gap(u: float) -> float:
        nonlocal count
        count += 1
        return period_map(engine, solver, period, u)[0] - u

    try:
        sol = root_scalar(gap, x0=v, x1=v_next, method="secant", xtol=tol, maxiter=50)
        if sol.converged:
            v_star = float(sol.root)
            v_after, xp_star = period_map(engine, solver, period, v_star)
            count += 1
            if abs(v_after - v_star) <= 100 * tol * (1.0 + abs(v_star)):
                return v_star, xp_star, count
    except (SolverFailure, SmoothedFailure, ArithmeticError):
        pass
    v = v_next
    while count < max_periods:
        v_next, xp = period_map(engine, solver, period, v)
        count += 1
        if abs(v_next - v) <= tol * (1.0 + abs(v)):
            return v_next, xp, count
        v = v_next
    return None
