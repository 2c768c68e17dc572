"""The friction-law registry: every law the toolkit knows, as symbolic expressions.

Each law declares its parameters (name, allowed range, default, units, meaning) and
gives, with forces divided by ``M g`` (paper, Eq. 6):

* ``kinetic``: the friction force ``T`` in slip, in the sliding velocity ``V`` and the
  normal reaction ``N`` (``sgn V`` gives the direction; Eqs. 4, 13, 15 with ``eta -> oo``);
* ``smoothed``: its arctan-smoothed form with steepness ``eta`` (Eqs. 14, 15), which the
  smoothed solvers integrate and which tends to ``kinetic`` as ``eta -> oo``;
* ``static_bound``: the largest ``|T|`` static friction can supply, so the box sticks
  while ``|FX| <= static_bound`` (Eq. 4);
* ``closed_form_when``: the parameter values under which the kinetic force does not
  depend on ``V``, so a slip arc at constant rotor speed has the closed form
  ``coulomb_arc`` (``{}``: always; ``None``: never).

``derivation.model`` prints the same set of functions for every law, with one argument
convention: the model's arguments first, then the law's parameters in declared order
(``FRICTION_LAWS[name].parameters``). The engines ask the law for them and never branch on its
name, so a law added here reaches the simulators, the map kernels and the optimal
control once ``python -m derivation.generate`` has been run.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from derivation.mechanics import V, delta, eta, mu

normal = sp.Symbol("N", real=True)
mu_static = sp.Symbol("mu_static", nonnegative=True)


@dataclass(frozen=True)
class LawParameter:
    """One parameter of a friction law (dimensionless unless ``units`` says otherwise).

    ``default_from`` names another parameter whose value is the default (``mu_static``
    defaults to ``mu``); ``default`` is then ``None``.
    """

    name: str
    symbol: sp.Symbol
    default: float | None
    low: float
    doc: str
    units: str = "1"
    low_inclusive: bool = True
    default_from: str | None = None

    @property
    def flag(self) -> str:
        """The command-line option, ``--mu-static`` for ``mu_static``."""
        return "--" + self.name.replace("_", "-")

    def range_text(self) -> str:
        return f"{self.name} {'>=' if self.low_inclusive else '>'} {self.low:g}"


@dataclass(frozen=True, eq=False)
class Law:
    """A friction law: parameters and expressions in ``V``, ``N``, ``eta`` (module docstring)."""

    name: str
    summary: str
    parameters: tuple[LawParameter, ...]
    kinetic: sp.Expr
    smoothed: sp.Expr
    static_bound: sp.Expr
    closed_form_when: dict | None = None
    # (expression >= 0 must hold, message): relations between the parameters.
    relations: tuple[tuple[sp.Expr, str], ...] = field(default=())

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(p.symbol for p in self.parameters)


MU = LawParameter("mu", mu, 0.4, 0.0, "kinetic friction coefficient (the paper's mu; Eqs. 4, 13)")
DELTA = LawParameter(
    "delta", delta, 2.0, 0.0, "Stribeck decay of the kinetic friction with |V| (Eq. 15)"
)
DELTA_OFF = LawParameter(
    "delta", delta, 0.0, 0.0, "Stribeck decay of the kinetic friction with |V| (Eq. 15); 0: none"
)
MU_STATIC = LawParameter(
    "mu_static",
    mu_static,
    None,
    0.0,
    "static friction coefficient, >= mu: the box sticks while |FX| <= mu_static N",
    default_from="mu",
)

_arctan = 2 / sp.pi * sp.atan(eta * V)  # the smoothed sgn V of Eqs. 14, 15
_decay = 1 + delta * sp.Abs(V)  # Stribeck's 1 + delta |V| (Eq. 15)

COULOMB = Law(
    name="coulomb",
    summary="Coulomb friction mu N sgn V (Eqs. 4, 13; smoothed: Eq. 14)",
    parameters=(MU,),
    kinetic=mu * normal * sp.sign(V),
    smoothed=mu * normal * _arctan,
    static_bound=mu * normal,
    closed_form_when={},
)
STRIBECK = Law(
    name="stribeck",
    summary="Stribeck friction mu N sgn V / (1 + delta |V|) (Eq. 15 with eta -> oo)",
    parameters=(MU, DELTA),
    kinetic=mu * normal * sp.sign(V) / _decay,
    smoothed=mu * normal * _arctan / _decay,
    static_bound=mu * normal,
    closed_form_when={delta: 0},
)
STATIC = Law(
    name="static",
    summary=(
        "static friction above kinetic: stick while |FX| <= mu_static N, slip against "
        "mu N sgn V / (1 + delta |V|)"
    ),
    parameters=(MU, MU_STATIC, DELTA_OFF),
    kinetic=mu * normal * sp.sign(V) / _decay,
    # The static excess decays over |V| ~ 1/sqrt(eta), much wider than the arctan's
    # 1/eta, so the peak of the smoothed force tends to mu_static N as eta -> oo (and the
    # smoothed motion to the exact one, slowly: the band where they differ shrinks only
    # as 1/sqrt(eta)); at mu_static = mu this is Eq. 15 exactly.
    smoothed=(mu + (mu_static - mu) / (1 + sp.sqrt(eta) * sp.Abs(V))) * normal * _arctan / _decay,
    static_bound=mu_static * normal,
    closed_form_when={delta: 0},
    relations=((mu_static - mu, "mu_static must satisfy mu_static >= mu"),),
)

FRICTION_LAWS: dict[str, Law] = {law.name: law for law in (COULOMB, STRIBECK, STATIC)}
"""Every friction law by name, in a fixed order (its index is the law's code)."""


def law_parameters() -> dict[str, LawParameter]:
    """Every parameter of any law by name (the first declaration of a shared name)."""
    found: dict[str, LawParameter] = {}
    for law in FRICTION_LAWS.values():
        for p in law.parameters:
            found.setdefault(p.name, p)
    return found
