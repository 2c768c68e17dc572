"""What the optimal rotor-speed problem is: one frozen, validated options object.

The problem (dimensionless, paper's scaling; primes are ``d/dtau``)::

    maximise     Xp = X(T) - X(0)                (or Xp / T with a free period)
    states       X, V = X', alpha (rotor angle), w = alpha' (rotor speed)
    control      u = alpha'' = w' (rotor angular acceleration), piecewise constant
    dynamics     (1 + 2 beta) X'' = FX - friction,  N = 1 + 2 beta - FX,
                 FX = beta (w^2 (sin alpha + cos alpha) + u (sin alpha - cos alpha))
                 (``derivation.model.casadi_functions()``; the ``u`` term is what a
                 time-varying speed adds to the paper's Eq. 9)
    periodicity  alpha(T) = alpha(0) + 2 pi, w(T) = w(0), V(T) = V(0), X(0) = 0
    bounds       0 <= w <= w_max, |u| <= u_max, N >= normal_reaction_margin.

Why the problem is bounded: for a periodic rotor (one revolution per period, w
periodic) FX is an exact derivative, ``FX = beta d/dtau [w (sin alpha - cos alpha)]``,
so its period mean is zero and no profile pushes the box on average. The box moves
only because the friction force is asymmetric (it scales with ``N = 1 + 2 beta - FX``,
smaller when FX pushes forward). Large Xp needs large |FX|, i.e. large ``w^2`` and
``|u|``; these are limited by ``w_max``, ``u_max`` and above all by the no-lift-off
constraint ``N >= margin``, i.e. ``FX <= 1 + 2 beta - margin``. The constraints, not
the objective, limit the optimum; without them Xp is unbounded.

Defaults: the paper's basic dataset (Eq. 8) ``mu = 0.4``, ``beta = 0.3``, rotor speed
``omega = Omega = 1.7`` so ``T = 2 pi / 1.7``; ``w_max = 3`` (about 1.8 times the mean
speed, a motor speed limit), ``u_max = 10`` (the motor's angular-acceleration limit,
i.e. torque / rotor inertia in the dimensionless time; 10 lets the speed change by
its mean value in 0.17 time units), ``normal_reaction_margin = 0`` (touch-down
allowed, lift-off not).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from enum import StrEnum
from typing import Any

from capsule.model import Model, all_law_parameters, friction_law
from capsule.modes import LETTERS as MODE_LETTERS
from capsule.motor import MotorGroups
from capsule.parameters import (
    FrictionLaw,
    ParameterError,
    Parameters,
    check_range,
    law_values,
    parse_friction,
)

OBJECTIVES = ("displacement", "energy", "weighted")
"""``displacement``: maximise Xp (Xp / T with a free period). ``energy``: minimise the
battery energy per distance (cost of transport) at the mean velocity
``target_mean_velocity``. ``weighted``: maximise ``Xp - energy_weight * E`` (per period;
``Vp - energy_weight * E / T`` with a free period), ``E`` the battery energy in units
of ``(M + 2m) g r`` (``capsule.energy``)."""


class Formulation(StrEnum):
    """How friction enters the NLP.

    ``exact``: multi-phase stick / slip with free phase durations (non-smooth Coulomb or
    Stribeck friction, true stick with ``|FX| <= mu N``); the mode sequence is searched.
    ``smoothed``: the paper's arctan law (Eqs. 14-15) with steepness ``eta``, solved on
    the mode-adapted mesh of the exact solution and warm-started from it.
    """

    EXACT = "exact"
    SMOOTHED = "smoothed"


class Mode(StrEnum):
    """Contact mode of one phase."""

    STICK = "stick"  # V = 0, |FX| <= mu N (static friction, Eq. 4)
    FORWARD = "forward"  # V >= 0, kinetic friction +mu N / (1 + delta V)
    BACKWARD = "backward"  # V <= 0, kinetic friction -mu N / (1 - delta V)


# The sequences searched by default are every cyclic sequence of up to five phases
# (``ocp.search.cyclic_sequences``), written with these letters.
SEQUENCE_LETTERS = {
    MODE_LETTERS[1]: Mode.FORWARD,
    MODE_LETTERS[0]: Mode.STICK,
    MODE_LETTERS[-1]: Mode.BACKWARD,
}


def parse_mode_sequence(text: str | tuple) -> tuple[Mode, ...]:
    """A mode sequence -> a tuple of ``Mode``.

    Accepts letters (``"+0-0"``: ``+`` forward slip, ``0`` stick, ``-`` backward slip),
    names (``"stick,forward,stick,backward"``, also joined by ``-``) or a tuple of names.
    """
    if isinstance(text, str) and text.strip() and set(text.strip()) <= set(SEQUENCE_LETTERS):
        modes = tuple(SEQUENCE_LETTERS[c] for c in text.strip())
    else:
        items = text.replace("-", ",").split(",") if isinstance(text, str) else list(text)
        try:
            modes = tuple(Mode(str(item).strip().lower()) for item in items if str(item).strip())
        except ValueError:
            raise ParameterError(
                "mode sequence must be letters + 0 - (forward, stick, backward) or names "
                f"stick, forward, backward; got {text!r}"
            ) from None
    if not modes or all(m is Mode.STICK for m in modes):
        raise ParameterError(f"mode sequence needs at least one slip phase, got {text!r}")
    return modes


SPEED_RANGE = (1e-3, 1e3)
"""Allowed ``omega`` and ``w_max`` (dimensionless rotor speeds; periods ``2 pi / omega``
from 0.006 to 6283). The paper's speeds are of order 1 (lift-off above Omegamax = 1.94
for the basic dataset, Eq. 12), so this is far beyond any admissible motion, and keeps
``T`` and ``w^2`` normal floats."""

U_MAX_LIMIT = 1e6
"""Upper limit of ``u_max``: the rotor then reaches ``w_max`` within ``1e-3 / 1e6``
time units, an instantaneous change for the box, and ``u / u_max`` stays a normal
float in the control-variation terms."""

PHYSICS_NAMES = ("beta", "friction", "eta", *all_law_parameters())
"""What ``RotorProblem`` takes as physics keywords and passes to its ``model``."""

BASIC_MODEL = Parameters().model
"""The paper's basic dataset (Eq. 8): Coulomb friction, ``mu = 0.4``, ``beta = 0.3``."""


@dataclass(frozen=True, init=False)
class RotorProblem:
    """The optimal rotor-speed problem (validated at construction).

    ``RotorProblem(model=None, **fields)``: the physics is one ``capsule.model.Model``
    (``model``; ``None`` is the basic dataset ``BASIC_MODEL``), changed by the physics
    keywords ``beta``, ``friction`` (a law of the registry: ``"coulomb"``,
    ``"stribeck"``, ``"static"``), ``eta`` and the law's parameters (``mu``,
    ``delta``, ``mu_static``, ...; absent ones take the registry's defaults, as in
    ``capsule.Parameters``). These are read-only properties delegating to ``model``;
    the problem has no friction fields of its own.

    Attributes:
        model: the physics: ``beta`` (Eq. 6), the friction law and its values, ``eta``
            (the arctan steepness of Eqs. 14-15, used by ``Formulation.SMOOTHED`` only).
        omega: rotor speed ``Omega``, the period mean of ``w = alpha'`` (the paper's
            constant speed for ``u = 0``); with a fixed period ``T = 2 pi / Omega``.
            With ``free_period`` it only seeds the initial guess (period and
            constant-speed start) and the ``Vp_constant_speed`` reference; the optimum's
            mean speed is ``2 pi / T`` at its optimal ``T``.
        period: the period ``T`` (dimensionless); ``None`` means ``2 pi / omega``.
            With ``free_period`` it is the initial guess.
        free_period: maximise the mean velocity ``Vp = Xp / T`` over ``T`` in
            ``[period_min, period_max]`` (one revolution per period still). Gains are
            then reported in Vp: over the constant mean speed and over the best
            admissible constant speed (``ocp.solver.best_constant_speed``).
        period_min, period_max: bounds on ``T`` for ``free_period``.
        w_max: upper bound on the rotor speed ``w = alpha'``, ``> 0`` (lower bound 0: the
            rotor never reverses).
        u_max: bound on ``|u| = |alpha''|``, ``> 0`` (motor torque / rotor inertia).
        normal_reaction_margin: ``N >= margin`` everywhere, ``0 <= margin < 1 + 2 beta``.
        alpha0: initial rotor angle when fixed; ``None`` (default) leaves ``alpha(0)`` free
            (Xp of a periodic steady state does not depend on it; the time origin
            then sits at the start of the first phase).
        objective: one of ``OBJECTIVES`` (default ``displacement``, the speed optimum).
        target_mean_velocity: ``Vp = Xp / T`` imposed by the ``energy`` objective, ``> 0``.
        energy_weight: weight of the battery energy in the ``weighted`` objective, ``>= 0``.
        motor: the drive (``capsule.motor.MotorGroups``): its losses price the energy, its
            voltage and current limits constrain every collocation point (beside
            ``u_max``); ``None`` is the ideal drive (no limits).
        uncertain: the friction parameters given as a range instead of one number
            (``mu=(0.3, 0.5)`` or ``"0.3:0.5"`` an interval, ``mu=[0.3, 0.4]`` or
            ``"0.3,0.4"`` a list; ``ocp.uncertain``), as sorted ``(name, range)`` pairs;
            ``model`` then holds each range's midpoint (the nominal problem that
            ``ocp.solve`` solves) and ``ocp.robust.solve_robust`` the whole range.
    """

    model: Model = BASIC_MODEL
    omega: float = 1.7
    period: float | None = None
    free_period: bool = False
    period_min: float = 1.0
    period_max: float = 20.0
    w_max: float = 3.0
    u_max: float = 10.0
    normal_reaction_margin: float = 0.0
    alpha0: float | None = None
    objective: str = "displacement"
    target_mean_velocity: float | None = None
    energy_weight: float = 0.0
    motor: MotorGroups | None = None
    uncertain: tuple = ()

    def __init__(self, model: Model | None = None, **values: Any) -> None:
        physics = {k: values.pop(k) for k in list(values) if k in PHYSICS_NAMES}
        uncertain = _uncertain_physics(physics, values.pop("uncertain", ()), model)
        _check_fields(values)
        if model is None:
            model = BASIC_MODEL
        if not isinstance(model, Model):
            raise ParameterError(f"model must be a capsule.model.Model, got {type(model).__name__}")
        if physics:
            model = _changed_model(model, physics)
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "uncertain", _checked_uncertain(model, uncertain))
        for f in fields(self):
            if f.name not in ("model", "uncertain"):
                object.__setattr__(self, f.name, values.get(f.name, f.default))
        self.__post_init__()

    def __post_init__(self) -> None:
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        # Ranges (module constants SPEED_RANGE, U_MAX_LIMIT) keep every derived number
        # (T = 2 pi / omega, u / u_max, w_max^2 in the bound) a normal float: a
        # subnormal omega or an overflowing bound is refused here, before any work.
        low, high = SPEED_RANGE
        set_("omega", check_range("omega", self.omega, low=low, high=high))
        set_("w_max", check_range("w_max", self.w_max, low=low, high=high))
        set_("u_max", check_range("u_max", self.u_max, low=low, high=U_MAX_LIMIT))
        set_(
            "normal_reaction_margin",
            check_range("normal_reaction_margin", self.normal_reaction_margin, low=0.0),
        )
        if self.normal_reaction_margin >= 1.0 + 2.0 * self.beta:
            raise ParameterError(
                f"normal_reaction_margin must be below the weight 1 + 2 beta = {1 + 2 * self.beta}"
            )
        periods = (2.0 * math.pi / high, 2.0 * math.pi / low)  # one revolution per period
        set_("period_min", check_range("period_min", self.period_min, low=periods[0]))
        set_(
            "period_max",
            check_range("period_max", self.period_max, low=self.period_min, high=periods[1]),
        )
        if self.period is not None:
            period = check_range("period", self.period)
            if self.free_period and not self.period_min <= period <= self.period_max:
                # A free period's seed is its first iterate: inside the bounds or nothing.
                raise ParameterError(
                    f"period (--period, the seed of --free-period) must satisfy period_min = "
                    f"{self.period_min:g} <= period <= period_max = {self.period_max:g}, "
                    f"got {period:g}"
                )
            set_("period", check_range("period", period, low=periods[0], high=periods[1]))
        if self.alpha0 is not None:
            set_("alpha0", check_range("alpha0", self.alpha0))
        set_("free_period", bool(self.free_period))
        if self.objective not in OBJECTIVES:
            raise ParameterError(
                f"objective must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}"
            )
        if self.objective == "energy":
            if self.target_mean_velocity is None:
                raise ParameterError("objective 'energy' needs target_mean_velocity > 0")
            set_(
                "target_mean_velocity",
                check_range(
                    "target_mean_velocity", self.target_mean_velocity, low=0.0, low_inclusive=False
                ),
            )
        set_("energy_weight", check_range("energy_weight", self.energy_weight, low=0.0))
        if self.motor is not None and not isinstance(self.motor, MotorGroups):
            raise ParameterError("motor must be a capsule.motor.MotorGroups (DCMotor.groups)")

    # -- the physics, read from the model ------------------------------------------------
    @property
    def beta(self) -> float:
        """Mass ratio ``m / M`` (Eq. 6), ``> 0``."""
        return self.model.beta

    @property
    def eta(self) -> float:
        """Arctan steepness of the smoothed law (Eqs. 14-15)."""
        return self.model.eta

    @property
    def friction(self) -> FrictionLaw:
        """The friction law's name."""
        return FrictionLaw(self.model.law.name)

    @classmethod
    def from_parameters(cls, physics: Parameters | Model, **problem: Any) -> RotorProblem:
        """The problem for the physics of a ``capsule.Parameters`` or a ``Model``.

        Taken from ``Parameters``: ``mu``, ``beta``, ``omega`` (the period mean of the
        rotor speed), ``friction`` and its law's parameters (``delta``, ``mu_static``),
        ``eta``. Not taken: ``alpha0``, ``x0``, ``v0`` (initial conditions of a run from
        rest; a periodic optimum has none, ``alpha(0)`` stays free unless ``alpha0=`` is
        given) and ``r``, ``g`` (SI conversion only). A ``Model`` gives ``beta``, the
        law, its values and ``eta``; it holds no rotor speed, so ``omega`` is the
        default 1.7 unless given.

        ``problem``: the other fields (``w_max``, ``u_max``, ``period``,
        ``free_period``, ``normal_reaction_margin``, ``objective``, ``motor``, ...),
        which may also override a value taken from ``physics``. Solver settings are
        not here but in ``ocp.SolverOptions``.

        >>> from capsule import Parameters
        >>> p = RotorProblem.from_parameters(Parameters(mu=0.3, omega=1.5), w_max=2.5)
        >>> p.mu, p.omega, p.w_max, p.friction.value
        (0.3, 1.5, 2.5, 'coulomb')
        """
        if isinstance(physics, Parameters):
            model, taken = physics.model, {"omega": physics.omega}
        elif isinstance(physics, Model):
            model, taken = physics, {}
        else:
            raise ParameterError(
                "physics must be a capsule.Parameters or a capsule.model.Model, "
                f"got {type(physics).__name__}"
            )
        _check_fields(problem)
        return cls(model, **{**taken, **problem})

    @property
    def T(self) -> float:
        """The (initial) period: ``period`` or ``2 pi / omega``."""
        return self.period if self.period is not None else 2.0 * math.pi / self.omega

    def replace(self, **changes: Any) -> RotorProblem:
        """A copy with fields or physics keywords changed (validated again)."""
        current = {f.name: getattr(self, f.name) for f in fields(self)}
        return RotorProblem(**{**current, **changes})

    def as_dict(self) -> dict[str, Any]:
        """The fields and the physics (``beta``, ``friction``, the law's values, ``eta``)."""
        data: dict[str, Any] = {"beta": self.beta, "friction": self.friction.value}
        data.update(self.model.friction_parameters)
        data["eta"] = self.eta
        data.update(
            {f.name: getattr(self, f.name) for f in fields(self) if f.name not in _NOT_IN_DICT}
        )
        if self.uncertain:  # e.g. "mu=0.3:0.5" (ocp.uncertain); absent when all are exact
            data["uncertain"] = ";".join(f"{k}={v.text()}" for k, v in self.uncertain)
        data["T"] = self.T
        motor = data.pop("motor")
        motor = None if motor is None else asdict(motor)
        data["motor"] = "ideal" if motor is None else "dc_motor"
        for key, value in (motor or {}).items():
            data[f"motor_{key}"] = value
        return data

    @property
    def uses_energy(self) -> bool:
        """The NLP carries the drive's energy or limits (not the plain speed problem)."""
        return self.objective != "displacement" or (self.motor is not None and self.motor.limited)

    def relaxes(self, other: RotorProblem) -> bool:
        """True when every feasible profile of ``other`` is feasible here (same physics)."""
        same = (
            self.model.law.name == other.model.law.name
            and self.model.friction == other.model.friction
            and self.beta == other.beta
            and self.free_period == other.free_period
            and (self.free_period or math.isclose(self.T, other.T))
        )
        return (
            same
            and self.w_max >= other.w_max
            and self.u_max >= other.u_max
            and self.normal_reaction_margin <= other.normal_reaction_margin
            and (self.alpha0 is None or self.alpha0 == other.alpha0)
            and self.objective == other.objective
            and self.target_mean_velocity == other.target_mean_velocity
            and self.energy_weight == other.energy_weight
            and self.motor == other.motor
            and self.uncertain == other.uncertain
            and (
                not self.free_period
                or (self.period_min <= other.period_min and self.period_max >= other.period_max)
            )
        )


def as_problem(problem: RotorProblem | Parameters | Model, **changes: Any) -> RotorProblem:
    """A ``RotorProblem`` from a problem, a ``capsule.Parameters`` or a ``Model``.

    ``changes``: fields of the problem set on top (``RotorProblem.from_parameters``).
    """
    if isinstance(problem, RotorProblem):
        _check_fields(changes)
        return problem.replace(**changes) if changes else problem
    return RotorProblem.from_parameters(problem, **changes)


def _changed_model(model: Model, physics: dict[str, Any]) -> Model:
    """``model`` with the physics keywords set (``Model.replace``), validated.

    A parameter of another law must be absent (``None``) or 0, as in ``Parameters``.
    """
    given = {k: v for k, v in physics.items() if k not in ("beta", "friction", "eta")}
    law = friction_law(parse_friction(physics.get("friction", model.law.name)))
    law_values(law.name, {k: v for k, v in given.items() if k not in law.parameter_names})
    changes = {k: v for k, v in given.items() if k in law.parameter_names and v is not None}
    if "beta" in physics:
        changes["beta"] = check_range("beta", physics["beta"], low=0.0, low_inclusive=False)
    if "eta" in physics:
        changes["eta"] = check_range("eta", physics["eta"], low=0.0, low_inclusive=False)
    return model.replace(friction=law, **changes)


_NOT_IN_DICT = ("model", "uncertain")


def _uncertain_physics(physics: dict[str, Any], given: Any, model: Model | None) -> dict[str, Any]:
    """Ranges given for physics keywords (``ocp.uncertain``), replaced by their midpoints.

    ``given``: the ranges the problem already had (``replace``); a number given for one
    of them makes that parameter exact again.
    """
    from ocp.uncertain import UncertaintyError, is_uncertain, parse_uncertain

    uncertain = dict(given or ())
    for name, value in list(physics.items()):
        if not is_uncertain(value):
            uncertain.pop(name, None)
            continue
        if name not in all_law_parameters():
            raise UncertaintyError(
                f"{name} must be one number: only the friction law's parameters "
                f"({', '.join(all_law_parameters())}) may be an interval or a list"
            )
        uncertain[name] = parse_uncertain(name, value)
        physics[name] = uncertain[name].nominal
    law = friction_law(parse_friction(physics.get("friction", (model or BASIC_MODEL).law.name)))
    _check_law_has(law, uncertain)
    return uncertain


def _check_law_has(law, uncertain: dict[str, Any]) -> None:
    from ocp.uncertain import UncertaintyError

    for name in uncertain:
        if name not in law.parameter_names:
            raise UncertaintyError(
                f"{name} is uncertain but the {law.name} friction law has no {name} "
                f"(its parameters: {', '.join(law.parameter_names)})"
            )


def _checked_uncertain(model: Model, uncertain: dict[str, Any]) -> tuple:
    """The ranges as sorted ``(name, range)`` pairs, each end a valid value of the law."""
    from ocp.uncertain import UncertaintyError

    _check_law_has(model.law, uncertain)
    for name, spec in uncertain.items():
        for end in spec.ends:
            try:
                _changed_model(model, {name: end})
            except ParameterError as error:
                raise UncertaintyError(f"{name} range {spec.text()}: {error}") from None
    return tuple(sorted(uncertain.items()))


def _install_law_properties() -> None:
    # One read-only property per parameter of the registry's laws (mu, delta, mu_static):
    # the model's value, None for a parameter its law does not have.
    for name in all_law_parameters():
        getter = lambda self, name=name: self.model.friction_parameters.get(name)  # noqa: E731
        getter.__doc__ = f"``{name}`` of the friction law (``model``), None if it has none."
        setattr(RotorProblem, name, property(getter))


_install_law_properties()


def _check_fields(changes: dict[str, Any]) -> None:
    known = {f.name for f in fields(RotorProblem)} | set(PHYSICS_NAMES)
    unknown = sorted(set(changes) - known)
    if unknown:
        raise ParameterError(
            f"{unknown[0]} is not a field of RotorProblem (fields: {', '.join(sorted(known))})"
        )
