"""Sensitivities of an optimum to the physics: ``dXp/dmu``, ``dXp/dbeta``, ... (envelope theorem).

``with_sensitivities(result)`` gives a copy carrying them (``OcpResult.sensitivities``,
``dXp_dmu``, ``dXp_dbeta``, ``dXp_ddelta``, ``dXp_dmu_static``); ``capsule ocp --json``
and ``ocp.robust.solve_robust`` (for the nominal optimum) report them.

At a KKT point of ``min f(x) s.t. lbg <= g(x, p) <= ubg, lbx <= x <= ubx`` the optimal
value ``f*(p)`` has the derivative ``df*/dp = d/dp [f + lam_g . g](x*, p)``, the partial
derivative of the Lagrangian at the optimum with its multipliers fixed (the envelope
theorem; it needs no derivative of ``x*``). Here ``f = -Xp`` with ``Xp = X(T) - X(0)``
independent of the physics, the bounds are constants (the margin on ``N`` does not move
with ``beta``), so ``dXp*/dp = -lam_g . dg/dp``. The constraint rows depend on ``mu``,
``beta``, ``delta`` and ``mu_static`` through the generated friction and force
expressions; ``dg/dp`` at ``x*`` is a fourth-order central difference of the rows
rebuilt by ``ocp.transcription`` at ``p +- h, p +- 2h`` (they are rational in ``p``, so
the stencil's error, ``O(h^4)``, is far below IPOPT's tolerance). The multipliers are
IPOPT's (``OcpResult.raw``).

The rows rebuilt must be the NLP that was solved: the mode sequence and mesh of
``raw``, and the N checks per interval whose row count matches the multipliers. The
rebuilt NLP's stationarity residual ``|grad f + J_g^T lam_g + lam_x|`` is checked
(``STATIONARITY_TOLERANCE``); where it fails (another NLP, e.g. a control-variation
polish with unknown weight), the sensitivities are NaN rather than a wrong number.
A polished optimum (``ocp.polish``) maximised ``Xp - weight * variation``: its
sensitivity is that objective's, which differs from Xp's by ``weight * d(variation)/dp``
(the penalty is 0.02 % of Xp).

Defined for the displacement objective with a fixed period and the exact formulation;
NaN otherwise (a free period's optimum is a Vp optimum; an energy optimum's value is
not Xp).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import casadi
import numpy as np

from ocp.problem import Formulation, Mode, RotorProblem
from ocp.transcription import Transcription, default_checks, variable_layout

if TYPE_CHECKING:
    from ocp.result import OcpResult

PARAMETERS = ("mu", "beta", "delta", "mu_static")
"""The physics an optimum is differentiated by (``beta`` and the law's own parameters)."""
RELATIVE_STEP = 1e-4  # h = RELATIVE_STEP * max(|p|, 0.1) in the central differences
STATIONARITY_TOLERANCE = 1e-5  # max |grad_x L| (relative to max |grad f|, 1) accepted


class _Rows(Transcription):
    """The constraint rows of ``Transcription`` as CasADi functions, no IPOPT instance."""

    def __init__(self, problem, modes, counts, degree, checks, weight=0.0, durations=None):
        self.problem = problem
        self.control_variation_weight = float(weight)
        self.normal_reaction_backoff = 1e-4  # Transcription's default
        self.modes = tuple(Mode(m) for m in modes)
        self.counts = tuple(int(c) for c in counts)
        self.checks_per_interval = max(2, int(checks))
        self.degree = int(degree)
        self.formulation = Formulation.EXACT
        self._fixed_durations = durations
        self._fixed_control = None
        self._duration_bounds = None
        self._drop_stick_rows = False
        self._build()

    @property
    def rows(self) -> int:
        return int(self._g.numel())


def parameter_names(problem: RotorProblem) -> tuple[str, ...]:
    """The parameters of ``PARAMETERS`` this problem's physics has (beta and its law's)."""
    own = problem.model.law.parameter_names
    return tuple(p for p in PARAMETERS if p == "beta" or p in own)


def sensitivities(result: OcpResult) -> dict[str, float]:
    """``{"mu": dXp/dmu, "beta": dXp/dbeta, ...}`` of a converged optimum (envelope theorem).

    Every name of ``parameter_names(result.problem)``; NaN for all when the result is
    not a converged exact fixed-period displacement optimum with multipliers, or when
    the rebuilt NLP does not reproduce its KKT conditions (see the module docstring).
    """
    problem = result.problem
    names = parameter_names(problem)
    nan = dict.fromkeys(names, math.nan)
    raw = result.raw or {}
    if (
        not result.converged
        or raw.get("x") is None
        or raw.get("lam_g") is None
        or result.formulation != Formulation.EXACT.value
        or problem.free_period
        or problem.uses_energy
    ):
        return nan
    x = np.asarray(raw["x"], float)
    lam_g = np.asarray(raw["lam_g"], float)
    lam_x = np.asarray(raw["lam_x"], float)
    modes = tuple(raw.get("modes", result.modes))
    counts = tuple(raw["counts"])
    weight = _polish_weight(result)
    # Free phase durations, or fixed ones (a polish on the optimum's durations): the
    # envelope theorem holds for both, the durations being optimal already.
    if x.size == variable_layout(counts, result.degree, False, True)["end"].start:
        durations = None
    elif x.size == variable_layout(counts, result.degree, False, False)["end"].start:
        durations = tuple(float(h) for h in raw.get("durations", result.durations))
    else:
        return nan
    shape = (modes, counts, result.degree)
    rows = _matching_rows(problem, *shape, lam_g.size, weight, durations)
    if rows is None or not _stationary(rows, x, lam_g, lam_x):
        return nan
    layout = (*shape, rows.checks_per_interval, durations)
    return {name: -_lagrangian_slope(problem, name, layout, x, lam_g) for name in names}


def _polish_weight(result: OcpResult) -> float:
    polish = getattr(result, "polish", None)
    if polish is not None and getattr(polish, "status", "") == "applied":
        return float(polish.weight)
    return 0.0


def _matching_rows(problem, modes, counts, degree, n_rows, weight, durations):
    """The rows of the solved NLP: the N checks per interval giving ``n_rows`` rows."""
    tried = []
    for checks in (default_checks(sum(counts)), 3, 4, 5, *range(2, 12)):
        if checks in tried:
            continue
        tried.append(checks)
        rows = _Rows(problem, modes, counts, degree, checks, weight, durations)
        if rows.rows == n_rows:
            return rows
    return None


def _stationary(rows: _Rows, x, lam_g, lam_x) -> bool:
    """``|grad f + J_g^T lam_g + lam_x|`` small: these rows and multipliers are the KKT point."""
    X = rows._x
    lagrangian = rows._f + casadi.dot(casadi.DM(lam_g), rows._g)
    gradient = casadi.Function("grad_l", [X], [casadi.gradient(lagrangian, X)])
    grad_f = casadi.Function("grad_f", [X], [casadi.gradient(rows._f, X)])
    residual = np.abs(np.asarray(gradient(x), float).ravel() + lam_x)
    scale = max(1.0, float(np.max(np.abs(np.asarray(grad_f(x), float)))))
    return float(np.max(residual)) <= STATIONARITY_TOLERANCE * scale


def _lagrangian_slope(problem, name, layout, x, lam_g) -> float:
    """``d/dp (lam_g . g(x, p))`` by the fourth-order central difference in ``p = name``."""
    value = float(getattr(problem, name))
    h = RELATIVE_STEP * max(abs(value), 0.1)
    if value - 2 * h >= 0.0 or name == "beta":
        weights = {2: -1.0, 1: 8.0, -1: -8.0, -2: 1.0}
    else:  # at the law's bound p >= 0 (delta = 0): the one-sided fourth-order stencil
        weights = {0: -25.0, 1: 48.0, 2: -36.0, 3: 16.0, 4: -3.0}
    total = 0.0
    for k, c in weights.items():
        changed = _changed(problem, name, value + k * h)
        modes, counts, degree, checks, durations = layout
        rows = _Rows(changed, modes, counts, degree, checks, durations=durations)
        g = casadi.Function("g", [rows._x], [rows._g])
        total += c * float(np.dot(lam_g, np.asarray(g(x), float).ravel()))
    return total / (12.0 * h)


def _changed(problem: RotorProblem, name: str, value: float) -> RotorProblem:
    """The problem at another value of one parameter (static friction follows mu only if
    it is its own parameter: ``mu_static`` stays fixed when ``mu`` moves)."""
    changes = {name: value}
    if name == "mu" and "mu_static" in problem.model.law.parameter_names:
        changes["mu_static"] = problem.mu_static
    return problem.replace(uncertain=(), **changes)


def with_sensitivities(result: OcpResult) -> OcpResult:
    """A copy of ``result`` carrying its ``sensitivities`` (``OcpResult.dXp_dmu``, ...).

    Example (the basic dataset's ``+0-`` optimum on 24 intervals: dXp/dmu = 0.716,
    dXp/dbeta = 2.978)::

        optimum = with_sensitivities(solve_sequence(RotorProblem(), "+0-", mesh=24))
        optimum.dXp_dmu, optimum.dXp_dbeta
    """
    return result.replace(sensitivities=sensitivities(result))


def sensitivity_keys(values: dict[str, float], names: Sequence[str] = PARAMETERS) -> dict:
    """``{"dXp_dmu": ..., "dXp_dbeta": ...}`` for the JSON (None where not defined)."""
    return {
        f"dXp_d{n}": (values[n] if math.isfinite(values.get(n, math.nan)) else None)
        for n in names
        if n in values
    }
