"""Steady-state atlas: mode-boundary curves, the stability map, coexisting motions.

* ``boundary_curves(plane)``: the parameters where the steady state's mode sequence
  changes, as curves over ``(omega, beta)`` or ``(omega, mu)``. Each curve is found on a
  seed branch in ``omega`` (``capsule.continuation``) and then continued itself in the
  other parameter: a secant predictor of the boundary's ``omega`` and a bracketing root
  finder on the signed grazing margin around it (``continuation._locate_boundary``),
  never a contour of a grid. The lift-off curve is ``min N = 0`` (Eq. 12). They are
  compared with the paper's ``Omega1``, ``Omega2``, ``Omegamax`` (Eqs. 11-12, from the
  derivation): a boundary from rest coincides with ``Omega1``; backward slip out of a
  stick phase with ``Omega2``; at small ``mu`` the steady state has no stick phase near
  ``Omega2`` and its backward slip starts elsewhere, which a map after k = 5 periods
  from rest does not show.
* ``stability_map``: the Floquet multiplier of the steady state over a grid.
* ``coexisting_motions``: every attracting steady state reached from a grid of initial
  velocities and phases (and from rest), with the share of starts ending on each. For
  Coulomb friction without lift-off the answer is provably one motion
  (``capsule.steady_state``: the period map's ``P(V) - V`` is nonincreasing with one zero).

Above Omegamax (``allow_lift_off=True``) the atlas continues with the box free to fly and
land (``capsule.solvers.hopping``, restitution ``e``):

* ``hopping_orbit``: the periodic hopping motion, a fixed point of the hopping engine's
  one-period map. The section is the start of a rotor period, ``tau = j tau_p`` (rotor
  angle ``alpha0``), and the state there ``(V, Y, W)`` (``X`` drops out: the map commutes
  with a shift of ``X``). Where the box is on the floor at the section, ``Y = W = 0`` and
  a neighbourhood of the orbit stays there (a plastic landing, ``e = 0``, forgets ``W``),
  so the map acts on ``V`` alone; in flight it acts on all three. The fixed point of
  ``P^m`` (``m`` rotor periods, ``m = 1`` first) is found by iterating the map from rest
  (a stick or a plastic landing contracts it strongly), finished by Newton's method on
  the components that are not identically 0 where the iteration converges slowly;
* ``stability_map(..., allow_lift_off=True)``: ``Xp``, flight fraction and hop height
  of that orbit beside the multiplier where the planar model would lift off;
* ``boundary_curves(..., allow_lift_off=True)``: the curve ``min N = 0`` (Eq. 12) is the
  take-off boundary (kind ``take_off``, ``modes_after`` ``hopping``) instead of the end of
  the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from capsule.continuation import _Family, _locate_boundary, continue_steady_state
from capsule.model import Model, as_model, check_model, model_at
from capsule.parameters import ParameterError, check_range
from capsule.results import (
    NotebookDisplay,
    SimulationStatus,
    Summary,
    figure_and_axes,
    finish_figure,
)
from capsule.solvers.drive import LIFT_OFF_TOLERANCE
from capsule.solvers.trajectory import EngineFailure
from capsule.steady_state import (
    PeriodMap,
    check_point,
    held_value,
    min_normal_reaction,
    steady_orbit,
)

PLANES = {"omega,beta": "beta", "omega,mu": "mu"}


@dataclass
class BoundaryCurve:
    """One mode boundary over a plane: ``omega`` (units ``omega0``) as a function of
    ``other`` (``beta`` or ``mu``, dimensionless) at the points ``other_values``."""

    kind: str
    modes_before: str  # for omega just below the curve
    modes_after: str
    other: str
    other_values: list[float] = field(default_factory=list)
    omega: list[float] = field(default_factory=list)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready: ``kind``, the mode change, the points (``other`` and ``omega``)."""
        return {
            "kind": self.kind,
            "modes_before": self.modes_before,
            "modes_after": self.modes_after,
            self.other: self.other_values,
            "omega": self.omega,
        }


class Atlas(NotebookDisplay, list):
    """The mode-boundary curves of ``boundary_curves``: a list of ``BoundaryCurve``.

    ``plane`` (``omega,beta`` or ``omega,mu``), ``other`` its second parameter, ``model``
    the physics at the other values. Each curve gives ``omega`` (units ``omega0``,
    Eq. 6) as a function of ``other`` (dimensionless); the last is the lift-off curve
    ``min N = 0`` (Eq. 12). For scripts: ``to_xarray()``, ``plot(ax=None)``,
    ``summary()``, ``compare_with_paper()``.
    """

    _display_name = "Atlas"

    def __init__(self, curves=(), *, plane: str = "omega,beta", model: Model | None = None):
        super().__init__(curves)
        self.plane = plane
        self.other = PLANES.get(plane, plane.split(",")[-1])
        self.model = model

    def to_xarray(self):
        """The curves as an ``xarray.Dataset``: their points along ``point``.

        ``omega`` [omega0] and the plane's second parameter along ``point``, with
        ``curve`` (the index of each point's curve); ``kind``, ``modes_before``,
        ``modes_after`` along ``curve``; the model, plane and provenance as attributes.
        """
        import xarray as xr

        from capsule.provenance import netcdf_attributes

        omega = [w for c in self for w in c.omega]
        other = [x for c in self for x in c.other_values]
        index = [i for i, c in enumerate(self) for _ in c.omega]
        model = {} if self.model is None else {
            "beta": self.model.beta, **self.model.attributes()
        }  # fmt: skip
        model.pop(self.other, None)
        return xr.Dataset(
            {
                "omega": ("point", np.asarray(omega, float),
                          {"long_name": "rotor speed Omega on the curve", "units": "omega0"}),
                self.other: ("point", np.asarray(other, float),
                             {"long_name": f"{self.other} on the curve", "units": "1"}),
                "curve": ("point", np.asarray(index, np.int32),
                          {"long_name": "index of the point's curve", "units": "1"}),
                "kind": ("curve", np.asarray([c.kind for c in self], str)),
                "modes_before": ("curve", np.asarray([c.modes_before for c in self], str),
                                 {"long_name": "mode sequence at smaller omega"}),
                "modes_after": ("curve", np.asarray([c.modes_after for c in self], str),
                                {"long_name": "mode sequence at larger omega"}),
            },
            attrs={
                "title": "capsule steady-state atlas: mode-boundary curves",
                "plane": self.plane,
                **{f"parameter_{k}": v for k, v in model.items()},
                "success": 1,
                "status": 0,
                "message": self.message,
                **netcdf_attributes(),
            },
        )  # fmt: skip

    @property
    def message(self) -> str:
        """How many curves of each kind."""
        kinds: dict[str, int] = {}
        for curve in self:
            kinds[curve.kind] = kinds.get(curve.kind, 0) + 1
        return f"{len(self)} curves: " + ", ".join(f"{n} {k}" for k, n in kinds.items())

    def plot(self, *, ax=None, path=None):
        """Every curve in the ``(omega, other)`` plane, lift-off (or take-off) dashed.

        ``ax``: an Axes to draw into (its title is kept; default a new Figure). Returns
        the Figure; writes ``path`` only when given.
        """
        fig, (axis,) = figure_and_axes(ax, 1, height=3.5)
        for i, curve in enumerate(self):
            edge = curve.kind in ("lift_off", "take_off")
            style = "--" if edge else "-"
            label = {"lift_off": "lift_off", "take_off": r"take-off ($\Omega_{max}$)"}.get(
                curve.kind, f"{curve.modes_before} -> {curve.modes_after}"
            )
            color = "k" if edge else f"C{i % 10}"
            axis.plot(curve.omega, curve.other_values, style, color=color, label=label)
        axis.set_xlabel("omega")
        axis.set_ylabel(self.other)
        axis.grid(alpha=0.3)
        if len(self):
            axis.legend(fontsize=7, loc="best")
        return finish_figure(fig, path)

    def summary(self) -> Summary:
        """The curves (kind, mode change, point count) as a ``Summary`` (prints as text)."""
        data = {
            "plane": self.plane,
            "curves": len(self),
            "kinds": [c.kind for c in self],
            "mode_changes": [f"{c.modes_before}->{c.modes_after}" for c in self],
            "points": [len(c.omega) for c in self],
        }
        return Summary(data, title=f"atlas over {self.plane}: {self.message}",
                       headline=("curves", "kinds", "points"))  # fmt: skip

    def compare_with_paper(self) -> list[dict]:
        """``compare_with_paper(self, model)``: the largest gap to Omega1, Omega2, Omegamax."""
        return compare_with_paper(list(self), self.model)

    def _summary_items(self) -> list[tuple[str, str]]:
        return [("plane", self.plane), ("curves", str(len(self))), ("message", self.message)]


class _Line:
    """Steady states (from rest) along the line ``z + s n`` of the scaled plane."""

    def __init__(self, other: str, model: Model, scale, z, n):
        self.other, self.model = other, model
        self.scale, self.z, self.n = scale, np.asarray(z, float), np.asarray(n, float)

    def point(self, s: float) -> tuple[float, float]:
        w, x = (self.z + s * self.n) * self.scale
        return float(w), float(x)

    def orbit(self, s: float, guess: float = 0.0):
        w, x = self.point(s)
        if w <= 0.0 or x <= 0.0:
            return None
        orbit = steady_orbit(model_at(self.model, self.other, x), w)
        return orbit if orbit.merit_valid else None


def _corrector(line: _Line, before: str, after: str, reach: float):
    """The crossing ``before -> after`` on ``line`` within ``|s| <= 4 reach``: ``s`` or None."""
    for width in (reach, 2.0 * reach, 4.0 * reach):
        a, b = line.orbit(-width), line.orbit(width)
        if a is None or b is None or {a.modes, b.modes} != {before, after}:
            continue
        first, second = (a, b) if a.modes == before else (b, a)
        sign = 1.0 if a.modes == before else -1.0
        located = _locate_boundary(
            line,
            (-width * sign, first.velocity, first.modes, first.margin),
            (width * sign, second.velocity, second.modes, second.margin),
        )
        if located is not None and located[1][2] == after:
            return located[0]
    return None


def _trace(seed, before, after, other, model, box, step, max_points):
    """Continue the boundary ``before -> after`` through ``seed = (omega, other)`` both ways.

    In coordinates scaled to the box: a predictor ``z + step t`` along the secant
    tangent ``t``, a corrector on the normal line through the prediction (a root finder
    on the signed grazing margin along it). Stops at the box's edge, at lift-off, or
    where the corrector loses the boundary (it ends on another one).
    """
    scale = np.array([box[0][1] - box[0][0], box[1][1] - box[1][0]])
    low = np.array([box[0][0], box[1][0]]) / scale
    high = np.array([box[0][1], box[1][1]]) / scale
    start = np.asarray(seed, float) / scale
    halves: list[list[np.ndarray]] = []
    first_tangent = None
    for half in range(2):
        if half == 0:
            # The seed's curve may run in any direction: try a few first tangents.
            candidates = [np.array(c) / np.linalg.norm(c) for c in
                          ((0.0, 1.0), (1.0, 0.0), (1.0, 1.0), (1.0, -1.0))]  # fmt: skip
        elif first_tangent is None:
            candidates = [np.array([0.0, -1.0]), np.array([-1.0, 0.0])]
        else:
            candidates = [-first_tangent]
        points: list[np.ndarray] = []
        for t in candidates:
            z = start
            for _ in range(max_points):
                pred = z + step * t
                if np.any(pred < low - 1e-9) or np.any(pred > high + 1e-9):
                    break
                line = _Line(other, model, scale, pred, np.array([-t[1], t[0]]))
                s = _corrector(line, before, after, 0.5 * step)
                if s is None:
                    break
                new = pred + s * line.n
                t = (new - z) / np.linalg.norm(new - z)
                if half == 0 and not points:
                    first_tangent = t
                z = new
                points.append(z * scale)
            if points:
                break
        halves.append(points)
    ordered = halves[1][::-1] + [np.asarray(seed, float)] + halves[0]
    return [float(p[0]) for p in ordered], [float(p[1]) for p in ordered]


def boundary_curves(
    physics,
    plane: str = "omega,beta",
    *,
    omega_range: tuple[float, float] = (0.5, 2.5),
    other_range: tuple[float, float] | None = None,
    samples: int = 60,
    seeds: int = 4,
    allow_lift_off: bool = False,
) -> Atlas:
    """Mode-boundary curves of the steady state over ``plane`` (``omega,beta`` or ``omega,mu``).

    ``physics``: a Model or Parameters (its model); the plane's second parameter varies,
    the model gives the others.

    Seeds: the boundaries on ``seeds`` branches in ``omega`` and ``seeds`` branches in the
    other parameter; each seed not already on a curve is continued both ways with steps
    of ``1 / samples`` of the box (scaled coordinates). ``modes_before`` is the side of
    smaller ``omega`` (of the smaller other parameter for a seed found along it).
    Returns an ``Atlas`` (a list of the curves, lift-off last). With ``allow_lift_off``
    the last curve, ``min N = 0`` at the same points, is the take-off boundary (kind
    ``take_off``, ``modes_after`` ``hopping``): past it the box hops
    (``hopping_orbit``) instead of leaving the model; the curves below it are unchanged.
    """
    if plane not in PLANES:
        raise ValueError(f"plane must be one of {', '.join(PLANES)}, got {plane!r}")
    other = PLANES[plane]
    model = check_model(as_model(physics))
    if other not in ("beta", *model.law.parameter_names):
        raise ValueError(f"plane {plane!r} needs {other}, not a parameter of {model.law.name}")
    if other_range is None:
        other_range = (0.05, 1.5) if other == "beta" else (0.02, 1.0)
    box = (omega_range, other_range)
    step = 1.0 / samples
    scale = np.array([omega_range[1] - omega_range[0], other_range[1] - other_range[0]])
    found_seeds = []
    for value in np.linspace(*other_range, seeds + 2)[1:-1]:
        branch = continue_steady_state(
            model_at(model, other, float(value)), "omega", omega_range[0], omega_range[1]
        )
        found_seeds += [((b["value"], float(value)), b) for b in branch.boundaries]
    for value in np.linspace(*omega_range, seeds + 2)[1:-1]:
        first = model_at(model, other, other_range[0])
        if min_normal_reaction(float(value), first.beta) < 0.0:
            continue
        branch = continue_steady_state(
            model, other, other_range[0], other_range[1], omega=float(value)
        )
        found_seeds += [((float(value), b["value"]), b) for b in branch.boundaries]
    curves: list[BoundaryCurve] = []
    for (w, x), b in found_seeds:
        if b["kind"] in ("lift_off", "fold"):
            continue
        here = np.array([w, x]) / scale
        if any(
            {c.modes_before, c.modes_after} == {b["modes_before"], b["modes_after"]}
            and np.min(np.hypot(*(np.array([c.omega, c.other_values]).T / scale - here).T))
            <= 2.0 * step
            for c in curves
        ):
            continue  # already on a curve continued from an earlier seed
        omegas, others = _trace(
            (w, x), b["modes_before"], b["modes_after"], other, model, box, step, 4 * samples
        )
        curves.append(
            BoundaryCurve(b["kind"], b["modes_before"], b["modes_after"], other, others, omegas)
        )
    curves = _without_repeats(curves, scale, 2.0 * step)
    lift = (
        BoundaryCurve("take_off", "", "hopping", other)
        if allow_lift_off
        else BoundaryCurve("lift_off", "", "lift_off", other)
    )
    for x in np.linspace(*other_range, samples):
        w = _Family(model_at(model, other, float(x)), "omega").lift_off_value()
        if w is not None and omega_range[0] <= w <= omega_range[1]:
            lift.other_values.append(float(x))
            lift.omega.append(float(w))
    curves.append(lift)
    return Atlas(curves, plane=plane, model=model)


def _without_repeats(curves: list[BoundaryCurve], scale, distance: float) -> list[BoundaryCurve]:
    """Drop a curve whose every point lies within ``distance`` (scaled) of a longer one."""
    kept: list[BoundaryCurve] = []
    for curve in sorted(curves, key=lambda c: -len(c.omega)):
        mine = np.array([curve.omega, curve.other_values]).T / scale
        repeat = False
        for longer in kept:
            if {longer.modes_before, longer.modes_after} != {curve.modes_before, curve.modes_after}:
                continue
            theirs = np.array([longer.omega, longer.other_values]).T / scale
            gaps = np.min(
                np.hypot(*(mine[:, None, :] - theirs[None, :, :]).transpose(2, 0, 1)), axis=1
            )
            if np.all(gaps <= distance):
                repeat = True
                break
        if not repeat:
            kept.append(curve)
    return kept


def paper_limits(physics, other: str, values) -> dict:
    """The paper's ``Omega1``, ``Omega2``, ``Omegamax`` along ``other`` (Eqs. 11-12).

    Closed forms in the coefficient that holds the box in stick (``mu`` for Coulomb and
    Stribeck friction; ``Model.holding_coefficient``) and ``beta``, with ``other``
    (``beta`` or a law parameter) set to each of ``values``.
    """
    from capsule.limits import characteristic_limits

    model = as_model(physics)
    out = {"omega1": [], "omega2": [], "omega_max": []}
    for x in values:
        here = model_at(model, other, float(x))
        limits = characteristic_limits(here.holding_coefficient, here.beta)
        for name in out:
            value = limits.get(name)
            out[name].append(math.nan if value is None else float(value))
    return {name: np.asarray(v) for name, v in out.items()}


def compare_with_paper(curves: list[BoundaryCurve], physics) -> list[dict]:
    """Largest ``|omega_curve - Omega_paper|`` for the curves that the paper's limits describe."""
    rows = []
    match = {"motion_starts": "omega1", "lift_off": "omega_max", "take_off": "omega_max"}
    for curve in curves:
        name = match.get(curve.kind)
        if curve.kind == "backward_appears" and "0" in curve.modes_before:
            name = "omega2"
        if name is None or not curve.omega:
            continue
        paper = paper_limits(physics, curve.other, curve.other_values)[name]
        gap = np.abs(np.asarray(curve.omega) - paper)
        rows.append(
            {"kind": curve.kind, "modes": f"{curve.modes_before}->{curve.modes_after}",
             "paper": name, "points": len(curve.omega), "max_gap": float(np.nanmax(gap))}
        )  # fmt: skip
    return rows


HOPPING_TOLERANCE = 1e-12
"""Fixed point of the hopping period map: ``|P^m(s) - s| <= HOPPING_TOLERANCE (1 + |s|)``
in each component of ``s = (V, Y, W)`` (units ``r omega0``, ``r``, ``r omega0``)."""

HOPPING_PERIOD_LIMIT = 400
"""Rotor periods the hopping period map is iterated from rest before giving up."""

NEWTON_AFTER = 4
"""Maps of ``m`` periods tried after a repeat is seen, before Newton's method takes over."""


@dataclass(frozen=True)
class HoppingOrbit:
    """A periodic hopping motion at constant rotor speed (``hopping_orbit``), dimensionless.

    ``state``: ``(V, Y, W)`` at the section ``tau = j tau_p`` (units ``r omega0``, ``r``,
    ``r omega0``; ``Y = W = 0`` on the floor); ``multiple``: the orbit's period in rotor
    periods ``m`` (a fixed point of ``P^m``); ``Xp``: displacement per rotor period
    averaged over the ``m`` (units ``r``, Eq. 16); ``multiplier``: the spectral radius of
    ``D P^m`` by central differences on the components that are not identically 0 (0
    when the orbit forgets its state in a stick); ``flight_fraction``: share of the orbit
    in flight; ``max_hop_height``: its highest ``Y`` (units ``r``);
    ``landing_loss_per_period``: impacts' energy loss per rotor period (units ``(M + 2m) g
    r``); ``landings_per_period``: landings per rotor period; ``sticks``: the orbit has a
    stick phase; ``iterations``: maps evaluated from rest (of one period until the repeat,
    then of ``m``); ``status``: a ``SimulationStatus`` (0 found, -1 no orbit of up to
    ``max_multiple`` periods within the iteration limit); ``message`` says which.
    """

    model: Model
    omega: float
    restitution: float
    status: SimulationStatus
    state: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    multiple: int = 0
    Xp: float = math.nan
    multiplier: float = math.nan
    flight_fraction: float = math.nan
    max_hop_height: float = math.nan
    landing_loss_per_period: float = math.nan
    landings_per_period: float = math.nan
    sticks: bool = False
    iterations: int = 0
    alpha0: float = 0.0
    message: str = ""

    @property
    def period(self) -> float:
        """The rotor period ``tau_p = 2 pi / omega`` (units ``1 / omega0``, Eq. 16)."""
        return 2.0 * math.pi / self.omega

    @property
    def Vp(self) -> float:
        """Mean velocity ``Xp / tau_p`` (units ``r omega0``, Eq. 16)."""
        return self.Xp / self.period

    @property
    def merit_valid(self) -> bool:
        """An orbit was found and its figures may be quoted."""
        return self.status == SimulationStatus.SUCCESS and math.isfinite(self.Xp)

    @property
    def hops(self) -> bool:
        """The orbit leaves the floor (flight fraction above 0)."""
        return self.merit_valid and self.flight_fraction > 0.0


class HoppingPeriodMap:
    """The one-period map of the hopping engine at constant speed: ``(V, Y, W)`` at the
    start of a rotor period to the state one period later (module docstring).

    ``physics``: a Model or Parameters; ``omega`` (units ``omega0``); ``restitution``
    ``e`` in ``[0, 1]``; ``alpha0`` the rotor angle at the section [rad].
    """

    def __init__(self, physics, omega: float, *, restitution: float = 0.0, alpha0: float = 0.0):
        from capsule.rotor import ConstantSpeed
        from capsule.solvers.drive import Drive
        from capsule.solvers.hopping import HoppingOptions, HoppingSolver

        self.model = as_model(physics)
        self.omega, self.restitution, self.alpha0 = float(omega), float(restitution), alpha0
        drive = Drive(self.model, ConstantSpeed(self.omega, float(alpha0)))
        self.engine = HoppingSolver(drive, HoppingOptions(restitution=self.restitution))
        self.period = drive.period

    def run(self, state, periods: int = 1):
        """``periods`` rotor periods from ``state``: the engine's ``(arcs, impacts, X, V, Y,
        W)`` with ``X`` from 0 at the period boundaries."""
        v, y, w = (float(q) for q in state)
        return self.engine.run(0.0, 0.0, v, periods, y, w)

    def __call__(self, state, periods: int = 1) -> tuple[tuple[float, float, float], float]:
        """``(P^periods(state), X after)``: the state and displacement ``periods`` later."""
        _, _, bx, bv, by, bw = self.run(state, periods)
        return (float(bv[-1]), float(by[-1]), float(bw[-1])), float(bx[-1])

    def newton(self, state, multiple: int, iterations: int = 8):
        """Newton's method on ``P^multiple(s) - s`` from ``state`` over the components that
        are not 0 (central-difference Jacobian); ``(state, residual, jacobian)``."""
        s = np.asarray(state, float)
        active = [0] + [i for i in (1, 2) if s[i] != 0.0]
        residual = self._residual(s, multiple)
        for _ in range(iterations):
            if _converged(residual, s):
                break
            jacobian = self._jacobian(s, multiple, active)
            try:
                step = np.linalg.solve(jacobian - np.eye(len(active)), -residual[active])
            except np.linalg.LinAlgError:
                break
            trial = s.copy()
            trial[active] += step
            if trial[1] < 0.0:  # below the floor: not a state of the map
                break
            trial_residual = self._residual(trial, multiple)
            if np.max(np.abs(trial_residual)) >= np.max(np.abs(residual)):
                break
            s, residual = trial, trial_residual
        return s, residual, self.jacobian(s, multiple)

    def jacobian(self, state, multiple: int = 1) -> np.ndarray:
        """``D P^multiple`` at ``state`` by central differences, over ``V`` and the
        components of ``(Y, W)`` that are not 0 (those that are stay 0 near a state on
        the floor: the map acts on ``V`` alone there)."""
        s = np.asarray(state, float)
        return self._jacobian(s, multiple, [0] + [i for i in (1, 2) if s[i] != 0.0])

    def _residual(self, s: np.ndarray, multiple: int) -> np.ndarray:
        after, _ = self(s, multiple)
        return np.asarray(after) - s

    def _jacobian(self, s: np.ndarray, multiple: int, active: list[int]) -> np.ndarray:
        jacobian = np.empty((len(active), len(active)))
        for column, i in enumerate(active):
            h = 1e-6 * (1.0 + abs(s[i]))
            if i == 1:
                h = min(h, 0.5 * s[1])  # keep Y >= 0
            plus, minus = s.copy(), s.copy()
            plus[i] += h
            minus[i] -= h
            forward = np.asarray(self(plus, multiple)[0])[active]
            backward = np.asarray(self(minus, multiple)[0])[active]
            jacobian[:, column] = (forward - backward) / (2.0 * h)
        return jacobian


def _converged(residual: np.ndarray, state: np.ndarray) -> bool:
    return bool(np.all(np.abs(residual) <= HOPPING_TOLERANCE * (1.0 + np.abs(state))))


def hopping_orbit(
    physics,
    omega: float | None = None,
    *,
    restitution: float = 0.0,
    alpha0: float | None = None,
    max_periods: int = HOPPING_PERIOD_LIMIT,
    max_multiple: int = 4,
    multiplier: bool = True,
    start: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> HoppingOrbit:
    """The periodic motion of ``physics`` (a Model or Parameters) at rotor speed ``omega``
    with lift-off allowed: the attractor of the hopping period map reached from rest.

    ``omega`` (units ``omega0``) and ``alpha0`` (rad) default to those of a ``Parameters``;
    ``restitution``: ``e`` in ``[0, 1]`` of the landings. The map is iterated from rest at
    the section (module docstring) until a state repeats after ``m <= max_multiple``
    periods to ``1e-8``; up to ``NEWTON_AFTER`` more maps of ``m`` periods, else Newton's
    method on ``P^m``, finish the fixed point to ``HOPPING_TOLERANCE`` (plain iteration
    goes on where Newton stalls), within ``max_periods`` maps. Below Omegamax the box never leaves the floor and the
    orbit is the planar steady state (``steady_orbit``) with flight fraction 0.
    ``multiplier``: estimate the orbit's multiplier (central differences, up to six more
    maps of ``m`` periods); without, it is NaN. ``start``: the state ``(V, Y, W)`` at the
    section to iterate from (units ``r omega0``, ``r``, ``r omega0``; default rest).
    """
    model = as_model(physics)
    omega = held_value(physics, "omega", omega, "the constant rotor speed")
    alpha0 = float(getattr(physics, "alpha0", 0.0) if alpha0 is None else alpha0)
    check_point(model, omega)
    check_range("restitution", restitution, low=0.0, high=1.0)
    pmap = HoppingPeriodMap(model, omega, restitution=restitution, alpha0=alpha0)
    common = {"model": model, "omega": float(omega), "restitution": float(restitution),
              "alpha0": alpha0}  # fmt: skip
    history = [np.asarray(start, float)]
    if history[0].shape != (3,) or history[0][1] < 0.0:
        raise ParameterError(f"start must be (V, Y, W) with Y >= 0, got {start!r}")
    found = None
    try:
        while len(history) <= max_periods and found is None:
            after, _ = pmap(history[-1])
            history.append(np.asarray(after))
            for m in range(1, min(max_multiple, len(history) - 1) + 1):
                gap = np.abs(history[-1] - history[-1 - m])
                if np.all(gap <= 1e-8 * (1.0 + np.abs(history[-1]))):
                    found = m
                    break
        if found is None:
            return HoppingOrbit(
                **common, status=SimulationStatus.FAILED, iterations=len(history) - 1,
                message=f"no periodic motion of up to {max_multiple} rotor periods within "
                f"{max_periods} periods from rest",
            )  # fmt: skip
        # A strongly contracting map (a stick or a plastic landing forgets the state)
        # converges in a few more periods; Newton's method where it does not.
        state = history[-1]
        for _ in range(NEWTON_AFTER):
            after, _ = pmap(state, found)
            history.append(np.asarray(after))
            residual, state = np.asarray(after) - state, np.asarray(after)
            if _converged(residual, state):
                break
        else:
            state, residual, _ = pmap.newton(state, found)
        while not _converged(residual, state) and len(history) <= max_periods:
            after, _ = pmap(state, found)
            history.append(np.asarray(after))
            residual, state = np.asarray(after) - state, np.asarray(after)
        if not _converged(residual, state):
            return HoppingOrbit(
                **common, status=SimulationStatus.FAILED, iterations=len(history) - 1,
                message=f"the hopping period map's fixed point not resolved to "
                f"{HOPPING_TOLERANCE:g} within {max_periods} periods",
            )  # fmt: skip
        jacobian = pmap.jacobian(state, found) if multiplier else None
        return _hopping_figures(pmap, state, found, jacobian, len(history) - 1, common)
    except EngineFailure as failure:  # e.g. a chattering sequence of bounces
        return HoppingOrbit(
            **common, status=SimulationStatus.FAILED, iterations=len(history) - 1,
            message=f"hopping solver failed: {failure}",
        )  # fmt: skip


def _hopping_figures(pmap, state, multiple, jacobian, iterations, common) -> HoppingOrbit:
    """The orbit's figures over its ``multiple`` rotor periods from the fixed ``state``."""
    from capsule.solvers.drive import STICK
    from capsule.solvers.hopping import FLIGHT

    arcs, impacts, bx, *_ = pmap.run(state, multiple)
    span = multiple * pmap.period
    flight = sum(arc.stop - arc.start for arc in arcs if arc.mode == FLIGHT)
    sticks = any(arc.mode == STICK and arc.stop > arc.start for arc in arcs)
    height = max(float(state[1]), pmap.engine.max_height(arcs, 0.0, span))
    radius = math.nan if jacobian is None else float(np.max(np.abs(np.linalg.eigvals(jacobian))))
    return HoppingOrbit(
        **common,
        status=SimulationStatus.SUCCESS,
        state=tuple(float(q) for q in state),
        multiple=int(multiple),
        Xp=float(bx[-1] - bx[0]) / multiple,
        multiplier=radius,
        flight_fraction=float(flight / span),
        max_hop_height=height,
        landing_loss_per_period=float(sum(h.loss for h in impacts)) / multiple,
        landings_per_period=len(impacts) / multiple,
        sticks=bool(sticks),
        iterations=int(iterations),
        message="success" if multiple == 1 else f"success: a motion of {multiple} rotor periods",
    )


def stability_map(
    physics, omega: np.ndarray, other: np.ndarray, other_name: str, *,
    allow_lift_off: bool = False, restitution: float = 0.0,
) -> dict[str, np.ndarray]:  # fmt: skip
    """Floquet multiplier and mode count of the steady state (from rest) on a grid.

    ``physics``: a Model or Parameters; ``other_name`` (``beta`` or a law parameter)
    takes the values ``other``. Returns arrays of shape ``(len(other), len(omega))``:
    ``multiplier`` (NaN at lift-off), ``Vp``, ``sticks`` (1 if the orbit has a stick
    phase).

    With ``allow_lift_off`` the map goes on past ``min N = 0`` (Eq. 12) with the periodic
    hopping motion (``hopping_orbit``, restitution ``e = restitution``) and adds ``Xp``
    (units ``r``; per rotor period), ``flight_fraction``, ``max_hop_height`` (units ``r``)
    and ``hopping`` (1 where the box flies); the points below are the planar ones,
    unchanged, with flight 0. NaN where no periodic motion was found.
    """
    model = as_model(physics)
    shape = (len(other), len(omega))
    mult, vp, sticks = np.full(shape, np.nan), np.full(shape, np.nan), np.zeros(shape)
    xp, flight, height = np.full(shape, np.nan), np.full(shape, np.nan), np.full(shape, np.nan)
    hops = np.zeros(shape)
    if allow_lift_off:
        check_range("restitution", restitution, low=0.0, high=1.0)
    for i, x in enumerate(other):
        here = model_at(model, other_name, float(x))
        for j, w in enumerate(omega):
            if allow_lift_off and min_normal_reaction(float(w), here.beta) < -LIFT_OFF_TOLERANCE:
                hop = hopping_orbit(here, float(w), restitution=restitution)
                if hop.merit_valid:
                    mult[i, j], vp[i, j], xp[i, j] = hop.multiplier, hop.Vp, hop.Xp
                    flight[i, j], height[i, j] = hop.flight_fraction, hop.max_hop_height
                    sticks[i, j], hops[i, j] = float(hop.sticks), float(hop.hops)
                continue
            orbit = steady_orbit(here, float(w))
            if orbit.merit_valid:
                mult[i, j], vp[i, j] = orbit.multiplier, orbit.Vp
                sticks[i, j] = 1.0 if "0" in orbit.modes else 0.0
                xp[i, j], flight[i, j], height[i, j] = orbit.Xp, 0.0, 0.0
    out = {"multiplier": mult, "Vp": vp, "sticks": sticks}
    if allow_lift_off:
        out.update(Xp=xp, flight_fraction=flight, max_hop_height=height, hopping=hops)
    return out


@dataclass(frozen=True)
class Motion:
    """An attracting steady state and the share of initial conditions that reach it."""

    Xp: float
    Vp: float
    multiplier: float
    modes: str
    share: float
    from_rest: bool


def coexisting_motions(
    physics, omega: float | None = None, *, velocities: int = 9, phases: int = 4,
    velocity_span: float = 1.0, tolerance: float = 1e-8, allow_lift_off: bool = False,
    restitution: float = 0.0,
) -> list[Motion]:  # fmt: skip
    """Attracting steady states of ``physics`` (a Model or Parameters) at speed ``omega``.

    ``omega`` (units ``omega0``) defaults to that of ``physics`` when it is a
    ``Parameters``; a ``Model`` needs it. ``Motion``: ``Xp`` [r], ``Vp`` [r omega0], the
    Floquet multiplier, the mode sequence and the share of starts reaching it.

    Starts: rest, and ``V0`` evenly in ``[-velocity_span, velocity_span]`` at phases
    ``2 pi k / phases`` (``velocities x phases`` of them); each start iterates its own
    period map to the attractor; two attractors are the same motion when their ``Xp``
    agree to ``tolerance``. Empty at lift-off, unless ``allow_lift_off``: then the
    attractors of the hopping period map (``hopping_orbit``, restitution ``restitution``)
    from the same starts on the floor, ``modes`` ``hopping`` (``hopping/m`` for a motion
    of ``m`` rotor periods, ``Xp`` its mean per period); starts that settle on no motion
    of up to four periods are not counted.
    """
    model = check_model(as_model(physics))
    omega = held_value(physics, "omega", omega, "the constant rotor speed")
    period = 2.0 * math.pi / omega
    starts = [(0.0, 0.0, True)] + [
        (k * period / phases, float(v), False)
        for k in range(phases)
        for v in np.linspace(-velocity_span, velocity_span, velocities)
    ]
    if min_normal_reaction(omega, model.beta) < 0.0:
        if not allow_lift_off:
            return []
        check_range("restitution", restitution, low=0.0, high=1.0)
        return _hopping_motions(model, omega, restitution, starts, tolerance)
    found: list[list] = []  # [Xp, multiplier, modes, count, from_rest]
    for tau0, v0, rest in starts:
        pmap = PeriodMap(model, omega, tau0=tau0)
        v = pmap.attractor(v0)
        if v is None:
            continue
        orbit = pmap.orbit(v)
        for entry in found:
            if abs(entry[0] - orbit.Xp) <= tolerance:
                entry[3] += 1
                entry[4] = entry[4] or rest
                break
        else:
            found.append([orbit.Xp, orbit.multiplier, orbit.modes, 1, rest])
    total = sum(e[3] for e in found)
    return [Motion(e[0], e[0] / period, e[1], e[2], e[3] / total, e[4]) for e in found]


def _hopping_motions(model, omega, restitution, starts, tolerance) -> list[Motion]:
    """``coexisting_motions`` past lift-off: the hopping attractors from ``starts``."""
    period = 2.0 * math.pi / omega
    found: list[list] = []  # [Xp, multiplier, modes, count, from_rest]
    for tau0, v0, rest in starts:
        orbit = hopping_orbit(
            model, omega, restitution=restitution, alpha0=omega * tau0, start=(v0, 0.0, 0.0)
        )
        if not orbit.merit_valid:
            continue
        modes = "hopping" if orbit.multiple == 1 else f"hopping/{orbit.multiple}"
        for entry in found:
            if abs(entry[0] - orbit.Xp) <= tolerance and entry[2] == modes:
                entry[3] += 1
                entry[4] = entry[4] or rest
                break
        else:
            found.append([orbit.Xp, orbit.multiplier, modes, 1, rest])
    total = sum(e[3] for e in found)
    return [Motion(e[0], e[0] / period, e[1], e[2], e[3] / total, e[4]) for e in found]


def coexistence_map(
    physics, omega: np.ndarray, other: np.ndarray, other_name: str, *,
    velocities: int = 5, phases: int = 2,
) -> np.ndarray:  # fmt: skip
    """Number of coexisting attracting steady states on a grid ``(len(other), len(omega))``."""
    model = as_model(physics)
    count = np.zeros((len(other), len(omega)), dtype=int)
    for i, x in enumerate(other):
        here = model_at(model, other_name, float(x))
        for j, w in enumerate(omega):
            count[i, j] = len(
                coexisting_motions(here, float(w), velocities=velocities, phases=phases)
            )
    return count


def with_floquet_multiplier(dataset):
    """A sweep dataset (``capsule sweep``) with the steady state's ``floquet_multiplier`` added.

    Computed at every grid point with the compiled exact period map (constant speed,
    the steady state reached from rest), whatever solver made the sweep; NaN at
    lift-off. The dataset's friction law and the dimensions present among ``omega``,
    ``beta`` and the law's parameters are used; the other law parameters are read from
    the attributes, the rest from the basic dataset (Eq. 8).
    """
    import xarray as xr

    from capsule.model import friction_law
    from capsule.parameters import BASIC_DATASET

    law = friction_law(str(dataset.attrs.get("friction", "coulomb")))
    names = ("omega", "beta", *law.parameter_names)
    dims = [d for d in dataset.sizes if d in names]
    axes = [np.asarray(dataset[d].values, dtype=float) for d in dims]
    given = {n: float(dataset.attrs[n]) for n in law.parameter_names if n in dataset.attrs}
    base = Model.create(law, beta=BASIC_DATASET.beta, **given)
    values = np.full(tuple(len(a) for a in axes), np.nan)
    for index in np.ndindex(values.shape):
        model, omega = base, BASIC_DATASET.omega
        for d, a, i in zip(dims, axes, index, strict=True):
            if d == "omega":
                omega = float(a[i])
            else:
                model = model_at(model, d, float(a[i]))
        orbit = steady_orbit(model, omega)
        if orbit.merit_valid:
            values[index] = orbit.multiplier
    out = dataset.copy()
    out["floquet_multiplier"] = xr.DataArray(
        values,
        dims=dims,
        attrs={
            "long_name": "Floquet multiplier of the steady state's period map",
            "units": "1",
            "description": "P'(V*) of V(0) -> V(tau_p); 0 when the orbit sticks, NaN at lift-off",
        },
    )
    return out
