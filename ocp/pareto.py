"""The speed-energy Pareto front: mean velocity against cost of transport.

``pareto_front(problem)`` traces, for the drive of ``problem`` (its motor, limits and
period settings), the least battery energy per distance at each mean velocity:

1. the speed optimum (``ocp.solver.solve`` with the ``displacement`` objective) gives the
   fastest admissible gait ``Vp_max`` and its mode sequence and mesh;
2. one NLP with the ``energy`` objective on that sequence and mesh is solved for
   targets from just below ``Vp_max`` down to ``low_fraction * Vp_max``, each solve
   started from the previous optimum (continuation: the imposed mean velocity is a
   constraint bound, changed without rebuilding the NLP);
3. every point is re-simulated exactly (``ocp.verify.verify``) and its energy figures
   recomputed from that simulation (``capsule.energy``, balance included); a point is
   ``verified`` when the verification passes, the balance closes and the motor limits
   hold.

Constant-speed operation is drawn on the same axes: the steady state of the exact
simulator at each admissible constant speed (its own period), with the same motor.

Cost of transport: battery energy per distance over the total weight,
``E / ((M + 2m) g d)``; mean velocity ``Vp`` in units of ``r omega0``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from capsule.progress import step
from capsule.results import NotebookDisplay, Summary, number
from ocp.problem import Formulation, RotorProblem

DEFAULT_POINTS = 24
LOW_FRACTION = 0.35  # slowest target, of the fastest mean velocity
TOP_FRACTION = 0.97  # fastest target, of the speed optimum (which sits on its limits)
CONSTANT_SPEED_POINTS = 40
STEADY_PERIODS = 40  # constant speed: the measured period k, well past the transient
PAST_MINIMUM = 2
"""Verified points costlier than the cheapest after which the trace stops (slower
gaits below the cheapest point are dominated: they cost more and go slower)."""


@dataclass(frozen=True)
class ParetoPoint:
    """One point of the front: imposed and re-simulated figures."""

    target_mean_velocity: float
    mean_velocity: float  # Vp of the exact re-simulation from the optimum's state
    cost_of_transport: float
    electrical_energy_per_period: float
    mechanical_work_per_period: float
    friction_dissipation_per_period: float
    copper_loss_per_period: float
    period: float
    energy_balance_residual: float
    converged: bool
    verified: bool
    message: str
    modes: str
    iterations: int = 0  # IPOPT iterations of this point's solve


@dataclass(repr=False)
class ParetoFront(NotebookDisplay):
    """The traced front, the constant-speed curve and the speed optimum it starts from.

    ``points`` (fastest first): mean velocity ``Vp`` [r omega0], cost of transport
    ``E / ((M + 2m) g d)`` [1], energies per period [M g r]; ``pareto_optimal`` marks
    the verified points no other verified point beats in speed and cost. Status as the
    toolkit's (``status``, ``success``, ``message``, ``merit_valid``). For scripts:
    ``to_xarray()``, ``plot(ax=None)``, ``summary()``.
    """

    _display_name = "ParetoFront"

    problem: RotorProblem
    points: list[ParetoPoint]
    constant_omega: np.ndarray
    constant_mean_velocity: np.ndarray
    constant_cost_of_transport: np.ndarray
    constant_admissible: np.ndarray  # within the motor limits and no lift-off
    speed_optimum_mean_velocity: float
    speed_optimum_cost_of_transport: float
    speed_optimum: object = field(default=None, repr=False)
    profiles: list = field(default_factory=list, repr=False)  # OcpResult per point

    @property
    def verified_points(self) -> list[ParetoPoint]:
        """The points whose re-simulation, energy balance and motor limits passed."""
        return [p for p in self.points if p.verified]

    @property
    def pareto_optimal(self) -> list[bool]:
        """Per point: verified and not dominated (no verified point as fast and cheaper)."""
        return _pareto_optimal(self.points)

    @property
    def pareto_points(self) -> list[ParetoPoint]:
        """Verified points no other verified point beats in both speed and cost."""
        return [p for p, keep in zip(self.points, self.pareto_optimal, strict=True) if keep]

    @property
    def monotone(self) -> bool:
        """On the traced branch above the cheapest point, cost rises with speed.

        A point of that branch costing more than a faster one is a worse local optimum
        of the continuation (it would be dominated): then this is False.
        """
        ok = self.verified_points
        if not ok:
            return False
        cheapest = min(ok, key=lambda p: p.cost_of_transport)
        branch = [(p.mean_velocity, p.cost_of_transport) for p in ok]
        return is_monotone([b for b in branch if b[0] >= cheapest.mean_velocity])

    @property
    def status(self) -> int:
        """0 when every point is verified, 1 when only some are, -1 when none is."""
        verified = len(self.verified_points)
        if self.points and verified == len(self.points):
            return 0
        return 1 if verified else -1

    @property
    def success(self) -> bool:
        """The front has at least one verified point (``status >= 0``)."""
        return self.status >= 0

    @property
    def merit_valid(self) -> bool:
        """Every point's figures may be quoted (all verified); per point see ``verified``."""
        return self.status == 0

    @property
    def message(self) -> str:
        """How many points the exact re-simulation verified."""
        verified = len(self.verified_points)
        return f"{verified} of {len(self.points)} points verified by exact re-simulation"

    def _summary_items(self) -> list[tuple[str, str]]:
        ok = self.verified_points
        return [
            ("status", str(self.status)),
            ("points", str(len(self.points))),
            ("verified", str(len(ok))),
            ("pareto_optimal", str(len(self.pareto_points))),
            ("Vp_max", number(self.speed_optimum_mean_velocity)),
            (
                "min_cost_of_transport",
                number(min((p.cost_of_transport for p in ok), default=math.nan)),
            ),
            ("beta", number(self.problem.beta)),
            ("omega", number(self.problem.omega)),
            ("message", self.message),
        ]

    def to_xarray(self):
        """The front (dimension ``point``) and the constant-speed curve (``constant_speed``).

        Per point: ``mean_velocity`` [r omega0], ``cost_of_transport`` [1], the target,
        the energies per period [M g r], ``period`` [1 / omega0], ``verified`` and
        ``pareto_optimal`` (1/0); the problem, status and provenance as attributes.
        ``write_front`` writes this Dataset.
        """
        import xarray as xr

        from ocp.result import provenance_attributes

        points = self.points

        def column(name, dtype=float):
            return ("point", np.array([getattr(p, name) for p in points], dtype=dtype))

        ds = xr.Dataset(
            {
                "mean_velocity": column("mean_velocity"),
                "cost_of_transport": column("cost_of_transport"),
                "target_mean_velocity": column("target_mean_velocity"),
                "electrical_energy_per_period": column("electrical_energy_per_period"),
                "mechanical_work_per_period": column("mechanical_work_per_period"),
                "friction_dissipation_per_period": column("friction_dissipation_per_period"),
                "copper_loss_per_period": column("copper_loss_per_period"),
                "period": column("period"),
                "energy_balance_residual": column("energy_balance_residual"),
                "verified": ("point", np.array([int(p.verified) for p in points], dtype=np.int8)),
                "pareto_optimal": ("point", np.array(self.pareto_optimal, dtype=np.int8)),
                "constant_speed_omega": ("constant_speed", self.constant_omega),
                "constant_speed_mean_velocity": ("constant_speed", self.constant_mean_velocity),
                "constant_speed_cost_of_transport": (
                    "constant_speed",
                    self.constant_cost_of_transport,
                ),
                "constant_speed_admissible": (
                    "constant_speed",
                    np.asarray(self.constant_admissible).astype(np.int8),
                ),
            },
            coords={"point": np.arange(len(points))},
        )
        units = {
            "mean_velocity": "r omega0 (Vp = Xp / T, exact re-simulation)",
            "target_mean_velocity": "r omega0",
            "cost_of_transport": "E / ((M + 2m) g d), battery energy",
            "electrical_energy_per_period": "M g r",
            "mechanical_work_per_period": "M g r",
            "friction_dissipation_per_period": "M g r",
            "copper_loss_per_period": "M g r",
            "period": "1 / omega0",
            "energy_balance_residual": "1 (relative)",
            "verified": "1",
            "pareto_optimal": "1",
            "constant_speed_omega": "omega0",
            "constant_speed_mean_velocity": "r omega0",
            "constant_speed_cost_of_transport": "E / ((M + 2m) g d)",
            "constant_speed_admissible": "1",
        }
        for name, unit in units.items():
            ds[name].attrs["units"] = unit
        ds["pareto_optimal"].attrs["long_name"] = (
            "verified and not dominated: no verified point is as fast and cheaper"
        )
        attrs = {
            "description": "speed-energy Pareto front of the rotor program (capsule pareto)",
            "speed_optimum_mean_velocity": float(self.speed_optimum_mean_velocity),
            "speed_optimum_cost_of_transport": float(self.speed_optimum_cost_of_transport),
            "verified_points": len(self.verified_points),
            "pareto_points": len(self.pareto_points),
            "success": int(self.success),
            "status": int(self.status),
            "message": self.message,
            "merit_valid": int(self.merit_valid),
        }
        for key, value in self.problem.as_dict().items():
            attrs[f"problem_{key}"] = (
                "none" if value is None else (int(value) if isinstance(value, bool) else value)
            )
        attrs.update(provenance_attributes())
        ds.attrs.update(attrs)
        return ds

    def plot(self, *, ax=None, path=None):
        """Cost of transport against mean velocity: the Pareto-optimal points, the dominated
        ones, constant-speed operation and the speed optimum (log cost axis).

        ``ax``: an Axes to draw into (its title is kept; default a new Figure). Returns the
        Figure; writes ``path`` only when given.
        """
        from capsule.results import figure_and_axes, finish_figure

        fig, (axis,) = figure_and_axes(ax, 1, height=3.0)
        draw_front(self, axis)
        return finish_figure(fig, path)

    def summary(self) -> Summary:
        """The front's figures as a ``Summary``: a dict (``--json``) printing as a short text."""
        ok = self.verified_points
        data = {
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "merit_valid": self.merit_valid,
            "points": len(self.points),
            "verified_points": len(ok),
            "mean_velocity": [p.mean_velocity for p in self.points],
            "cost_of_transport": [p.cost_of_transport for p in self.points],
            "verified": [p.verified for p in self.points],
            "speed_optimum_mean_velocity": self.speed_optimum_mean_velocity,
            "speed_optimum_cost_of_transport": self.speed_optimum_cost_of_transport,
            "min_cost_of_transport": min((p.cost_of_transport for p in ok), default=math.nan),
            "pareto_optimal": self.pareto_optimal,
            "pareto_points": len(self.pareto_points),
            "monotone": self.monotone,
            "constant_speed_best_cost_of_transport": float(
                np.nanmin(
                    np.where(self.constant_admissible, self.constant_cost_of_transport, np.nan)
                )
            )
            if np.any(self.constant_admissible)
            else math.nan,
            "max_energy_balance_residual": max(
                (p.energy_balance_residual for p in ok), default=math.nan
            ),
            "problem": self.problem.as_dict(),
        }
        return Summary(
            data,
            title=f"speed-energy Pareto front: {self.message}",
            headline=("points", "verified_points", "pareto_points", "min_cost_of_transport",
                      "speed_optimum_mean_velocity", "monotone"),
        )  # fmt: skip


def is_monotone(pairs, tolerance: float = 1e-9) -> bool:
    """Cost of transport non-decreasing with mean velocity (a Pareto front's shape)."""
    ordered = sorted(pairs)
    return all(
        b[1] >= a[1] - tolerance * max(1.0, abs(a[1])) for a, b in itertools.pairwise(ordered)
    )


def pareto_front(
    problem: RotorProblem,
    points: int = DEFAULT_POINTS,
    options=None,
    low_fraction: float = LOW_FRACTION,
    constant_points: int = CONSTANT_SPEED_POINTS,
) -> ParetoFront:
    """Trace the front for ``problem``'s drive (module docstring); ``options`` of the solves.

    ``points`` targets from ``TOP_FRACTION`` to ``low_fraction`` of the fastest mean
    velocity, traced from the fastest down; ``constant_points`` constant speeds for the
    comparison curve. Below the cheapest point slower gaits cost more (they are
    dominated): the trace stops after ``PAST_MINIMUM`` such points and spends the
    remaining solves on midpoints between Pareto-optimal neighbours (largest gap first,
    warm-started from the faster one), until ``points`` points are Pareto-optimal and
    verified or ``points`` midpoints were tried. Points are ordered fastest first;
    ``pareto_optimal`` marks the dominated ones.
    """
    from capsule.parameters import ParameterError
    from ocp.solver import QUICK, solve
    from ocp.transcription import Transcription

    if isinstance(points, bool) or not isinstance(points, int) or not 2 <= points <= 200:
        raise ParameterError(f"points must be an integer in [2, 200], got {points!r}")
    if not 0.0 < float(low_fraction) < TOP_FRACTION:
        raise ParameterError(f"low_fraction must satisfy 0 < low_fraction < {TOP_FRACTION}")
    options = options or QUICK
    speed_problem = problem.replace(objective="displacement", target_mean_velocity=None)
    step("pareto: the speed optimum")
    # Unaligned: the front is traced on the speed optimum's own mesh, whose phases keep
    # their intervals (the align stage's split phases would need its trust region).
    fastest = solve(speed_problem, dataclasses.replace(options, align_switches=False))
    if not fastest.converged:
        raise ParameterError(f"no speed optimum to start the front from: {fastest.message}")
    vp_max = fastest.Vp
    targets = np.linspace(TOP_FRACTION * vp_max, low_fraction * vp_max, points)
    energy_problem = problem.replace(objective="energy", target_mean_velocity=float(targets[0]))
    transcription = Transcription(
        energy_problem,
        fastest.modes,
        fastest.raw["counts"],
        options.degree,
        Formulation.EXACT,
        # SX expansion: cheaper IPOPT iterations on this mesh (benchmarks/bench_pareto.py).
        ipopt_options=options.ipopt() | {"expand": True},
    )
    code = "".join({"forward": "+", "stick": "0", "backward": "-"}[m.value] for m in fastest.modes)
    traced: list[_Traced] = []
    warm = (fastest.raw["x"], fastest.raw["lam_x"], None)
    cheapest, costlier = math.inf, 0
    for index, target in enumerate(targets):
        step(f"pareto: point {index + 1}/{points}, Vp = {target:.4f}")
        point = _trace_point(problem, transcription, float(target), warm, options, code)
        traced.append(point)
        warm = point.warm or warm
        if point.point.verified:
            cost = point.point.cost_of_transport
            costlier = costlier + 1 if cost > cheapest else 0
            cheapest = min(cheapest, cost)
            if costlier >= PAST_MINIMUM:
                break
    for fill in range(points):
        optimal = _pareto_optimal([t.point for t in traced])
        front = sorted(
            (t for t, keep in zip(traced, optimal, strict=True) if keep),
            key=lambda t: -t.point.target_mean_velocity,
        )
        if len(front) >= points or len(front) < 2:
            break
        faster, slower = max(
            itertools.pairwise(front),
            key=lambda pair: (
                pair[0].point.target_mean_velocity - pair[1].point.target_mean_velocity
            ),
        )
        target = 0.5 * (faster.point.target_mean_velocity + slower.point.target_mean_velocity)
        step(f"pareto: midpoint {fill + 1}, Vp = {target:.4f}")
        traced.append(_trace_point(problem, transcription, target, faster.warm, options, code))
    traced.sort(key=lambda t: -t.point.target_mean_velocity)
    step("pareto: constant-speed operation")
    omega, vp, cot, admissible = constant_speed_curve(problem, constant_points)
    fastest_energy = fastest.energy
    return ParetoFront(
        problem=problem,
        points=[t.point for t in traced],
        constant_omega=omega,
        constant_mean_velocity=vp,
        constant_cost_of_transport=cot,
        constant_admissible=admissible,
        speed_optimum_mean_velocity=float(vp_max),
        speed_optimum_cost_of_transport=fastest_energy.cost_of_transport
        if fastest_energy
        else math.nan,
        speed_optimum=fastest,
        profiles=[t.profile for t in traced],
    )


@dataclass
class _Traced:
    """One solve of the front: its point, its ``OcpResult`` and its solution (a warm start)."""

    point: ParetoPoint
    profile: object
    warm: tuple | None  # (x, lam_x, lam_g) when converged


def _trace_point(problem, transcription, target: float, warm, options, code: str) -> _Traced:
    """Solve the energy NLP at mean velocity ``target`` from ``warm``; verify the optimum."""
    from ocp.energy import limit_violations, optimum_energy
    from ocp.result import Status
    from ocp.search import SUCCESS, result_from
    from ocp.verify import verify

    transcription.set_mean_velocity(target)
    sol = transcription.solve(*warm)
    status = str(sol["stats"].get("return_status", "unknown"))
    converged = status in SUCCESS and sol["constraint_violation"] < 1e-6
    point_problem = problem.replace(objective="energy", target_mean_velocity=target)
    result = result_from(
        point_problem,
        transcription,
        sol,
        Status.CONVERGED if converged else Status.NOT_CONVERGED,
        f"IPOPT: {status}",
    )
    figures, message, verified, after = None, f"IPOPT: {status}", False, None
    if converged:
        after = (sol["x"], sol["lam_x"], sol["lam_g"])
        verification = verify(result, periods=options.verify_periods)
        figures = optimum_energy(result)
        problems = [] if verification.passed else [verification.message]
        if figures is None or not figures.balance_closed:
            problems.append("energy balance not closed")
        problems += limit_violations(figures, problem.motor)
        verified = not problems
        message = "; ".join(problems) if problems else "verified"
        result = result.replace(verification=verification, energy=figures)
    nan = math.nan
    point = ParetoPoint(
        target_mean_velocity=target,
        mean_velocity=figures.displacement_per_period / figures.period if figures else nan,
        cost_of_transport=figures.cost_of_transport if figures else nan,
        electrical_energy_per_period=figures.electrical_energy_per_period if figures else nan,
        mechanical_work_per_period=figures.mechanical_work_per_period if figures else nan,
        friction_dissipation_per_period=figures.friction_dissipation_per_period if figures else nan,
        copper_loss_per_period=figures.copper_loss_per_period if figures else nan,
        period=float(sol["period"]),
        energy_balance_residual=figures.energy_balance_residual if figures else nan,
        converged=converged,
        verified=verified,
        message=message,
        modes=code,
        iterations=int(sol["stats"].get("iter_count", 0)),
    )
    return _Traced(point, result, after)


def _pareto_optimal(points: list[ParetoPoint]) -> list[bool]:
    """Per point: verified, and no other verified point is as fast and cheaper."""
    ok = [p for p in points if p.verified]
    return [
        p.verified
        and not any(
            q.mean_velocity >= p.mean_velocity and q.cost_of_transport < p.cost_of_transport
            for q in ok
            if q is not p
        )
        for p in points
    ]


def constant_speed_curve(problem: RotorProblem, count: int = CONSTANT_SPEED_POINTS):
    """``(omega, Vp, cost of transport, admissible)`` of steady constant-speed operation.

    Speeds from just above the stick-exit speed Omega1 to ``min(w_max, Omegamax)``;
    admissible where the motor limits hold and the box does not lift off.
    """
    from capsule.limits import characteristic_limits
    from capsule.parameters import Parameters
    from capsule.simulation import simulate
    from ocp.energy import limit_violations

    limits = characteristic_limits(problem.model.holding_coefficient, problem.beta)
    omega1 = limits.get("omega1") or 0.0
    low = max(omega1 * 1.01, 0.3)
    high = min(problem.w_max, limits.get("omega_max") or problem.w_max)
    omega = np.linspace(low, high, count)
    vp = np.full(count, math.nan)
    cot = np.full(count, math.nan)
    admissible = np.zeros(count, bool)
    for i, speed in enumerate(omega):
        params = Parameters(beta=problem.beta, omega=float(speed), **problem.model.attributes())
        run = simulate(params, k=STEADY_PERIODS, record=False, motor=problem.motor)
        if run.energy is None or not run.success:
            continue
        vp[i] = run.Vp
        cot[i] = run.energy.cost_of_transport
        admissible[i] = run.regime.value != "lift_off" and not limit_violations(
            run.energy, problem.motor
        )
    return omega, vp, cot, admissible


def write_front(front: ParetoFront, path: str | Path) -> Path:
    """NetCDF of the front (``ParetoFront.to_xarray()``: dimension ``point``, with
    ``pareto_optimal``) and the constant-speed curve, with provenance."""
    from capsule.outputs import atomic_output

    ds = front.to_xarray()
    path = Path(path)
    with atomic_output(path) as temporary:
        ds.to_netcdf(temporary, engine="h5netcdf")
    return path


def front_figure(front: ParetoFront):
    """Cost of transport against mean velocity: the front and constant-speed operation."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5, 3.8), constrained_layout=True)
    draw_front(front, fig.add_subplot())
    return fig


def draw_front(front: ParetoFront, ax) -> None:
    """The front into ``ax``: Pareto-optimal points joined, dominated ones as rings,
    constant-speed operation (admissible and beyond the motor limits), the speed optimum."""
    optimal = front.pareto_optimal
    best = [p for p, keep in zip(front.points, optimal, strict=True) if keep]
    dominated = [
        p for p, keep in zip(front.points, optimal, strict=True) if p.verified and not keep
    ]
    ax.plot(
        [p.mean_velocity for p in best],
        [p.cost_of_transport for p in best],
        "o-",
        ms=3.5,
        label="energy-optimal rotor programs",
    )
    if dominated:
        ax.plot(
            [p.mean_velocity for p in dominated],
            [p.cost_of_transport for p in dominated],
            "o",
            ms=3.5,
            mfc="none",
            color="C0",
            label="dominated (slower and costlier)",
        )
    adm = np.asarray(front.constant_admissible, bool)
    ax.plot(
        front.constant_mean_velocity[adm],
        front.constant_cost_of_transport[adm],
        "s--",
        ms=3,
        color="0.4",
        label="constant speed (admissible)",
    )
    if np.any(~adm):
        ax.plot(
            front.constant_mean_velocity[~adm],
            front.constant_cost_of_transport[~adm],
            "x",
            color="0.6",
            label="constant speed (beyond motor limits)",
        )
    ax.plot(
        [front.speed_optimum_mean_velocity],
        [front.speed_optimum_cost_of_transport],
        "*",
        ms=10,
        color="C3",
        label="speed optimum",
    )
    ax.set_yscale("log")
    ax.set_xlabel(r"mean velocity $V_p$ [$r\,\omega_0$]")
    ax.set_ylabel(r"cost of transport $E/((M+2m) g d)$")
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)
