"""The derived model functions compiled with numba, plus per-point constants of the exact solver.

Every equation comes from ``derivation.generated_numpy`` (printed from the SymPy
derivation into a module, so numba can cache it) and is jitted as it is; nothing is
retyped here. The friction law enters as its code ``law`` (its index in the registry)
and its parameter values ``q`` (an array, the law's declared order): the generated
dispatchers call the law's own functions, so no kernel names a friction parameter.
What this module adds is
numerics: root finding of the stick-exit angles on the monotone pieces of the
propelling force, and the time at which a stick-exit angle is next reached.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.extending import register_jitable

from capsule.kernels import cache  # first: registers the on-disk cache
from capsule.solvers.drive import LIFT_OFF_TOLERANCE  # noqa: F401  (re-exported)
from derivation import generated_numpy
from derivation.generated_numpy import numpy_functions

for _name, _function in numpy_functions().items():
    if "__" in _name:  # a law's own function: callable from the compiled dispatchers
        register_jitable(_function)

forces = numba.njit(cache=cache.ENABLED)(generated_numpy.forces)
coulomb_arc = numba.njit(cache=cache.ENABLED)(generated_numpy.coulomb_arc)
slip_acceleration = numba.njit(cache=cache.ENABLED)(generated_numpy.slip_acceleration)
smoothed_jacobian = numba.njit(cache=cache.ENABLED)(generated_numpy.smoothed_jacobian)
static_bound = numba.njit(cache=cache.ENABLED)(generated_numpy.static_bound)
kinetic_bound = numba.njit(cache=cache.ENABLED)(generated_numpy.kinetic_bound)
has_closed_form = numba.njit(cache=cache.ENABLED)(generated_numpy.has_closed_form)
MAX_LAW_PARAMETERS = max(
    len(data["parameters"]) for data in generated_numpy.FRICTION_LAW_DATA.values()
)

TWO_PI = 2.0 * math.pi
# Extremes of the propelling force at constant speed (paper, Sec. 3): max at a1 = pi/4,
# min at a2 = 5 pi/4. Between them FX, hence FX -/+ c N for any c >= 0, is monotone.
ALPHA_FX_MAX = 0.25 * math.pi
ALPHA_FX_MIN = 1.25 * math.pi

MARGIN_TOLERANCE = 1e-12
"""Static friction fails only when ``FX - bound > tol`` or ``FX + bound < -tol`` (tangency
is not slip), as the simulator's ``ExactOptions.margin_tolerance``."""


@numba.njit(cache=cache.ENABLED)
def margin(
    alpha: float, omega: float, law: int, q: np.ndarray, beta: float, side: float, kinetic: bool
) -> float:
    """``FX - side bound(N)`` at constant speed, with the law's static bound (stick test:
    ``> 0`` for ``side = +1`` means forward slip starts, ``< 0`` for ``side = -1``
    backward) or, with ``kinetic``, its kinetic bound (the sign of a slip's acceleration
    where kinetic friction does not depend on ``V``)."""
    fx, normal = forces(alpha, omega, 0.0, beta)
    bound = kinetic_bound(law, normal, q)[0] if kinetic else static_bound(law, normal, q)[0]
    return fx - side * bound


@numba.njit(cache=cache.ENABLED)
def static_margin(alpha: float, omega: float, law: int, q: np.ndarray, beta: float, side: float):
    """``margin`` with the static bound: stick holds while ``|FX| <= bound``."""
    return margin(alpha, omega, law, q, beta, side, False)


@numba.njit(cache=cache.ENABLED)
def monotone_root(
    lo: float, hi: float, omega: float, law: int, q, beta: float, side: float, kinetic: bool
) -> float:
    """Root of ``margin`` on ``[lo, hi]`` where it is monotone and changes sign.

    Illinois regula falsi: superlinear, never leaves the bracket. Returns NaN when the
    margin does not change sign on the interval (no such exit angle).
    """
    fa = margin(lo, omega, law, q, beta, side, kinetic)
    fb = margin(hi, omega, law, q, beta, side, kinetic)
    if fa == 0.0:
        return lo
    if fb == 0.0:
        return hi
    if (fa > 0.0) == (fb > 0.0):
        return np.nan
    a, b = lo, hi
    last = 0
    for _ in range(200):
        c = b - fb * (b - a) / (fb - fa)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        fc = margin(c, omega, law, q, beta, side, kinetic)
        if fc == 0.0:
            return c
        if (fc > 0.0) == (fb > 0.0):
            b, fb = c, fc
            if last == -1:
                fa *= 0.5
            last = -1
        else:
            a, fa = c, fc
            if last == 1:
                fb *= 0.5
            last = 1
        if abs(b - a) <= 4e-16 * max(1.0, abs(a)):
            break
    return c


@numba.njit(cache=cache.ENABLED)
def exit_angles(
    omega: float, law: int, q: np.ndarray, beta: float, kinetic: bool
) -> tuple[float, float, float, float]:
    """The four zeros of ``FX -/+ bound`` over one revolution, in radians (NaN if absent).

    With the static bound (``kinetic = False``): ``forward_up`` (rising ``FX - bound``:
    forward slip starts from stick) and ``backward_down`` (falling ``FX + bound``:
    backward slip starts from stick). With the kinetic bound: also ``forward_down``
    (a forward slip starts decelerating) and ``backward_up`` (a backward slip starts
    decelerating). For Coulomb friction both bounds are ``mu N``.
    """
    # A margin that only touches zero at its extreme (Omega = Omega1 or Omega2 exactly)
    # is a double root, not a crossing: static friction still holds there.
    if margin(ALPHA_FX_MAX, omega, law, q, beta, 1.0, kinetic) <= MARGIN_TOLERANCE:
        forward_up = forward_down = np.nan
    else:
        forward_up = forward_down = 0.0
    if margin(ALPHA_FX_MIN, omega, law, q, beta, -1.0, kinetic) >= -MARGIN_TOLERANCE:
        backward_down = backward_up = np.nan
    else:
        backward_down = backward_up = 0.0
    rising_lo, rising_hi = ALPHA_FX_MIN - TWO_PI, ALPHA_FX_MAX
    falling_lo, falling_hi = ALPHA_FX_MAX, ALPHA_FX_MIN
    if not math.isnan(forward_up):
        forward_up = monotone_root(rising_lo, rising_hi, omega, law, q, beta, 1.0, kinetic)
        forward_down = monotone_root(falling_lo, falling_hi, omega, law, q, beta, 1.0, kinetic)
    if not math.isnan(backward_down):
        backward_down = monotone_root(falling_lo, falling_hi, omega, law, q, beta, -1.0, kinetic)
        backward_up = monotone_root(rising_lo, rising_hi, omega, law, q, beta, -1.0, kinetic)
    return forward_up, forward_down, backward_down, backward_up


@numba.njit(cache=cache.ENABLED)
def minimum_normal_reaction(omega: float, beta: float) -> float:
    """``min N`` over a revolution at constant speed: ``N`` at the ``FX`` maximum ``a1 = pi/4``."""
    return forces(ALPHA_FX_MAX, omega, 0.0, beta)[1]


@numba.njit(cache=cache.ENABLED)
def exit_time(angle: float, tau: float, omega: float, alpha0: float) -> float:
    """First time ``>= tau`` at which the stick-exit ``angle`` is reached (inf if NaN).

    A phase within 1e-10 rad of the angle counts as reached now: a stick entered a hair
    past the exit angle by rounding must end at once, not one period later.
    """
    if math.isnan(angle):
        return np.inf
    phase = alpha0 + omega * tau
    turns = math.ceil((phase - angle) / TWO_PI - 1e-10 / TWO_PI)
    t = (angle + TWO_PI * turns - alpha0) / omega
    return max(t, tau)
