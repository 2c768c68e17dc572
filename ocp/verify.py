"""Verification of an optimal rotor profile by exact stick-slip re-simulation.

The optimum's control is piecewise constant on the collocation intervals, so the
compiled kernel ``capsule.kernels.rotor_program.run_program`` replays exactly the rotor
profile the OCP used (``replay`` does the same through ``capsule.simulate``, the
event-driven simulator, slower; the tests compare the two). ``verify`` checks:

* **reproduced**: one period from the OCP's initial state gives the OCP's Xp within
  ``TOLERANCE`` (0.5 %), and the motion is periodic (``periodicity_residual``);
* **reached**: from rest (``X = V = 0``, same rotor program) the motion settles
  (two periods agree to ``SETTLE_TOLERANCE``) within ``MAX_PERIODS`` periods, on the
  OCP's Xp within ``TOLERANCE``;
* **stable**: the Floquet multiplier of the velocity return map ``V(0) -> V(T)`` is
  below 1 in modulus (0 when the orbit has a stick phase: the velocity is reset; a
  central difference of the period map otherwise);
* **certificates** (``ocp.result.Certificates``): no lift-off on ``DENSE_POINTS``
  points per period (``N >= margin - NORMAL_MARGIN_TOLERANCE``), the period mean of FX is
  zero, the friction impulse over the period vanishes and balances the momentum.
"""

from __future__ import annotations

import math

import numpy as np

from capsule.solvers.exact import ExactOptions
from derivation.numeric import numpy_functions
from ocp.problem import RotorProblem
from ocp.profiles import (
    NORMAL_MARGIN_TOLERANCE,
    clean_knots,
    parameters_for,
)
from ocp.result import Certificates, OcpResult, Verification

TOLERANCE = 0.005
MAX_PERIODS = 400  # periods from rest before "not reached"
SETTLE_TOLERANCE = 1e-10  # two consecutive periods agree in Xp and V(T) to this
STEPS_PER_PERIOD = 4000  # Runge-Kutta steps of the kernel (never across a knot)
DENSE_POINTS = 20_000  # N >= margin is checked at this many points per period
FLOQUET_STEP = 1e-6  # velocity perturbation of the finite-difference return map
CERTIFICATE_TOLERANCE = 1e-6
# |V(T) - V(0)| and |Xp_k - Xp_(k-1)| of the last two periods from rest (the orbit
# reported); above it the motion has not settled on a periodic orbit.
PERIODICITY_TOLERANCE = 1e-6
# Static friction holds within this margin (units of M g): an optimum holds FX on the
# static limit |FX| = mu N to the NLP's tolerance (1e-9), which must count as stick.
STATIC_TOLERANCE = 1e-7
# DOP853 tolerances of the re-simulation: 1e-9 is far below the 1 % test and faster
# than the simulator's default 1e-12, since it integrates every control interval
# (benchmarks/bench_ocp.py prints both times and the change of Xp).
VERIFY_OPTIONS = ExactOptions(rtol=1e-9, atol=1e-11, max_step_fraction=0.5, compiled_rhs=True)


def replay(
    problem: RotorProblem,
    knots: np.ndarray,
    u: np.ndarray,
    alpha0: float,
    w0: float,
    *,
    x0: float,
    v0: float,
    periods: int,
    motor=None,
):
    """Exact simulation of the box under the periodic piecewise-acceleration rotor.

    Returns the ``capsule.simulation.SimulationResult`` (``boundary_X``, ``boundary_V`` at
    the period boundaries, ``tau, X, V`` histories, ``regime``, ``min_normal_reaction``).
    """
    from capsule.rotor import PiecewiseAcceleration
    from capsule.simulation import simulate

    knots, u = clean_knots(knots, u)
    rotor = PiecewiseAcceleration(
        tuple(knots - knots[0]), tuple(u), alpha0=alpha0, w0=w0, speed_tolerance=1e-6
    )
    params = parameters_for(problem, alpha0, w0, x0, v0)
    return simulate(
        params,
        solver="exact",
        rotor=rotor,
        k=periods - 1,
        periods=periods,
        liftoff_tolerance=NORMAL_MARGIN_TOLERANCE,
        record=False,
        exact_options=VERIFY_OPTIONS,
        motor=motor,
    )


def dense_min_normal_reaction(
    beta: float, knots, u, alpha0: float, w0: float, points: int = 20
) -> float:
    """Minimum of ``N`` over the replayed rotor profile, ``points`` per interval (both ends).

    See ``dense_checks`` for the per-period grid the verification uses.
    """
    forces = numpy_functions()["forces"]
    knots = np.asarray(knots, float)
    u = np.asarray(u, float)
    s = np.linspace(0.0, 1.0, points)
    a, w = alpha0, w0
    minimum = math.inf
    for i, ui in enumerate(u):
        h = knots[i + 1] - knots[i]
        t = s * h
        alpha = a + w * t + 0.5 * ui * t * t
        speed = w + ui * t
        normal = forces(alpha, speed, ui * np.ones_like(t), beta)[1]
        minimum = min(minimum, float(np.min(normal)))
        a, w = a + w * h + 0.5 * ui * h * h, w + ui * h
    return minimum


def rotor_states(knots, u, alpha0: float, w0: float, tau: np.ndarray):
    """Exact ``(alpha, w, u)`` of the piecewise-constant-acceleration program at ``tau``.

    ``tau`` in ``[knots[0], knots[-1]]``; at a knot the interval starting there is used.
    """
    knots = np.asarray(knots, float)
    u = np.asarray(u, float)
    widths = np.diff(knots)
    a_start = np.empty(len(u))
    w_start = np.empty(len(u))
    a, w = alpha0, w0
    for i, (h, ui) in enumerate(zip(widths, u, strict=True)):
        a_start[i], w_start[i] = a, w
        a, w = a + w * h + 0.5 * ui * h * h, w + ui * h
    i = np.clip(np.searchsorted(knots, tau, "right") - 1, 0, len(u) - 1)
    t = tau - knots[i]
    return a_start[i] + w_start[i] * t + 0.5 * u[i] * t * t, w_start[i] + u[i] * t, u[i], (a, w)


def dense_checks(beta: float, knots, u, alpha0: float, w0: float, points: int = DENSE_POINTS):
    """``(min N, period mean of FX, alpha(T) - alpha(0), w(T) - w(0))`` of a rotor program.

    ``N`` at ``points`` equispaced times per period and on both sides of every knot
    (``N`` jumps with ``u``); the mean of FX by composite Simpson's rule on each interval.
    """
    forces = numpy_functions()["forces"]
    knots = np.asarray(knots, float)
    u = np.asarray(u, float)
    tau = np.linspace(knots[0], knots[-1], points)
    alpha, w, ui, (a_end, w_end) = rotor_states(knots, u, alpha0, w0, tau)
    minimum = float(np.min(forces(alpha, w, ui, beta)[1]))
    # both sides of each knot: the end of interval i (with u_i) and its start
    alpha_s, w_s, _, _ = rotor_states(knots, u, alpha0, w0, knots[:-1])
    widths = np.diff(knots)
    alpha_e = alpha_s + w_s * widths + 0.5 * u * widths**2
    w_e = w_s + u * widths
    minimum = min(
        minimum,
        float(np.min(forces(alpha_s, w_s, u, beta)[1])),
        float(np.min(forces(alpha_e, w_e, u, beta)[1])),
    )
    # Composite Simpson on each interval, about ``points`` evaluations per period.
    sub = max(8, 2 * math.ceil(points / (2 * len(u))))
    s = np.linspace(0.0, 1.0, sub + 1)[None, :]
    t = widths[:, None] * s
    fx = forces(
        alpha_s[:, None] + w_s[:, None] * t + 0.5 * u[:, None] * t * t,
        w_s[:, None] + u[:, None] * t,
        u[:, None] + 0.0 * t,
        beta,
    )[0]
    simpson = np.ones(sub + 1)
    simpson[1:-1:2], simpson[2:-1:2] = 4.0, 2.0
    simpson /= 3.0 * sub
    fx_integral = float(np.sum(widths * (np.asarray(fx) * simpson).sum(axis=1)))
    period = knots[-1] - knots[0]
    return minimum, fx_integral / period, a_end - alpha0 - 2.0 * math.pi, w_end - w0


def run_kernel(
    problem: RotorProblem,
    knots,
    u,
    alpha0: float,
    w0: float,
    v0: float,
    periods: int,
    settle: float = 0.0,
    trace: bool = False,
):
    """``capsule.kernels.rotor_program.run_program``: (periods run, record, trace)."""
    from capsule.kernels import rotor_program

    knots, u = clean_knots(knots, u)
    knots = np.ascontiguousarray(knots - knots[0])
    u = np.ascontiguousarray(u)
    record = np.zeros((periods, rotor_program.N_RECORD))
    rows = rotor_program.trace_rows(knots, STEPS_PER_PERIOD) if trace else 0
    samples = np.zeros((rows, 3))
    ran = rotor_program.run_program(
        knots,
        u,
        float(alpha0),
        float(w0),
        float(v0),
        problem.model.law.code,
        np.asarray(problem.model.friction, dtype=float),
        problem.beta,
        int(periods),
        STEPS_PER_PERIOD,
        float(settle),
        STATIC_TOLERANCE,
        record,
        samples,
    )
    return ran, record[:ran], samples


def floquet_multiplier(problem: RotorProblem, knots, u, alpha0, w0, v_orbit, sticks) -> float:
    """Derivative of the return map ``V(0) -> V(T)`` at the orbit (0 if it sticks)."""
    from capsule.kernels.rotor_program import R_V_END

    if sticks:
        return 0.0
    ends = []
    for dv in (FLOQUET_STEP, -FLOQUET_STEP):
        _, record, _ = run_kernel(problem, knots, u, alpha0, w0, v_orbit + dv, 1)
        ends.append(record[0, R_V_END])
    return float((ends[0] - ends[1]) / (2.0 * FLOQUET_STEP))


def verify(result: OcpResult, periods: int = MAX_PERIODS) -> Verification:
    """Re-simulate ``result``'s rotor program exactly; see the module docstring."""
    from capsule.kernels.rotor_program import (
        R_DV,
        R_FRICTION_IMPULSE,
        R_FX_IMPULSE,
        R_STICK,
        R_V_END,
        R_XP,
    )

    problem = result.problem
    alpha0, w0 = float(result.alpha[0]), float(result.w[0])
    knots, u = result.knots, result.u_intervals
    Xp = float(result.Xp_of_collocation)  # the NLP's value, not the headline
    scale = max(abs(Xp), 1e-12)
    min_normal, fx_mean, alpha_gap, w_gap = dense_checks(problem.beta, knots, u, alpha0, w0)
    v0 = float(result.V[0])
    _, own, _ = run_kernel(problem, knots, u, alpha0, w0, v0, 1)
    ran, rest, _ = run_kernel(problem, knots, u, alpha0, w0, 0.0, periods, SETTLE_TOLERANCE)
    from_state = float(own[0, R_XP])
    from_rest = float(rest[-1, R_XP])
    # The certificates are those of the orbit reached from rest (its last period).
    box_periodicity = max(
        abs(float(rest[-1, R_V_END] - rest[-2, R_V_END])),
        abs(float(rest[-1, R_XP] - rest[-2, R_XP])),
    )
    settled = box_periodicity <= SETTLE_TOLERANCE
    # The rotor returns to within the NLP's constraint tolerance.
    periodicity = max(box_periodicity, abs(alpha_gap), abs(w_gap))
    sticks = float(rest[-1, R_STICK]) > 1e-9
    multiplier = floquet_multiplier(problem, knots, u, alpha0, w0, float(rest[-1, R_V_END]), sticks)
    friction = float(rest[-1, R_FRICTION_IMPULSE])
    balance = abs(
        friction
        - float(rest[-1, R_FX_IMPULSE])
        + (1.0 + 2.0 * problem.beta) * float(rest[-1, R_DV])
    )
    margin = problem.normal_reaction_margin
    failures = []
    if periodicity > PERIODICITY_TOLERANCE:
        failures.append(f"periodicity residual {periodicity:.2e} > {PERIODICITY_TOLERANCE:g}")
    if ran < 2:
        failures.append("fewer than two periods simulated")
    if min_normal < margin - NORMAL_MARGIN_TOLERANCE:
        failures.append(
            f"lift-off: min N {min_normal:.3g} < margin {margin:g} on {DENSE_POINTS} points"
        )
    if abs(fx_mean) > CERTIFICATE_TOLERANCE:
        failures.append(f"period mean of FX {fx_mean:.2e} is not zero")
    if abs(friction) / result.T > CERTIFICATE_TOLERANCE:
        failures.append(f"mean friction force {friction / result.T:.2e} is not zero")
    if balance / result.T > CERTIFICATE_TOLERANCE:
        failures.append(f"friction impulse balance residual {balance:.2e}")
    certificates = Certificates(
        periodicity_residual=float(periodicity),
        min_normal_reaction=float(min_normal),
        dense_points=DENSE_POINTS,
        fx_period_mean=float(fx_mean),
        friction_impulse=friction,
        impulse_balance_residual=balance,
        failures=tuple(failures),
    )
    mismatch_state = abs(from_state - Xp) / scale
    mismatch_rest = abs(from_rest - Xp) / scale
    reached = settled and mismatch_rest <= TOLERANCE
    problems = list(failures)
    if mismatch_state > TOLERANCE:
        problems.append(
            f"Xp mismatch from the OCP state {100 * mismatch_state:.2f}% > {100 * TOLERANCE:g}%"
        )
    if not settled:
        problems.append(
            f"not settled from rest after {ran} periods (residual {box_periodicity:.2e})"
        )
    elif mismatch_rest > TOLERANCE:
        problems.append(
            f"not reached from rest: settles on Xp {from_rest:.5f} "
            f"({100 * mismatch_rest:.2f}% off) after {ran} periods"
        )
    if not abs(multiplier) < 1.0:
        problems.append(f"unstable orbit: Floquet multiplier {multiplier:.4f}")
    regime = "lift_off" if min_normal < margin - NORMAL_MARGIN_TOLERANCE else _regime(rest[-1])
    return Verification(
        passed=not problems,
        Xp_ocp=Xp,
        Xp_from_ocp_state=from_state,
        Xp_from_rest=from_rest,
        mismatch_from_ocp_state=mismatch_state,
        mismatch_from_rest=mismatch_rest,
        periodicity_residual=float(periodicity),
        min_normal_reaction=float(min_normal),
        periods=int(ran),
        regime=regime,
        message="; ".join(problems) if problems else "passed",
        tolerance=TOLERANCE,
        floquet_multiplier=multiplier,
        reached_from_rest=reached,
        certificates=certificates,
    )


def _regime(record_row) -> str:
    from capsule.kernels.rotor_program import R_STICK

    return "stick_slip" if record_row[R_STICK] > 1e-9 else "slip_only"
