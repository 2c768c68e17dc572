"""Hopping: the box's height ``y >= 0`` free, the floor a unilateral constraint.

The same Lagrangian as ``derivation.mechanics`` and ``derivation.drive`` (box ``x, y``,
two particles on a prescribed rotor angle ``a(t)``, rotor inertia ``J``), with ``y`` kept
as a coordinate instead of being held at zero. Generalised forces ``Q_x = -T``
(friction), ``Q_y = N`` (the floor's reaction, ``N >= 0``, zero unless ``y = 0``) and
``Q_a = Q`` (the drive torque).

Phases, in the paper's scaling (Eq. 6: ``tau = omega0 t``, ``X = x / r``, ``Y = y / r``,
``V = X'``, ``W = Y'``; forces over ``M g``):

* contact (``Y = W = 0``): the prescribed-angle model of ``derivation.mechanics``,
  ``N = 1 + 2 beta - FY`` while ``N >= 0`` (Eq. 9b; ``FY = FX`` for this rotor pair);
* take-off: ``N`` would become negative. At constant speed ``N = 0`` is
  ``sin(alpha + pi/4) = (Omegamax / Omega)^2`` (Eq. 12);
* flight (``N = T = 0``): ``X'' = FX / (1 + 2 beta)``, ``Y'' = FY / (1 + 2 beta) - 1``,
  i.e. ``F_X / ((M + 2m) g)`` and ``F_Y / ((M + 2m) g) - 1``;
* landing (``Y = 0``, ``W < 0``): an impact with restitution ``e``. Over the impact only
  the floor's impulses are unbounded, so ``Delta(dL/dq') = int Q_q dt`` gives, per unit of
  total mass, ``W+ = -e W-`` with the normal impulse ``p = (1 + e) |W-|`` (units of
  ``r omega0``) and ``dV/dp = -k(|V|) sgn V`` with ``k = T / N`` the law's kinetic ratio
  (``mu`` for Coulomb): ``G(|V+|) = max(G(|V-|) - p, 0)`` with ``G(V) = int_0^V du / k(u)``,
  so ``V+ = sgn(V) max(|V| - mu p, 0)`` for Coulomb.

The drive's impulse over an impact, ``Delta(dL/da')``, times ``A'`` is the work the
prescribed rotor does then; the impact's loss is that work minus the jump of the
mechanical energy, ``(V-^2 - V+^2 + W-^2 - W+^2) / 2`` in units of ``(M + 2m) g r``.

``python -m derivation.hopping`` prints the functions into ``derivation/generated_hopping.py``
(numpy, no SymPy at run time); a test re-derives them and checks that file is up to date.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import sympy as sp

from derivation import friction
from derivation.codegen import NUMPY_MODULE_HEADER, GeneratedSource, generate_source
from derivation.codegen import render_numpy_module as _render_numpy_module
from derivation.drive import J, Xdd, drive_torque_symbol, iota
from derivation.friction import FRICTION_LAWS, Law
from derivation.mechanics import (
    M,
    Omega,
    V,
    X,
    alpha,
    alpha0,
    alpha_d,
    alpha_dd,
    beta,
    friction_force,
    g,
    m,
    particle_positions,
    r,
    t,
    tau,
)

# Dimensionless height, vertical velocity and acceleration of the box; the impact's
# restitution and the states just before (minus) and after (plus) it.
Y, W, Ydd = sp.symbols("Y W Ydd", real=True)
restitution = sp.Symbol("e", nonnegative=True)
V_minus, W_minus, V_plus, W_plus = sp.symbols("V_minus W_minus V_plus W_plus", real=True)
tau0, X0, V0, Y0, W0 = sp.symbols("tau0 X0 V0 Y0 W0", real=True)
# The rotor's angle and speed at the start ``tau0`` of a flight (``alpha``, ``alpha_d``
# are their values at ``tau``).
alpha_start, alpha_d_start = sp.symbols("alpha_start alpha_d_start", real=True)
speed = sp.Symbol("speed", nonnegative=True)  # |V| along a friction impulse
normal_symbol = sp.Symbol("N", real=True)


@dataclass(frozen=True)
class FreeBodyEquations:
    """Lagrange's equations with ``x, y, a`` coordinates, dimensionless (module docstring).

    Expressions in ``V, W, Y, alpha, alpha_d, alpha_dd, Xdd, Ydd, T, N, beta, iota``.
    """

    lagrangian: sp.Expr  # SI, functions of t
    horizontal_force: sp.Expr  # FX = F_x / (M g)
    vertical_force: sp.Expr  # FY = F_y / (M g)
    contact_normal_reaction: sp.Expr  # N / (M g) with Y = W = Y'' = 0
    contact_acceleration: sp.Expr  # X'' in contact, in T
    flight_x_acceleration: sp.Expr  # X'' with N = T = 0
    flight_y_acceleration: sp.Expr  # Y'' with N = T = 0
    drive_torque: sp.Expr  # Q / ((M + 2m) g r), in Xdd and Ydd
    mechanical_energy: sp.Expr  # E / ((M + 2m) g r)
    friction_power: sp.Expr  # T V / (1 + 2 beta)
    horizontal_impulse: sp.Expr  # Delta(dL/dx') per (M + 2m) r omega0, in V_minus, V_plus
    vertical_impulse: sp.Expr  # Delta(dL/dy') per (M + 2m) r omega0
    rotor_impulse: sp.Expr  # Delta(dL/da') per (M + 2m) g r / omega0
    impact_drive_work: sp.Expr  # A' * rotor_impulse, units (M + 2m) g r
    impact_loss: sp.Expr  # impact_drive_work - Delta E
    horizontal_momentum: sp.Expr  # dL/dx' per (M + 2m) r omega0, in V, alpha, alpha_d
    vertical_momentum: sp.Expr  # dL/dy' per (M + 2m) r omega0, in W, alpha, alpha_d


@cache
def free_body_equations() -> FreeBodyEquations:
    """Derive the equations of the free box from the Lagrangian (SI, then Eq. 6 scaling)."""
    x = sp.Function("x", real=True)(t)
    y = sp.Function("y", real=True)(t)
    a = sp.Function("alpha", real=True)(t)
    p1, p2 = particle_positions(x, y, a)
    v1, v2 = p1.diff(t), p2.diff(t)
    kinetic = (
        sp.Rational(1, 2) * M * (x.diff(t) ** 2 + y.diff(t) ** 2)
        + sp.Rational(1, 2) * m * (v1.dot(v1) + v2.dot(v2))
        + sp.Rational(1, 2) * J * a.diff(t) ** 2
    )
    potential = g * (M * y + m * p1[1] + m * p2[1])
    lagrangian = kinetic - potential

    def momentum(q):
        return lagrangian.diff(q.diff(t))

    def euler_lagrange(q):
        return sp.diff(momentum(q), t) - lagrangian.diff(q)

    omega0 = sp.sqrt(g / r)
    derivatives = {
        x.diff(t, 2): r * omega0**2 * Xdd,
        y.diff(t, 2): r * omega0**2 * Ydd,
        x.diff(t): r * omega0 * V,
        y.diff(t): r * omega0 * W,
        a.diff(t, 2): omega0**2 * alpha_dd,
        a.diff(t): omega0 * alpha_d,
    }
    scale = {m: beta * M, J: iota * (M + 2 * beta * M) * r**2}

    def to_dimensionless(expr, unit):
        expr = expr.subs(derivatives).subs({x: r * X, y: r * Y}).subs(a, alpha)
        # cancel() is enough here (polynomial in the states, the scales cancel) and far
        # cheaper than simplify().
        return sp.expand(sp.cancel(sp.expand(expr.subs(scale) / unit.subs(scale))))

    force_unit = M * g
    # Equations of the box per M g: EL_x = -T, EL_y = N (T, N in units of M g).
    box_x = to_dimensionless(euler_lagrange(x), force_unit) + friction_force
    box_y = to_dimensionless(euler_lagrange(y), force_unit) - normal_symbol
    solved = sp.solve([box_x, box_y], [Xdd, Ydd], dict=True)[0]
    # The inertial forces: what the box's equations carry besides (1 + 2 beta) q'' and gravity.
    horizontal = sp.expand(sp.expand_trig(-(box_x - friction_force - (1 + 2 * beta) * Xdd)))
    vertical = sp.expand(
        sp.expand_trig(-(box_y + normal_symbol - (1 + 2 * beta) * Ydd - (1 + 2 * beta)))
    )
    contact = {Y: 0, W: 0, Ydd: 0}
    contact_normal = sp.expand(sp.solve(box_y.subs(contact), normal_symbol)[0])
    contact_acc = sp.factor(solved[Xdd].subs(normal_symbol, contact_normal))
    flight = {normal_symbol: 0, friction_force: 0}
    energy_unit = (M + 2 * m) * g * r
    rotor = to_dimensionless(euler_lagrange(a), energy_unit)
    torque = sp.collect(
        sp.expand(sp.expand_trig(sp.solve(rotor - drive_torque_symbol, drive_torque_symbol)[0])),
        [alpha_dd, Xdd, Ydd],
        sp.factor,
    )
    energy = sp.collect(
        sp.expand(sp.expand_trig(to_dimensionless(kinetic + potential, energy_unit))),
        [alpha_d, V, W],
        lambda coefficient: sp.factor(sp.trigsimp(coefficient)),
    )

    # Impulses: Delta(dL/dq') between the states just before and after an impact (the
    # positions, the rotor angle and its speed do not jump).
    impulse_unit = (M + 2 * m) * r * omega0
    rotor_unit = energy_unit / omega0

    def jump(q, unit):
        p = to_dimensionless(momentum(q), unit)
        return sp.cancel(
            sp.expand(p.subs({V: V_plus, W: W_plus}) - p.subs({V: V_minus, W: W_minus}))
        )

    def dimensionless_momentum(q):
        return sp.expand(sp.expand_trig(to_dimensionless(momentum(q), impulse_unit)))

    rotor_jump = sp.factor(jump(a, rotor_unit))
    drive_work = sp.factor(alpha_d * rotor_jump)
    energy_jump = energy.subs({V: V_plus, W: W_plus}) - energy.subs({V: V_minus, W: W_minus})
    return FreeBodyEquations(
        lagrangian=lagrangian,
        horizontal_force=horizontal,
        vertical_force=vertical,
        contact_normal_reaction=contact_normal,
        contact_acceleration=contact_acc,
        flight_x_acceleration=sp.factor(solved[Xdd].subs(flight)),
        flight_y_acceleration=sp.factor(solved[Ydd].subs(flight)),
        drive_torque=torque,
        mechanical_energy=energy,
        friction_power=friction_force * V / (1 + 2 * beta),
        horizontal_impulse=jump(x, impulse_unit),
        vertical_impulse=jump(y, impulse_unit),
        rotor_impulse=rotor_jump,
        impact_drive_work=drive_work,
        impact_loss=sp.factor(sp.expand(sp.expand_trig(drive_work - energy_jump))),
        horizontal_momentum=dimensionless_momentum(x),
        vertical_momentum=dimensionless_momentum(y),
    )


def kinetic_ratio(law: Law) -> sp.Expr:
    """``k(speed) = T / N`` of the law's kinetic friction at sliding speed ``speed >= 0``."""
    ratio = law.kinetic.subs(sp.sign(V), 1).subs(V, speed).subs(friction.normal, 1)
    return sp.simplify(ratio)


def impulse_measure(law: Law) -> sp.Expr:
    """``G(speed) = int_0^speed du / k(u)``: the normal impulse that stops a slide at ``speed``.

    Along a friction impulse ``d|V| = -k(|V|) dp``, so ``G(|V|)`` falls by ``p``.
    """
    u = sp.Dummy("u", nonnegative=True)
    return sp.simplify(sp.integrate(1 / kinetic_ratio(law).subs(speed, u), (u, 0, speed)))


@cache
def flight_arc_expressions() -> tuple[sp.Expr, ...]:
    """``X, V, Y, W, X'', Y''`` in flight at constant speed from ``(tau0, X0, V0, Y0, W0)``."""
    eqs = free_body_equations()
    at_speed = {alpha_dd: 0, alpha_d: Omega}
    s = sp.Dummy("s", real=True)
    results = []
    for acceleration, (q0, v0) in (
        (eqs.flight_x_acceleration, (X0, V0)),
        (eqs.flight_y_acceleration, (Y0, W0)),
    ):
        acc = acceleration.subs(at_speed).subs(alpha, alpha0 + Omega * tau)
        velocity = v0 + sp.integrate(sp.expand(acc.subs(tau, s)), (s, tau0, tau))
        position = q0 + sp.integrate(sp.expand(velocity.subs(tau, s)), (s, tau0, tau))
        results.append(tuple(sp.factor(sp.expand(q)) for q in (position, velocity, acc)))
    (x_, v_, ax), (y_, w_, ay) = results
    return x_, v_, y_, w_, ax, ay


@cache
def flight_program_expressions() -> tuple[sp.Expr, ...]:
    """``X, V, Y, W`` in flight under any rotor program ``alpha(tau)``, in closed form.

    In flight ``Q_x = 0`` and ``Q_y = N = 0``: the horizontal momentum ``dL/dx'`` is
    conserved and the vertical one falls at the rate of the weight (``-1`` per unit of
    ``tau`` in units of ``(M + 2m) r omega0``). Both are ``V`` (``W``) plus a term
    ``alpha_d h(alpha)`` of the particles, so the velocities depend on the rotor's state
    at ``tau`` and at the flight's start only, and the positions on ``H(alpha) = int h``:
    no integration of the ``alpha''`` terms is needed (``flight_program_check`` verifies
    the second derivatives against ``flight_x_acceleration`` and ``flight_y_acceleration``).
    Arguments: ``tau, tau0, X0, V0, Y0, W0`` and the rotor's ``alpha, alpha_d`` at ``tau``
    and ``alpha_start, alpha_d_start`` at ``tau0``.
    """
    eqs = free_body_equations()
    results = []
    for momentum, (q0, v0, speed_symbol, gravity) in (
        (eqs.horizontal_momentum, (X0, V0, V, 0)),
        (eqs.vertical_momentum, (Y0, W0, W, 1)),
    ):
        coefficient = sp.diff(momentum, speed_symbol)  # 1 per unit of total mass
        offset = sp.expand(momentum - coefficient * speed_symbol)
        h = sp.diff(offset, alpha_d)
        if sp.simplify(offset - h * alpha_d) != 0 or sp.diff(coefficient, alpha) != 0:
            raise ValueError("the momentum is not speed + alpha_d h(alpha)")
        antiderivative = sp.integrate(h, alpha)
        start = {alpha: alpha_start, alpha_d: alpha_d_start}
        elapsed = tau - tau0
        velocity = v0 + (offset.subs(start) - offset) / coefficient - gravity * elapsed
        position = (
            q0
            + (v0 + offset.subs(start) / coefficient) * elapsed
            - (antiderivative - antiderivative.subs(start)) / coefficient
            - gravity * elapsed**2 / 2
        )
        results.append((sp.factor(sp.expand(position)), sp.factor(sp.expand(velocity))))
    (x_, v_), (y_, w_) = results
    return x_, v_, y_, w_


def flight_program_check() -> tuple[sp.Expr, sp.Expr, sp.Expr, sp.Expr]:
    """Residuals of ``flight_program_expressions`` along a symbolic rotor ``a(tau)``.

    ``(X' - V, V' - X''_flight, Y' - W, W' - Y''_flight)`` with ``alpha = a(tau)``,
    ``alpha_d = a'``, ``alpha_dd = a''``; each simplifies to 0 if the closed form is right.
    At ``tau = tau0`` the states equal ``X0, V0, Y0, W0`` (checked by the test).
    """
    eqs = free_body_equations()
    a = sp.Function("a", real=True)(tau)
    along = {alpha: a, alpha_d: a.diff(tau)}
    rates = {alpha_dd: a.diff(tau, 2), alpha_d: a.diff(tau), alpha: a}
    x_, v_, y_, w_ = (q.subs(along) for q in flight_program_expressions())
    ax = eqs.flight_x_acceleration.subs(rates)
    ay = eqs.flight_y_acceleration.subs(rates)
    return tuple(
        sp.simplify(sp.expand(residual))
        for residual in (x_.diff(tau) - v_, v_.diff(tau) - ax, y_.diff(tau) - w_, w_.diff(tau) - ay)
    )


@cache
def hopping_sources() -> dict[str, GeneratedSource]:
    """Every function of the hopping model, printed from the derivation."""
    eqs = free_body_equations()
    kinematics = (alpha, alpha_d, alpha_dd)
    arc = flight_arc_expressions()
    sources = [
        generate_source(
            "hopping_forces",
            (*kinematics, beta),
            {
                "horizontal_force": eqs.horizontal_force,
                "vertical_force": eqs.vertical_force,
                "normal_reaction": eqs.contact_normal_reaction,
            },
        ),
        generate_source(
            "flight_acceleration",
            (*kinematics, beta),
            {
                "x_acceleration": eqs.flight_x_acceleration,
                "y_acceleration": eqs.flight_y_acceleration,
            },
        ),
        generate_source(
            "flight_arc",
            (tau, tau0, X0, V0, Y0, W0, Omega, alpha0, beta),
            dict(zip(("X", "V", "Y", "W", "x_acceleration", "y_acceleration"), arc, strict=True)),
        ),
        generate_source(
            "flight_program",
            (tau, tau0, X0, V0, Y0, W0, alpha, alpha_d, alpha_start, alpha_d_start, beta),
            dict(zip(("X", "V", "Y", "W"), flight_program_expressions(), strict=True)),
        ),
        generate_source(
            "hopping_drive_energy",
            (V, W, Y, *kinematics, Xdd, Ydd, friction_force, beta, iota),
            {
                "drive_torque": eqs.drive_torque,
                "drive_power": eqs.drive_torque * alpha_d,
                "friction_power": eqs.friction_power,
                "mechanical_energy": eqs.mechanical_energy,
            },
        ),
        generate_source(
            "impact",
            (V_minus, W_minus, V_plus, W_plus, alpha, alpha_d, beta, iota),
            {"drive_work": eqs.impact_drive_work, "loss": eqs.impact_loss},
        ),
    ]
    for law in FRICTION_LAWS.values():
        sources.append(
            generate_source(
                f"{law.name}__impact_friction",
                (speed, *law.symbols),
                {"kinetic_ratio": kinetic_ratio(law), "impulse_measure": impulse_measure(law)},
            )
        )
    return {s.name: s for s in sources}


GENERATED_HOPPING_MODULE = Path(__file__).with_name("generated_hopping.py")
HOPPING_MODULE_HEADER = '''"""The hopping model's functions over numpy. Generated by ``python -m derivation.hopping``
from the SymPy derivation (``derivation.hopping``); do not edit.

A test re-derives every function and checks this file is up to date.
"""

# ruff: noqa
# fmt: off

import numpy as np
'''


CASADI_BINDING = '''
def casadi_functions():
    """The same functions as ``casadi.Function`` objects (the sources bound to CasADi by
    ``derivation.numeric.casadi_function``; names with ``__`` get one ``_``). Cached."""
    global _CASADI
    if _CASADI is None:
        from derivation.numeric import GeneratedSource, casadi_function

        _CASADI = {
            name: casadi_function(GeneratedSource(name, ARGUMENTS[name], OUTPUTS[name], text))
            for name, text in SOURCES.items()
        }
    return _CASADI


_CASADI = None
'''


def hopping_module_text() -> str:
    """The text of ``generated_hopping.py`` from a fresh derivation.

    Beside the numpy functions it holds their source text (``SOURCES``) and
    ``casadi_functions()``, which binds that text to CasADi for the optimal control
    (the same printed expressions, one source of truth).
    """
    sources = hopping_sources()
    texts = "".join(f"    {name!r}: {src.source!r},\n" for name, src in sources.items())
    extra = f"SOURCES = {{\n{texts}}}\n\n{CASADI_BINDING}"
    text = _render_numpy_module(sources, extra)
    return HOPPING_MODULE_HEADER + text[len(NUMPY_MODULE_HEADER) :]


def main() -> None:
    GENERATED_HOPPING_MODULE.write_text(hopping_module_text())
    print(f"wrote {GENERATED_HOPPING_MODULE}")


if __name__ == "__main__":
    main()
