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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from capsule.continuation import _Family, _locate_boundary, continue_steady_state
from capsule.model import Model, as_model, check_model, model_at
from capsule.results import NotebookDisplay, Summary, figure_and_axes, finish_figure
from capsule.steady_state import PeriodMap, held_value, min_normal_reaction, steady_orbit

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
        """Every curve in the ``(omega, other)`` plane, lift-off dashed.

        ``ax``: an Axes to draw into (its title is kept; default a new Figure). Returns
        the Figure; writes ``path`` only when given.
        """
        fig, (axis,) = figure_and_axes(ax, 1, height=3.5)
        for i, curve in enumerate(self):
            style = "--" if curve.kind == "lift_off" else "-"
            label = curve.kind if curve.kind == "lift_off" else (
                f"{curve.modes_before} -> {curve.modes_after}"
            )  # fmt: skip
            color = "k" if curve.kind == "lift_off" else f"C{i % 10}"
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
) -> Atlas:
    """Mode-boundary curves of the steady state over ``plane`` (``omega,beta`` or ``omega,mu``).

    ``physics``: a Model or Parameters (its model); the plane's second parameter varies,
    the model gives the others.

    Seeds: the boundaries on ``seeds`` branches in ``omega`` and ``seeds`` branches in the
    other parameter; each seed not already on a curve is continued both ways with steps
    of ``1 / samples`` of the box (scaled coordinates). ``modes_before`` is the side of
    smaller ``omega`` (of the smaller other parameter for a seed found along it).
    Returns an ``Atlas`` (a list of the curves, lift-off last).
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
    lift = BoundaryCurve("lift_off", "", "lift_off", other)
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
    match = {"motion_starts": "omega1", "lift_off": "omega_max"}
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


def stability_map(
    physics, omega: np.ndarray, other: np.ndarray, other_name: str
) -> dict[str, np.ndarray]:
    """Floquet multiplier and mode count of the steady state (from rest) on a grid.

    ``physics``: a Model or Parameters; ``other_name`` (``beta`` or a law parameter)
    takes the values ``other``. Returns arrays of shape ``(len(other), len(omega))``:
    ``multiplier`` (NaN at lift-off), ``Vp``, ``sticks`` (1 if the orbit has a stick
    phase).
    """
    model = as_model(physics)
    shape = (len(other), len(omega))
    mult, vp, sticks = np.full(shape, np.nan), np.full(shape, np.nan), np.zeros(shape)
    for i, x in enumerate(other):
        here = model_at(model, other_name, float(x))
        for j, w in enumerate(omega):
            orbit = steady_orbit(here, float(w))
            if orbit.merit_valid:
                mult[i, j], vp[i, j] = orbit.multiplier, orbit.Vp
                sticks[i, j] = 1.0 if "0" in orbit.modes else 0.0
    return {"multiplier": mult, "Vp": vp, "sticks": sticks}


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
    velocity_span: float = 1.0, tolerance: float = 1e-8,
) -> list[Motion]:  # fmt: skip
    """Attracting steady states of ``physics`` (a Model or Parameters) at speed ``omega``.

    ``omega`` (units ``omega0``) defaults to that of ``physics`` when it is a
    ``Parameters``; a ``Model`` needs it. ``Motion``: ``Xp`` [r], ``Vp`` [r omega0], the
    Floquet multiplier, the mode sequence and the share of starts reaching it.

    Starts: rest, and ``V0`` evenly in ``[-velocity_span, velocity_span]`` at phases
    ``2 pi k / phases`` (``velocities x phases`` of them); each start iterates its own
    period map to the attractor; two attractors are the same motion when their ``Xp``
    agree to ``tolerance``. Empty at lift-off.
    """
    model = check_model(as_model(physics))
    omega = held_value(physics, "omega", omega, "the constant rotor speed")
    if min_normal_reaction(omega, model.beta) < 0.0:
        return []
    period = 2.0 * math.pi / omega
    found: list[list] = []  # [Xp, multiplier, modes, count, from_rest]
    starts = [(0.0, 0.0, True)] + [
        (k * period / phases, float(v), False)
        for k in range(phases)
        for v in np.linspace(-velocity_span, velocity_span, velocities)
    ]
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
