"""Characteristic speeds and mass ratios as numbers, with reasons where none exists.

Evaluates the generated ``limits`` function (derived in ``derivation.limits``,
paper Eqs. 10-12) and turns the cases with no solution into ``None`` plus a reason.
"""

from __future__ import annotations

import math

import numpy as np

from capsule.parameters import check_range
from derivation.model import LIMIT_NAMES, numpy_functions


def characteristic_limits(mu: float, beta: float, omega: float | None = None) -> dict[str, object]:
    """``omega1, omega2, omega_max`` for ``(mu, beta)``; with ``omega`` also ``beta1, beta2, beta_max``.

    Where a condition has no solution the value is ``None`` and ``<name>_reason`` says why.
    """
    mu = check_range("mu", mu, low=0.0)
    beta = check_range("beta", beta, low=0.0, low_inclusive=False)
    if omega is not None:
        omega = check_range("omega", omega, low=0.0, low_inclusive=False)
    with np.errstate(all="ignore"):
        raw = numpy_functions()["limits"](mu, beta, 1.0 if omega is None else omega)
    values = dict(zip(LIMIT_NAMES, (float(v) for v in raw), strict=True))
    reasons = {
        "omega2": "mu >= 1: static friction always holds the backward force, no backward slip at any speed",
        "beta1": "the propelling force cannot overcome friction at this speed for any beta",
        "beta2": "no backward slip at this speed for any beta",
        "beta_max": "no lift-off at this speed for any beta (sqrt(2) Omega^2 <= 2)",
    }
    if omega is None:
        values = {k: v for k, v in values.items() if k.startswith("omega")}
    result: dict[str, object] = {}
    for name, value in values.items():
        if math.isfinite(value) and value > 0:
            result[name] = value
        elif name == "omega1" and mu == 0:
            result[name] = 0.0  # frictionless: any speed moves the box
        elif name == "beta1" and mu == 0:
            result[name] = 0.0
        else:
            result[name] = None
            result[f"{name}_reason"] = reasons.get(name, "no solution")
    return result
