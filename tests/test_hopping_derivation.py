"""The hopping model's derivation (``derivation.hopping``): the planar model as its
contact limit, the take-off phase of Eq. 12, the flight and impact equations."""

from __future__ import annotations

import pytest
import sympy as sp

pytestmark = pytest.mark.slow  # SymPy derivation of the free box, several seconds


def vanishes(expr) -> bool:
    """``expr`` is identically zero (trigonometric sums expanded, fractions cancelled)."""
    expanded = sp.expand(sp.expand_trig(expr))
    return sp.cancel(expanded) == 0 or sp.simplify(expanded) == 0


@pytest.fixture(scope="module")
def eqs():
    from derivation.hopping import free_body_equations

    return free_body_equations()


def test_contact_limit_is_the_prescribed_angle_model(eqs) -> None:
    """With Y = W = Y'' = 0 the free box's equations are derivation.mechanics' (Eqs. 9a-9b)."""
    from derivation.drive import dimensionless_drive
    from derivation.hopping import W, Y, Ydd
    from derivation.mechanics import dimensionless_equations

    planar = dimensionless_equations()
    assert vanishes(eqs.contact_normal_reaction - planar.normal_reaction)
    assert vanishes(eqs.contact_acceleration - planar.acceleration)
    assert vanishes(eqs.horizontal_force - planar.propelling_force)
    drive = dimensionless_drive()
    on_floor = {Y: 0, W: 0, Ydd: 0}
    assert vanishes(eqs.drive_torque.subs(on_floor) - drive.drive_torque)
    assert vanishes(eqs.mechanical_energy.subs(on_floor) - drive.mechanical_energy)


def test_take_off_phase_at_constant_speed_is_eq_12(eqs) -> None:
    """N = 0 at constant speed <=> sin(alpha + pi/4) = (Omegamax / Omega)^2."""
    from derivation.limits import limit_expressions
    from derivation.mechanics import Omega, alpha, alpha_d, alpha_dd, beta

    normal = eqs.contact_normal_reaction.subs({alpha_dd: 0, alpha_d: Omega})
    omega_max = limit_expressions().omega_max
    scaled = normal / (sp.sqrt(2) * beta * Omega**2)
    assert vanishes(scaled - ((omega_max / Omega) ** 2 - sp.sin(alpha + sp.pi / 4)))


def test_flight_accelerations(eqs) -> None:
    """In flight dV/dtau = F_X / ((M + 2m) g) and dW/dtau = F_Y / ((M + 2m) g) - 1."""
    from derivation.mechanics import beta

    fx, fy = eqs.horizontal_force, eqs.vertical_force
    assert vanishes(eqs.flight_x_acceleration - fx / (1 + 2 * beta))
    assert vanishes(eqs.flight_y_acceleration - (fy / (1 + 2 * beta) - 1))
    assert vanishes(fy - fx)  # the counter-rotating pair: F_Y = F_X (paper, Eq. 2)


def test_flight_arc_solves_the_flight_equations(eqs) -> None:
    from derivation.hopping import V0, W0, X0, Y0, flight_arc_expressions, tau0
    from derivation.mechanics import Omega, alpha, alpha0, alpha_d, alpha_dd, tau

    x, v, y, w, ax, ay = flight_arc_expressions()
    at_speed = {alpha_dd: 0, alpha_d: Omega}
    angle = alpha0 + Omega * tau
    assert vanishes(x.diff(tau) - v) and vanishes(y.diff(tau) - w)
    assert vanishes(v.diff(tau) - eqs.flight_x_acceleration.subs(at_speed).subs(alpha, angle))
    assert vanishes(w.diff(tau) - eqs.flight_y_acceleration.subs(at_speed).subs(alpha, angle))
    assert vanishes(v.diff(tau) - ax) and vanishes(w.diff(tau) - ay)
    start = {tau: tau0}
    assert [sp.simplify(q.subs(start)) for q in (x, v, y, w)] == [X0, V0, Y0, W0]


def test_impact_impulses_and_loss(eqs) -> None:
    """Only the floor's impulses act: Delta V, Delta W are the impulses per unit of total mass;
    the loss is the drive's work during the impact minus the jump of E, the kinetic energy
    the box's velocity jump removes."""
    from derivation.hopping import V_minus, V_plus, W_minus, W_plus

    assert vanishes(eqs.horizontal_impulse - (V_plus - V_minus))
    assert vanishes(eqs.vertical_impulse - (W_plus - W_minus))
    kinetic = (V_minus**2 - V_plus**2 + W_minus**2 - W_plus**2) / 2
    assert vanishes(eqs.impact_loss - kinetic)


def test_friction_impulse_measure() -> None:
    """Coulomb: G = |V| / mu, so V+ = V - mu p; Stribeck: dG/d|V| = (1 + delta |V|) / mu."""
    from derivation.friction import COULOMB, STRIBECK
    from derivation.hopping import impulse_measure, kinetic_ratio, speed
    from derivation.mechanics import delta, mu

    assert vanishes(impulse_measure(COULOMB) - speed / mu)
    assert vanishes(kinetic_ratio(STRIBECK) - mu / (1 + delta * speed))
    assert vanishes(impulse_measure(STRIBECK).diff(speed) - (1 + delta * speed) / mu)


def test_generated_hopping_module_is_fresh() -> None:
    """``derivation/generated_hopping.py`` equals a fresh derivation (python -m derivation.hopping)."""
    from derivation.hopping import GENERATED_HOPPING_MODULE, hopping_module_text

    assert GENERATED_HOPPING_MODULE.read_text() == hopping_module_text()
