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
from capsule.steady_state import PeriodMap, min_normal_reaction, steady_orbit

PLANES = {"omega,beta": "beta", "omega,mu": "mu"}


@dataclass
class BoundaryCurve:
    """One mode boundary over a plane: ``omega`` as a function of ``other``."""

    kind: str
    modes_before: str  # for omega just below the curve
    modes_after: str
    other: str
    other_values: list[float] = field(default_factory=list)
    omega: list[float] = field(default_factory=list)

    def sorted(self) -> BoundaryCurve:
        order = np.argsort(self.other_values)
        self.other_values = [self.other_values[i] for i in order]
        self.omega = [self.omega[i] for i in order]
        return self

    def as_dict(self) -> dict[str, object]:
        return {
            "kind": self.kind,
            "modes_before": self.modes_before,
            "modes_after": self.modes_after,
            self.other: self.other_values,
            "omega": self.omega,
        }


def _family(other: str, value: float, fixed: dict[str, float], friction: str) -> _Family:
    return _Family("omega", {**fixed, other: float(value)}, friction)


def _boundary_at(family: _Family, guess: float, width: float, before: str, after: str):
    """The boundary ``before -> after`` in ``omega`` within ``guess -/+ width``, or None."""
    lift = family.lift_off_value()
    for _ in range(4):
        lo = max(1e-3, guess - width)
        hi = guess + width if lift is None else min(guess + width, lift)
        if not lo < hi:
            return None
        a = _orbit_from_rest(family, lo)
        b = _orbit_from_rest(family, hi)
        if a is None or b is None:
            return None
        if a.modes != before:
            width *= 0.5
            continue
        if b.modes == before:
            width *= 2.0
            continue
        located = _locate_boundary(
            family, (lo, a.velocity, a.modes, a.margin), (hi, b.velocity, b.modes, b.margin)
        )
        if located is None:
            return None
        value, side = located
        if side[2] == after:
            return value
        width *= 0.5
    return None


def _orbit_from_rest(family: _Family, omega: float):
    v = family.values(omega)
    orbit = steady_orbit(v["mu"], v["beta"], omega, v["delta"], family.friction)
    return orbit if orbit.ok else None


def boundary_curves(
    plane: str = "omega,beta",
    *,
    omega_range: tuple[float, float] = (0.5, 2.5),
    other_range: tuple[float, float] | None = None,
    samples: int = 60,
    seeds: int = 4,
    mu: float = 0.4,
    beta: float = 0.3,
    delta: float = 0.0,
    friction: str = "coulomb",
) -> list[BoundaryCurve]:
    """Mode-boundary curves of the steady state over ``plane`` (``omega,beta`` or ``omega,mu``).

    ``samples`` points of the other parameter per curve; ``seeds`` seed branches in
    ``omega`` at evenly spread values of the other parameter.
    """
    if plane not in PLANES:
        raise ValueError(f"plane must be one of {', '.join(PLANES)}, got {plane!r}")
    other = PLANES[plane]
    if other_range is None:
        other_range = (0.05, 1.5) if other == "beta" else (0.02, 1.0)
    fixed = {"mu": mu, "beta": beta, "delta": delta}
    grid = np.linspace(other_range[0], other_range[1], samples)
    seed_at = np.linspace(0, samples - 1, seeds + 2)[1:-1].round().astype(int)
    curves: list[BoundaryCurve] = []
    for index in seed_at:
        value = float(grid[index])
        branch = continue_steady_state(
            "omega", omega_range[0], omega_range[1], friction=friction,
            **{**fixed, other: value, "omega": 1.0},
        )  # fmt: skip
        for b in branch.boundaries:
            if b["kind"] in ("lift_off", "fold"):
                continue
            if any(
                c.modes_before == b["modes_before"] and c.modes_after == b["modes_after"]
                for c in curves
            ):
                continue
            curve = BoundaryCurve(b["kind"], b["modes_before"], b["modes_after"], other)
            curve.other_values.append(value)
            curve.omega.append(b["value"])
            for step in (1, -1):
                history = [(value, b["value"])]
                j = index + step
                while 0 <= j < samples:
                    x = float(grid[j])
                    if len(history) >= 2:
                        (x1, w1), (x2, w2) = history[-2], history[-1]
                        guess = w2 + (w2 - w1) * (x - x2) / (x2 - x1)
                        width = max(4.0 * abs(w2 - w1), 0.01)
                    else:
                        guess, width = history[-1][1], 0.05
                    family = _family(other, x, fixed, friction)
                    found = _boundary_at(family, guess, width, b["modes_before"], b["modes_after"])
                    if found is None:
                        break
                    history.append((x, found))
                    curve.other_values.append(x)
                    curve.omega.append(found)
                    j += step
            curves.append(curve.sorted())
    lift = BoundaryCurve("lift_off", "", "lift_off", other)
    for x in grid:
        w = _family(other, float(x), fixed, friction).lift_off_value()
        if w is not None and omega_range[0] <= w <= omega_range[1]:
            lift.other_values.append(float(x))
            lift.omega.append(float(w))
    curves.append(lift)
    return curves


def paper_limits(other: str, values, *, mu: float = 0.4, beta: float = 0.3) -> dict:
    """The paper's ``Omega1``, ``Omega2``, ``Omegamax`` along the other parameter (Eqs. 11-12)."""
    from capsule.limits import characteristic_limits

    out = {"omega1": [], "omega2": [], "omega_max": []}
    for x in values:
        args = {"mu": mu, "beta": beta, other: float(x)}
        limits = characteristic_limits(args["mu"], args["beta"])
        for name in out:
            value = limits.get(name)
            out[name].append(math.nan if value is None else float(value))
    return {name: np.asarray(v) for name, v in out.items()}


def compare_with_paper(curves: list[BoundaryCurve], *, mu=0.4, beta=0.3) -> list[dict]:
    """Largest ``|omega_curve - Omega_paper|`` for the curves that the paper's limits describe."""
    rows = []
    match = {"motion_starts": "omega1", "lift_off": "omega_max"}
    for curve in curves:
        name = match.get(curve.kind)
        if curve.kind == "backward_appears" and "S" in curve.modes_before:
            name = "omega2"
        if name is None or not curve.omega:
            continue
        paper = paper_limits(curve.other, curve.other_values, mu=mu, beta=beta)[name]
        gap = np.abs(np.asarray(curve.omega) - paper)
        rows.append(
            {"kind": curve.kind, "modes": f"{curve.modes_before}->{curve.modes_after}",
             "paper": name, "points": len(curve.omega), "max_gap": float(np.nanmax(gap))}
        )  # fmt: skip
    return rows


def stability_map(
    omega: np.ndarray, other: np.ndarray, other_name: str = "mu", *, mu=0.4, beta=0.3,
    delta=0.0, friction="coulomb",
) -> dict[str, np.ndarray]:  # fmt: skip
    """Floquet multiplier and mode count of the steady state (from rest) on a grid.

    Returns arrays of shape ``(len(other), len(omega))``: ``multiplier`` (NaN at
    lift-off), ``Vp``, ``sticks`` (1 if the orbit has a stick phase).
    """
    shape = (len(other), len(omega))
    mult, vp, sticks = np.full(shape, np.nan), np.full(shape, np.nan), np.zeros(shape)
    for i, x in enumerate(other):
        for j, w in enumerate(omega):
            args = {"mu": mu, "beta": beta, "delta": delta, other_name: float(x)}
            orbit = steady_orbit(args["mu"], args["beta"], float(w), args["delta"], friction)
            if orbit.ok:
                mult[i, j], vp[i, j] = orbit.multiplier, orbit.Vp
                sticks[i, j] = 1.0 if "S" in orbit.modes else 0.0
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
    mu: float, beta: float, omega: float, delta: float = 0.0, friction: str = "coulomb", *,
    velocities: int = 9, phases: int = 4, velocity_span: float = 1.0, tolerance: float = 1e-8,
) -> list[Motion]:  # fmt: skip
    """Attracting steady states from ``velocities x phases`` starts and from rest.

    Starts: ``V0`` evenly in ``[-velocity_span, velocity_span]`` at phases
    ``2 pi k / phases``; each start iterates its own period map to the attractor; two
    attractors are the same motion when their ``Xp`` agree to ``tolerance``. Empty at
    lift-off.
    """
    if min_normal_reaction(omega, beta) < 0.0:
        return []
    period = 2.0 * math.pi / omega
    found: list[list] = []  # [Xp, multiplier, modes, count, from_rest]
    starts = [(0.0, 0.0, True)] + [
        (k * period / phases, float(v), False)
        for k in range(phases)
        for v in np.linspace(-velocity_span, velocity_span, velocities)
    ]
    for tau0, v0, rest in starts:
        pmap = PeriodMap(mu, beta, omega, delta, friction, tau0=tau0)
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
    omega: np.ndarray, other: np.ndarray, other_name: str = "mu", *, mu=0.4, beta=0.3,
    delta=0.0, friction="coulomb", velocities: int = 5, phases: int = 2,
) -> np.ndarray:  # fmt: skip
    """Number of coexisting attracting steady states on a grid ``(len(other), len(omega))``."""
    count = np.zeros((len(other), len(omega)), dtype=int)
    for i, x in enumerate(other):
        for j, w in enumerate(omega):
            args = {"mu": mu, "beta": beta, "delta": delta, other_name: float(x)}
            count[i, j] = len(
                coexisting_motions(
                    args["mu"], args["beta"], float(w), args["delta"], friction,
                    velocities=velocities, phases=phases,
                )
            )  # fmt: skip
    return count
