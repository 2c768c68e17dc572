"""Compiled per-point kernels for parameter maps (issue 4), parallel over points with numba.

``compute_points`` evaluates the paper's measures (Eq. 16) at many parameter points at
once, at constant rotor speed from the given initial conditions:

- ``solver="exact"``, ``friction="coulomb"``: true stick-slip with closed-form Coulomb
  slip arcs (``exact``);
- ``solver="exact"``, ``friction="stribeck"``: true stick-slip with compiled DOP853
  slip arcs and event location (``exact``, ``dop853``);
- ``solver="smoothed"``: the paper's arctan-smoothed friction (Eqs. 14, 15), integrated
  by a compiled adaptive 3-stage Radau IIA (order 5, L-stable) (``smoothed``).

Outputs per point: ``Xp``, ``Vp``, ``regime`` (``capsule.results.REGIME_CODES``),
``steady``, ``min_normal_reaction``, ``stick_fraction``, ``failed``, and with
``steady_values=True`` also ``Xp_steady``, ``Vp_steady``. Lift-off points
(``min N < -LIFT_OFF_TOLERANCE``; at constant speed ``min N`` is ``N`` at ``alpha = pi/4``)
are NaN with regime ``lift_off`` and are never integrated.

Numba compiles each kernel on first use (``cache=False``: nothing is written into the
source tree); a process pays that once per solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from capsule.kernels import exact, smoothed
from capsule.kernels.model import LIFT_OFF_TOLERANCE, minimum_normal_reaction
from capsule.parameters import FrictionLaw, ParameterError, check_range, parse_friction
from capsule.results import REGIME_CODES, Regime

SOLVERS = ("exact", "smoothed")
OUTPUT_FIELDS = (
    "Xp",
    "Vp",
    "stick_fraction",
    "steady",
    "failed",
    "Xp_steady",
    "regime",
    "min_normal_reaction",
    "Vp_steady",
)
_N_OUT = len(OUTPUT_FIELDS)
_REST = REGIME_CODES[Regime.REST]
_FORWARD = REGIME_CODES[Regime.FORWARD]
_FORWARD_BACKWARD = REGIME_CODES[Regime.FORWARD_BACKWARD]
_BACKWARD = REGIME_CODES[Regime.BACKWARD]
_LIFT_OFF = REGIME_CODES[Regime.LIFT_OFF]
STEADY_PERIODS = 400
"""Extra periods allowed when looking for the steady state (``steady_values=True``)."""


@dataclass(frozen=True)
class KernelOptions:
    """How every point of a sweep is computed.

    Attributes:
        friction: ``"coulomb"`` or ``"stribeck"``.
        solver: ``"exact"`` (stick-slip) or ``"smoothed"`` (the paper's arctan laws).
        eta: smoothing steepness of Eqs. 14-15 (smoothed solver only), ``> 0``.
        k: measured period ``[k tau_p, (k + 1) tau_p]`` (Eq. 16), integer ``>= 0``.
        x0, v0: initial position and velocity (dimensionless); the paper's zeros by default.
        steady_values: also compute the steady periodic ``Xp``, ``Vp``.
    """

    friction: FrictionLaw = FrictionLaw.COULOMB
    solver: str = "exact"
    eta: float = 1e4
    k: int = 5
    x0: float = 0.0
    v0: float = 0.0
    steady_values: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction", parse_friction(self.friction))
        if self.solver not in SOLVERS:
            raise ParameterError(f"solver must be one of {', '.join(SOLVERS)}, got {self.solver!r}")
        object.__setattr__(self, "eta", check_range("eta", self.eta, low=0.0, low_inclusive=False))
        if int(self.k) != self.k or self.k < 0:
            raise ParameterError(f"k must be an integer >= 0, got {self.k}")
        object.__setattr__(self, "k", int(self.k))
        object.__setattr__(self, "x0", check_range("x0", self.x0))
        object.__setattr__(self, "v0", check_range("v0", self.v0))


@numba.njit(cache=False)
def _regime(had_forward: float, had_backward: float) -> int:
    if had_forward > 0.0 and had_backward > 0.0:
        return _FORWARD_BACKWARD
    if had_forward > 0.0:
        return _FORWARD
    if had_backward > 0.0:
        return _BACKWARD
    return _REST


# Named columns of the result rows (OUTPUT_FIELDS order) and of a point's output
# (``exact.exact_point`` / ``smoothed.smoothed_point``: POINT_FIELDS order).
(_XP, _VP, _STICK, _STEADY, _FAILED, _XP_STEADY, _REGIME, _MIN_N, _VP_STEADY) = range(_N_OUT)
POINT_FIELDS = (
    "Xp", "Vp", "stick_fraction", "steady", "failed", "Xp_steady", "had_forward", "had_backward",
)  # fmt: skip
(_P_XP, _P_VP, _P_STICK, _P_STEADY, _P_FAILED, _P_XP_STEADY, _P_FWD, _P_BWD) = range(
    len(POINT_FIELDS)
)
_SOLVER_EXACT, _SOLVER_SMOOTHED = 0, 1


@numba.njit(parallel=True, cache=False)
def _kernel(solver, omega, mu, beta, delta, alpha0, x0, v0, k, law, eta, want_steady, out):
    """Every point: lift-off check, then the exact or smoothed point solver, into ``out``."""
    for i in numba.prange(omega.size):
        row = out[i]
        min_normal = minimum_normal_reaction(omega[i], beta[i])
        if min_normal < -LIFT_OFF_TOLERANCE:
            row[:] = np.nan
            row[_STEADY] = 0.0
            row[_FAILED] = 0.0
            row[_REGIME] = _LIFT_OFF
            row[_MIN_N] = min_normal
            continue
        res = np.empty(len(POINT_FIELDS))
        if solver == _SOLVER_EXACT:
            exact.exact_point(
                omega[i], mu[i], beta[i], delta[i], alpha0[i], x0, v0, k, law, want_steady,
                STEADY_PERIODS, res,
            )  # fmt: skip
        else:
            smoothed.smoothed_point(
                omega[i], mu[i], beta[i], delta[i], alpha0[i], x0, v0, k, eta, want_steady,
                STEADY_PERIODS, res,
            )  # fmt: skip
        period = 2.0 * np.pi / omega[i]
        row[_XP] = res[_P_XP]
        row[_VP] = res[_P_VP]
        row[_STICK] = res[_P_STICK]
        row[_STEADY] = res[_P_STEADY]
        row[_FAILED] = res[_P_FAILED]
        row[_XP_STEADY] = res[_P_XP_STEADY]
        row[_REGIME] = _regime(res[_P_FWD], res[_P_BWD]) if res[_P_FAILED] == 0.0 else -1
        row[_MIN_N] = min_normal
        row[_VP_STEADY] = res[_P_XP_STEADY] / period


def compute_points(
    mu: np.ndarray,
    beta: np.ndarray,
    omega: np.ndarray,
    options: KernelOptions,
    *,
    delta: np.ndarray | float = 0.0,
    alpha0: np.ndarray | float = 0.0,
) -> dict[str, np.ndarray]:
    """Measures at every point (arrays broadcast together; results have their shape).

    ``regime`` is an ``int8`` code (``capsule.results.REGIME_CODES``; ``-1`` where the
    solver failed, with ``failed = True`` and NaN measures), ``steady`` and ``failed``
    are booleans, the rest ``float64``. ``Xp_steady``/``Vp_steady`` only with
    ``options.steady_values``.
    """
    arrays = np.broadcast_arrays(
        *(np.asarray(a, dtype=np.float64) for a in (mu, beta, omega, delta, alpha0))
    )
    shape = arrays[0].shape
    mu_, beta_, omega_, delta_, alpha0_ = (np.array(a, dtype=np.float64).ravel() for a in arrays)
    if options.friction is FrictionLaw.COULOMB and np.any(delta_ != 0.0):
        raise ParameterError("delta must be 0 for friction='coulomb'")
    for name, values, low, inclusive in (
        ("mu", mu_, 0.0, True),
        ("beta", beta_, 0.0, False),
        ("omega", omega_, 0.0, False),
        ("delta", delta_, 0.0, True),
    ):
        bad = ~np.isfinite(values) | ((values < low) if inclusive else (values <= low))
        if np.any(bad):
            check_range(name, float(values[np.argmax(bad)]), low=low, low_inclusive=inclusive)
    out = np.empty((omega_.size, _N_OUT))
    if omega_.size:
        law = (
            exact.LAW_COULOMB_CLOSED_FORM
            if options.friction is FrictionLaw.COULOMB
            else exact.LAW_INTEGRATED
        )
        solver = _SOLVER_EXACT if options.solver == "exact" else _SOLVER_SMOOTHED
        _kernel(
            solver, omega_, mu_, beta_, delta_, alpha0_, options.x0, options.v0, options.k,
            law, options.eta, options.steady_values, out,
        )  # fmt: skip
    result: dict[str, np.ndarray] = {}
    for j, name in enumerate(OUTPUT_FIELDS):
        column = out[:, j].reshape(shape)
        if name in ("steady", "failed"):
            column = column == 1.0
        elif name == "regime":
            column = column.astype(np.int8)
        if name in ("Xp_steady", "Vp_steady") and not options.steady_values:
            continue
        result[name] = column
    return result


__all__ = ["LIFT_OFF_TOLERANCE", "OUTPUT_FIELDS", "KernelOptions", "compute_points"]
