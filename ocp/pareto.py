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
from ocp.problem import Formulation, RotorProblem

DEFAULT_POINTS = 24
LOW_FRACTION = 0.35  # slowest target, of the fastest mean velocity
TOP_FRACTION = 0.97  # fastest target, of the speed optimum (which sits on its limits)
CONSTANT_SPEED_POINTS = 40
STEADY_PERIODS = 40  # constant speed: the measured period k, well past the transient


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


@dataclass
class ParetoFront:
    """The traced front, the constant-speed curve and the speed optimum it starts from."""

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
        return [p for p in self.points if p.verified]

    @property
    def pareto_points(self) -> list[ParetoPoint]:
        """Verified points no other verified point beats in both speed and cost."""
        ok = self.verified_points
        return [
            p
            for p in ok
            if not any(
                q.mean_velocity >= p.mean_velocity and q.cost_of_transport < p.cost_of_transport
                for q in ok
                if q is not p
            )
        ]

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
        verified = len(self.verified_points)
        return f"{verified} of {len(self.points)} points verified by exact re-simulation"

    def summary(self) -> dict:
        ok = self.verified_points
        return {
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
            "pareto_optimal": [p in self.pareto_points for p in self.points],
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
    velocity; ``constant_points`` constant speeds for the comparison curve.
    """
    from capsule.parameters import ParameterError
    from ocp.energy import limit_violations, optimum_energy
    from ocp.search import SUCCESS, result_from
    from ocp.solver import QUICK, solve
    from ocp.transcription import Transcription
    from ocp.verify import verify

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
    x, lam_x, lam_g = fastest.raw["x"], fastest.raw["lam_x"], None
    traced, profiles = [], []
    code = "".join({"forward": "+", "stick": "0", "backward": "-"}[m.value] for m in fastest.modes)
    for index, target in enumerate(targets):
        step(f"pareto: point {index + 1}/{points}, Vp = {target:.4f}")
        transcription.set_mean_velocity(float(target))
        sol = transcription.solve(x, lam_x, lam_g)
        status = str(sol["stats"].get("return_status", "unknown"))
        converged = status in SUCCESS and sol["constraint_violation"] < 1e-6
        point_problem = problem.replace(objective="energy", target_mean_velocity=float(target))
        from ocp.result import Status

        result = result_from(
            point_problem,
            transcription,
            sol,
            Status.CONVERGED if converged else Status.NOT_CONVERGED,
            f"IPOPT: {status}",
        )
        figures, message, verified = None, f"IPOPT: {status}", False
        if converged:
            x, lam_x, lam_g = sol["x"], sol["lam_x"], sol["lam_g"]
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
        traced.append(
            ParetoPoint(
                target_mean_velocity=float(target),
                mean_velocity=figures.displacement_per_period / figures.period if figures else nan,
                cost_of_transport=figures.cost_of_transport if figures else nan,
                electrical_energy_per_period=figures.electrical_energy_per_period
                if figures
                else nan,
                mechanical_work_per_period=figures.mechanical_work_per_period if figures else nan,
                friction_dissipation_per_period=figures.friction_dissipation_per_period
                if figures
                else nan,
                copper_loss_per_period=figures.copper_loss_per_period if figures else nan,
                period=float(sol["period"]),
                energy_balance_residual=figures.energy_balance_residual if figures else nan,
                converged=converged,
                verified=verified,
                message=message,
                modes=code,
                iterations=int(sol["stats"].get("iter_count", 0)),
            )
        )
        profiles.append(result)
    step("pareto: constant-speed operation")
    omega, vp, cot, admissible = constant_speed_curve(problem, constant_points)
    fastest_energy = fastest.energy
    return ParetoFront(
        problem=problem,
        points=traced,
        constant_omega=omega,
        constant_mean_velocity=vp,
        constant_cost_of_transport=cot,
        constant_admissible=admissible,
        speed_optimum_mean_velocity=float(vp_max),
        speed_optimum_cost_of_transport=fastest_energy.cost_of_transport
        if fastest_energy
        else math.nan,
        speed_optimum=fastest,
        profiles=profiles,
    )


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
    """NetCDF of the front (dimension ``point``) and the constant-speed curve, with provenance."""
    import xarray as xr

    from capsule.outputs import atomic_output
    from ocp.result import provenance_attributes

    points = front.points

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
            "constant_speed_omega": ("constant_speed", front.constant_omega),
            "constant_speed_mean_velocity": ("constant_speed", front.constant_mean_velocity),
            "constant_speed_cost_of_transport": (
                "constant_speed",
                front.constant_cost_of_transport,
            ),
            "constant_speed_admissible": (
                "constant_speed",
                front.constant_admissible.astype(np.int8),
            ),
        },
        coords={"point": np.arange(len(points))},
    )
    ds["mean_velocity"].attrs["units"] = "r omega0 (Vp = Xp / T, exact re-simulation)"
    ds["cost_of_transport"].attrs["units"] = "E / ((M + 2m) g d), battery energy"
    attrs = {
        "description": "speed-energy Pareto front of the rotor program (capsule pareto)",
        "speed_optimum_mean_velocity": float(front.speed_optimum_mean_velocity),
        "speed_optimum_cost_of_transport": float(front.speed_optimum_cost_of_transport),
        "verified_points": len(front.verified_points),
        "success": int(front.success),
        "status": int(front.status),
        "message": front.message,
        "merit_valid": int(front.merit_valid),
    }
    for key, value in front.problem.as_dict().items():
        attrs[f"problem_{key}"] = (
            "none" if value is None else (int(value) if isinstance(value, bool) else value)
        )
    attrs.update(provenance_attributes())
    ds.attrs.update(attrs)
    path = Path(path)
    with atomic_output(path) as temporary:
        ds.to_netcdf(temporary, engine="h5netcdf")
    return path


def front_figure(front: ParetoFront):
    """Cost of transport against mean velocity: the front and constant-speed operation."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5, 3.8), constrained_layout=True)
    ax = fig.add_subplot()
    ok = front.verified_points
    ax.plot(
        [p.mean_velocity for p in ok],
        [p.cost_of_transport for p in ok],
        "o-",
        ms=3.5,
        label="energy-optimal rotor programs",
    )
    adm = front.constant_admissible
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
    return fig
