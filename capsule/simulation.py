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

Status contract (as scipy's ``OdeResult``; ``capsule.results.SimulationStatus``):
``status = 0`` success, ``1`` stopped by lift-off (the planar model does not hold),
``-1`` solver failure; ``success`` is ``status >= 0``; ``message`` says what happened;
``merit_valid`` is False whenever ``Xp`` and ``Vp`` are not numbers of the model (lift-off,
failure, or lift-off ignored on request).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from capsule.energy import EnergyFigures, simulation_energy, smoothed_energy
from capsule.energy import json_keys as energy_json
from capsule.motor import MotorGroups
from capsule.parameters import (
    PERIOD_LIMIT,
    ParameterError,
    Parameters,
    check_periods,
    check_range,
    count_text,
)
from capsule.results import (
    MERIT_VALID_DOC,
    NotebookDisplay,
    Regime,
    SimulationStatus,
    Summary,
    figure_and_axes,
    finish_figure,
    number,
)
from capsule.rotor import ConstantSpeed, RotorProfile
from capsule.solvers.drive import LIFT_OFF_TOLERANCE, Drive
from capsule.solvers.exact import ExactOptions, ExactSolver
from capsule.solvers.smoothed import SmoothedOptions, SmoothedSolver
from capsule.solvers.trajectory import EngineFailure

ENGINES = {"exact": ExactSolver, "smoothed": SmoothedSolver}
"""Every simulation engine by solver name; each keeps ``capsule.solvers.trajectory``'s contract."""
SOLVERS = tuple(ENGINES)


TIME_SERIES_ATTRS = {
    "tau": {"long_name": "dimensionless time tau = omega0 t (Eq. 6)", "units": "1 / omega0"},
    "X": {"long_name": "box position X = x / r", "units": "r"},
    "V": {"long_name": "box velocity V = dX / dtau", "units": "r omega0"},
    "alpha": {"long_name": "rotor angle alpha", "units": "rad"},
    "w": {
        "long_name": "rotor speed w = dalpha / dtau (Omega at constant speed)",
        "units": "omega0",
    },
    "u": {"long_name": "rotor angular acceleration u = d2alpha / dtau2", "units": "omega0^2"},
    "FX": {"long_name": "propelling force FX / (M g) (Eq. 9a)", "units": "M g"},
    "N": {"long_name": "normal reaction N / (M g) (Eq. 9b)", "units": "M g"},
}
"""Long names and units of the time histories (dimensionless scales of Eq. 6)."""

HISTORY_NAMES = ("X", "V", "alpha", "w", "u", "FX", "N")


@dataclass(frozen=True, repr=False)
class SimulationResult(NotebookDisplay):
    """Outcome of one simulation (dimensionless; paper, Eq. 16).

    Time histories ``tau, X, V, alpha, w, u, FX, N`` share one strictly increasing grid
    (``samples_per_period`` points per period plus the ends of the phases of motion);
    ``alpha, w, u`` are the rotor profile and ``FX, N`` the forces of Eqs. 9a-9b on it.
    ``to_xarray()`` gives them as a Dataset with units and provenance, ``sample(tau)`` at
    chosen times, ``plot()`` as a figure. Status: ``success``, ``status``
    (``SimulationStatus``), ``message``, ``merit_valid``.

    Examples
    --------
    >>> from capsule import Parameters, simulate
    >>> result = simulate(Parameters(omega=1.7))
    >>> result.regime.value, round(result.Xp, 3), result.merit_valid
    ('forward_backward', 0.756, True)
    >>> bool(np.all(np.diff(result.tau) > 0))
    True
    >>> simulate(Parameters(omega=2.2)).merit_valid
    False

    With ``steady_state=True`` it also carries the periodic steady state and its Floquet
    multiplier ``P'(V*)`` (0 here: the orbit sticks, which forgets the velocity):

    >>> simulate(Parameters(omega=1.7), steady_state=True).floquet_multiplier
    0.0
    """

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
    # P'(V*) of the period map at the steady state (Floquet multiplier; None without one)
    floquet_multiplier: float | None = None
    boundary_X: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    boundary_V: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    tau: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    X: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    V: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    arcs: tuple = field(default=(), repr=False)  # exact solver: the phases of motion
    rotor: RotorProfile | None = field(default=None, repr=False)
    alpha: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    w: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    u: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    FX: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    N: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    mirror: bool = False
    # Computes the energy figures of the measured period on first use (``energy``).
    energy_source: Any = field(default=None, repr=False, compare=False)
    _energy: tuple = field(default=(), repr=False, compare=False)
    # Lift-off allowed (simulate(allow_lift_off=True)): flight, hop height, impacts, and
    # the height Y on the time grid (capsule.hopping.HoppingFigures); None otherwise.
    hopping: Any = field(default=None, repr=False)
    Y: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)

    _display_name = "SimulationResult"

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", SimulationStatus(int(self.status)))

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
        """The run finished (``status >= 0``): lift-off is a finding, not a failure."""
        return self.status >= 0

    @property
    def merit_valid(self) -> bool:
        return (
            self.status == SimulationStatus.SUCCESS
            and self.regime is not Regime.LIFT_OFF
            and math.isfinite(self.displacement_per_period)
        )

    merit_valid.__doc__ = MERIT_VALID_DOC

    def _summary_items(self) -> list[tuple[str, str]]:
        p = self.parameters
        items = [
            ("status", str(self.status)),
            ("regime", "None" if self.regime is None else self.regime.value),
            ("Xp", number(self.displacement_per_period)),
            ("Vp", number(self.mean_velocity)),
            ("tau_p", number(self.period)),
            ("merit_valid", str(self.merit_valid)),
            ("solver", self.solver),
            ("k", str(self.k)),
            *((name, number(value)) for name, value in p.model.friction_parameters.items()),
            ("beta", number(p.beta)),
            (
                "omega",
                number(p.omega) if self.rotor is None or _constant(self.rotor) else "profile",
            ),
            ("friction", p.friction.value),
            ("min_N", number(self.min_normal_reaction)),
            ("samples", str(self.tau.size)),
        ]
        if self.message != "success":  # what happened first: the repr keeps the leading items
            items.insert(1, ("message", self.message))
        return items

    @property
    def energy(self) -> EnergyFigures | None:
        """Energy figures of the measured period (``capsule.energy``), computed on first use;
        None at lift-off, on failure, or when the simulation was run with ``energy=False``."""
        if not self._energy:
            value = None if self.energy_source is None else self.energy_source()
            object.__setattr__(self, "_energy", (value,))
        return self._energy[0]

    # Short aliases in the paper's notation.
    @property
    def Xp(self) -> float:
        """Displacement per period ``Xp`` (units ``r``, Eq. 16); NaN at lift-off or failure."""
        return self.displacement_per_period

    @property
    def Vp(self) -> float:
        """Mean velocity ``Vp = Xp / tau_p`` (units ``r omega0``, Eq. 16)."""
        return self.mean_velocity

    @property
    def tau_p(self) -> float:
        """Rotor period ``tau_p`` (units ``1 / omega0``, Eq. 16)."""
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
            "success": self.success,
            "status": int(self.status),
            "message": self.message,
            "merit_valid": self.merit_valid,
            "parameters": self.parameters.as_dict(),
            **energy_json(self.energy),
            **(self.hopping.json_keys() if self.hopping is not None else {}),
        }

    # -- notebooks -------------------------------------------------------------------
    def attributes(self) -> dict[str, Any]:
        """Settings, figures of merit, status and provenance as NetCDF attributes."""
        from capsule.provenance import netcdf_attributes

        attrs: dict[str, Any] = {
            "title": "capsule simulation: time histories of one run (Eq. 16)",
            **{f"parameter_{k}": v for k, v in self.parameters.as_dict().items()},
            "solver": self.solver,
            "rotor": _rotor_text(self.rotor),
            "mirror": int(self.mirror),
            "k": self.k,
            "periods": self.periods,
            "tau_p": self.period,
            "Xp": self.displacement_per_period,
            "Vp": self.mean_velocity,
            "regime": "none" if self.regime is None else self.regime.value,
            "status": int(self.status),
            "status_name": str(self.status),
            "success": int(self.success),
            "merit_valid": int(self.merit_valid),
            "message": self.message,
            "min_normal_reaction": self.min_normal_reaction,
            **netcdf_attributes(),
        }
        return attrs

    def to_xarray(self):
        """The time histories as an ``xarray.Dataset`` over ``tau``, with units and provenance.

        Variables ``X, V, alpha, w, u, FX, N`` (long names and units in their attributes,
        dimensionless scales of Eq. 6); the run's parameters, figures of merit, status and
        the toolkit's version and commit are attributes. Empty ``tau`` when the run
        recorded nothing (``record=False``, lift-off, failure).
        """
        values = {name: getattr(self, name) for name in HISTORY_NAMES}
        if self.tau.size and any(values[n].size != self.tau.size for n in HISTORY_NAMES):
            values = self._evaluate(self.tau)
        return self._with_height(_history_dataset(self.tau, values, self.attributes()))

    def sample(self, tau):
        """The solution at the times ``tau`` (1-D, inside ``[0, periods tau_p]``), a Dataset.

        Exact solver: each phase of motion evaluated at ``tau`` (closed form or its dense
        output), so the values are the solver's own. Smoothed solver: cubic Hermite
        interpolation of the recorded ``X, V`` with their derivatives ``V`` and the
        model's acceleration. ``alpha, w, u, FX, N`` are evaluated exactly (rotor profile,
        Eqs. 9a-9b) in both cases.
        """
        times = np.atleast_1d(np.asarray(tau, dtype=float))
        if times.ndim != 1:
            raise ParameterError("tau must be a number or a 1-D sequence of times")
        if not self.tau.size and not self.arcs:
            raise ParameterError(
                "this result has no solution to sample (record=False, lift-off or failure): "
                f"{self.message}"
            )
        end = self.periods * self.period
        if not np.all(np.isfinite(times)) or times.min() < 0.0 or times.max() > end * (1 + 1e-9):
            raise ParameterError(f"tau must lie in [0, {end:.6g}] (periods * tau_p)")
        return self._with_height(_history_dataset(times, self._evaluate(times), self.attributes()))

    def _with_height(self, dataset):
        """With lift-off allowed: the height ``Y`` and its rate ``W`` beside ``X, V``."""
        if self.hopping is None or not self.arcs or not dataset.sizes.get("tau"):
            return dataset
        from capsule.solvers.hopping import heights

        y, w = heights(self.arcs, np.asarray(dataset["tau"].values, dtype=float))
        dataset["Y"] = ("tau", y, {"long_name": "box height Y = y / r (hopping)", "units": "r"})
        dataset["W"] = (
            "tau",
            w,
            {"long_name": "vertical velocity W = dY / dtau", "units": "r omega0"},
        )
        return dataset

    def _evaluate(self, times: np.ndarray) -> dict[str, np.ndarray]:
        rotor = self.rotor or ConstantSpeed(self.parameters.omega, self.parameters.alpha0)
        drive = Drive(self.parameters.model, rotor, mirror=self.mirror)
        if self.arcs:
            x, v = _evaluate_arcs(self.arcs, times)
        else:
            x, v = _hermite(drive, self.tau, self.X, self.V, times)
        return {"X": x, "V": v, **_rotor_and_forces(drive, times)}

    def plot(self, variables=("X", "V"), *, ax=None, path=None, label=None):
        """Time histories of ``variables`` (any of ``X V alpha w u FX N``) against tau.

        ``ax``: one Axes (every variable drawn into it) or one per variable (default: a
        new Figure, titled with the regime and ``Xp``; given Axes keep their titles).
        Returns the Figure; writes it to ``path`` (.pdf, .svg, .png) only when given.
        """
        variables = (variables,) if isinstance(variables, str) else tuple(variables)
        unknown = [v for v in variables if v not in HISTORY_NAMES]
        if unknown:
            raise ParameterError(
                f"variables must be among {', '.join(HISTORY_NAMES)}, got {unknown[0]!r}"
            )
        shared = hasattr(ax, "plot")  # one Axes for every variable
        fig, axes = figure_and_axes([ax] * len(variables) if shared else ax, len(variables))
        label = label or f"{self.solver}, {self.parameters.friction.value}"
        for axis, name in zip(axes, variables, strict=True):
            axis.plot(self.tau, getattr(self, name), label=f"{name}, {label}" if shared else label)
            axis.set_ylabel(", ".join(variables) if shared else name)
            axis.grid(alpha=0.3)
        axes[-1].set_xlabel("tau")
        if ax is None:  # given Axes keep their titles
            axes[0].set_title(
                f"regime {self.regime.value if self.regime else 'none'}, Xp = "
                f"{number(self.displacement_per_period, 4)}",
                fontsize=9,
            )
        return finish_figure(fig, path)

    def summary(self) -> Summary:
        """The run's figures (``as_dict()``, with ``floquet_multiplier``) as a ``Summary``:
        a dict that prints as a short text (regime, ``Xp`` [r], ``Vp`` [r omega0], ...)."""
        data = {**self.as_dict(), "floquet_multiplier": self.floquet_multiplier}
        return Summary(
            data,
            title=f"simulation ({self.solver}, {self.parameters.friction.value}): {self.message}",
            headline=("regime", "Xp", "Vp", "tau_p", "steady_Xp", "floquet_multiplier",
                      "merit_valid", "min_normal_reaction"),
        )  # fmt: skip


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
    motor: MotorGroups | None = None,
    energy: bool = True,
    allow_lift_off: bool = False,
    restitution: float = 0.0,
) -> SimulationResult:
    """Simulate ``periods`` rotor periods from ``(params.x0, params.v0)`` at ``tau = 0``.

    Args:
        params: model parameters (friction law, eta, delta, initial conditions).
        solver: ``"exact"`` (stick-slip) or ``"smoothed"`` (the paper's Eqs. 14-15).
        k: the measured period is the ``(k+1)``-th, ``[k tau_p, (k+1) tau_p]`` (Eq. 16).
        rotor: rotor-angle profile; ``None`` is ``ConstantSpeed(params.omega, params.alpha0)``.
        periods: periods integrated, ``>= k + 1`` (default ``k + 1``).
        steady_state: also find the periodic steady state (fixed point of the period map).
        record: keep time histories ``tau, X, V, alpha, w, u, FX, N`` (``samples_per_period``
            per period plus the ends of the phases of motion, strictly increasing).
        liftoff_tolerance: ``min N < -liftoff_tolerance`` is lift-off; touching zero
            (as at ``Omega = Omegamax``) is not.
        samples_per_period: recorded samples per period, an integer from 2 to
            ``SAMPLES_LIMIT``.
        steady_tolerance: ``|Xp - Xp(previous or steady)|`` (units of ``r``) below which the
            measured period counts as steady, ``> 0``; default 1e-10 (exact) or 1e-7
            (smoothed).
        max_steady_periods: period maps allowed when looking for the steady state, an
            integer from 1 to ``STEADY_PERIOD_LIMIT``.
        ignore_lift_off: integrate the planar model even where ``N < 0`` (for reproducing
            published numbers computed that way). The regime stays ``lift_off`` and the
            message says the numbers are outside the model's validity.
        mirror: simulate the mirror-image robot (propelling force reversed, normal
            reaction unchanged); its motion is the original's with ``X -> -X``.
        max_periods: refuse (``ParameterError``) more than this many periods, so a huge
            ``k`` fails at once instead of running for hours (``PERIOD_LIMIT`` by default).
        motor: the drive's dimensionless groups (``capsule.motor.DCMotor.groups``) for the
            energy figures; ``None`` is the ideal (lossless, regenerative) drive.
        energy: give the result its energy figures of the measured period
            (``capsule.energy``; computed when ``result.energy`` is first read).
        allow_lift_off: where ``N`` would become negative the box flies and lands
            (``capsule.solvers.hopping``; exact solver, constant speed or a rotor
            program): regime ``hopping``
            with ``result.hopping`` (flight fraction, hop height, landing loss). Where it
            stays on the floor the result is the planar one.
        restitution: ``e`` in ``[0, 1]`` of the landings, ``W+ = -e W-`` (0: plastic).
    """
    if not isinstance(params, Parameters):
        raise ParameterError(f"params must be a capsule.Parameters, got {params!r}")
    if solver not in SOLVERS:
        raise ParameterError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    samples_per_period = _count("samples_per_period", samples_per_period, 2, SAMPLES_LIMIT)
    max_steady_periods = _count("max_steady_periods", max_steady_periods, 1, STEADY_PERIOD_LIMIT)
    if steady_tolerance is not None:
        check_range("steady_tolerance", steady_tolerance, low=0.0, low_inclusive=False)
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
    _check_lift_off_options(allow_lift_off, restitution, solver, ignore_lift_off)
    if rotor is None:
        rotor = ConstantSpeed(params.omega, params.alpha0)
    elif not isinstance(rotor, RotorProfile):
        raise ParameterError("rotor must be a RotorProfile (ConstantSpeed, PiecewiseAcceleration)")
    drive = Drive(params.model, rotor, mirror=bool(mirror))
    options = {"exact": exact_options, "smoothed": smoothed_options}[solver]
    engine = ENGINES[solver](drive, options)
    if steady_tolerance is None:
        steady_tolerance = engine.steady_tolerance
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
        "mirror": bool(mirror),
    }
    nan = math.nan
    lifts_off = min_n < -liftoff_tolerance
    if lifts_off and allow_lift_off:
        steady_search = (steady_state, steady_tolerance, max_steady_periods)
        return _hopping(drive, common, k, periods, record, samples_per_period, restitution,
                        exact_options, liftoff_tolerance, steady_search, motor, energy)  # fmt: skip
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
        try:
            run = engine.trajectory(
                params.x0, params.v0, periods, (k * period, (k + 1) * period), record,
                samples_per_period,
            )  # fmt: skip
        except EngineFailure as failure:
            return SimulationResult.without_measures(
                **common, regime=None, status=-1, message=f"{solver} solver failed: {failure}"
            )
    bx, bv = run.boundary_X, run.boundary_V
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
    regime = Regime.LIFT_OFF if lifts_off else _regime(run.forward, run.backward)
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
            found = _steady_state(engine, float(bv[-1]), max_steady_periods)
            if found is None:
                message = "steady state not found within max_steady_periods"
            else:
                v_star, xp_star, evaluations = found
                from capsule.floquet import floquet_multiplier_at

                extra = {
                    "steady_displacement_per_period": xp_star,
                    "steady_mean_velocity": xp_star / period,
                    "steady_velocity": v_star,
                    "steady_periods": evaluations,
                    "floquet_multiplier": floquet_multiplier_at(params, rotor, solver, v_star),
                }
                steady = abs(xp - xp_star) <= steady_tolerance
    tau, x, v = _strictly_increasing(run.tau, run.X, run.V)
    histories = _rotor_and_forces(drive, tau) if tau.size else {}
    source = (
        functools.partial(_energy, engine, solver, drive, run.arcs, bx, bv, k, motor)
        if energy
        else None
    )
    if allow_lift_off:  # on the floor throughout: the planar result, with zero flight
        from capsule.hopping import HoppingFigures

        extra["hopping"] = HoppingFigures(restitution=float(restitution))
    return _moving_result(
        common, histories, run, xp, period, regime, steady, message, previous,
        (bx, bv, tau, x, v), energy_source=source, **extra,
    )  # fmt: skip


def _moving_result(
    common, histories, run, xp, period, regime, steady, message, previous, motion, **fields
) -> SimulationResult:
    """The result of a run that moved (sliding or hopping): its measures per period
    (``xp`` [r] over ``period``), the run's phase shares and arcs, and ``motion``
    (period boundaries X, V and the recorded tau, X, V)."""
    bx, bv, tau, x, v = motion
    return SimulationResult(
        **common,
        **histories,
        displacement_per_period=xp,
        mean_velocity=xp / period,
        regime=regime,
        steady=bool(steady),
        stick_fraction=float(run.stick),
        forward_fraction=float(run.forward),
        backward_fraction=float(run.backward),
        status=0,
        message=message,
        previous_displacement_per_period=previous,
        boundary_X=bx,
        boundary_V=bv,
        tau=tau,
        X=x,
        V=v,
        arcs=run.arcs,
        **fields,
    )


def _check_lift_off_options(allow: Any, restitution: Any, solver: str, ignore: bool) -> None:
    if not isinstance(allow, bool):
        raise ParameterError(f"allow_lift_off must be True or False, got {allow!r}")
    check_range("restitution", restitution, low=0.0, high=1.0)
    if allow and solver != "exact":
        raise ParameterError(f"allow_lift_off needs solver='exact', got solver={solver!r}")
    if allow and ignore:
        raise ParameterError("allow_lift_off and ignore_lift_off exclude each other")


def _hopping(drive, common, k, periods, record, samples_per_period, restitution,
             exact_options, liftoff_tolerance, steady_search, motor, energy) -> SimulationResult:  # fmt: skip
    """The run with flight and landings (``capsule.solvers.hopping``), regime ``hopping``."""
    from capsule.hopping import HoppingFigures, hopping_energy
    from capsule.solvers.hopping import HoppingOptions, HoppingSolver

    options = HoppingOptions(
        restitution=float(restitution), takeoff_tolerance=liftoff_tolerance, exact=exact_options
    )
    engine = HoppingSolver(drive, options)
    period = drive.period
    with np.errstate(over="ignore", invalid="ignore"):
        try:
            run = engine.trajectory(
                common["parameters"].x0, common["parameters"].v0, periods,
                (k * period, (k + 1) * period), record, samples_per_period,
            )  # fmt: skip
        except EngineFailure as failure:
            return SimulationResult.without_measures(
                **common, regime=None, status=-1, message=f"hopping solver failed: {failure}"
            )
    bx, bv = run.boundary_X, run.boundary_V
    if not (np.all(np.isfinite(bx)) and np.all(np.isfinite(bv))):
        return SimulationResult.without_measures(
            **common, regime=None, status=-1,
            message="hopping solver failed: X or V is not finite by the end of the run",
        )  # fmt: skip
    xp = float(bx[k + 1] - bx[k])
    previous = float(bx[k] - bx[k - 1]) if k >= 1 else math.nan
    message = "success"
    steady_state, steady_tolerance, max_steady_periods = steady_search
    if steady_tolerance is None:
        steady_tolerance = engine.steady_tolerance
    steady = k >= 1 and all(
        abs(q[k] - q[k - 1]) <= steady_tolerance
        for q in (bx[1:] - bx[:-1], bv[1:], run.boundary_Y[1:], run.boundary_W[1:])
    )
    extra: dict[str, Any] = {}
    if steady_state:
        start = (float(bv[-1]), float(run.boundary_Y[-1]), float(run.boundary_W[-1]))
        try:
            found = _hopping_steady_state(engine, start, max_steady_periods)
        except EngineFailure:
            found = None
        if found is None:
            message = "steady state not found within max_steady_periods (hopping: V, Y, W)"
        else:
            v_star, xp_star, evaluations = found
            extra = {
                "steady_displacement_per_period": xp_star,
                "steady_mean_velocity": xp_star / period,
                "steady_velocity": v_star,
                "steady_periods": evaluations,
            }
            steady = abs(xp - xp_star) <= steady_tolerance
    hopping = HoppingFigures(
        restitution=float(restitution),
        flight_fraction=float(run.flight),
        max_hop_height=float(run.max_height),
        landing_loss_per_period=float(run.landing_loss),
        landings_per_period=int(run.landings),
        boundary_Y=run.boundary_Y,
        boundary_W=run.boundary_W,
        impacts=run.impacts,
    )
    tau = np.asarray(run.tau, dtype=float)
    keep = np.ones(tau.size, dtype=bool)
    keep[1:] = np.diff(tau) > 0.0
    tau, x, v, y = (np.asarray(q, dtype=float)[keep] for q in (tau, run.X, run.V, run.Y))
    histories = _rotor_and_forces(drive, tau) if tau.size else {}

    def energy_figures():
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                return hopping_energy(drive, run.arcs, run.impacts, k, motor)
        except (ArithmeticError, ValueError):
            return None

    return _moving_result(
        common, histories, run, xp, period, Regime.HOPPING, steady, message, previous,
        (bx, bv, tau, x, v), energy_source=energy_figures if energy else None,
        hopping=hopping, Y=y, **extra,
    )  # fmt: skip


def _hopping_steady_state(engine, state: tuple[float, float, float], max_periods: int):
    """Periodic hopping: plain iteration of the period map on ``(V, Y, W)`` at phase 0 until
    it repeats (to ``fixed_point_tolerance``); ``(V*, Xp*, evaluations)`` or None."""
    tol = engine.fixed_point_tolerance
    for count in range(1, max_periods + 1):
        _, _, bx, bv, by, bw = engine.run(0.0, 0.0, state[0], 1, state[1], state[2])
        after = (float(bv[-1]), float(by[-1]), float(bw[-1]))
        if all(abs(a - b) <= tol * (1.0 + abs(b)) for a, b in zip(after, state, strict=True)):
            return after[0], float(bx[-1] - bx[0]), count
        state = after
    return None


SAMPLES_LIMIT = 100_000
"""Largest ``samples_per_period`` of ``simulate``."""
STEADY_PERIOD_LIMIT = 1_000_000
"""Largest ``max_steady_periods`` of ``simulate``."""


def _count(name: str, value: Any, low: int, high: int) -> int:
    """An integer option in ``[low, high]``, or ``ParameterError`` naming it and the range."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | np.integer)
        or not low <= value <= high
    ):
        raise ParameterError(f"{name} must be an integer from {low} to {high}, got {value!r}")
    return int(value)


def _strictly_increasing(tau, x, v):
    """Drop repeated times (the exact solver samples both ends of every phase)."""
    tau = np.asarray(tau, dtype=float)
    if tau.size < 2:
        return tau, np.asarray(x, dtype=float), np.asarray(v, dtype=float)
    keep = np.ones(tau.size, dtype=bool)
    keep[1:] = np.diff(tau) > 0.0
    # A zero-length step can hide a later step backwards; no solver produces one.
    return tau[keep], np.asarray(x, dtype=float)[keep], np.asarray(v, dtype=float)[keep]


def _rotor_and_forces(drive: Drive, tau: np.ndarray) -> dict[str, np.ndarray]:
    """``alpha, w, u`` of the rotor profile and ``FX, N`` (Eqs. 9a-9b) at ``tau``."""
    tau = np.asarray(tau, dtype=float)
    alpha, w, u = (np.broadcast_to(q, tau.shape).astype(float) for q in drive.kinematics(tau))
    fx, normal = drive.forces(tau)
    return {
        "alpha": alpha,
        "w": w,
        "u": u,
        "FX": np.broadcast_to(fx, tau.shape).astype(float),
        "N": np.broadcast_to(normal, tau.shape).astype(float),
    }


def _evaluate_arcs(arcs, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``X, V`` at ``times`` from the exact solver's phases of motion."""
    kept = [arc for arc in arcs if arc.duration > 0.0]
    starts = np.array([arc.start for arc in kept])
    index = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(kept) - 1)
    x = np.empty(times.size)
    v = np.empty(times.size)
    for i in np.unique(index):
        where = index == i
        xi, vi = kept[i].evaluate(times[where])
        x[where] = np.broadcast_to(xi, times[where].shape)
        v[where] = np.broadcast_to(vi, times[where].shape)
    return x, v


def _hermite(drive: Drive, tau, x, v, times) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite interpolation of ``X`` (slope ``V``) and ``V`` (slope ``X''``)."""
    from scipy.interpolate import CubicHermiteSpline

    acceleration = np.broadcast_to(drive.smoothed_acceleration(tau, v), np.shape(tau))
    return (
        CubicHermiteSpline(tau, x, v)(times),
        CubicHermiteSpline(tau, v, acceleration)(times),
    )


def _history_dataset(tau: np.ndarray, values: dict[str, np.ndarray], attrs: dict[str, Any]):
    import xarray as xr

    data_vars = {
        name: ("tau", np.asarray(values[name], dtype=float), dict(TIME_SERIES_ATTRS[name]))
        for name in HISTORY_NAMES
    }
    coords = {"tau": ("tau", np.asarray(tau, dtype=float), dict(TIME_SERIES_ATTRS["tau"]))}
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def _constant(rotor: RotorProfile) -> bool:
    return isinstance(rotor, ConstantSpeed)


def _rotor_text(rotor: RotorProfile | None) -> str:
    if rotor is None:
        return "none"
    if isinstance(rotor, ConstantSpeed):
        return f"constant speed omega={rotor.omega:.17g} alpha0={rotor.alpha0:.17g}"
    return f"{type(rotor).__name__} period={rotor.period:.17g}"


def _energy(engine, solver, drive, arcs, bx, bv, k, motor) -> EnergyFigures | None:
    """Energy figures of the measured period; None if they cannot be evaluated."""
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            if solver == "exact":
                return simulation_energy(drive, arcs, k, motor)
            return smoothed_energy(drive, float(bx[k]), float(bv[k]), k, motor)
    except (ArithmeticError, ValueError):
        return None


def _regime(forward: float, backward: float) -> Regime:
    if forward > 0.0 and backward > 0.0:
        return Regime.FORWARD_BACKWARD
    if forward > 0.0:
        return Regime.FORWARD
    if backward > 0.0:
        return Regime.BACKWARD
    return Regime.REST


def _steady_state(engine, v_start: float, max_periods: int):
    """Fixed point ``V* = P(V*)`` of the period map; ``(V*, Xp*, evaluations)`` or None.

    Plain iteration first (exact whenever the box sticks: the map is then constant
    near the orbit), then secant steps on ``P(V) - V`` for slowly contracting maps
    (small mu, no stick), then plain iteration again as the fallback.
    """
    from scipy.optimize import root_scalar

    tol = engine.fixed_point_tolerance
    count = 0
    v = v_start
    v_next, xp = engine.period_map(v)
    count += 1
    for _ in range(6):
        if abs(v_next - v) <= tol * (1.0 + abs(v)):
            return v_next, xp, count
        v = v_next
        v_next, xp = engine.period_map(v)
        count += 1

    def gap(u: float) -> float:
        nonlocal count
        count += 1
        return engine.period_map(u)[0] - u

    try:
        sol = root_scalar(gap, x0=v, x1=v_next, method="secant", xtol=tol, maxiter=50)
        if sol.converged:
            v_star = float(sol.root)
            v_after, xp_star = engine.period_map(v_star)
            count += 1
            if abs(v_after - v_star) <= 100 * tol * (1.0 + abs(v_star)):
                return v_star, xp_star, count
    except (EngineFailure, ArithmeticError):
        pass
    v = v_next
    while count < max_periods:
        v_next, xp = engine.period_map(v)
        count += 1
        if abs(v_next - v) <= tol * (1.0 + abs(v)):
            return v_next, xp, count
        v = v_next
    return None
