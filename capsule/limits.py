"""Characteristic speeds and mass ratios as numbers, with reasons where none exists.

Evaluates the generated ``limits`` function (derived in ``derivation.limits``,
paper Eqs. 10-12) and turns the cases with no solution into ``None`` plus a reason.
"""

from __future__ import annotations

import math

import numpy as np

from capsule.parameters import check_range
from derivation.generated_numpy import OUTPUTS, numpy_functions

LIMIT_NAMES = OUTPUTS["limits"]

_NO_SOLUTION = {
    "omega1": "no speed starts the motion",
    "omega2": "mu >= 1: static friction always holds the backward force, no backward slip at any speed",
    "beta1": "the propelling force cannot overcome friction at this speed for any beta",
    "beta2": "no backward slip at this speed for any beta",
    "beta_max": "no lift-off at this speed for any beta (sqrt(2) Omega^2 <= 2)",
}


def characteristic_limits(mu: float, beta: float, omega: float | None = None) -> dict[str, object]:
    """Limits of the working region (paper, Eqs. 11-12), dimensionless.

    Returns ``omega1, omega2, omega_max`` for ``(mu, beta)``, and with ``omega`` also
    ``beta1, beta2, beta_max``. Where a condition has no solution the value is ``None``
    and ``<name>_reason`` says why. Frictionless (``mu = 0``): every speed and mass
    ratio moves the box and slips it backward, so ``omega1 = omega2 = beta1 = beta2 = 0``.
    """
    mu = check_range("mu", mu, low=0.0)
    beta = check_range("beta", beta, low=0.0, low_inclusive=False)
    if omega is not None:
        omega = check_range("omega", omega, low=0.0, low_inclusive=False)
    # numpy scalars, so that 1/(mu - 1) at mu = 1 is inf/nan rather than ZeroDivisionError.
    args = (np.float64(mu), np.float64(beta), np.float64(1.0 if omega is None else omega))
    with np.errstate(all="ignore"):
        raw = numpy_functions()["limits"](*args)
    values = dict(zip(LIMIT_NAMES, (float(v) for v in raw), strict=True))
    names = LIMIT_NAMES if omega is not None else ("omega1", "omega2", "omega_max")
    result: dict[str, object] = {}
    for name in names:
        value = values[name]
        if mu == 0.0 and name in ("omega1", "omega2", "beta1", "beta2"):
            result[name] = 0.0
        elif math.isfinite(value) and value > 0:
            result[name] = value
        else:
            result[name] = None
            result[f"{name}_reason"] = _NO_SOLUTION[name]
    return result
