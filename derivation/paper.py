"""The paper's printed equations and numbers, typed from the paper (its formulas restated cleanly) as references.

These are the *references* the derivation is checked against, never used for
computation.
"""

from __future__ import annotations

import sympy as sp

from derivation.mechanics import M, Omega, V, alpha, alpha0, beta, g, m, mu, r, t, tau

omega = sp.Symbol("omega", positive=True)  # rotor speed [rad/s]
xdot = sp.Symbol("xdot", real=True)

# Eq. (2): inertial force components at constant speed.
eq2_force = m * r * omega**2 * (sp.sin(omega * t) + sp.cos(omega * t))
# Eq. (5): the dimensional equation of motion, (M + 2m) x'' = ...
eq5_rhs = m * r * omega**2 * (sp.sin(omega * t) + sp.cos(omega * t)) * (
    1 + mu * sp.sign(xdot)
) - mu * (M + 2 * m) * g * sp.sign(xdot)
# Eq. (7): the dimensionless equation of motion, X'' = ...
eq7_rhs = beta * Omega**2 / (1 + 2 * beta) * (sp.sin(Omega * tau) + sp.cos(Omega * tau)) * (
    1 + mu * sp.sign(V)
) - mu * sp.sign(V)
# Eqs. (9a), (9b): propelling force and normal reaction scaled by M g.
eq9a_propelling_force = beta * Omega**2 * (sp.sin(alpha) + sp.cos(alpha))
eq9b_normal_reaction = 1 + 2 * beta - beta * Omega**2 * (sp.sin(alpha) + sp.cos(alpha))
# Eqs. (11), (12): characteristic speeds.
eq11_omega1 = sp.sqrt(mu * (1 + 2 * beta) / (sp.sqrt(2) * (1 + mu) * beta))
eq11_omega2 = sp.sqrt(mu * (1 + 2 * beta) / (sp.sqrt(2) * (1 - mu) * beta))
eq12_omega_max = sp.sqrt((1 + 2 * beta) / (sp.sqrt(2) * beta))

# Printed values for the basic dataset (Sec. 3) and at Omega = 1.7 (Sec. 4).
BASIC = {mu: sp.Rational(2, 5), beta: sp.Rational(3, 10), Omega: sp.Rational(17, 10), alpha0: 0}
PRINTED_LIMITS = {
    "omega1": 1.04,
    "omega2": 1.59,
    "omega_max": 1.94,
    "beta2": 0.24,
    "beta_max": 0.48,
}

# Table 1 (Coulomb, eta = 1e4, mu = 0.4, beta = 0.3, k = 2): Omega -> (tau_p, Xp, Vp).
TABLE1 = {
    1.30: (4.83, 0.242, 0.050),
    1.59: (3.96, 0.629, 0.159),
    1.70: (3.70, 0.756, 0.205),
    1.94: (3.24, 0.979, 0.303),
}
