"""The periodic steady state at constant rotor speed and its stability (Floquet multiplier).

The steady state is a fixed point ``V*`` of the once-per-period velocity map
``P: V(tau0) -> V(tau0 + tau_p)`` (paper, Eq. 16 measured on it: ``Xp``, ``Vp``). Its
Floquet multiplier is ``P'(V*)`` from the exact solution (``capsule.kernels.orbit``:
closed-form Coulomb arcs, variational equations along Stribeck arcs, saltation factors
at direct reversals); it is exactly 0 when the orbit has a stick phase, which forgets
the velocity. ``P`` is nondecreasing (solutions of the scalar equation of motion never
cross, they can only merge in a stick), so the multiplier is ``>= 0``, no orbit of
period two or more exists, and the steady state is stable iff the multiplier is ``< 1``;
a branch of steady states folds where it equals 1.

Uniqueness for Coulomb friction without lift-off (``N > 0``, ``mu > 0``): along a slip
arc the acceleration does not depend on ``V``, so ``P' = 1`` on an orbit that never
reaches ``V = 0``; a stick gives ``P' = 0``; a reversal from slip ``s`` into ``-s``
gives ``P' = (FX + s mu N) / (FX - s mu N)``, in ``(0, 1)`` because ``N > 0``. Hence
``P(V) - V`` is nonincreasing. On an orbit that never reaches ``V = 0`` it equals
``-/+ mu tau_p`` (the mean of ``FX`` is 0 and that of ``N`` is ``1 + 2 beta``), never 0.
Two fixed points would make ``P(V) - V = 0`` on the interval between them, so every
orbit started there would keep ``P' = 1``, never reach ``V = 0``, and have ``P(V) - V
!= 0``: a contradiction. The Coulomb steady state is unique and attracts every initial
velocity and phase. Stribeck friction falls with speed, ``da/dV > 0`` along slip, so
``P'`` can exceed 1 and several steady states can coexist (``capsule.atlas``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from capsule.model import Model, as_model, check_model
from capsule.modes import cyclic_code
from capsule.parameters import ParameterError, check_range
from capsule.results import NotebookDisplay, SimulationStatus, Summary, number
from capsule.solvers.drive import LIFT_OFF_TOLERANCE

NEWTON_ITERATIONS = 60


ORBIT_MESSAGES = {
    SimulationStatus.SUCCESS: "success",
    SimulationStatus.LIFT_OFF: (
        "lift-off: min N < 0 over a revolution, the planar model does not hold (Eq. 12); no orbit"
    ),
    SimulationStatus.FAILED: "no fixed point of the period map found",
}
"""The default ``message`` of an orbit by its status."""


@dataclass(frozen=True, repr=False)
class Orbit(NotebookDisplay):
    """A periodic steady state (dimensionless), with the status convention of simulations.

    ``model``: the physics (``capsule.model.Model``); ``omega``: the constant rotor speed.
    ``status``: a ``capsule.results.SimulationStatus`` (an integer; a name or code is
    accepted): ``0`` success, ``1`` lift-off (``min N < 0``: the planar model does not
    hold, Eq. 12; no orbit), ``-1`` failed (no fixed point found). ``success`` is
    ``status >= 0`` (lift-off is a finding, not a failure); ``message`` says what
    happened; ``merit_valid``: ``Xp``, ``Vp`` and the multiplier are numbers of the model.
    ``velocity``: ``V*`` at phase ``tau0`` of the period map; ``multiplier``: ``P'(V*)``;
    ``modes``: the cyclic mode sequence (``S`` stick, ``F`` forward, ``B`` backward slip),
    rotated to its least rotation; ``margin``: the least grazing margin (>= 0, 0 on a
    mode boundary; see :func:`grazing_margin`); ``alpha0``: the rotor angle at ``tau = 0``
    [rad], ``tau0`` the phase (units ``1 / omega0``) where the period map starts.

    For scripts: ``simulation()`` (one period from ``V*``, a ``SimulationResult``),
    ``to_xarray()``, ``plot(ax=None)``, ``summary()``.

    Examples
    --------
    >>> from capsule import Parameters, steady_orbit
    >>> orbit = steady_orbit(Parameters(omega=1.7))
    >>> orbit.modes, round(orbit.Xp, 6), orbit.multiplier, orbit.stable
    ('+0-0', 0.755907, 0.0, True)
    """

    model: Model
    omega: float
    status: SimulationStatus
    velocity: float = math.nan
    Xp: float = math.nan
    multiplier: float = math.nan
    modes: str = ""
    margin: float = math.nan
    tau0: float = 0.0
    arcs: np.ndarray = field(default_factory=lambda: np.empty((0, 4)), repr=False)
    message: str = ""
    alpha0: float = 0.0

    _display_name = "Orbit"

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", SimulationStatus(self.status))
        if not self.message:
            object.__setattr__(self, "message", ORBIT_MESSAGES[self.status])

    @property
    def period(self) -> float:
        """The rotor period ``tau_p = 2 pi / omega`` (units ``1 / omega0``, Eq. 16)."""
        return 2.0 * math.pi / self.omega

    @property
    def Vp(self) -> float:
        """Mean velocity ``Xp / tau_p`` on the orbit (units ``r omega0``, Eq. 16)."""
        return self.Xp / self.period

    @property
    def success(self) -> bool:
        """The search finished (``status >= 0``): lift-off is a finding, not a failure."""
        return self.status >= 0

    @property
    def merit_valid(self) -> bool:
        """An orbit exists and its ``Xp``, ``Vp`` and multiplier may be quoted."""
        return self.status == SimulationStatus.SUCCESS and math.isfinite(self.Xp)

    @property
    def stable(self) -> bool | None:
        """The multiplier is below 1 (the orbit attracts); None when there is no orbit."""
        return None if not self.merit_valid else bool(self.multiplier < 1.0)

    @property
    def parameters(self):
        """``capsule.Parameters`` of the orbit: the model, ``omega`` and ``v0 = V*`` at
        ``alpha0 + omega tau0`` (simulated from ``tau = 0`` it runs along the orbit)."""
        from capsule.parameters import Parameters

        v0 = self.velocity if math.isfinite(self.velocity) else 0.0
        return Parameters(
            beta=self.model.beta, omega=self.omega, eta=self.model.eta,
            alpha0=self.alpha0 + self.omega * self.tau0, v0=v0, **self.model.attributes(),
        )  # fmt: skip

    def simulation(self, samples_per_period: int = 400):
        """One period of the orbit from ``V*`` by the exact simulator (``SimulationResult``)."""
        from capsule.simulation import simulate

        return simulate(self.parameters, k=0, samples_per_period=samples_per_period)

    def attributes(self) -> dict[str, object]:
        """The orbit's figures, status, model and provenance as NetCDF attributes."""
        from capsule.provenance import netcdf_attributes

        return {
            "title": "capsule periodic steady state at constant rotor speed (Eq. 16)",
            **{f"parameter_{k}": v for k, v in self._model_values().items()},
            "tau0": self.tau0,
            "V_star": self.velocity,
            "Xp": self.Xp,
            "Vp": self.Vp,
            "floquet_multiplier": self.multiplier,
            "stable": "none" if self.stable is None else int(self.stable),
            "modes": self.modes,
            "grazing_margin": self.margin,
            "success": int(self.success),
            "status": int(self.status),
            "status_name": str(self.status),
            "merit_valid": int(self.merit_valid),
            "message": self.message,
            **netcdf_attributes(),
        }

    def _model_values(self) -> dict[str, object]:
        return {
            "beta": self.model.beta, "omega": self.omega, "alpha0": self.alpha0,
            "friction": self.model.law.name, **self.model.friction_parameters,
        }  # fmt: skip

    def to_xarray(self):
        """One period of the orbit as an ``xarray.Dataset`` over ``tau`` (from 0 to ``tau_p``).

        The time histories ``X, V, alpha, w, u, FX, N`` of ``simulation()`` (units of
        Eq. 6 in their attributes; ``X`` from 0), the orbit's figures (``V_star`` [r
        omega0], ``Xp`` [r], ``floquet_multiplier``, ``modes``), status and provenance
        as attributes. No time (``tau`` empty) when there is no orbit (lift-off, failed).
        """
        from capsule.simulation import HISTORY_NAMES, _history_dataset

        if not self.merit_valid:
            empty = {name: np.empty(0) for name in HISTORY_NAMES}
            return _history_dataset(np.empty(0), empty, self.attributes())
        dataset = self.simulation().to_xarray()
        dataset.attrs = self.attributes()
        return dataset

    def plot(self, variables=("X", "V"), *, ax=None, path=None):
        """``variables`` (any of ``X V alpha w u FX N``) over one period of the orbit.

        ``ax``: an Axes or one per variable (default: a new Figure); given Axes keep their
        titles. Returns the Figure; writes ``path`` only when given.
        """
        if not self.merit_valid:
            raise ParameterError(f"no orbit to plot: {self.message}")
        return self.simulation().plot(variables, ax=ax, path=path, label=f"orbit {self.modes}")

    def summary(self) -> Summary:
        """``as_dict()`` as a ``Summary``: a dict that prints as a short text."""
        return Summary(
            {**self.as_dict(), **self._model_values()},
            title=f"steady orbit at omega = {number(self.omega)}: {self.message}",
            headline=("modes", "Xp", "Vp", "V_star", "floquet_multiplier", "stable"),
        )

    def _summary_items(self) -> list[tuple[str, str]]:
        items = [
            ("status", str(self.status)),
            ("modes", self.modes or "none"),
            ("Xp", number(self.Xp)),
            ("Vp", number(self.Vp)),
            ("V_star", number(self.velocity)),
            ("multiplier", number(self.multiplier)),
            ("omega", number(self.omega)),
            ("beta", number(self.model.beta)),
            ("friction", self.model.law.name),
            *((k, number(v)) for k, v in self.model.friction_parameters.items()),
        ]
        if self.status != SimulationStatus.SUCCESS:
            items.append(("message", self.message))
        return items

    def as_dict(self) -> dict[str, object]:
        """JSON-ready figures: status, ``V_star``, ``Xp``, ``Vp``, multiplier, ``modes``."""
        return {
            "success": self.success,
            "status": int(self.status),
            "status_name": str(self.status),
            "message": self.message,
            "merit_valid": self.merit_valid,
            "V_star": self.velocity,
            "Xp": self.Xp,
            "Vp": self.Vp,
            "floquet_multiplier": self.multiplier,
            "stable": self.stable,
            "modes": self.modes,
        }


def check_point(model: Model, omega: float) -> None:
    """Refuse a model or rotor speed out of range (``ParameterError`` naming it)."""
    check_model(model)
    check_range("omega", omega, low=0.0, low_inclusive=False)


def min_normal_reaction(omega: float, beta: float) -> float:
    """``min N`` over a revolution at constant speed, at ``alpha = pi/4`` (Eq. 9b)."""
    from derivation.generated_numpy import numpy_functions

    return float(numpy_functions()["forces"](0.25 * math.pi, omega, 0.0, beta)[1])


class PeriodMap:
    """The compiled period map of ``physics`` (a Model or Parameters) at rotor speed ``omega``.

    Constant speed, initial rotor angle ``alpha0``, phase ``tau0``. The model is not
    validated here: continuation evaluates the map a hair outside the physical ranges;
    ``steady_orbit`` and the continuation's entry point validate user input.
    """

    def __init__(self, physics, omega: float, *, alpha0: float = 0.0, tau0: float = 0.0):
        from capsule.kernels import exact

        self.model = as_model(physics)
        self.omega = float(omega)
        q = np.asarray(self.model.friction, dtype=float)
        self.p = exact.make_parameters(self.omega, self.model.law.code, q, self.model.beta, alpha0)
        self.tau0 = float(tau0)
        self.alpha0 = float(alpha0)
        self.arcs = np.empty((64, 4))

    def __call__(self, velocity: float) -> tuple[float, float, float]:
        """``(P(V), displacement over the period, P'(V))``."""
        from capsule.kernels import orbit

        v1, x1, d, _, failed = orbit.period_orbit(self.p, self.tau0, float(velocity), self.arcs)
        if failed:
            return math.nan, math.nan, math.nan
        return v1, x1, d

    def orbit(self, velocity: float) -> Orbit:
        from capsule.kernels import orbit

        v1, x1, d, n, failed = orbit.period_orbit(self.p, self.tau0, float(velocity), self.arcs)
        if failed:
            return Orbit(
                self.model, self.omega, SimulationStatus.FAILED, tau0=self.tau0, alpha0=self.alpha0
            )
        arcs = self.arcs[:n].copy()
        return Orbit(
            self.model, self.omega, SimulationStatus.SUCCESS, velocity=v1, Xp=x1, multiplier=d,
            modes=mode_sequence(arcs),
            margin=grazing_margin(arcs, self.model, self.omega, self.alpha0), tau0=self.tau0,
            arcs=arcs, alpha0=self.alpha0,
        )  # fmt: skip

    def newton(self, guess: float, iterations: int = NEWTON_ITERATIONS) -> float | None:
        """A fixed point near ``guess`` (Newton on ``P(V) - V`` with the exact ``P'``)."""
        v = float(guess)
        for _ in range(iterations):
            v1, _, d = self(v)
            if not math.isfinite(v1):
                return None
            r = v1 - v
            if abs(r) <= 1e-13 * max(1.0, abs(v)):
                return v1
            v = v1 if d == 0.0 else v - r / (d - 1.0) if d != 1.0 else v1
        return None

    def attractor(self, guess: float = 0.0, iterations: int = 100_000) -> float | None:
        """The attracting fixed point reached by iterating ``P`` from ``guess``.

        ``P`` is nondecreasing, so the iterates move monotonically to the nearest fixed
        point on the side ``P(V) - V`` points to. Newton steps with the exact ``P'``
        shortcut slow contraction; a step that passes a fixed point has bracketed it,
        and Brent's method finishes inside that bracket.
        """
        from scipy.optimize import brentq

        def gap(u: float) -> float:
            return self(u)[0] - u

        v = float(guess)
        for _ in range(iterations):
            v1, _, d = self(v)
            if not math.isfinite(v1):
                return None
            r = v1 - v
            if abs(r) <= 1e-13 * max(1.0, abs(v)):
                return v1
            if d < 1.0 and d != 0.0:
                jump = v - r / (d - 1.0)
                r_jump = gap(jump)
                if not math.isfinite(r_jump):
                    v = v1
                    continue
                if r_jump * r > 0.0:
                    v = max(jump, v1) if r > 0.0 else min(jump, v1)
                    continue
                # The fixed point lies between the last iterate and the jump.
                side = v1 if (gap(v1) * r > 0.0) else v
                if r_jump == 0.0:
                    return jump
                root = brentq(gap, min(side, jump), max(side, jump), xtol=1e-15, rtol=1e-15)
                return self(root)[0]
            v = v1
        return None


def steady_orbit(
    physics,
    omega: float | None = None,
    *,
    guess: float | None = None,
    alpha0: float | None = None,
) -> Orbit:
    """The periodic steady state of ``physics`` (a Model or Parameters) at rotor speed ``omega``.

    ``omega`` (dimensionless, Eq. 6) and ``alpha0`` (rad) default to those of
    ``physics`` when it is a ``Parameters`` (a ``Model`` holds no speed: then ``omega``
    is required, ``alpha0`` 0); given, they override it. The orbit reached from rest by
    default; with ``guess`` (a velocity, units ``r omega0``) a Newton solve from that
    velocity (it may return an unstable orbit, as continuation needs); without, the
    attractor reached from ``V = 0`` at phase 0.
    """
    model = as_model(physics)
    omega = held_value(physics, "omega", omega, "the constant rotor speed")
    alpha0 = float(getattr(physics, "alpha0", 0.0) if alpha0 is None else alpha0)
    check_point(model, omega)
    if min_normal_reaction(omega, model.beta) < -LIFT_OFF_TOLERANCE:
        return Orbit(model, float(omega), SimulationStatus.LIFT_OFF, alpha0=alpha0)
    pmap = PeriodMap(model, omega, alpha0=alpha0)
    v = pmap.attractor(0.0) if guess is None else pmap.newton(guess)
    if v is None:
        return Orbit(model, pmap.omega, SimulationStatus.FAILED, alpha0=alpha0)
    return pmap.orbit(v)


def held_value(physics, name: str, given: float | None, what: str) -> float:
    """``given``, else the ``name`` a ``Parameters`` holds; a ``Model`` holds none: then
    ``ParameterError`` asking for it."""
    if given is not None:
        return given
    held = getattr(physics, name, None)
    if held is None:
        raise ParameterError(
            f"{name} ({what}) is needed: give {name}=..., or Parameters that hold it"
        )
    return float(held)


def mode_sequence(arcs: np.ndarray) -> str:
    """Cyclic mode sequence of one period's arcs in the one alphabet (``capsule.modes``:
    ``+`` forward, ``0`` stick, ``-`` backward), cyclic repeats merged, canonical rotation."""
    return cyclic_code(arcs[:, 0])


def grazing_margin(arcs: np.ndarray, model: Model, omega: float, alpha0: float = 0.0) -> float:
    """Least distance of the orbit from a change of its mode sequence (>= 0).

    The candidates, each 0 exactly on a mode boundary: the length of each stick phase
    (fraction of a period); inside a stick, the static margin ``FX + mu N`` at the
    least propelling force (``alpha = 5 pi/4``: backward slip about to start; Omega2 of
    Eq. 11) and ``mu N - FX`` at the largest (``alpha = pi/4``: Omega1); at the end of a
    slip in direction ``s`` at ``V = 0``, ``|FX + s mu N|`` (the opposite direction's
    static margin: a stick about to appear or vanish); the least ``|V|`` at an interior
    minimum of a slip arc (a new stop about to appear); the length of every phase (a
    phase about to vanish). Forces in units of ``M g``; ``mu N`` stands for the static
    bound of ``model``'s law; ``omega`` is the constant rotor speed.
    """
    from derivation.generated_numpy import numpy_functions

    beta = model.beta
    forces = numpy_functions()["forces"]
    period = 2.0 * math.pi / omega
    if arcs.shape[0] == 0:
        return math.nan
    candidates: list[float] = []

    def margins(tau):
        fx, n = forces(alpha0 + omega * tau, omega, 0.0, beta)
        bound = model.static_bound(n)
        return float(fx - bound), float(fx + bound)

    phases = [list(row) for row in arcs]
    if len(phases) > 1 and phases[0][0] == phases[-1][0]:
        last = phases.pop()  # the phase across the period boundary is one phase
        phases[0][1] = last[1] - period
        phases[0][3] = min(phases[0][3], last[3])
    for mode, start, stop, least in phases:
        if len(phases) > 1:
            candidates.append((stop - start) / period)
        if mode == 0.0:
            for angle, side in ((1.25 * math.pi, 1), (0.25 * math.pi, 0)):
                turns = math.ceil((alpha0 + omega * start - angle) / (2.0 * math.pi))
                tau = (angle + 2.0 * math.pi * turns - alpha0) / omega
                if start < tau < stop:
                    forward, backward = margins(tau)
                    candidates.append(backward if side else -forward)
            continue
        if math.isfinite(least):
            candidates.append(float(least))
        if len(phases) > 1:
            forward, backward = margins(stop)
            candidates.append(abs(backward) if mode > 0 else abs(forward))
    return float(min(candidates)) if candidates else math.inf


def period_map_derivative_fd(pmap: PeriodMap, velocity: float, step: float = 1e-6) -> float:
    """Central finite difference of the period map (an independent check of ``P'``)."""
    return (pmap(velocity + step)[0] - pmap(velocity - step)[0]) / (2.0 * step)


def floquet_multiplier_of(result) -> float | None:
    """``P'(V*)`` of a ``SimulationResult`` computed with ``steady_state=True``.

    The multiplier the result carries (``result.floquet_multiplier``), else
    ``capsule.floquet.floquet_multiplier_at`` its steady state. ``None`` where no steady state
    exists (lift-off, a rotor program, not found).
    """
    from capsule.rotor import ConstantSpeed

    if result.floquet_multiplier is not None:
        return result.floquet_multiplier
    v_star = result.steady_velocity
    if v_star is None or not result.success or not isinstance(result.rotor, ConstantSpeed):
        return None
    from capsule.floquet import floquet_multiplier_at

    return floquet_multiplier_at(result.parameters, result.rotor, result.solver, v_star)
