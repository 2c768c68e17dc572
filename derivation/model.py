"""The derived model as generated numeric functions: the toolkit's one source of equations.

``model_sources()`` lists every function the numerical layers use, each printed from
the SymPy derivation by ``derivation.codegen``. ``numpy_functions()`` and
``casadi_functions()`` bind the same sources to numpy and to CasADi.

Functions (all dimensionless, paper's scaling; primes are ``d/dtau``):

``forces(alpha, alpha_d, alpha_dd, beta)``
    -> ``propelling_force`` FX, ``normal_reaction`` N (Eqs. 9a, 9b with ``alpha''``).
``smoothed_acceleration(V, alpha, alpha_d, alpha_dd, mu, beta, eta, delta)``
    -> ``acceleration`` X'' with arctan-smoothed Stribeck friction (Eq. 15; ``delta = 0``
    is smoothed Coulomb, Eq. 14), ``propelling_force``, ``normal_reaction``.
``smoothed_jacobian(V, alpha, alpha_d, alpha_dd, mu, beta, eta, delta)``
    -> ``acceleration`` (as above) and ``d_acceleration_dV``, its derivative in ``V``
    (the stiff direction; Newton iterations of implicit integrators).
``slip_acceleration(V, alpha, alpha_d, alpha_dd, mu, beta, delta, slip)``
    -> ``acceleration`` X'' in slip with direction ``slip = +-1`` and kinetic friction
    ``slip mu N / (1 + delta |V|)`` (Eq. 7 for ``delta = 0``), ``propelling_force``,
    ``normal_reaction``.
``coulomb_arc(tau, tau0, X0, V0, slip, Omega, alpha0, mu, beta)``
    -> ``X``, ``V``, ``acceleration``: the closed-form Coulomb slip arc at constant
    speed started from ``(tau0, X0, V0)``, by symbolic integration of Eq. (7).
``drive_energy(V, alpha, alpha_d, alpha_dd, Xdd, T, beta, iota)``
    -> ``drive_torque`` on the rotor shaft, ``drive_power``, ``friction_power`` and
    ``mechanical_energy``, in units of ``(M + 2m) g r`` (``derivation.drive``: the rotor
    as a generalised coordinate; ``Xdd`` the box acceleration, ``T`` friction / (M g),
    ``iota = J / ((M + 2m) r^2)``).
``limits(mu, beta, Omega)``
    -> ``omega1``, ``omega2``, ``omega_max``, ``beta1``, ``beta2``, ``beta_max``
    (Eqs. 11, 12; NaN or non-positive where a condition has no solution).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from pathlib import Path

import casadi
import sympy as sp

from derivation import friction
from derivation.codegen import GeneratedSource, casadi_function, generate_source, numpy_function
from derivation.drive import Xdd, dimensionless_drive, iota
from derivation.limits import characteristic_limits
from derivation.mechanics import (
    Omega,
    V,
    alpha,
    alpha0,
    alpha_d,
    alpha_dd,
    beta,
    constant_speed,
    delta,
    dimensionless_equations,
    eta,
    friction_force,
    mu,
    tau,
)

slip = sp.Symbol("slip", real=True)  # slip direction, +1 forward, -1 backward
tau0, X0, V0 = sp.symbols("tau0 X0 V0", real=True)
X = sp.Symbol("X", real=True)


def coulomb_arc_expressions() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """``X(tau), V(tau), X''(tau)`` on a constant-speed Coulomb slip arc (integral of Eq. 7)."""
    eqs = dimensionless_equations()
    kinetic = slip * mu * eqs.normal_reaction
    acceleration = constant_speed(eqs.acceleration.subs(friction_force, kinetic))
    s = sp.Dummy("s", real=True)
    velocity = V0 + sp.integrate(acceleration.subs(tau, s), (s, tau0, tau))
    position = X0 + sp.integrate(velocity.subs(tau, s), (s, tau0, tau))
    return sp.simplify(position), sp.simplify(velocity), sp.simplify(acceleration)


@cache
def derive_sources() -> dict[str, GeneratedSource]:
    """Derive and print every function of the model (slow: several seconds of SymPy)."""
    eqs = dimensionless_equations()
    fx, normal = eqs.propelling_force, eqs.normal_reaction
    kinematics = (alpha, alpha_d, alpha_dd)
    smoothed = eqs.acceleration.subs(friction_force, friction.smoothed_stribeck(V, normal))
    kinetic = eqs.acceleration.subs(friction_force, slip * mu * normal / (1 + delta * sp.Abs(V)))
    arc_x, arc_v, arc_a = coulomb_arc_expressions()
    drive = dimensionless_drive()
    lim = characteristic_limits()
    sources = [
        generate_source(
            "forces",
            (*kinematics, beta),
            {"propelling_force": fx, "normal_reaction": normal},
        ),
        generate_source(
            "smoothed_acceleration",
            (V, *kinematics, mu, beta, eta, delta),
            {"acceleration": smoothed, "propelling_force": fx, "normal_reaction": normal},
        ),
        generate_source(
            "smoothed_jacobian",
            (V, *kinematics, mu, beta, eta, delta),
            {"acceleration": smoothed, "d_acceleration_dV": sp.diff(smoothed, V)},
        ),
        generate_source(
            "slip_acceleration",
            (V, *kinematics, mu, beta, delta, slip),
            {"acceleration": kinetic, "propelling_force": fx, "normal_reaction": normal},
        ),
        generate_source(
            "friction_force",
            (V, *kinematics, mu, beta, eta, delta),
            {
                # T of the smoothed law (Eq. 15; delta = 0 is Eq. 14) and its eta -> infinity
                # limit, the kinetic friction mu N sgn(V) / (1 + delta |V|) (Eq. 13).
                "smoothed_friction": friction.smoothed_stribeck(V, normal),
                "kinetic_friction": mu * normal * sp.sign(V) / (1 + delta * sp.Abs(V)),
                "normal_reaction": normal,
            },
        ),
        generate_source(
            "coulomb_arc",
            (tau, tau0, X0, V0, slip, Omega, alpha0, mu, beta),
            {"X": arc_x, "V": arc_v, "acceleration": arc_a},
        ),
        generate_source(
            "drive_energy",
            (V, *kinematics, Xdd, friction_force, beta, iota),
            {
                "drive_torque": drive.drive_torque,
                "drive_power": drive.drive_power,
                "friction_power": drive.friction_power,
                "mechanical_energy": drive.mechanical_energy,
            },
        ),
        generate_source(
            "limits",
            (mu, beta, Omega),
            {name: lim.as_dict()[name] for name in LIMIT_NAMES},
        ),
    ]
    return {s.name: s for s in sources}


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


@cache
def model_sources() -> dict[str, GeneratedSource]:
    """Every function of the model, as printed from the derivation (loaded from the cache)."""
    from derivation.generated_sources import SOURCES

    return {
        name: GeneratedSource(name, tuple(arguments), tuple(outputs), source)
        for name, (arguments, outputs, source) in SOURCES.items()
    }


@cache
def numpy_functions() -> dict[str, Callable]:
    """The model's functions over numpy (scalars or arrays); numba-compilable."""
    return {name: numpy_function(src) for name, src in model_sources().items()}


@cache
def casadi_functions() -> dict[str, casadi.Function]:
    """The model's functions as named-input ``casadi.Function`` objects."""
    return {name: casadi_function(src) for name, src in model_sources().items()}
