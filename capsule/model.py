"""The physics of one capsule as a value: mass ratio, friction law and its parameters.

A ``Model`` is what every engine takes (the exact and smoothed simulators, the map
kernels, the optimal-control transcription): ``beta`` (Eq. 6), a friction law of the
registry (``derivation.friction``) with its parameter values, and the smoothing
steepness ``eta`` of the law's smoothed form (Eqs. 14, 15). The engines ask the law for
what they need -- static bound, kinetic and smoothed friction, closed-form arcs -- and
never name a friction parameter. ``Parameters.model`` builds one from the user-facing
bundle.

Reads the registry from ``derivation.generated_numpy`` (plain data and numpy
functions), so importing this module loads neither SymPy nor numba.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import Any

from derivation import generated_numpy as _generated


class ParameterError(ValueError):
    """A parameter is outside its allowed range; the message names it and the range.

    Defined here, where the registry's parameters are checked, and exported by
    ``capsule.parameters`` (its usual home for callers).
    """


@dataclass(frozen=True)
class LawParameter:
    """One parameter of a friction law, as declared in ``derivation.friction``."""

    name: str
    default: float | None
    low: float
    low_inclusive: bool
    default_from: str | None
    units: str
    doc: str

    @property
    def flag(self) -> str:
        """The command-line option: ``--mu-static`` for ``mu_static``."""
        return "--" + self.name.replace("_", "-")

    def range_text(self) -> str:
        return f"{self.name} {'>=' if self.low_inclusive else '>'} {self.low:g}"

    def check(self, value: float, error: type[ValueError]) -> float:
        """``value`` as a float, or ``error`` naming the parameter and its range."""
        if isinstance(value, bool):
            raise error(f"{self.name} must be a real number, got {value!r}")
        try:
            value = float(value)
        except (TypeError, ValueError, OverflowError):
            raise error(f"{self.name} must be a finite real number, got {value!r}") from None
        bad = value < self.low if self.low_inclusive else value <= self.low
        if not math.isfinite(value) or bad:
            relation = "<=" if self.low_inclusive else "<"
            raise error(
                f"{self.name} must satisfy {self.low:g} {relation} {self.name}, got {value}"
            )
        return value


@dataclass(frozen=True, eq=False)
class Law:
    """A friction law of the registry with its generated functions (``derivation.model``)."""

    name: str
    code: int  # index in the registry: the law's number in compiled code
    summary: str
    parameters: tuple[LawParameter, ...]
    closed_form_when: Mapping[str, float] | None
    relation_messages: tuple[str, ...]

    def __repr__(self) -> str:
        return f"Law({self.name!r})"

    def __reduce__(self):
        # A law unpickled (worker processes) is the registry's own object.
        return friction_law, (self.name,)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def function(self, name: str) -> Callable:
        """The generated numpy function ``name`` of this law (``L__name``)."""
        return _generated.FUNCTIONS[f"{self.name}__{name}"]

    def values(
        self, given: Mapping[str, Any], error: type[ValueError] = ParameterError
    ) -> tuple[float, ...]:
        """The law's parameter values from ``given`` (``None`` or absent: the default)."""
        resolved: dict[str, float] = {}
        for p in self.parameters:
            value = given.get(p.name)
            if value is None:
                value = resolved[p.default_from] if p.default_from else p.default
            resolved[p.name] = p.check(value, error)
        values = tuple(resolved.values())
        margins = self.function("relations")(*values) if self.relation_messages else ()
        for margin, message in zip(margins, self.relation_messages, strict=True):
            if margin < 0.0:
                shown = ", ".join(f"{k} = {v:g}" for k, v in resolved.items())
                raise error(f"{message}, got {shown}")
        return values

    def has_closed_form(self, values: tuple[float, ...]) -> bool:
        """Slip arcs at constant speed have the closed form ``coulomb_arc`` (Eq. 7)."""
        if self.closed_form_when is None:
            return False
        named = dict(zip(self.parameter_names, values, strict=True))
        return all(named[k] == v for k, v in self.closed_form_when.items())


@cache
def friction_laws() -> dict[str, Law]:
    """Every law of the registry by name, in registry order."""
    laws = {}
    for code, (name, data) in enumerate(_generated.FRICTION_LAW_DATA.items()):
        laws[name] = Law(
            name=name,
            code=code,
            summary=data["summary"],
            parameters=tuple(LawParameter(*p) for p in data["parameters"]),
            closed_form_when=data["closed_form_when"],
            relation_messages=tuple(data["relations"]),
        )
    return laws


@cache
def all_law_parameters() -> dict[str, LawParameter]:
    """Every parameter of any law by name (the first law declaring it gives the default)."""
    found: dict[str, LawParameter] = {}
    for law in friction_laws().values():
        for p in law.parameters:
            found.setdefault(p.name, p)
    return found


def friction_law(name: Any, error: type[ValueError] = ParameterError) -> Law:
    """The registry's law called ``name`` (case-insensitive), or ``error`` listing them."""
    laws = friction_laws()
    if isinstance(name, Law):
        return name
    key = str(getattr(name, "value", name)).lower()
    if key not in laws:
        raise error(f"friction must be one of {', '.join(laws)}, got {name!r}")
    return laws[key]


@dataclass(frozen=True)
class Model:
    """The physics the engines integrate (dimensionless, paper's scaling, Eq. 6).

    Attributes:
        beta: mass ratio ``m / M`` of one particle to the box, ``> 0``.
        law: the friction law (``friction_law(name)``).
        friction: the law's parameter values, in ``law.parameters`` order.
        eta: steepness of the law's smoothed form (Eqs. 14, 15), ``> 0``.
    """

    beta: float
    law: Law
    friction: tuple[float, ...]
    eta: float = 1e4
    _functions: dict = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction", tuple(float(v) for v in self.friction))
        object.__setattr__(self, "_functions", {})

    @classmethod
    def create(
        cls,
        friction: Any = "coulomb",
        *,
        beta: float = 0.3,
        eta: float = 1e4,
        error: type[ValueError] = ParameterError,
        **law_values: Any,
    ) -> Model:
        """A validated model; law parameters by name, absent ones at their defaults."""
        law = friction_law(friction, error)
        unknown = set(law_values) - set(law.parameter_names)
        if unknown:
            name = sorted(unknown)[0]
            raise error(f"{name} is not a parameter of friction={law.name!r}")
        return cls(beta=beta, law=law, friction=law.values(law_values, error), eta=eta)

    # -- what the engines ask ---------------------------------------------------------
    @property
    def friction_parameters(self) -> dict[str, float]:
        """The law's parameters by name."""
        return dict(zip(self.law.parameter_names, self.friction, strict=True))

    @property
    def closed_form(self) -> bool:
        """Constant-speed slip arcs have the closed form ``coulomb_arc``."""
        return self.law.has_closed_form(self.friction)

    @property
    def holding_coefficient(self) -> float:
        """``static_bound / N``: the coefficient that holds the box in stick (Eqs. 4, 11)."""
        return float(self.static_bound(1.0))

    def _f(self, name: str) -> Callable:
        return self.law.function(name)

    def static_bound(self, normal):
        """Largest ``|T|`` of static friction at normal reaction ``N`` (Eq. 4)."""
        return self._f("static_bound")(normal, *self.friction)[0]

    def kinetic_bound(self, normal):
        """``|T|`` of kinetic friction at the onset of slip, ``|V| -> 0``."""
        return self._f("kinetic_bound")(normal, *self.friction)[0]

    def slip_acceleration(self, velocity, alpha, alpha_d, alpha_dd, slip):
        """``X''`` in slip with direction ``slip`` (Eqs. 7, 13, 15): ``(X'', FX, N)``."""
        return self._f("slip_acceleration")(
            velocity, alpha, alpha_d, alpha_dd, self.beta, slip, *self.friction
        )

    def smoothed_acceleration(self, velocity, alpha, alpha_d, alpha_dd):
        """``X''`` with the law's smoothed form (Eqs. 14, 15): ``(X'', FX, N)``."""
        return self._f("smoothed_acceleration")(
            velocity, alpha, alpha_d, alpha_dd, self.beta, self.eta, *self.friction
        )

    def smoothed_jacobian(self, velocity, alpha, alpha_d, alpha_dd):
        """``(X'', dX''/dV)`` of the smoothed form."""
        return self._f("smoothed_jacobian")(
            velocity, alpha, alpha_d, alpha_dd, self.beta, self.eta, *self.friction
        )

    def friction_force(self, velocity, alpha, alpha_d, alpha_dd):
        """``(smoothed T, kinetic T, N)`` at one state."""
        return self._f("friction_force")(
            velocity, alpha, alpha_d, alpha_dd, self.beta, self.eta, *self.friction
        )

    def coulomb_arc(self, tau, tau0, x0, v0, slip, omega, alpha0):
        """Closed-form slip arc at constant speed (``closed_form`` only): ``(X, V, X'')``."""
        return self._f("coulomb_arc")(
            tau, tau0, x0, v0, slip, omega, alpha0, self.beta, *self.friction
        )

    def casadi(self, name: str):
        """The law's CasADi function ``name`` (``derivation.model.casadi_functions``)."""
        from derivation.numeric import casadi_functions

        return casadi_functions()[f"{self.law.name}__{name}"]

    # -- records ----------------------------------------------------------------------
    def attributes(self) -> dict[str, Any]:
        """``friction`` and the law's parameters by name, for JSON and NetCDF records."""
        return {"friction": self.law.name, **self.friction_parameters}

    def replace(self, **changes: Any) -> Model:
        """A copy with ``beta``, ``eta``, ``friction`` or law parameters changed (validated).

        The new law takes the values of its parameters this model has; a parameter at
        the value of the one it defaults to (``mu_static = mu``) follows that one, so
        ``replace(mu=0.6)`` of a static law at its default moves ``mu_static`` along.
        """
        beta = changes.pop("beta", self.beta)
        eta = changes.pop("eta", self.eta)
        law = friction_law(changes.pop("friction", self.law))
        old = self.friction_parameters
        values: dict[str, Any] = {}
        for p in law.parameters:
            if p.name not in old:
                continue
            follows = p.default_from is not None and old[p.name] == old.get(p.default_from)
            if not follows:
                values[p.name] = old[p.name]
        values.update(changes)
        return Model.create(law, beta=beta, eta=eta, **values)


def as_model(physics: Any) -> Model:
    """The ``Model`` of ``physics``: a ``Model`` itself, or the ``model`` of a ``Parameters``.

    The one way the steady-state, continuation and atlas functions accept either.
    """
    if isinstance(physics, Model):
        return physics
    model = getattr(physics, "model", None)
    if isinstance(model, Model):
        return model
    raise ParameterError(
        f"physics must be a capsule.Parameters or a capsule.model.Model, "
        f"got {type(physics).__name__}"
    )


def model_at(model: Model, name: str, value: float) -> Model:
    """``model`` with ``beta`` or one of its law's parameters set to ``value``, not validated.

    For maps and continuation, which evaluate a hair outside the physical ranges (a
    central difference at ``delta = 0``); their entry points validate what the user gave.
    """
    if name == "beta":
        return dataclasses.replace(model, beta=float(value))
    if name not in model.law.parameter_names:
        raise ParameterError(f"{name} is not a parameter of friction={model.law.name!r}")
    index = model.law.parameter_names.index(name)
    friction = (*model.friction[:index], float(value), *model.friction[index + 1 :])
    return dataclasses.replace(model, friction=friction)


def check_model(model: Model, error: type[ValueError] = ParameterError) -> Model:
    """``model`` if ``beta`` and its law's values are in range, else ``error`` naming one."""
    if not (math.isfinite(model.beta) and model.beta > 0.0):
        raise error(f"beta must satisfy 0 < beta, got {model.beta}")
    model.law.values(model.friction_parameters, error)
    return model


# -- command line -----------------------------------------------------------------------
def add_friction_arguments(parser, *, value_type: type = float, skip: tuple = ()) -> None:
    """``--friction`` and one option per law parameter of the registry (``--mu-static``).

    Every option defaults to ``None``: the chosen law's default (``friction_values``).
    ``value_type=str`` takes ranges such as ``A:B:STEP`` (sweeps); ``skip`` names
    parameters whose option the caller defines itself.
    """
    laws = friction_laws()
    parser.add_argument(
        "--friction",
        choices=tuple(laws),
        default="coulomb",
        help="friction law: " + "; ".join(f"{law.name}: {law.summary}" for law in laws.values()),
    )
    for p in all_law_parameters().values():
        if p.name in skip:
            continue
        defaults = []
        for law in laws.values():
            for own in law.parameters:
                if own.name == p.name:
                    shown = f"--{own.default_from}" if own.default_from else f"{own.default:g}"
                    defaults.append((shown, law.name))
        if len({shown for shown, _ in defaults}) == 1:
            default_text = defaults[0][0]
        else:
            default_text = ", ".join(f"{shown} for {name}" for shown, name in defaults)
        ranges = ", value or A:B:STEP" if value_type is str else ""
        parser.add_argument(
            p.flag,
            type=value_type,
            default=None,
            help=f"{p.doc} ({p.range_text()}{ranges}; default {default_text})",
        )


def friction_values(friction: Any, values: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword values of the law parameters for ``Parameters`` from flag-like ``values``.

    The law's own parameters not given take the law's default (``default_from``: left
    to ``Parameters``, which resolves it); another law's parameter is passed on only when
    given, so that ``Parameters`` refuses it with a message naming it.
    """
    law = friction_law(friction)
    chosen: dict[str, Any] = {}
    for name in all_law_parameters():
        value = values.get(name)
        if name in law.parameter_names:
            own = law.parameters[law.parameter_names.index(name)]
            if value is None and own.default_from is None:
                value = own.default
        if value is not None:
            chosen[name] = value
    return chosen
