"""Compiled per-point kernels for parameter maps, parallel over points with numba.

``compute_points`` evaluates the paper's measures (Eq. 16) at many parameter points at
once, at constant rotor speed from the given initial conditions:

- ``solver="exact"``: true stick-slip with the friction law's static bound; closed-form
  slip arcs where the law has them (Coulomb), compiled DOP853 slip arcs with event
  location otherwise (``exact``, ``dop853``);
- ``solver="smoothed"``: the law's arctan-smoothed form (Eqs. 14, 15), integrated by a
  compiled adaptive 3-stage Radau IIA (order 5, L-stable) (``smoothed``).

Any law of the registry (``capsule.model.friction_laws``) runs unchanged: the kernels
receive its code and parameter values and call its generated functions.

Outputs per point: ``Xp``, ``Vp``, ``regime`` (``capsule.results.REGIME_CODES``),
``steady``, ``min_normal_reaction``, ``stick_fraction``, ``failed``, and with
``steady_values=True`` also ``Xp_steady``, ``Vp_steady``. Lift-off points
(``min N < -LIFT_OFF_TOLERANCE``; at constant speed ``min N`` is ``N`` at ``alpha = pi/4``)
are NaN with regime ``lift_off`` and are never integrated.

The compiled code lives in ``capsule.kernels.points`` and its helpers; importing this
package does not import numba. Numba compiles the kernels on their first use in an
installation and keeps them on disk (``capsule.kernels.cache``: ``NUMBA_CACHE_DIR`` or a
user cache folder, never the source tree); later processes load them in well under a
second. The compilation is announced on stderr (``capsule.progress``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from capsule.kernels.fields import OUTPUT_FIELDS, STEADY_PERIODS  # noqa: F401  (re-exported)
from capsule.model import friction_law
from capsule.parameters import FrictionLaw, ParameterError, check_range, parse_friction
from capsule.solvers.drive import LIFT_OFF_TOLERANCE

SOLVERS = ("exact", "smoothed")


@dataclass(frozen=True)
class KernelOptions:
    """How every point of a sweep is computed.

    Attributes:
        friction: a law of the registry: ``"coulomb"``, ``"stribeck"``, ``"static"``.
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


def compute_points(
    mu: np.ndarray,
    beta: np.ndarray,
    omega: np.ndarray,
    options: KernelOptions,
    *,
    alpha0: np.ndarray | float = 0.0,
    **law_values: np.ndarray | float,
) -> dict[str, np.ndarray]:
    """Measures at every point (arrays broadcast together; results have their shape).

    ``mu`` and ``law_values`` (e.g. ``delta``, ``mu_static``) are the parameters of the
    friction law ``options.friction``; a law's parameter not given takes its default
    (``mu_static``: ``mu``); a parameter of another law must be 0.

    ``regime`` is an ``int8`` code (``capsule.results.REGIME_CODES``; ``-1`` where the
    solver failed, with ``failed = True`` and NaN measures), ``steady`` and ``failed``
    are booleans, the rest ``float64``. ``Xp_steady``/``Vp_steady`` only with
    ``options.steady_values``.
    """
    law = friction_law(options.friction, ParameterError)
    given = {"mu": mu, **law_values}
    for name, value in given.items():
        if name not in law.parameter_names and np.any(np.asarray(value) != 0.0):
            raise ParameterError(f"{name} must be 0 for friction={law.name!r}")
    named = [given[p.name] for p in law.parameters if given.get(p.name) is not None]
    arrays = np.broadcast_arrays(
        *(np.asarray(a, dtype=np.float64) for a in (beta, omega, alpha0, *named))
    )
    shape = arrays[0].shape
    beta_, omega_, alpha0_, *law_arrays = (np.array(a, dtype=np.float64).ravel() for a in arrays)
    for name, values, low, inclusive in (
        ("beta", beta_, 0.0, False),
        ("omega", omega_, 0.0, False),
    ):
        bad = ~np.isfinite(values) | ((values < low) if inclusive else (values <= low))
        if np.any(bad):
            check_range(name, float(values[np.argmax(bad)]), low=low, low_inclusive=inclusive)
    columns: dict[str, np.ndarray] = {}
    supplied = iter(law_arrays)
    for p in law.parameters:
        if given.get(p.name) is not None:
            column = next(supplied)
        elif p.default_from is not None:
            column = columns[p.default_from]
        else:
            column = np.full(omega_.shape, p.default)
        bad = ~np.isfinite(column) | ((column < p.low) if p.low_inclusive else (column <= p.low))
        if np.any(bad):
            p.check(float(column[np.argmax(bad)]), ParameterError)
        columns[p.name] = column
    law_table = np.stack([columns[name] for name in law.parameter_names], axis=1)
    for i, message in enumerate(law.relation_messages):
        margins = np.asarray(law.function("relations")(*law_table.T)[i])
        if np.any(margins < 0.0):
            first = law_table[np.argmax(margins < 0.0)]
            law.values(dict(zip(law.parameter_names, first, strict=True)), ParameterError)
            raise ParameterError(message)
    out = np.empty((omega_.size, len(OUTPUT_FIELDS)))
    if omega_.size:
        from capsule.kernels import points

        points.evaluate(
            options.solver, omega_, law.code, np.ascontiguousarray(law_table), beta_, alpha0_,
            options.x0, options.v0, options.k, options.eta, options.steady_values, out,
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
