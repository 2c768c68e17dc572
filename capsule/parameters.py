"""The model's parameters: one frozen, validated object, with SI conversion.

Defaults are the paper's basic dataset (Eq. 8): ``r = 0.2 m``, ``mu = 0.4``,
``beta = 0.3``, ``Omega = 1.7``, with zero initial conditions (Sec. 4).
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass, field, fields, replace
from enum import StrEnum
from typing import Any

from capsule.model import (
    Model,
    ParameterError,
    all_law_parameters,
    friction_law,
    friction_laws,
)

STANDARD_GRAVITY = 9.81  # m/s^2
PERIOD_LIMIT = 10_000
"""Rotor periods one simulation (or one sweep point) integrates unless the caller raises
it (``max_periods=``, ``--max-periods``): the paper measures period k = 5, and the steady
state of the basic dataset settles within tens of periods."""


def count_text(value: int) -> str:
    """An integer for a message: its digits, or how many digits it has when very long."""
    text = str(value)
    return text if len(text) <= 20 else f"an integer of {len(text.lstrip('-'))} digits"


def check_periods(k: int, periods: int, max_periods: int) -> None:
    """Refuse ``periods`` (integrated for measured period ``k``) above ``max_periods``."""
    if periods > max_periods:
        raise ParameterError(
            f"k = {count_text(k)} needs {count_text(periods)} periods, more than the limit "
            f"max_periods = {max_periods} (--max-periods {max_periods}); raise it explicitly "
            "to integrate longer"
        )


FrictionLaw = StrEnum(
    "FrictionLaw", {name.upper(): name for name in friction_laws()}, module=__name__
)
FrictionLaw.__doc__ = """The friction laws of the registry (``derivation.friction``) by name."""


def _require_finite(name: str, value: float) -> float:
    # bool is an int subclass: True would silently become 1.0.
    if isinstance(value, bool):
        raise ParameterError(f"{name} must be a real number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:
        digits = len(str(abs(value))) if isinstance(value, int) else None
        what = f"an integer of {digits} digits" if digits else repr(value)
        raise ParameterError(f"{name} must be finite, got {what}") from None
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(value):
        raise ParameterError(f"{name} must be finite, got {value}")
    return value


def check_range(
    name: str,
    value: float,
    *,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
) -> float:
    """Validate one number; raise ``ParameterError`` naming ``name`` and the allowed range."""
    value = _require_finite(name, value)
    bad_low = low is not None and (value < low if low_inclusive else value <= low)
    bad_high = high is not None and value > high
    if bad_low or bad_high:
        lower = "" if low is None else (f"{low} <= " if low_inclusive else f"{low} < ")
        upper = "" if high is None else f" <= {high}"
        raise ParameterError(f"{name} must satisfy {lower}{name}{upper}, got {value}")
    return value


def parse_friction(value: str | FrictionLaw) -> FrictionLaw:
    return FrictionLaw(friction_law(value, ParameterError).name)


def law_values(friction: str | FrictionLaw, given: dict[str, Any]) -> tuple[float, ...]:
    """The law's parameter values from ``given`` (name -> value or None), validated.

    A parameter of another law must be absent (``None``) or at its neutral value 0:
    ``delta = 0.5`` with Coulomb friction is an error, not a silently ignored number.
    """
    law = friction_law(friction, ParameterError)
    for name, value in given.items():
        if name in law.parameter_names or value is None:
            continue
        owner = next(o.name for o in friction_laws().values() if name in o.parameter_names)
        if all_law_parameters()[name].default_from is not None:
            raise ParameterError(
                f"{name} is a parameter of friction={owner!r}, not of friction={law.name!r} "
                f"(got {name} = {value})"
            )
        if value != 0.0:
            raise ParameterError(
                f"{name} must be 0 for friction={law.name!r} (got {value}); "
                f"use friction={owner!r} for {name} > 0"
            )
    return law.values(given, ParameterError)


_LAW_PARAMETERS = all_law_parameters()


def _with_law_parameters(cls: type) -> type:
    """Add one field per parameter of the registry's laws (``derivation.friction``).

    Each defaults to ``None``: the chosen law's default from the registry, so the API,
    the command line and the files share one default, and a new law's new parameter
    needs no edit here. ``mu``, the coefficient every law has, is declared in the class.
    """
    for name in _LAW_PARAMETERS:
        if name not in cls.__annotations__:
            cls.__annotations__[name] = "float | None"
            setattr(cls, name, None)
    return cls


@dataclass(frozen=True)
@_with_law_parameters
class Parameters:
    """Dimensionless parameters of the capsule model (paper, Eqs. 6-9 and 13-16).

    Attributes:
        mu: kinetic friction coefficient, ``mu >= 0`` (``mu = 0`` is frictionless); the
            registry's default.
        beta: mass ratio ``m / M`` of one particle to the box, ``> 0``.
        omega: rotor speed ``Omega = omega / omega0``, ``omega0 = sqrt(g / r)``, ``> 0``.
        r: rotor radius [m], ``> 0``; only for SI conversion.
        alpha0: initial rotor angle [rad].
        x0: initial position ``X(0) = x(0) / r``.
        v0: initial velocity ``V(0) = x'(0) / (r omega0)``.
        friction: friction law of the registry: ``"coulomb"``, ``"stribeck"``, ``"static"``.
        eta: smoothing steepness of Eqs. 14-15, ``> 0`` (used by the smoothed solver).
        g: gravitational acceleration [m/s^2], ``> 0``; only for SI conversion.

    And one field per parameter the registry's laws declare beside ``mu`` (today
    ``delta``, the Stribeck decay of Eq. 15, and ``mu_static``, the static coefficient
    of the ``"static"`` law), each ``None`` by default: the chosen law's default from
    the registry (``delta = 2`` for Stribeck, ``0`` for static friction; ``mu_static``
    follows ``mu``). A field keeps what was given, so ``replace(friction=...)`` or
    ``replace(mu=...)`` moves a default along; the values the engines use are
    ``model.friction_parameters``. A parameter of another law must be absent or 0.

    ``model`` is the physics the engines take (``capsule.model.Model``).
    """

    mu: float = _LAW_PARAMETERS["mu"].default
    beta: float = 0.3
    omega: float = 1.7
    r: float = 0.2
    alpha0: float = 0.0
    x0: float = 0.0
    v0: float = 0.0
    friction: FrictionLaw = FrictionLaw.COULOMB
    eta: float = 1e4
    g: float = field(default=STANDARD_GRAVITY)

    def __post_init__(self) -> None:
        checked = {
            "mu": check_range("mu", self.mu, low=0.0),
            "beta": check_range("beta", self.beta, low=0.0, low_inclusive=False),
            "omega": check_range("omega", self.omega, low=0.0, low_inclusive=False),
            "r": check_range("r", self.r, low=0.0, low_inclusive=False),
            "alpha0": _require_finite("alpha0", self.alpha0),
            "x0": _require_finite("x0", self.x0),
            "v0": _require_finite("v0", self.v0),
            "eta": check_range("eta", self.eta, low=0.0, low_inclusive=False),
            "g": check_range("g", self.g, low=0.0, low_inclusive=False),
            "friction": parse_friction(self.friction),
        }
        given = {name: getattr(self, name) for name in _LAW_PARAMETERS}
        given["mu"] = checked["mu"]
        values = law_values(checked["friction"], given)
        law = friction_law(checked["friction"])
        resolved = dict(zip(law.parameter_names, values, strict=True))
        for name, value in given.items():
            # What was given, as the float the law checked (None: the law's default).
            if value is not None:
                checked[name] = resolved.get(name, float(value))
        for name, value in checked.items():
            object.__setattr__(self, name, value)
        model = Model(beta=checked["beta"], law=law, friction=values, eta=checked["eta"])
        object.__setattr__(self, "_model", model)

    @property
    def model(self) -> Model:
        """The physics of these parameters: ``beta``, the friction law and its values, ``eta``."""
        return self._model  # type: ignore[attr-defined]

    # -- derived quantities -------------------------------------------------------
    @property
    def period(self) -> float:
        """Dimensionless excitation period ``tau_p = 2 pi / Omega`` (Eq. 16)."""
        return 2.0 * math.pi / self.omega

    @property
    def omega0(self) -> float:
        """Time scale ``omega0 = sqrt(g / r)`` [rad/s] (Eq. 6)."""
        return math.sqrt(self.g / self.r)

    def replace(self, **changes: Any) -> Parameters:
        """A copy with some fields changed (validated again; an unknown name is a
        ``ParameterError`` listing the fields)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """The fields, with the friction law's parameters as the model resolved them."""
        data = {k: v for k, v in asdict(self).items() if v is not None}
        data["friction"] = self.friction.value
        data.update(self.model.friction_parameters)
        return data

    # -- SI conversion -------------------------------------------------------------
    @property
    def omega_rad_s(self) -> float:
        """Rotor speed [rad/s]."""
        return self.omega * self.omega0

    @property
    def omega_rpm(self) -> float:
        """Rotor speed [rev/min]."""
        return self.omega_rad_s * 60.0 / (2.0 * math.pi)

    def time_s(self, tau: float) -> float:
        """Dimensionless time ``tau`` in seconds."""
        return tau / self.omega0

    def position_m(self, position: float) -> float:
        """Dimensionless position ``X`` in metres."""
        return position * self.r

    def velocity_m_s(self, velocity: float) -> float:
        """Dimensionless velocity ``V`` in m/s."""
        return velocity * self.r * self.omega0

    @classmethod
    def from_si(
        cls,
        *,
        mu: float,
        box_mass_kg: float,
        particle_mass_kg: float,
        r_m: float,
        omega_rad_s: float | None = None,
        rpm: float | None = None,
        g: float = STANDARD_GRAVITY,
        x0_m: float = 0.0,
        v0_m_s: float = 0.0,
        **others: Any,
    ) -> Parameters:
        """Build dimensionless parameters from SI quantities; give one of ``omega_rad_s``, ``rpm``."""
        if (omega_rad_s is None) == (rpm is None):
            raise ParameterError("give exactly one of omega_rad_s or rpm")
        box = check_range("box_mass_kg", box_mass_kg, low=0.0, low_inclusive=False)
        particle = check_range("particle_mass_kg", particle_mass_kg, low=0.0, low_inclusive=False)
        r = check_range("r_m", r_m, low=0.0, low_inclusive=False)
        g = check_range("g", g, low=0.0, low_inclusive=False)
        if rpm is None:
            speed = check_range("omega_rad_s", omega_rad_s, low=0.0, low_inclusive=False)
        else:  # checked in the unit given, so the message shows the user's number
            speed = check_range("rpm", rpm, low=0.0, low_inclusive=False) * 2.0 * math.pi / 60.0
        omega0 = math.sqrt(g / r)
        return cls(
            mu=mu,
            beta=particle / box,
            omega=speed / omega0,
            r=r,
            g=g,
            x0=x0_m / r,
            v0=v0_m_s / (r * omega0),
            **others,
        )


def _check_names(names: Any) -> None:
    """Refuse a keyword that is not a field of ``Parameters`` (one line naming them all)."""
    allowed = [f.name for f in fields(Parameters)]
    unknown = [name for name in names if name not in allowed]
    if unknown:
        raise ParameterError(
            f"{unknown[0]!r} is not a parameter of Parameters; the parameters are "
            f"{', '.join(allowed)}"
        )


_DATACLASS_INIT = Parameters.__init__


@functools.wraps(_DATACLASS_INIT)
def _checked_init(self: Parameters, *args: Any, **kwargs: Any) -> None:
    _check_names(kwargs)
    _DATACLASS_INIT(self, *args, **kwargs)


# ``Parameters(Mu=1)`` and ``params.replace(Mu=1)`` name the allowed fields instead of
# Python's "unexpected keyword argument".
Parameters.__init__ = _checked_init  # type: ignore[method-assign]


BASIC_DATASET = Parameters()
