"""Numerical continuation of the periodic steady state in one parameter (constant speed).

A branch is the curve ``F(V, p) = P(V; p) - V = 0`` of fixed points of the period map
(``capsule.steady_state``) in the plane of the parameter ``p`` (``omega``, ``beta`` or
a parameter of the friction law, such as ``mu`` or ``delta``; the others fixed) and the velocity ``V*`` at phase 0.
It is followed by pseudo-arclength continuation: a secant predictor of length ``ds``
and a Newton corrector on ``(F, t . (z - z_pred))`` with ``F_V = P' - 1`` from the exact
multiplier and ``F_p`` a central difference; ``ds`` grows after easy corrections and
shrinks after hard or failed ones. Folds (Stribeck friction) are passed, marked where
the parameter turns back, and located by Newton on ``F = 0, P' = 1``.

Mode boundaries: between two branch points with different mode sequences the parameter
where the sequence changes is found by a bracketing root finder (regula falsi with
bisection steps) on the signed grazing margin (``steady_state.grazing_margin``: ``+``
the margin on the side of the first sequence, ``-`` on the other side), to
``BOUNDARY_TOLERANCE`` in the parameter. Lift-off (``min N = 0``, Eq. 12) ends a branch
in ``omega`` or ``beta``; it is located by Brent's method on ``N(pi/4)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from capsule.model import Model, as_model, check_model, model_at
from capsule.parameters import ParameterError, check_range
from capsule.progress import advance
from capsule.results import (
    NotebookDisplay,
    SimulationStatus,
    Summary,
    figure_and_axes,
    finish_figure,
    number,
)
from capsule.solvers.drive import LIFT_OFF_TOLERANCE
from capsule.steady_state import Orbit, PeriodMap, held_value, min_normal_reaction, steady_orbit

BOUNDARY_TOLERANCE = 1e-11
"""Bracket width (in the parameter) at which a mode boundary counts as located."""
CORRECTOR_ITERATIONS = 8
RESIDUAL_TOLERANCE = 1e-12
MAX_POINTS = 20_000
"""Default cap on the points of one branch (``max_points=``, ``capsule continue
--max-points``): a branch cut there has not reached its end and is reported as failed."""
MAX_POINTS_LIMIT = 1_000_000
"""Largest ``max_points`` accepted (a branch point costs a few period maps)."""
PARAMETER_UNITS = {"omega": "omega0", "beta": "1", "mu": "1", "mu_static": "1", "delta": "r omega0"}
"""Units of the continued parameters (Eq. 6; ``delta`` scales a velocity, Eq. 15)."""


@dataclass(repr=False)
class Branch(NotebookDisplay):
    """A continued branch: arrays along it, the boundaries on it, why it ended.

    Status as a simulation's (``capsule.results.SimulationStatus``): ``status`` is -1
    when the continuation failed (the step fell below its minimum, or the branch was cut
    at ``max_points`` before its end), 1 when the branch ends at lift-off (the planar
    model ends there, Eq. 12), else 0 (the branch was traced to ``stop``, or back past
    ``start`` after a fold); ``success`` is ``status >= 0``;
    ``message`` says why the branch ended (``end``); ``merit_valid``: the branch was
    traced and every point has a finite ``Xp``.

    Along the branch: ``values`` of ``param``, ``velocity`` (``V*`` at phase 0, units
    ``r omega0``), ``Xp`` (units ``r``), ``Vp`` (``r omega0``), ``multiplier`` (the
    Floquet multiplier ``P'(V*)``, 1) and ``modes``; ``boundaries`` as
    ``continue_steady_state`` describes. For scripts: ``to_xarray()``, ``plot(ax=None)``,
    ``summary()``.
    """

    param: str
    fixed: dict[str, float]
    friction: str
    values: list[float] = field(default_factory=list)
    velocity: list[float] = field(default_factory=list)
    Xp: list[float] = field(default_factory=list)
    Vp: list[float] = field(default_factory=list)
    multiplier: list[float] = field(default_factory=list)
    modes: list[str] = field(default_factory=list)
    boundaries: list[dict] = field(default_factory=list)
    end: str = ""
    steps_rejected: int = 0
    status: SimulationStatus = SimulationStatus.SUCCESS

    _display_name = "Branch"

    def __post_init__(self) -> None:
        self.status = SimulationStatus(self.status)

    @property
    def success(self) -> bool:
        """The continuation finished (``status >= 0``): ending at lift-off is a finding."""
        return self.status >= 0

    @property
    def message(self) -> str:
        """Why the branch ended (``end``)."""
        return self.end

    @property
    def merit_valid(self) -> bool:
        """The branch was traced and every point's ``Xp`` is a number of the model."""
        finite = len(self.Xp) > 0 and all(math.isfinite(x) for x in self.Xp)
        return self.success and finite

    @property
    def stable(self) -> list[bool]:
        """Per point: the Floquet multiplier is below 1 (the orbit attracts)."""
        return [bool(m < 1.0) for m in self.multiplier]

    def to_xarray(self):
        """The branch as an ``xarray.Dataset``: dimensions ``point`` and ``boundary``.

        Variables ``V_star`` [r omega0], ``Xp`` [r], ``Vp`` [r omega0],
        ``floquet_multiplier`` [1], ``stable``, ``modes`` along ``point`` (coordinate
        ``param``); ``boundary_value``, ``boundary_kind``, ``modes_before``,
        ``modes_after`` along ``boundary``; the fixed parameters, status and provenance
        as attributes. ``write_branch`` writes this Dataset.
        """
        import xarray as xr

        from capsule.provenance import netcdf_attributes

        bounds = self.boundaries

        def along(name, values, dtype, long_name, units):
            data = np.asarray(values, dtype=dtype)
            return (name, data, {"long_name": long_name, "units": units})

        point, boundary = "point", "boundary"
        return xr.Dataset(
            {
                "V_star": along(point, self.velocity, float, "V at phase 0 on the orbit", "r omega0"),
                "Xp": along(point, self.Xp, float, "displacement per period (Eq. 16)", "r"),
                "Vp": along(point, self.Vp, float, "mean velocity Xp / tau_p", "r omega0"),
                "floquet_multiplier": along(
                    point, self.multiplier, float, "Floquet multiplier P'(V*)", "1"
                ),
                "stable": along(point, self.stable, bool, "multiplier below 1", "1"),
                "modes": along(point, self.modes, str, "cyclic mode sequence (+ 0 -)", "1"),
                "boundary_value": along(
                    boundary, [b["value"] for b in bounds], float,
                    f"{self.param} where the mode sequence changes", PARAMETER_UNITS.get(self.param, "1"),
                ),
                "boundary_kind": along(boundary, [b["kind"] for b in bounds], str, "kind", "1"),
                "modes_before": along(
                    boundary, [b["modes_before"] for b in bounds], str,
                    f"mode sequence at the smaller {self.param}", "1",
                ),
                "modes_after": along(
                    boundary, [b["modes_after"] for b in bounds], str,
                    f"mode sequence at the larger {self.param}", "1",
                ),
            },
            coords={
                self.param: (
                    point, np.asarray(self.values, dtype=float),
                    {"long_name": f"continued parameter {self.param}",
                     "units": PARAMETER_UNITS.get(self.param, "1")},
                )
            },
            attrs={
                **netcdf_attributes(),
                "content": "periodic steady state continued in one parameter (exact stick-slip)",
                "param": self.param,
                "friction": self.friction,
                "end": self.end,
                "success": int(self.success),
                "status": int(self.status),
                "status_name": str(self.status),
                "message": self.message,
                "merit_valid": int(self.merit_valid),
                **{name: float(value) for name, value in self.fixed.items() if value is not None},
            },
        )  # fmt: skip

    def plot(self, y: str = "Xp", *, ax=None, path=None):
        """``y`` (``Xp``, ``Vp``, ``V_star`` or ``floquet_multiplier``) along the branch.

        Stable points solid, unstable dashed, the mode boundaries as dotted vertical
        lines. ``ax``: an Axes to draw into (its title is kept; default a new Figure).
        Returns the Figure; writes ``path`` only when given.
        """
        columns = {"Xp": self.Xp, "Vp": self.Vp, "V_star": self.velocity,
                   "floquet_multiplier": self.multiplier}  # fmt: skip
        if y not in columns:
            raise ParameterError(f"y must be one of {', '.join(columns)}, got {y!r}")
        fig, (axis,) = figure_and_axes(ax, 1)
        x = np.asarray(self.values, float)
        values = np.asarray(columns[y], float)
        stable = np.asarray(self.stable, bool)
        axis.plot(x, np.where(stable, values, np.nan), "-", color="C0", label="stable")
        if not stable.all():
            axis.plot(x, np.where(~stable, values, np.nan), "--", color="C3", label="unstable")
        for b in self.boundaries:
            axis.axvline(b["value"], color="0.5", lw=0.6, ls=":")
        axis.set_xlabel(self.param)
        axis.set_ylabel(y)
        axis.grid(alpha=0.3)
        return finish_figure(fig, path)

    def summary(self) -> Summary:
        """``as_dict()`` as a ``Summary`` (a dict that prints as a short text)."""
        data = self.as_dict()
        finite = [x for x in self.Xp if math.isfinite(x)]
        data["Xp_min"] = min(finite, default=math.nan)
        data["Xp_max"] = max(finite, default=math.nan)
        data["boundary_values"] = [b["value"] for b in self.boundaries]
        data["boundary_kinds"] = [b["kind"] for b in self.boundaries]
        return Summary(
            data,
            title=f"branch in {self.param} ({self.friction}): {self.message}",
            headline=("points", "Xp_min", "Xp_max", "boundary_kinds", "boundary_values"),
        )

    def _summary_items(self) -> list[tuple[str, str]]:
        lo, hi = (min(self.values), max(self.values)) if self.values else (math.nan, math.nan)
        return [
            ("status", str(self.status)),
            ("param", self.param),
            ("from", number(lo)),
            ("to", number(hi)),
            ("points", str(len(self))),
            ("boundaries", str(len(self.boundaries))),
            ("friction", self.friction),
            *((k, number(v)) for k, v in self.fixed.items() if v is not None),
            ("message", self.message),
        ]

    def add(self, value: float, orbit: Orbit) -> None:
        """Append the orbit at ``param = value``."""
        self.values.append(float(value))
        self.velocity.append(orbit.velocity)
        self.Xp.append(orbit.Xp)
        self.Vp.append(orbit.Vp)
        self.multiplier.append(orbit.multiplier)
        self.modes.append(orbit.modes)

    def __len__(self) -> int:
        return len(self.values)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready: status, the fixed parameters, the boundaries and the branch's arrays."""
        stable = self.stable
        return {
            "success": self.success,
            "status": int(self.status),
            "status_name": str(self.status),
            "message": self.message,
            "merit_valid": self.merit_valid,
            "param": self.param,
            "fixed": self.fixed,
            "friction": self.friction,
            "points": len(self),
            "end": self.end,
            "boundaries": self.boundaries,
            "branch": {
                self.param: self.values,
                "V_star": self.velocity,
                "Xp": self.Xp,
                "Vp": self.Vp,
                "floquet_multiplier": self.multiplier,
                "stable": stable,
                "modes": self.modes,
            },
        }


class _Family:
    """Period maps of ``model`` along ``param`` (``omega``, ``beta`` or a law parameter).

    ``omega`` is the fixed rotor speed when ``param`` is not ``"omega"``.
    """

    def __init__(self, model: Model, param: str, omega: float | None = None) -> None:
        self.model, self.param, self.omega = model, param, omega

    def point(self, p: float) -> tuple[Model, float]:
        """``(model, omega)`` at parameter value ``p`` (not validated)."""
        if self.param == "omega":
            return self.model, float(p)
        return model_at(self.model, self.param, p), self.omega

    def pmap(self, p: float) -> PeriodMap:
        return PeriodMap(*self.point(p))

    def valid(self, p: float) -> bool:
        model, omega = self.point(p)
        if not omega > 0.0 or not model.kinetic_bound(1.0) > 0.0:
            return False
        try:
            check_model(model)
        except ParameterError:
            return False
        return min_normal_reaction(omega, model.beta) >= -LIFT_OFF_TOLERANCE

    def residual(self, v: float, p: float) -> tuple[float, float]:
        v1, _, d = self.pmap(p)(v)
        return v1 - v, d - 1.0

    def residual_dp(self, v: float, p: float) -> float:
        h = 1e-7 * max(1.0, abs(p))
        return (self.residual(v, p + h)[0] - self.residual(v, p - h)[0]) / (2.0 * h)

    def orbit_at(self, p: float, v: float) -> Orbit:
        return self.pmap(p).orbit(v)

    def orbit(self, p: float, guess: float) -> Orbit | None:
        pmap = self.pmap(p)
        v = pmap.newton(guess)
        if v is None:
            v = pmap.attractor(guess)
        return None if v is None else pmap.orbit(v)

    def lift_off_value(self) -> float | None:
        """The parameter value where ``min N = 0`` (Omegamax or betamax; Eq. 12)."""
        if self.param not in ("omega", "beta"):
            return None
        from scipy.optimize import brentq

        def n_min(p):
            model, omega = self.point(p)
            return min_normal_reaction(omega, model.beta)

        lo, hi = 1e-6, 1.0
        while n_min(hi) > 0.0:
            hi *= 2.0
            if hi > 1e6:
                return None
        return brentq(n_min, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)


def continuation_parameters(model: Model) -> tuple[str, ...]:
    """What a branch of ``model`` can be continued in: ``omega``, ``beta``, its law's parameters."""
    return ("omega", "beta", *model.law.parameter_names)


def continue_steady_state(
    physics,
    param: str,
    start: float,
    stop: float,
    *,
    omega: float | None = None,
    max_step: float | None = None,
    min_step: float | None = None,
    max_points: int = MAX_POINTS,
) -> Branch:
    """Follow the steady state of ``physics`` from ``param = start`` to ``stop`` (or lift-off).

    ``physics``: a Model or Parameters (its model); ``param``: ``"omega"``, ``"beta"``
    or a parameter of the model's friction law (``mu``, ``delta``, ...), the others
    staying at the model's values; ``omega``: the fixed rotor speed (dimensionless,
    Eq. 6) unless ``param`` is ``"omega"``: by default that of ``physics`` when it is a
    ``Parameters``, required for a ``Model``; given, it overrides the Parameters'.

    ``max_step`` (default ``|stop - start| / 100``) bounds the arclength step in the
    ``(p, V*)`` plane; ``min_step`` (default ``1e-9 |stop - start|``) is where the
    continuation gives up; ``max_points`` (2 to ``MAX_POINTS_LIMIT``) caps the points of
    the branch: a branch cut there is a failure (status -1) whose message names the cap.
    The starting orbit is the one reached from rest.

    ``Branch.boundaries``: dicts with ``param``, ``value``, ``kind``, ``modes_before``
    (the mode sequence on the side of the smaller parameter value), ``modes_after``,
    in the order the branch meets them. A frictionless model (``mu = 0``) is excluded:
    without friction every velocity is periodic and no steady state is isolated.
    """
    model = check_model(as_model(physics))
    allowed = continuation_parameters(model)
    if param not in allowed:
        raise ParameterError(
            f"param must be one of {', '.join(allowed)} for friction={model.law.name!r}, "
            f"got {param!r}"
        )
    if param == "omega":
        if omega is not None:
            raise ParameterError("omega is the continued parameter: give --from/--to only")
    else:
        omega = held_value(physics, "omega", omega, f"the fixed rotor speed to continue in {param}")
        omega = check_range("omega", omega, low=0.0, low_inclusive=False)
    if (
        isinstance(max_points, bool)
        or not isinstance(max_points, int | np.integer)
        or not 2 <= max_points <= MAX_POINTS_LIMIT
    ):
        raise ParameterError(
            f"max_points must be an integer from 2 to {MAX_POINTS_LIMIT}, got {max_points!r}"
        )
    max_points = int(max_points)
    family = _Family(model, param, omega)
    start = _check_end(family, param, start)
    stop = _check_end(family, param, stop)
    if start == stop:
        raise ParameterError(f"start and stop (--from, --to) must differ, both are {start}")
    span = abs(stop - start)
    max_step = span / 100.0 if max_step is None else check_range("max_step", max_step, low=0.0)
    min_step = 1e-9 * span if min_step is None else min_step
    fixed = {"beta": model.beta, "omega": omega, **model.friction_parameters}
    branch = Branch(param, {k: v for k, v in fixed.items() if k != param}, model.law.name)
    first = steady_orbit(*family.point(start))
    if first.status == SimulationStatus.LIFT_OFF:
        raise ParameterError(
            f"{param} = {start}: the box lifts off (min N < 0, Eq. 12); start the branch "
            "inside the planar regime"
        )
    if not first.merit_valid:
        raise ParameterError(f"{param} = {start}: no steady state found to start the branch")
    return _follow(family, branch, start, stop, first, max_step, min_step, max_points)


def _check_end(family: _Family, param: str, value: float) -> float:
    """An end of the branch, validated as the model there (``ParameterError`` naming it)."""
    value = check_range(param, value)
    if param == "omega":
        return check_range("omega", value, low=0.0, low_inclusive=False)
    check_model(family.point(value)[0])
    if not family.point(value)[0].kinetic_bound(1.0) > 0.0:
        raise ParameterError(
            f"{param} = {value:g} leaves no friction: a steady state needs friction "
            "(without it every velocity is periodic)"
        )
    return value


def _follow(family, branch, start, stop, first, max_step, min_step, max_points) -> Branch:
    """Pseudo-arclength from ``first`` (at ``start``) towards ``stop``, then the boundaries.

    ``family`` supplies ``valid(p)``, ``residual(V, p) -> (P(V) - V, P'(V) - 1)``,
    ``residual_dp``, ``orbit(p, guess)``, ``orbit_at(p, V)``, ``lift_off_value()`` and
    ``param``. The branch ends where the predictor leaves ``[start, stop]`` (at ``stop``,
    or back past ``start`` after a fold), at lift-off, or when the step falls below
    ``min_step``.
    """
    param = family.param
    direction = 1.0 if stop > start else -1.0
    branch.add(start, first)
    lift = family.lift_off_value()
    p, v = float(start), first.velocity
    f_v = first.multiplier - 1.0
    f_p = family.residual_dp(v, p)
    tangent = np.array([1.0, -f_p / f_v if f_v != 0.0 else 0.0]) * direction
    tangent /= np.linalg.norm(tangent)
    ds = max_step
    end_value = stop
    end_reason = f"reached {param} = {stop:g}"
    if lift is not None and (lift - start) * direction > 0.0 and (stop - lift) * direction >= 0.0:
        end_value, end_reason = lift, f"lift-off at {param} = {lift:.12g} (min N = 0, Eq. 12)"
    while len(branch) < max_points:
        advance("{} points, {} = {:.6g}", len(branch), param, p)
        z_pred = np.array([p, v]) + ds * tangent
        edge = None
        if (z_pred[0] - end_value) * direction >= 0.0 and tangent[0] * direction > 0.0:
            edge = (end_value, end_reason)
        elif (z_pred[0] - start) * direction <= 0.0 and tangent[0] * direction < 0.0:
            edge = (start, f"turned back past {param} = {start:g} after a fold")
        if edge is not None:
            last = family.orbit(edge[0], v + (edge[0] - p) * tangent[1] / tangent[0])
            if last is not None:
                branch.add(edge[0], last)
            branch.end = edge[1]
            break
        corrected = _correct(family, z_pred, tangent)
        if corrected is None or not family.valid(corrected[0][0]):
            branch.steps_rejected += 1
            ds *= 0.5
            if ds < min_step:
                branch.end = (
                    f"continuation failed near {param} = {p:.12g} (step below {min_step:g})"
                )
                branch.status = SimulationStatus.FAILED
                break
            continue
        z, iterations = corrected
        orbit = family.orbit_at(z[0], z[1])
        secant = z - np.array([p, v])
        tangent = secant / np.linalg.norm(secant)
        p, v = float(z[0]), float(z[1])
        branch.add(p, orbit)
        if iterations <= 2:
            ds = min(max_step, 1.5 * ds)
        elif iterations >= 5:
            ds *= 0.6
    else:
        branch.end = (
            f"stopped after {max_points} points at {param} = {p:.6g}, before reaching "
            f"{param} = {stop:g}: the limit max_points = {max_points} (raise it, or take "
            "larger steps)"
        )
        branch.status = SimulationStatus.FAILED
    if branch.end.startswith("lift-off"):
        branch.status = SimulationStatus.LIFT_OFF
        branch.boundaries.append(
            {"param": param, "value": end_value, "kind": "lift_off",
             "modes_before": branch.modes[-1], "modes_after": "lift_off"}
        )  # fmt: skip
    branch.boundaries = sorted(
        _locate_all(family, branch) + branch.boundaries, key=lambda b: b["value"] * direction
    )
    return branch


def _correct(family: _Family, z_pred: np.ndarray, tangent: np.ndarray):
    """Newton on ``(F(V, p), t . (z - z_pred)) = 0``; ``(z, iterations)`` or None."""
    z = z_pred.copy()
    for iteration in range(1, CORRECTOR_ITERATIONS + 1):
        if not family.valid(z[0]):
            return None
        f, f_v = family.residual(z[1], z[0])
        if not math.isfinite(f):
            return None
        if abs(f) <= RESIDUAL_TOLERANCE * max(1.0, abs(z[1])) and iteration > 1:
            return z, iteration
        f_p = family.residual_dp(z[1], z[0])
        jac = np.array([[f_p, f_v], [tangent[0], tangent[1]]])
        g = np.array([f, tangent @ (z - z_pred)])
        try:
            dz = np.linalg.solve(jac, -g)
        except np.linalg.LinAlgError:
            return None
        z = z + dz
        if np.linalg.norm(dz) <= 1e-14 * max(1.0, np.linalg.norm(z)):
            f, _ = family.residual(z[1], z[0])
            if abs(f) <= 1e3 * RESIDUAL_TOLERANCE * max(1.0, abs(z[1])):
                return z, iteration
    return None


def boundary_kind(before: str, after: str) -> str:
    """Name of the change of the cyclic mode sequence ``before -> after`` (parameter rising)."""
    if after == "lift_off" or before == "lift_off":
        return "lift_off"
    if before == "0" and after != "0":
        return "motion_starts"
    if after == "0" and before != "0":
        return "motion_stops"
    for letter, name in (("-", "backward"), ("0", "stick"), ("+", "forward")):
        a, b = before.count(letter), after.count(letter)
        if b > a:
            return f"{name}_appears"
        if b < a:
            return f"{name}_vanishes"
    return "mode_change"


def _locate_all(family: _Family, branch: Branch) -> list[dict]:
    found: list[dict] = []
    for i in range(len(branch) - 1):
        p_a, p_b = branch.values[i], branch.values[i + 1]
        # A fold: the parameter turns back between the secants of points i-1, i, i+1.
        if 0 < i and (p_b - p_a) * (p_a - branch.values[i - 1]) < 0.0:
            fold = _locate_fold(family, branch.velocity[i], p_a)
            if fold is not None:
                found.append(
                    {"param": family.param, "value": fold[1], "kind": "fold",
                     "modes_before": branch.modes[i], "modes_after": branch.modes[i],
                     "V_star": fold[0]}
                )  # fmt: skip
        if branch.modes[i] == branch.modes[i + 1]:
            continue
        v_a, v_b = branch.velocity[i], branch.velocity[i + 1]
        a = (p_a, v_a, branch.modes[i], family.orbit_at(p_a, v_a).margin)
        b = (p_b, v_b, branch.modes[i + 1], family.orbit_at(p_b, v_b).margin)
        for _ in range(8):  # several boundaries may lie between two points
            located = _locate_boundary(family, a, b)
            if located is None:
                break
            value, inner = located
            before, after = (a[2], inner[2]) if p_b > p_a else (inner[2], a[2])
            found.append(
                {"param": family.param, "value": value, "kind": boundary_kind(before, after),
                 "modes_before": before, "modes_after": after}
            )  # fmt: skip
            if inner[2] == b[2]:
                break
            a = inner
    return found


def _locate_boundary(family: _Family, a, b):
    """Bracketing root finder on the signed grazing margin between ``a`` and ``b``.

    ``a``, ``b``: ``(p, V*, modes, margin)``. Returns ``(p*, side)`` with ``side`` the
    ``(p, V*, modes, margin)`` of the bracket end on the far side of the first boundary
    from ``a`` (its modes are those just past it), or None if the bracket is lost.
    """
    pa, va, ma, ga = a
    pb, vb, mb, gb = b
    ha, hb = ga, -gb
    side = b
    use_secant = True
    for _ in range(200):
        if abs(pb - pa) <= BOUNDARY_TOLERANCE * max(1.0, abs(pa)):
            return 0.5 * (pa + pb), side
        c = pa + 0.5 * (pb - pa)
        if use_secant and math.isfinite(ha) and math.isfinite(hb) and ha != hb:
            guess = pa - ha * (pb - pa) / (hb - ha)
            width = abs(pb - pa)
            if min(pa, pb) + 1e-3 * width < guess < max(pa, pb) - 1e-3 * width:
                c = guess
        use_secant = not use_secant  # every other step bisects: the bracket halves for sure
        vc = va + (vb - va) * (c - pa) / (pb - pa)
        orbit = family.orbit(c, vc)
        if orbit is None:
            return None
        if orbit.modes == ma:
            pa, va, ha = c, orbit.velocity, orbit.margin
        else:
            pb, vb, mb, hb = c, orbit.velocity, orbit.modes, -orbit.margin
            side = (pb, vb, mb, orbit.margin)
    return 0.5 * (pa + pb), side


def _locate_fold(family: _Family, v: float, p: float):
    """Newton on ``(P(V; p) - V, P'(V; p) - 1) = 0`` from ``(v, p)``: ``(V, p)`` or None."""
    z = np.array([v, p], dtype=float)
    for _ in range(30):
        f, g = family.residual(z[0], z[1])
        if not (math.isfinite(f) and math.isfinite(g)):
            return None
        hv = 1e-6 * max(1.0, abs(z[0]))
        hp = 1e-6 * max(1.0, abs(z[1]))
        fv_up, gv_up = family.residual(z[0] + hv, z[1])
        fv_dn, gv_dn = family.residual(z[0] - hv, z[1])
        fp_up, gp_up = family.residual(z[0], z[1] + hp)
        fp_dn, gp_dn = family.residual(z[0], z[1] - hp)
        jac = np.array(
            [
                [(fv_up - fv_dn) / (2 * hv), (fp_up - fp_dn) / (2 * hp)],
                [(gv_up - gv_dn) / (2 * hv), (gp_up - gp_dn) / (2 * hp)],
            ]
        )
        try:
            dz = np.linalg.solve(jac, -np.array([f, g]))
        except np.linalg.LinAlgError:
            return None
        z = z + dz
        if np.linalg.norm(dz) <= 1e-12 * max(1.0, np.linalg.norm(z)):
            return float(z[0]), float(z[1])
    return None


def write_branch(branch: Branch, path) -> None:
    """The branch as NetCDF (``Branch.to_xarray()``: ``point`` and ``boundary`` dimensions,
    provenance attributes)."""
    from capsule.outputs import atomic_output

    dataset = branch.to_xarray()
    with atomic_output(path) as temporary:
        dataset.to_netcdf(temporary, engine="h5netcdf")
