"""Stick (creep) or slip of a smoothed-friction sample: the one rule shared by the
simulator (``capsule.solvers.smoothed``) and the sweep kernel (``capsule.kernels.smoothed``).

The arctan-smoothed laws (Eqs. 14, 15) never hold the box at ``V = 0``: under a
sub-critical force ``|FX| < mu N`` the box *creeps* at the quasi-static speed where the
smoothed friction balances the force, ``mu N (2/pi) arctan(eta V) = |FX|``, i.e.

    V_c = tan(pi |FX| / (2 mu N)) / eta                                   (Coulomb, Eq. 14)

(with Stribeck, Eq. 15, ``arctan(eta V) / (1 + delta |V|)`` is balanced instead; at the
creep speeds ``delta |V| << 1`` and the Coulomb ``V_c`` is within a few per cent).
``V_c`` grows without bound as ``|FX| -> mu N``, so a fixed band ``|V| <= c / eta``
calls creep near the stick-exit angles slip (e.g. backward "slip" of ``V = -0.002`` at
Omega = 1.55 < Omega2, where the exact solver sticks).

Rule: a sample is stick/creep when static friction could hold it, ``|FX| <= mu N`` (the
law's static bound), and
``|V| <= CREEP_FACTOR (V_c + 1/eta)``; otherwise it slips in the direction of ``V``.
The ``1/eta`` floor covers ``FX ~ 0`` (``V_c = 0``) and the transient relaxation to
``V_c``; ``CREEP_FACTOR = 10`` makes the floor the former ``10/eta`` band. A real slip
(``|V| = O(0.1)`` at ``eta = 1e4``) is far above the bound except where the bound
diverges, i.e. where the exact solver itself ends or starts a stick.

Written with ``math`` only so that ``numba.njit`` compiles it unchanged.
"""

from __future__ import annotations

import math

CREEP_FACTOR = 10.0
"""Multiple of ``V_c + 1/eta`` below which a held sample counts as creep (stick)."""

STICK = 0
FORWARD = 1
BACKWARD = -1


def motion_mode(velocity: float, fx: float, hold: float, eta: float) -> int:
    """``STICK`` (0), ``FORWARD`` (+1) or ``BACKWARD`` (-1) for one smoothed sample.

    ``velocity`` is ``V`` [r omega0], ``fx`` the propelling force (Eq. 9a, in ``M g``),
    ``hold`` the static bound at the sample's normal reaction (``mu N`` for Coulomb
    friction) and ``eta`` the smoothing steepness. Self-contained (no calls) so that
    numba compiles it as it is.
    """
    if hold > 0.0 and abs(fx) <= hold:  # static friction could hold the box
        ratio = abs(fx) / hold
        creep_speed = math.tan(0.5 * math.pi * ratio) / eta if ratio < 1.0 else math.inf
        if abs(velocity) <= CREEP_FACTOR * (creep_speed + 1.0 / eta):
            return STICK
    direction = velocity if velocity != 0.0 else fx  # at V = 0 the box slips along FX
    return FORWARD if direction > 0.0 else BACKWARD
