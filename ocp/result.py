"""The result of an optimal rotor-speed solve: a status contract, not exceptions.

``status`` (with the reason in ``message``):

* ``converged``: IPOPT reported success, the constraints hold, and the exact
  re-simulation confirms the optimum (reached from rest, stable, certificates pass);
* ``not_converged``: no candidate converged (the best last iterate is kept, labelled);
* ``infeasible``: the constraints cannot be met (e.g. a mean speed above ``w_max``, or a
  lift-off no admissible profile avoids);
* ``verification_failed``: candidates converged but none passed the re-simulation;
* ``time_limit``: the optional wall-clock limit aborted the search (no result);
* ``interrupted``: Ctrl-C (the command line exits 130; ``solve`` raises
  ``KeyboardInterrupt``, this status only labels records written on the way out).

The figures of merit (``Xp``, ``Vp``, gains) in ``summary()`` are null unless the
status is ``converged``; the last iterate of a failed solve is under ``last_iterate``.
So is its verification: ``verification_passed`` is true only for a converged result, and
a result that did not converge carries NaN verification figures, its last iterate's
re-simulation (if one ran) under ``last_iterate["verification"]``.

The status follows the toolkit's convention (``capsule.results``): ``status`` is an
integer (0 converged, 1 not converged, 2 infeasible, 3 verification failed, 4 time
limit, 5 interrupted) that prints as its name; ``success`` is ``status == 0``;
``merit_valid`` says whether ``Xp`` and ``Vp`` may be quoted (only when converged and
verified). ``rotor`` and ``parameters`` hand the optimal rotor program back to
``capsule.simulate``; ``to_xarray()``, ``sample(tau)`` and ``plot()`` serve notebooks.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from capsule.parameters import ParameterError
from capsule.results import (
    CodedStatus,
    NotebookDisplay,
    Summary,
    figure_and_axes,
    finish_figure,
    number,
)
from ocp.problem import Mode, RotorProblem


class Status(CodedStatus):
    """How a solve ended. Figures of merit are valid only for ``CONVERGED`` (verified).

    An integer code (scipy's ``status``: 0 is success) that prints as its name;
    ``status.value`` is the name (``"converged"``), ``status_name`` in the JSON summary
    and the NetCDF attributes (where ``status`` is the integer).

    >>> Status.CONVERGED == 0, str(Status.INFEASIBLE), Status("time_limit") == 4
    (True, 'infeasible', True)
    """

    CONVERGED = (0, "converged")
    NOT_CONVERGED = (1, "not_converged")
    INFEASIBLE = (2, "infeasible")
    VERIFICATION_FAILED = (3, "verification_failed")
    TIME_LIMIT = (4, "time_limit")
    INTERRUPTED = (5, "interrupted")


PROFILE_NAMES = ("X", "V", "alpha", "w", "u", "FX", "N")


@dataclass(frozen=True)
class Certificates:
    """Checks of an optimum that could fail (each with its value and tolerance).

    ``periodicity_residual``: ``max(|V(T) - V(0)|, |Xp_k - Xp_(k-1)|)`` of the last two
    periods re-simulated from rest (the orbit reported), and the rotor's own return
    ``|alpha(T) - alpha(0) - 2 pi|``, ``|w(T) - w(0)|``. ``min_normal_reaction``: minimum of ``N`` on
    ``dense_points`` equispaced points per period plus both sides of every knot.
    ``fx_period_mean``: period mean of ``FX`` (zero for a periodic rotor, the reason the
    problem is bounded). ``friction_impulse``: the friction force integrated over the
    last period from rest, which must vanish on a periodic orbit (mean FX is zero and V
    returns); ``impulse_balance_residual``: ``|int F - int FX + (1 + 2 beta) dV|``, the
    momentum balance of that period.
    """

    periodicity_residual: float
    min_normal_reaction: float
    dense_points: int
    fx_period_mean: float
    friction_impulse: float
    impulse_balance_residual: float
    failures: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        """No check failed."""
        return not self.failures

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready checks, with ``failures`` and ``passed``."""
        data = {k: getattr(self, k) for k in self.__dataclass_fields__}
        data["failures"] = list(self.failures)
        data["passed"] = self.passed
        return data


@dataclass(frozen=True)
class Candidate:
    """One solve of the search: mode sequence, start, mesh, value and fate.

    ``status`` is ``converged``, ``not_converged``, ``infeasible``, ``rejected`` (it
    converged but is not the answer: ``reason`` says why, e.g. unstable or not reached
    from rest) or ``screened_out`` (its coarse value was not among the best refined).
    """

    sequence: str  # e.g. "+0-0": forward slip, stick, backward slip, stick (cyclic)
    start: str
    intervals: int
    value: float
    status: str
    reason: str
    iterations: int
    Xp_from_rest: float = math.nan
    floquet_multiplier: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class Verification:
    """Exact stick-slip re-simulation of the optimal rotor profile.

    ``Xp_from_ocp_state``: Xp of the first period simulated from the OCP's initial state;
    ``Xp_from_rest``: Xp of the periodic motion reached from ``X = V = 0`` (``periods``
    periods simulated until two agree); mismatches are relative to the OCP's Xp.
    ``periodicity_residual``: ``max(|V(T) - V(0)|, |Xp_2 - Xp_1|)`` of two periods from
    the OCP's state. ``min_normal_reaction``: minimum of ``N`` on the dense grid of
    ``certificates``. ``floquet_multiplier``: derivative of the velocity return map
    ``V(0) -> V(T)`` at the orbit (0 when the orbit sticks: the velocity is reset).
    """

    passed: bool
    Xp_ocp: float
    Xp_from_ocp_state: float
    Xp_from_rest: float
    mismatch_from_ocp_state: float
    mismatch_from_rest: float
    periodicity_residual: float
    min_normal_reaction: float
    periods: int
    regime: str
    message: str
    tolerance: float = 0.005
    floquet_multiplier: float = math.nan
    reached_from_rest: bool = False
    certificates: Certificates | None = None

    @property
    def error(self) -> float:
        """The larger relative mismatch (the figure reported as ``verification_error``)."""
        return max(self.mismatch_from_ocp_state, self.mismatch_from_rest)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready figures, with ``error`` and the certificates."""
        data = {k: getattr(self, k) for k in self.__dataclass_fields__} | {"error": self.error}
        data["certificates"] = self.certificates.as_dict() if self.certificates else None
        return data


@dataclass
class StageStats:
    """One stage of a solve: name, IPOPT iterations, wall time [s], return status."""

    name: str
    iterations: int
    wall_time_s: float
    return_status: str
    objective: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(repr=False)
class OcpResult(NotebookDisplay):
    """Optimal rotor-speed profile over one period, with its verification.

    Profiles are on the solution grid ``tau`` = ``[0]`` + every Radau point (the last is
    ``T``), so both ends of the period are included. ``u`` there is the control of the
    interval the point closes (the first point takes the first interval's). ``knots`` and
    ``u_intervals`` define the piecewise-constant control exactly.

    Status: ``success``, ``status`` (``Status``, an integer), ``message``,
    ``merit_valid``. The rotor program goes back into the simulator as
    ``capsule.simulate(result.parameters, rotor=result.rotor)``.
    """

    _display_name = "OcpResult"

    problem: RotorProblem
    status: Status
    message: str
    objective: float  # Xp, or Xp / T with a free period
    Xp: float
    T: float
    modes: tuple[Mode, ...] = ()
    durations: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tau: np.ndarray = field(default_factory=lambda: np.zeros(0))
    X: np.ndarray = field(default_factory=lambda: np.zeros(0))
    V: np.ndarray = field(default_factory=lambda: np.zeros(0))
    alpha: np.ndarray = field(default_factory=lambda: np.zeros(0))
    w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    u: np.ndarray = field(default_factory=lambda: np.zeros(0))
    FX: np.ndarray = field(default_factory=lambda: np.zeros(0))
    N: np.ndarray = field(default_factory=lambda: np.zeros(0))
    knots: np.ndarray = field(default_factory=lambda: np.zeros(0))
    u_intervals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    Xp_constant_speed: float = math.nan  # NaN when the constant speed lifts off
    # The constant rotor speed of that reference (``ocp.baselines.constant_mean_speed``:
    # 2 pi / T for a fixed period); NaN until recorded.
    constant_speed_omega: float = math.nan
    constant_speed_feasible: bool = False
    constant_speed_regime: str = ""  # simulator regime at constant mean speed ("lift_off", ...)
    # Free period only: the admissible constant speed of largest Vp (see
    # ``ocp.solver.best_constant_speed``); NaN for a fixed period.
    best_constant_speed: float = math.nan
    Vp_best_constant_speed: float = math.nan
    stages: list[StageStats] = field(default_factory=list)
    verification: Verification | None = None
    # "solved": the reported optimum is a converged NLP solve of this problem;
    # "kept_warm_start": the relaxed solve found less (or failed) and the solution of the
    # tighter problem it relaxes, feasible here, is reported instead (see ocp.solver).
    origin: str = "solved"
    formulation: str = "exact"
    degree: int = 3
    intervals: int = 0
    raw: dict | None = field(default=None, repr=False)  # warm-start data (x, lam_x, lam_g)
    candidates: tuple[Candidate, ...] = ()
    # Energy of the orbit by exact re-simulation (capsule.energy.EnergyFigures); None
    # unless converged.
    energy: Any = None
    # ``ocp.bound.UpperBound`` of the problem (a relaxation: valid for every admissible
    # rotor program and mode sequence), None when not computed.
    upper_bound: Any = None
    # A control-variation polish report of older results; the search no longer polishes
    # (its effect on Xp was below 1e-5 on the held-out set): None.
    polish: Any = None
    # ``{"mu": dXp/dmu, "beta": dXp/dbeta, ...}`` of the optimum by the envelope theorem
    # (``ocp.sensitivity.with_sensitivities``), None until computed.
    sensitivities: dict | None = None
    # The NLP's (collocation) value of Xp; ``Xp`` itself is the motion the box reaches
    # from rest when the verification passed (``ocp.sequence.headline``). NaN: not set.
    Xp_collocation: float = math.nan

    def with_constant_speed(self, reference: Any) -> OcpResult:
        """A copy recording an ``ocp.baselines.ConstantSpeedSteadyState``."""
        return dataclasses.replace(
            self,
            Xp_constant_speed=reference.Xp,
            constant_speed_omega=float(getattr(reference, "omega", math.nan)),
            constant_speed_feasible=reference.feasible,
            constant_speed_regime=reference.regime,
        )

    def replace(self, **changes: Any) -> OcpResult:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @property
    def verified(self) -> bool:
        """A verification ran and passed."""
        return self.verification is not None and self.verification.passed

    @property
    def reported_verification(self) -> Verification | None:
        """The verification the result may quote: that of a converged NLP solve.

        ``converged`` (passed) and ``verification_failed`` (the figures say why) carry
        it; any other status (not converged, infeasible, time limit, interrupted) has no
        optimum to verify, so a re-simulation of its last iterate, even one that
        matched, is reported only under ``last_iterate``, never as the result's.
        """
        if self.status in (Status.CONVERGED, Status.VERIFICATION_FAILED):
            return self.verification
        return None

    def __post_init__(self) -> None:
        self.status = Status(self.status)

    @property
    def converged(self) -> bool:
        """The solve converged and the re-simulation verified it (``status == 0``)."""
        return self.status is Status.CONVERGED

    @property
    def success(self) -> bool:
        """The solve converged and was verified (``status == 0``)."""
        return self.status is Status.CONVERGED

    @property
    def merit_valid(self) -> bool:
        """True when ``Xp``, ``Vp`` and the gains may be quoted: converged and verified."""
        return self.converged and (self.verification is None or self.verification.passed)

    # -- back into the simulator ----------------------------------------------------
    @property
    def rotor(self):
        """The optimal rotor program as ``capsule.rotor.PiecewiseAcceleration``.

        Knots from ``tau = 0``, one acceleration per collocation interval (vanished
        intervals dropped), ``alpha(0)`` and ``w(0)`` of the optimum; periodic with
        period ``T``.
        """
        from capsule.rotor import PiecewiseAcceleration
        from ocp.profiles import clean_knots

        if not self.tau.size:
            raise ParameterError(f"this result has no rotor program: {self.message}")
        knots, u = clean_knots(self.knots, self.u_intervals)
        return PiecewiseAcceleration(
            tuple(knots - knots[0]),
            tuple(u),
            alpha0=float(self.alpha[0]),
            w0=float(self.w[0]),
            speed_tolerance=1e-6,
        )

    @property
    def parameters(self):
        """``capsule.Parameters`` of the problem, starting on the optimum's orbit.

        ``x0, v0`` are ``X(0), V(0)`` of the optimum and ``alpha0`` its ``alpha(0)``, so
        ``simulate(result.parameters, rotor=result.rotor, k=0)`` re-simulates its period.
        """
        from ocp.profiles import parameters_for

        if not self.tau.size:
            raise ParameterError(f"this result has no solution: {self.message}")
        return parameters_for(
            self.problem,
            float(self.alpha[0]),
            float(self.w[0]),
            float(self.X[0]),
            float(self.V[0]),
        )

    # -- notebooks ---------------------------------------------------------------------
    def _summary_items(self) -> list[tuple[str, str]]:
        p = self.problem
        items = [
            ("status", str(self.status)),
            ("Xp", number(self.Xp) if self.merit_valid else f"{number(self.Xp)} (not valid)"),
            ("Vp", number(self.Vp) if self.merit_valid else "nan"),
            ("T", number(self.T)),
            ("merit_valid", str(self.merit_valid)),
            ("modes", _sequence_text([m for m, _ in self.lasting_phases])),
            ("effective_modes", _sequence_text([m for m, _ in self.effective_phases])),
            ("Xp_constant_speed", number(self.Xp_constant_speed)),
            ("gain", number(self.gain_over_constant_speed, 4)),
            ("verified", str(self.converged and self.verified)),
            *((name, number(value)) for name, value in p.model.friction_parameters.items()),
            ("beta", number(p.beta)),
            ("omega", number(p.omega)),
            ("w_max", number(p.w_max)),
            ("u_max", number(p.u_max)),
            ("friction", p.friction.value),
            ("intervals", str(self.intervals)),
            ("candidates", str(len(self.candidates))),
        ]
        if not self.converged:  # what happened first (shortened: the repr keeps 300 characters)
            text = self.message if len(self.message) <= 120 else self.message[:117] + "..."
            items.insert(1, ("message", text))
        return items

    def attributes(self) -> dict[str, Any]:
        """Status, figures of merit, problem and provenance as NetCDF attributes."""
        attrs: dict[str, Any] = {
            "title": "capsule optimal rotor-speed profile over one period",
            "description": "optimal rotor-speed profile over one period (capsule ocp)",
            "T": float(self.T),
            "status": int(self.status),
            "status_name": self.status.value,
            "success": int(self.success),
            "merit_valid": int(self.merit_valid),
            "content": "optimum" if self.converged else "last iterate (not a result)",
            "message": self.message,
            "Xp_constant_speed": float(self.Xp_constant_speed),  # NaN at lift-off
            "constant_speed_regime": self.constant_speed_regime,
            "modes": ",".join(m.value for m, _ in self.lasting_phases),
            "durations": np.asarray([h for _, h in self.lasting_phases], float),
            "effective_modes": ",".join(m.value for m, _ in self.effective_phases),
            **self.control_measures,
            "formulation": self.formulation,
            "degree": int(self.degree),
            "intervals": int(self.intervals),
        }
        if self.converged:
            attrs["Xp"] = float(self.Xp)
            attrs["Xp_collocation"] = float(self.Xp_of_collocation)
            attrs["Vp"] = float(self.Vp)
            attrs["optimality_gap"] = float(self.optimality_gap)
        if self.upper_bound is not None:
            attrs["upper_bound"] = float(self.upper_bound.value)
            attrs["upper_bound_measure"] = self.upper_bound.measure
        reported = self.reported_verification
        if reported is not None:
            attrs["Xp_verified"] = float(reported.Xp_from_ocp_state)
            attrs["verification_passed"] = int(self.converged and reported.passed)
            attrs["verification_message"] = reported.message
        else:
            attrs["verification_passed"] = 0
            if self.verification is not None:
                attrs["verification_message"] = (
                    "last iterate, not a result: " + self.verification.message
                )
        for key, value in self.problem.as_dict().items():
            attrs[f"problem_{key}"] = (
                "none" if value is None else (int(value) if isinstance(value, bool) else value)
            )
        attrs.update(provenance_attributes())
        return attrs

    def to_xarray(self):
        """The profiles as an ``xarray.Dataset`` over ``tau`` (the solution grid).

        Variables ``X, V, alpha, w, u, FX, N`` with units (dimensionless scales of Eq. 6),
        the exact control ``u_interval`` over ``interval`` and its ``knot`` times;
        status, figures of merit (only when converged), problem and provenance are
        attributes.
        """
        import xarray as xr

        from capsule.simulation import TIME_SERIES_ATTRS

        data = {
            name: ("tau", np.asarray(getattr(self, name), float), dict(TIME_SERIES_ATTRS[name]))
            for name in PROFILE_NAMES
        }
        data["u"][2]["meaning"] = (
            "control of the interval each point closes (first point: first interval)"
        )
        data["u_interval"] = (
            "interval",
            np.asarray(self.u_intervals, float),
            {
                "long_name": "piecewise-constant angular acceleration per interval",
                "units": "omega0^2",
            },
        )
        data["knot"] = (
            "knot",
            np.asarray(self.knots, float),
            {"long_name": "interval ends of the control", "units": "1 / omega0"},
        )
        coords = {"tau": ("tau", np.asarray(self.tau, float), dict(TIME_SERIES_ATTRS["tau"]))}
        return xr.Dataset(data, coords=coords, attrs=self.attributes())

    def sample(self, tau):
        """The optimum at the times ``tau`` (1-D, in ``[0, T]``), as a Dataset.

        ``alpha, w, u`` exactly (the piecewise-constant control), ``FX, N`` from them
        (Eqs. 9a-9b); ``X, V`` by cubic Hermite interpolation of the collocation states
        within each collocation interval, with slopes ``V`` and the phase's acceleration
        (stick: 0; slip: the friction law of the phase).
        """
        from capsule.simulation import _history_dataset, _rotor_and_forces
        from capsule.solvers.drive import Drive

        times = np.atleast_1d(np.asarray(tau, dtype=float))
        if times.ndim != 1:
            raise ParameterError("tau must be a number or a 1-D sequence of times")
        if not self.tau.size:
            raise ParameterError(f"this result has no solution to sample: {self.message}")
        # The grid's last point is T to the NLP's tolerance, which may lie just past T.
        end = max(float(self.T), float(self.tau[-1])) * (1 + 1e-9)
        if not np.all(np.isfinite(times)) or times.min() < 0.0 or times.max() > end:
            raise ParameterError(f"tau must lie in [0, {self.T:.6g}] (the period T)")
        drive = Drive(self.parameters.model, self.rotor)
        grid = np.asarray(self.tau, float)
        keep = np.concatenate(([True], np.diff(grid) > 0.0))
        grid, x, v = grid[keep], np.asarray(self.X, float)[keep], np.asarray(self.V, float)[keep]
        slips = self._interval_slips(grid)
        j = np.clip(np.searchsorted(grid, times, side="right") - 1, 0, grid.size - 2)
        left, right = grid[j], grid[j + 1]
        h = right - left
        # The control jumps at knots: take each end's slope from inside the interval.
        inset = 1e-10 * h
        acc_left = self._acceleration(drive, left + inset, v[j], slips[j])
        acc_right = self._acceleration(drive, right - inset, v[j + 1], slips[j])
        s = (times - left) / h
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        values = {
            "X": h00 * x[j] + h10 * h * v[j] + h01 * x[j + 1] + h11 * h * v[j + 1],
            "V": h00 * v[j] + h10 * h * acc_left + h01 * v[j + 1] + h11 * h * acc_right,
            **_rotor_and_forces(drive, times),
        }
        return _history_dataset(times, values, self.attributes())

    def _interval_slips(self, grid: np.ndarray) -> np.ndarray:
        """Slip direction (1, 0, -1) of the phase holding each grid interval."""
        ends = np.cumsum(np.asarray(self.durations, float))
        slip_of = {Mode.FORWARD: 1, Mode.STICK: 0, Mode.BACKWARD: -1}
        codes = np.array([slip_of[m] for m in self.modes] or [0])
        middles = 0.5 * (grid[1:] + grid[:-1])
        phase = np.clip(np.searchsorted(ends, middles, side="right"), 0, codes.size - 1)
        return codes[phase]

    def _acceleration(self, drive, tau, velocity, slips) -> np.ndarray:
        if self.formulation == "smoothed":
            return np.asarray(drive.smoothed_acceleration(tau, velocity), float)
        out = np.zeros(np.shape(tau))
        for slip in (1, -1):
            where = slips == slip
            if np.any(where):
                out[where] = drive.slip_acceleration(tau[where], velocity[where], slip)
        return out

    def plot(self, *, ax=None, path=None, constant: bool | dict = True):
        """Six panels (w, u, FX, N, V, X against tau), the constant speed dashed.

        ``ax``: six Axes to draw the panels into, or one Axes for the rotor speed ``w``
        (units ``omega0``) against ``tau`` alone (default: a new Figure); given Axes
        keep their titles. ``constant``: False for no constant-speed reference, or its
        profiles (``ocp.plots.constant_speed_profiles``). Returns the Figure; writes it
        to ``path`` (.pdf, .svg, .png) only when given.
        """
        from ocp.plots import result_figure

        if hasattr(ax, "plot"):  # one Axes: the optimal rotor speed
            ax.plot(self.tau, self.w, label="optimal rotor speed w")
            if constant is not False and math.isfinite(self.constant_speed_omega):
                ax.axhline(self.constant_speed_omega, ls="--", color="0.4", label="constant speed")
            ax.set_xlabel("tau")
            ax.set_ylabel("w")
            ax.grid(alpha=0.3)
            return finish_figure(ax.figure, path)
        if ax is None:
            fig = result_figure(self, constant=constant)
        else:
            _, axes = figure_and_axes(ax, 6)
            fig = result_figure(self, constant=constant, axes=axes)
        return finish_figure(fig, path)

    @property
    def lasting_phases(self) -> list[tuple[Mode, float]]:
        """``(mode, duration)`` of the phases in their solved order, vanished ones dropped.

        A phase lasting at most ``1e-6 T`` (a zero-length phase of the mode sequence) is
        not a phase of the motion: it never appears in the ``modes`` the summary, the
        text output and the files print. Durations in units of ``1 / omega0``.
        """
        floor = 1e-6 * max(float(self.T), 1e-12)
        durations = np.asarray(self.durations, float)
        return [
            (Mode(m), float(h)) for m, h in zip(self.modes, durations, strict=False) if h > floor
        ]

    def marked_coarse(self) -> OcpResult:
        """A copy whose ``message`` says the answer is coarse (``QUICK`` settings).

        ``QUICK`` (``capsule ocp --quick``) solves a coarse mesh without the align stage:
        a first look, about 1% below the full answer on the basic problem.
        """
        note = (
            f"coarse answer (QUICK settings: {self.intervals} intervals, switch times not "
            "aligned); solve with the default SolverOptions to refine"
        )
        if note in self.message:
            return self
        return self.replace(message=f"{self.message}; {note}")

    @property
    def effective_phases(self) -> list[tuple[Mode, float]]:
        """``(mode, duration)`` of the phases that last, in order from ``tau = 0``.

        Vanished phases (duration below ``1e-6 T``) are dropped and neighbours of one
        mode merged, the last with the first when the period ends in the mode it starts
        with (that phase then wraps around ``tau = T``).
        """
        floor = 1e-6 * max(float(self.T), 1e-12)
        phases: list[tuple[Mode, float]] = []
        for mode, h in zip(self.modes, np.asarray(self.durations, float), strict=False):
            if h <= floor:
                continue
            if phases and phases[-1][0] is Mode(mode):
                phases[-1] = (phases[-1][0], phases[-1][1] + float(h))
            else:
                phases.append((Mode(mode), float(h)))
        if len(phases) > 1 and phases[0][0] is phases[-1][0]:
            last = phases.pop()
            phases[0] = (phases[0][0], phases[0][1] + last[1])
        return phases

    @property
    def control_measures(self) -> dict[str, float | int]:
        """``control_total_variation`` and ``control_switches`` (``ocp.profiles``)."""
        from ocp.profiles import control_measures

        if not self.u_intervals.size:
            return {"control_total_variation": math.nan, "control_switches": 0}
        return control_measures(self.knots, self.u_intervals, self.problem.u_max)

    @property
    def Vp(self) -> float:
        """Mean velocity ``Xp / T``."""
        return self.Xp / self.T if self.T else math.nan

    @property
    def solve_time_s(self) -> float:
        """Wall time of the solve stages [s], verification excluded (machine dependent)."""
        return float(sum(s.wall_time_s for s in self.stages if not s.name.startswith("verify")))

    @property
    def iterations(self) -> int:
        """IPOPT iterations of every stage."""
        return int(sum(s.iterations for s in self.stages))

    @property
    def Vp_constant_speed(self) -> float:
        """Mean velocity at the constant speed: ``Xp_constant_speed * Omega_c / 2 pi``.

        ``Omega_c`` is ``constant_speed_omega`` (``2 pi / T`` for a fixed period); before
        a reference is recorded, the same rule from the problem.
        """
        speed = self.constant_speed_omega
        if not math.isfinite(speed):
            p = self.problem
            speed = p.omega if p.free_period else 2.0 * math.pi / p.T
        return self.Xp_constant_speed * speed / (2.0 * math.pi)

    @property
    def gain_measure(self) -> str:
        """What ``gain_over_constant_speed`` compares: ``"Xp"`` (fixed period) or ``"Vp"``."""
        return "Vp" if self.problem.free_period else "Xp"

    @property
    def gain_over_constant_speed(self) -> float:
        """The optimum over the constant mean speed, in the objective's measure.

        Fixed period: ``Xp / Xp_constant_speed`` (same period, so equal to the Vp ratio).
        Free period: ``Vp / Vp_constant_speed`` (the optimum's period differs from
        ``2 pi / omega``, so an Xp ratio would compare different periods). NaN
        when the constant speed is inadmissible or at rest.
        """
        if not self.constant_speed_feasible or not self.Xp_constant_speed > 0:
            return math.nan
        if self.problem.free_period:
            return self.Vp / self.Vp_constant_speed
        return self.Xp / self.Xp_constant_speed

    @property
    def optimality_gap(self) -> float:
        """``(bound - value) / bound`` for the upper bound (the value in its measure: the
        headline ``Xp``, or ``Vp``, otherwise the objective); NaN without one."""
        if self.upper_bound is None:
            return math.nan
        measure = getattr(self.upper_bound, "measure", None)
        value = {"Xp": self.Xp, "Vp": self.Vp}.get(measure, self.objective)
        return self.upper_bound.gap(value)

    @property
    def gain_over_best_constant_speed(self) -> float:
        """Free period: ``Vp / Vp_best_constant_speed`` (NaN for a fixed period or none > 0)."""
        if not self.Vp_best_constant_speed > 0:
            return math.nan
        return self.Vp / self.Vp_best_constant_speed

    @property
    def Xp_of_collocation(self) -> float:
        """The NLP's value of Xp (``Xp_collocation``; ``Xp`` when that is not set)."""
        return self.Xp_collocation if math.isfinite(self.Xp_collocation) else self.Xp

    @property
    def dXp_dmu(self) -> float:
        """``dXp/dmu`` of the optimum (``sensitivities``; NaN until computed or if undefined).

        ``ocp.sensitivity.with_sensitivities(result)`` computes them: the derivative of
        the optimal (collocation) Xp when the physics moves and the optimum follows, from
        the NLP's multipliers (envelope theorem).
        """
        return self._sensitivity("mu")

    @property
    def dXp_dbeta(self) -> float:
        """``dXp/dbeta`` of the optimum (``sensitivities``; NaN until computed)."""
        return self._sensitivity("beta")

    @property
    def dXp_ddelta(self) -> float:
        """``dXp/ddelta`` (Stribeck law; NaN for a law without ``delta``)."""
        return self._sensitivity("delta")

    @property
    def dXp_dmu_static(self) -> float:
        """``dXp/dmu_static`` (static-friction law; NaN for a law without it)."""
        return self._sensitivity("mu_static")

    def _sensitivity(self, name: str) -> float:
        return float((self.sensitivities or {}).get(name, math.nan))

    def summary(self) -> Summary:
        """The flat figures the CLI prints (``--json``), as a ``capsule.results.Summary``:
        a dict of every figure that prints as a short text (status, ``Xp`` [r], ``Vp``
        [r omega0], ``T`` [1 / omega0], modes, gain, verification).

        Figures of merit (``Xp``, ``Vp``, ``objective``, gains) are None unless the status
        is ``converged``; a failed solve's last iterate is under ``last_iterate``. The
        verification keys (``verification_passed``, ``Xp_verified``, ...) are those of
        ``reported_verification``: ``verification_passed`` is true only when converged,
        and a result that did not converge reports NaN there and the re-simulation of
        its last iterate, if any, as ``last_iterate["verification"]``.
        """
        ver = self.reported_verification
        good = self.converged

        def merit(value: float) -> float | None:
            return value if good else None

        lasting = self.lasting_phases
        data = {
            "status": int(self.status),
            "status_name": self.status.value,
            "success": self.success,
            "merit_valid": self.merit_valid,
            "message": self.message,
            "Xp": merit(self.Xp),
            "Xp_collocation": merit(self.Xp_of_collocation),
            "Vp": merit(self.Vp),
            "T": self.T,
            "objective": merit(self.objective),
            "last_iterate": None
            if good or not self.tau.size
            else {
                "label": "last iterate of the best candidate: not a result",
                "Xp": self.Xp,
                "modes": [m.value for m, _ in lasting],
                # Its re-simulation, if one ran: it verifies an iterate, not an optimum.
                "verification": self.verification.as_dict()
                if self.verification is not None and ver is None
                else None,
            },
            "Xp_constant_speed": self.Xp_constant_speed,
            "constant_speed_omega": self.constant_speed_omega,
            "constant_speed_feasible": self.constant_speed_feasible,
            "constant_speed_regime": self.constant_speed_regime,
            "Vp_constant_speed": self.Vp_constant_speed,
            "gain_measure": self.gain_measure,
            "gain_over_constant_speed": merit(self.gain_over_constant_speed),
            "best_constant_speed": self.best_constant_speed,
            "Vp_best_constant_speed": self.Vp_best_constant_speed,
            "gain_over_best_constant_speed": merit(self.gain_over_best_constant_speed),
            "Xp_verified": ver.Xp_from_ocp_state if ver else math.nan,
            "Xp_verified_from_rest": ver.Xp_from_rest if ver else math.nan,
            "verification_error": ver.error if ver else math.nan,
            "verification_passed": bool(good and ver is not None and ver.passed),
            "periodicity_residual": ver.periodicity_residual if ver else math.nan,
            "min_normal_reaction": ver.min_normal_reaction
            if ver
            else (float(np.min(self.N)) if self.N.size else math.nan),
            "origin": self.origin,
            "solve_time_s": self.solve_time_s,
            "iterations": self.iterations,
            "modes": [m.value for m, _ in lasting],
            "durations": [h for _, h in lasting],
            "effective_modes": [m.value for m, _ in self.effective_phases],
            "effective_durations": [h for _, h in self.effective_phases],
            **self.control_measures,
            "polish": self.polish.as_dict() if self.polish is not None else None,
            "formulation": self.formulation,
            "degree": self.degree,
            "intervals": self.intervals,
            "floquet_multiplier": ver.floquet_multiplier if ver else math.nan,
            "reached_from_rest": ver.reached_from_rest if ver else False,
            "certificates": ver.certificates.as_dict() if ver and ver.certificates else None,
            "upper_bound": self.upper_bound.value if self.upper_bound else math.nan,
            "upper_bound_measure": self.upper_bound.measure if self.upper_bound else None,
            "optimality_gap": merit(self.optimality_gap),
            "upper_bound_detail": self.upper_bound.as_dict() if self.upper_bound else None,
            "candidates": [c.as_dict() for c in self.candidates],
            "candidate_count": len(self.candidates),
            "stages": [s.as_dict() for s in self.stages],
            "problem": self.problem.as_dict(),
            **self._energy_summary(),
            **self._sensitivity_summary(),
        }
        return Summary(
            data,
            title=f"optimal rotor program: {self.status} ({self.message})",
            headline=("Xp", "Vp", "T", "effective_modes", "gain_over_constant_speed",
                      "verification_passed", "floquet_multiplier", "optimality_gap"),
        )  # fmt: skip

    def _sensitivity_summary(self) -> dict[str, Any]:
        """``dXp_dmu``, ``dXp_dbeta``, ... once computed (None where undefined)."""
        if self.sensitivities is None:
            return {}
        return {
            f"dXp_d{name}": value if self.converged and math.isfinite(value) else None
            for name, value in self.sensitivities.items()
        }

    def _energy_summary(self) -> dict[str, Any]:
        from capsule.energy import json_keys

        data = json_keys(self.energy if self.converged else None)
        if self.energy is not None and self.converged:
            from ocp.profiles import limit_violations

            data["motor_limit_violations"] = limit_violations(self.energy, self.problem.motor)
        return data


def _sequence_text(modes) -> str:
    """Modes as the cyclic sequence letters (``+0-0``); ``none`` when empty."""
    letters = {Mode.FORWARD: "+", Mode.STICK: "0", Mode.BACKWARD: "-"}
    return "".join(letters[Mode(m)] for m in modes) or "none"


def provenance_attributes() -> dict[str, str]:
    """``capsule.provenance.provenance()`` as NetCDF attributes (same keys, strings)."""
    from capsule.provenance import netcdf_attributes

    return netcdf_attributes()


class OcpFamily(NotebookDisplay, list):
    """Optima along one parameter (``ocp.solve_family``'s results): a list of ``OcpResult``.

    ``param``: the parameter that varies (``mu``, ``beta``, ``w_max``, ...); its value
    at each member is read from the member's problem (``values``). For scripts:
    ``to_xarray()``, ``plot(ax=None)``, ``summary()``::

        family = solve_family(problem, "mu", [0.3, 0.4, 0.5])  # an OcpFamily
        family.to_xarray()  # Xp, Vp, T, status, ... along mu
    """

    _display_name = "OcpFamily"

    def __init__(self, results=(), *, param: str) -> None:
        super().__init__(results)
        self.param = param

    @property
    def values(self) -> list[float]:
        """The parameter's value at each member (from its problem)."""
        return [float(r.problem.as_dict()[self.param]) for r in self]

    @property
    def success(self) -> bool:
        """Every member converged and was verified."""
        return bool(self) and all(r.success for r in self)

    @property
    def status(self) -> int:
        """0 when every member converged and was verified, 1 when only some did, -1 when
        none did (as ``ParetoFront.status``); each member's own is in ``to_xarray()``."""
        good = sum(r.success for r in self)
        return 0 if self and good == len(self) else 1 if good else -1

    @property
    def message(self) -> str:
        """How many members ended in each status."""
        counts = {s.value: sum(r.status == s for r in self) for s in Status}
        return f"{len(self)} optima: " + ", ".join(f"{n} {k}" for k, n in counts.items() if n)

    def to_xarray(self):
        """The family as an ``xarray.Dataset`` along the parameter (coordinate ``param``).

        ``Xp`` [r], ``Vp`` [r omega0], ``T`` [1 / omega0] (NaN unless ``merit_valid``),
        ``gain_over_constant_speed`` [1], ``floquet_multiplier`` [1], ``status``
        (``ocp.Status`` codes, CF flags), ``merit_valid``, ``effective_modes``; the
        first member's problem and provenance as attributes.
        """
        import xarray as xr

        def merit(name: str) -> np.ndarray:
            return np.array([getattr(r, name) if r.merit_valid else math.nan for r in self], float)

        multipliers = [
            r.verification.floquet_multiplier if r.verification is not None else math.nan
            for r in self
        ]
        dim = self.param
        ds = xr.Dataset(
            {
                "Xp": (dim, merit("Xp"), {"long_name": "displacement per period", "units": "r"}),
                "Vp": (dim, merit("Vp"), {"long_name": "mean velocity", "units": "r omega0"}),
                "T": (dim, np.array([r.T for r in self], float), {"units": "1 / omega0"}),
                "gain_over_constant_speed": (dim, merit("gain_over_constant_speed"),
                                             {"units": "1"}),
                "floquet_multiplier": (dim, np.array(multipliers, float), {"units": "1"}),
                "status": (dim, np.array([int(r.status) for r in self], np.int8), {
                    "long_name": "status of the solve (ocp.Status)",
                    "flag_values": np.array([int(c) for c in Status], np.int8),
                    "flag_meanings": " ".join(c.value for c in Status),
                }),
                "merit_valid": (dim, np.array([r.merit_valid for r in self], np.int8),
                                {"long_name": "Xp and the gains may be quoted", "units": "1"}),
                "effective_modes": (dim, np.array(
                    [_sequence_text([m for m, _ in r.effective_phases]) for r in self], str)),
            },
            coords={dim: (dim, np.array(self.values, float))},
        )  # fmt: skip
        attrs: dict[str, Any] = {
            "title": f"capsule optimal rotor programs along {self.param}",
            "param": self.param,
            "success": int(self.success),
            "status": self.status,
            "message": self.message,
        }
        if self:
            for key, value in self[0].problem.as_dict().items():
                if key != self.param:
                    attrs[f"problem_{key}"] = (
                        "none"
                        if value is None
                        else (int(value) if isinstance(value, bool) else value)
                    )
        attrs.update(provenance_attributes())
        ds.attrs.update(attrs)
        return ds

    def plot(self, y: str = "Xp", *, ax=None, path=None):
        """``y`` (``Xp``, ``Vp`` or ``gain_over_constant_speed``) against the parameter;
        members whose figures may not be quoted are left out.

        ``ax``: an Axes to draw into (its title is kept; default a new Figure). Returns the
        Figure; writes ``path`` only when given.
        """
        choices = ("Xp", "Vp", "gain_over_constant_speed")
        if y not in choices:
            raise ParameterError(f"y must be one of {', '.join(choices)}, got {y!r}")
        fig, (axis,) = figure_and_axes(ax, 1)
        data = self.to_xarray()
        axis.plot(data[self.param].values, data[y].values, "o-", ms=3)
        axis.set_xlabel(self.param)
        axis.set_ylabel(y)
        axis.grid(alpha=0.3)
        return finish_figure(fig, path)

    def summary(self) -> Summary:
        """Per member: the parameter, ``Xp``, status; as a ``Summary`` (prints as text)."""
        data = {
            "param": self.param,
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "values": self.values,
            "Xp": [r.Xp if r.merit_valid else None for r in self],
            "member_status": [int(r.status) for r in self],
            "effective_modes": [_sequence_text([m for m, _ in r.effective_phases]) for r in self],
        }
        return Summary(data, title=f"optima along {self.param}: {self.message}",
                       headline=("values", "Xp", "effective_modes"))  # fmt: skip

    def _summary_items(self) -> list[tuple[str, str]]:
        values = self.values
        return [
            ("param", self.param),
            ("members", str(len(self))),
            ("from", number(min(values)) if values else "nan"),
            ("to", number(max(values)) if values else "nan"),
            ("message", self.message),
        ]
