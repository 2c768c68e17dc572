"""The derived model as generated numeric functions: the toolkit's one source of equations.

``model_sources()`` lists every function the numerical layers use, each printed from
the SymPy derivation by ``derivation.codegen``. ``numpy_functions()`` and
``casadi_functions()`` bind the same sources to numpy and to CasADi.

Functions of the mechanics (all dimensionless, paper's scaling; primes are ``d/dtau``):

``forces(alpha, alpha_d, alpha_dd, beta)``
    -> ``propelling_force`` FX, ``normal_reaction`` N (Eqs. 9a, 9b with ``alpha''``).
``limits(mu, beta, Omega)``
    -> ``omega1``, ``omega2``, ``omega_max``, ``beta1``, ``beta2``, ``beta_max``
    (Eqs. 11, 12, with ``mu`` the coefficient that holds the box in stick; NaN or
    non-positive where a condition has no solution).
``drive_energy(V, alpha, alpha_d, alpha_dd, Xdd, T, beta, iota)``
    -> ``drive_torque`` on the rotor shaft, ``drive_power``, ``friction_power`` and
    ``mechanical_energy``, in units of ``(M + 2m) g r`` (``derivation.drive``: the rotor
    as a generalised coordinate; ``Xdd`` the box acceleration, ``T`` friction / (M g),
    ``iota = J / ((M + 2m) r^2)``).

The same set for every friction law ``L`` of ``derivation.friction.FRICTION_LAWS``, named
``L__function``; ``*law`` stands for the law's parameters in declared order:

``static_bound(N, *law)``: the largest ``|T|`` static friction supplies (stick holds
    while ``|FX| <= static_bound``, Eq. 4).
``kinetic_bound(N, *law)``: ``|T|`` of kinetic friction as ``|V| -> 0``.
``slip_acceleration(V, alpha, alpha_d, alpha_dd, beta, slip, *law)``
    -> ``acceleration`` X'' in slip with direction ``slip = +-1`` (Eqs. 7, 13, 15),
    ``propelling_force``, ``normal_reaction``.
``smoothed_acceleration(V, alpha, alpha_d, alpha_dd, beta, eta, *law)``
    -> ``acceleration`` X'' with the law's smoothed form (Eqs. 14, 15),
    ``propelling_force``, ``normal_reaction``.
``smoothed_jacobian(V, alpha, alpha_d, alpha_dd, beta, eta, *law)``
    -> ``acceleration`` (as above) and ``d_acceleration_dV``, its derivative in ``V``
    (the stiff direction; Newton iterations of implicit integrators).
``friction_force(V, alpha, alpha_d, alpha_dd, beta, eta, *law)``
    -> ``smoothed_friction``, ``kinetic_friction`` and ``normal_reaction``.
``coulomb_arc(tau, tau0, X0, V0, slip, Omega, alpha0, beta, *law)`` (laws with a
    closed form only) -> ``X``, ``V``, ``acceleration``: the slip arc at constant speed
    started from ``(tau0, X0, V0)``, by symbolic integration of Eq. (7).

The numpy module (``derivation.generated_numpy``) adds, for compiled code, one
dispatcher per function, ``function(law_code, ..., q)`` with the law's parameters in the
array ``q``, and ``has_closed_form(law_code, q)``.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import sympy as sp

from derivation import friction
from derivation.codegen import GeneratedSource, generate_source, render_numpy_module
from derivation.drive import Xdd, dimensionless_drive, iota
from derivation.friction import COULOMB, FRICTION_LAWS, Law
from derivation.limits import limit_expressions
from derivation.mechanics import (
    Omega,
    V,
    alpha,
    alpha0,
    alpha_d,
    alpha_dd,
    beta,
    constant_speed,
    dimensionless_equations,
    eta,
    friction_force,
    mu,
    tau,
)
from derivation.numeric import (  # noqa: F401  (re-exported: bound without SymPy)
    casadi_function,
    casadi_functions,
    model_sources,
    numpy_function,
    numpy_functions,
)

slip = sp.Symbol("slip", real=True)  # slip direction, +1 forward, -1 backward
tau0, X0, V0 = sp.symbols("tau0 X0 V0", real=True)
X = sp.Symbol("X", real=True)


def law_function_name(law: Law, function: str) -> str:
    """The generated name of ``function`` for ``law``: ``coulomb__slip_acceleration``."""
    return f"{law.name}__{function}"


@cache
def coulomb_arc_expressions(law: Law = COULOMB) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """``X(tau), V(tau), X''(tau)`` on a constant-speed slip arc (integral of Eq. 7).

    Under ``law.closed_form_when`` the kinetic force does not depend on ``V``.
    """
    eqs = dimensionless_equations()
    kinetic = law.kinetic.subs(sp.sign(V), slip).subs(law.closed_form_when)
    kinetic = kinetic.subs(friction.normal, eqs.normal_reaction)
    if V in kinetic.free_symbols:
        raise ValueError(f"{law.name}: kinetic friction depends on V under closed_form_when")
    acceleration = constant_speed(eqs.acceleration.subs(friction_force, kinetic))
    s = sp.Dummy("s", real=True)
    velocity = V0 + sp.integrate(acceleration.subs(tau, s), (s, tau0, tau))
    position = X0 + sp.integrate(velocity.subs(tau, s), (s, tau0, tau))
    return sp.simplify(position), sp.simplify(velocity), sp.simplify(acceleration)


def law_sources(law: Law) -> list[GeneratedSource]:
    """The law's set of functions (module docstring), printed from its expressions."""
    eqs = dimensionless_equations()
    fx, normal = eqs.propelling_force, eqs.normal_reaction
    kinematics = (alpha, alpha_d, alpha_dd)
    parameters = law.symbols

    def in_model(expr: sp.Expr) -> sp.Expr:
        return expr.subs(friction.normal, normal)

    smoothed = eqs.acceleration.subs(friction_force, in_model(law.smoothed))
    # The arctan's slope eta / (1 + eta^2 V^2) printed as one factor, for every law: the
    # Coulomb derivative then rounds as the Stribeck one at delta = 0 does (bit for bit).
    slope = eta / (eta**2 * V**2 + 1)
    smoothed_dv = sp.diff(smoothed, V).subs(slope, sp.UnevaluatedExpr(slope))
    kinetic = eqs.acceleration.subs(friction_force, in_model(law.kinetic.subs(sp.sign(V), slip)))
    onset = law.kinetic.subs(sp.sign(V), 1).subs(V, 0)

    def source(function, arguments, outputs):
        return generate_source(law_function_name(law, function), arguments, outputs)

    sources = [
        source("static_bound", (friction.normal, *parameters), {"static_bound": law.static_bound}),
        source("kinetic_bound", (friction.normal, *parameters), {"kinetic_bound": onset}),
        source(
            "slip_acceleration",
            (V, *kinematics, beta, slip, *parameters),
            {"acceleration": kinetic, "propelling_force": fx, "normal_reaction": normal},
        ),
        source(
            "smoothed_acceleration",
            (V, *kinematics, beta, eta, *parameters),
            {"acceleration": smoothed, "propelling_force": fx, "normal_reaction": normal},
        ),
        source(
            "smoothed_jacobian",
            (V, *kinematics, beta, eta, *parameters),
            {"acceleration": smoothed, "d_acceleration_dV": smoothed_dv},
        ),
        source(
            "friction_force",
            (V, *kinematics, beta, eta, *parameters),
            {
                "smoothed_friction": in_model(law.smoothed),
                "kinetic_friction": in_model(law.kinetic),
                "normal_reaction": normal,
            },
        ),
    ]
    if law.relations:
        margins = {f"relation{i}": expr for i, (expr, _) in enumerate(law.relations)}
        sources.append(source("relations", parameters, margins))
    if law.closed_form_when is not None:
        arc_x, arc_v, arc_a = coulomb_arc_expressions(law)
        sources.append(
            source(
                "coulomb_arc",
                (tau, tau0, X0, V0, slip, Omega, alpha0, beta, *parameters),
                {"X": arc_x, "V": arc_v, "acceleration": arc_a},
            )
        )
    return sources


@cache
def derive_sources() -> dict[str, GeneratedSource]:
    """Derive and print every function of the model (slow: several seconds of SymPy)."""
    eqs = dimensionless_equations()
    fx, normal = eqs.propelling_force, eqs.normal_reaction
    lim = limit_expressions()
    drive = dimensionless_drive()
    sources = [
        generate_source(
            "forces",
            (alpha, alpha_d, alpha_dd, beta),
            {"propelling_force": fx, "normal_reaction": normal},
        ),
        generate_source(
            "limits",
            (mu, beta, Omega),
            {name: lim.as_dict()[name] for name in LIMIT_NAMES},
        ),
        generate_source(
            "drive_energy",
            (V, alpha, alpha_d, alpha_dd, Xdd, friction_force, beta, iota),
            {
                "drive_torque": drive.drive_torque,
                "drive_power": drive.drive_power,
                "friction_power": drive.friction_power,
                "mechanical_energy": drive.mechanical_energy,
            },
        ),
    ]
    for law in FRICTION_LAWS.values():
        sources.extend(law_sources(law))
    return {s.name: s for s in sources}


LAW_FUNCTIONS = (
    "static_bound",
    "kinetic_bound",
    "slip_acceleration",
    "smoothed_acceleration",
    "smoothed_jacobian",
    "friction_force",
    "coulomb_arc",
    "relations",
)
"""The functions generated for every law (``coulomb_arc`` where a closed form exists,
``relations`` where the parameters must satisfy relations: one margin >= 0 each)."""


def dispatcher_module_text(sources: dict[str, GeneratedSource]) -> str:
    """Dispatchers over the law code for compiled code (module docstring), as source."""
    lines = [
        f"LAW_NAMES = {tuple(FRICTION_LAWS)!r}",
        "",
        "# name -> summary, parameters (name, default, low, low_inclusive, default_from,",
        "# units, doc), closed_form_when (parameter -> value, or None), relations (messages).",
        f"FRICTION_LAW_DATA = {law_data()!r}",
        "",
    ]
    laws = list(FRICTION_LAWS.values())
    for function in LAW_FUNCTIONS:
        if function == "relations":  # checked in Python only, where the messages are
            continue
        owner = next(law for law in laws if law_function_name(law, function) in sources)
        example = sources[law_function_name(owner, function)]
        common = example.arguments[: len(example.arguments) - len(owner.parameters)]
        missing = "(" + "".join("np.nan, " for _ in example.outputs).rstrip() + ")"
        lines.append(f"\n\ndef {function}(law, {', '.join(common)}, q):")
        for code, law in enumerate(laws):
            name = law_function_name(law, function)
            keyword = "if" if code == 0 else "elif"
            values = ", ".join(f"q[{i}]" for i in range(len(law.parameters)))
            if name in sources:
                call = f"{name}({', '.join(common)}, {values})"
            else:
                call = missing
            lines.append(f"    {keyword} law == {code}:")
            lines.append(f"        return {call}")
        lines.append(f"    return {missing}")
    lines.append("\n\ndef has_closed_form(law, q):")
    for code, law in enumerate(laws):
        keyword = "if" if code == 0 else "elif"
        if law.closed_form_when is None:
            test = "False"
        else:
            index = {p.symbol: i for i, p in enumerate(law.parameters)}
            test = (
                " and ".join(
                    f"q[{index[symbol]}] == {float(value)!r}"
                    for symbol, value in law.closed_form_when.items()
                )
                or "True"
            )
        lines.append(f"    {keyword} law == {code}:")
        lines.append(f"        return {test}")
    lines.append("    return False")
    return "\n".join(lines) + "\n"


def law_data() -> dict[str, dict]:
    """The registry as plain data, for code that must not import SymPy."""
    data = {}
    for law in FRICTION_LAWS.values():
        closed = law.closed_form_when
        data[law.name] = {
            "summary": law.summary,
            "parameters": tuple(
                (p.name, p.default, p.low, p.low_inclusive, p.default_from, p.units, p.doc)
                for p in law.parameters
            ),
            "closed_form_when": None
            if closed is None
            else {str(symbol): float(value) for symbol, value in closed.items()},
            "relations": tuple(message for _, message in law.relations),
        }
    return data


def numpy_module_text() -> str:
    """The text of ``generated_numpy.py`` from a fresh derivation."""
    sources = derive_sources()
    return render_numpy_module(sources, dispatcher_module_text(sources))


LIMIT_NAMES = ("omega1", "omega2", "omega_max", "beta1", "beta2", "beta_max")
GENERATED_MODULE = Path(__file__).with_name("generated_sources.py")


def render_generated_module(sources: dict[str, GeneratedSource]) -> str:
    """The text of ``generated_sources.py``: the printed sources, as data."""
    lines = [
        '"""Generated by ``python -m derivation.generate`` from the SymPy derivation; do not edit.',
        "",
        "A test re-derives every source and checks this file is up to date.",
        '"""',
        "",
        "SOURCES = {",
    ]
    for name, src in sources.items():
        lines.append(f"    {name!r}: (")
        lines.append(f"        {src.arguments!r},")
        lines.append(f"        {src.outputs!r},")
        lines.append('        """\\\n' + src.source + '""",')
        lines.append("    ),")
    lines.append("}")
    return "\n".join(lines) + "\n"
