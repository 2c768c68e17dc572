"""The result of an optimal rotor-speed solve: a status contract, not exceptions.

``status`` (with the reason in ``message``):

* ``converged``: IPOPT reported success, the constraints hold, and the exact
  re-simulation confirms the optimum (reached from rest, stable, certificates pass);
* ``not_converged``: no candidate converged (the best last iterate is kept, labelled);
* ``infeasible``: the constraints cannot be met (e.g. a mean speed above ``w_max``, or a
  lift-off no admissible profile avoids);
* ``verification_failed``: candidates converged but none passed the re-simulation;
* ``time_limit``: the optional wall-clock limit aborted the search (no result);
* ``interrupted``: Ctrl-C (the command line exits 130; ``solve`` raises
  ``KeyboardInterrupt``, this status only labels records written on the way out).

The figures of merit (``Xp``, ``Vp``, gains) in ``summary()`` are null unless the
status is ``converged``; the last iterate of a failed solve is under ``last_iterate``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from ocp.problem import Mode, RotorProblem


class Status(StrEnum):
    """How a solve ended. Figures of merit are valid only for ``CONVERGED`` (verified)."""

    CONVERGED = "converged"
    NOT_CONVERGED = "not_converged"
    INFEASIBLE = "infeasible"
    VERIFICATION_FAILED = "verification_failed"
    TIME_LIMIT = "time_limit"
    INTERRUPTED = "interrupted"


@dataclass(frozen=True)
class Certificates:
    """Checks of an optimum that could fail (each with its value and tolerance).

    ``periodicity_residual``: ``max(|V(T) - V(0)|, |Xp_k - Xp_(k-1)|)`` of the last two
    periods re-simulated from rest (the orbit reported), and the rotor's own return
    ``|alpha(T) - alpha(0) - 2 pi|``, ``|w(T) - w(0)|``. ``min_normal_reaction``: minimum of ``N`` on
    ``dense_points`` equispaced points per period plus both sides of every knot.
    ``fx_period_mean``: period mean of ``FX`` (zero for a periodic rotor, the reason the
    problem is bounded). ``friction_impulse``: the friction force integrated over the
    last period from rest, which must vanish on a periodic orbit (mean FX is zero and V
    returns); ``impulse_balance_residual``: ``|int F - int FX + (1 + 2 beta) dV|``, the
    momentum balance of that period.
    """

    periodicity_residual: float
    min_normal_reaction: float
    dense_points: int
    fx_period_mean: float
    friction_impulse: float
    impulse_balance_residual: float
    failures: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        return not self.failures

    def as_dict(self) -> dict[str, Any]:
        data = {k: getattr(self, k) for k in self.__dataclass_fields__}
        data["failures"] = list(self.failures)
        data["passed"] = self.passed
        return data


@dataclass(frozen=True)
class Candidate:
    """One solve of the search: mode sequence, start, mesh, value and fate.

    ``status`` is ``converged``, ``not_converged``, ``infeasible``, ``rejected`` (it
    converged but is not the answer: ``reason`` says why, e.g. unstable or not reached
    from rest) or ``screened_out`` (its coarse value was not among the best refined).
    """

    sequence: str  # e.g. "+0-0": forward slip, stick, backward slip, stick (cyclic)
    start: str
    intervals: int
    value: float
    status: str
    reason: str
    iterations: int
    Xp_from_rest: float = math.nan
    floquet_multiplier: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class Verification:
    """Exact stick-slip re-simulation of the optimal rotor profile.

    ``Xp_from_ocp_state``: Xp of the first period simulated from the OCP's initial state;
    ``Xp_from_rest``: Xp of the periodic motion reached from ``X = V = 0`` (``periods``
    periods simulated until two agree); mismatches are relative to the OCP's Xp.
    ``periodicity_residual``: ``max(|V(T) - V(0)|, |Xp_2 - Xp_1|)`` of two periods from
    the OCP's state. ``min_normal_reaction``: minimum of ``N`` on the dense grid of
    ``certificates``. ``floquet_multiplier``: derivative of the velocity return map
    ``V(0) -> V(T)`` at the orbit (0 when the orbit sticks: the velocity is reset).
    """

    passed: bool
    Xp_ocp: float
    Xp_from_ocp_state: float
    Xp_from_rest: float
    mismatch_from_ocp_state: float
    mismatch_from_rest: float
    periodicity_residual: float
    min_normal_reaction: float
    periods: int
    regime: str
    message: str
    tolerance: float = 0.005
    floquet_multiplier: float = math.nan
    reached_from_rest: bool = False
    certificates: Certificates | None = None

    @property
    def error(self) -> float:
        """The larger relative mismatch (the figure reported as ``verification_error``)."""
        return max(self.mismatch_from_ocp_state, self.mismatch_from_rest)

    def as_dict(self) -> dict[str, Any]:
        data = {k: getattr(self, k) for k in self.__dataclass_fields__} | {"error": self.error}
        data["certificates"] = self.certificates.as_dict() if self.certificates else None
        return data


@dataclass
class StageStats:
    """One stage of a solve: name, IPOPT iterations, wall time [s], return status."""

    name: str
    iterations: int
    wall_time_s: float
    return_status: str
    objective: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class OcpResult:
    """Optimal rotor-speed profile over one period, with its verification.

    Profiles are on the solution grid ``tau`` = ``[0]`` + every Radau point (the last is
    ``T``), so both ends of the period are included. ``u`` there is the control of the
    interval the point closes (the first point takes the first interval's). ``knots`` and
    ``u_intervals`` define the piecewise-constant control exactly.
    """

    problem: RotorProblem
    status: Status
    message: str
    objective: float  # Xp, or Xp / T with a free period
    Xp: float
    T: float
    modes: tuple[Mode, ...] = ()
    durations: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tau: np.ndarray = field(default_factory=lambda: np.zeros(0))
    X: np.ndarray = field(default_factory=lambda: np.zeros(0))
    V: np.ndarray = field(default_factory=lambda: np.zeros(0))
    alpha: np.ndarray = field(default_factory=lambda: np.zeros(0))
    w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    u: np.ndarray = field(default_factory=lambda: np.zeros(0))
    FX: np.ndarray = field(default_factory=lambda: np.zeros(0))
    N: np.ndarray = field(default_factory=lambda: np.zeros(0))
    knots: np.ndarray = field(default_factory=lambda: np.zeros(0))
    u_intervals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    Xp_constant_speed: float = math.nan  # NaN when the constant speed lifts off
    constant_speed_feasible: bool = False
    constant_speed_regime: str = ""  # simulator regime at constant mean speed ("lift_off", ...)
    # Free period only: the admissible constant speed of largest Vp (see
    # ``ocp.solver.best_constant_speed``); NaN for a fixed period.
    best_constant_speed: float = math.nan
    Vp_best_constant_speed: float = math.nan
    stages: list[StageStats] = field(default_factory=list)
    verification: Verification | None = None
    # "solved": the reported optimum is a converged NLP solve of this problem;
    # "kept_warm_start": the relaxed solve found less (or failed) and the solution of the
    # tighter problem it relaxes, feasible here, is reported instead (see ocp.solver).
    origin: str = "solved"
    formulation: str = "exact"
    degree: int = 3
    intervals: int = 0
    raw: dict | None = field(default=None, repr=False)  # warm-start data (x, lam_x, lam_g)
    candidates: tuple[Candidate, ...] = ()

    def with_constant_speed(self, reference: Any) -> OcpResult:
        """A copy recording an ``ocp.baselines.ConstantSpeedSteadyState``."""
        return dataclasses.replace(
            self,
            Xp_constant_speed=reference.Xp,
            constant_speed_feasible=reference.feasible,
            constant_speed_regime=reference.regime,
        )

    def replace(self, **changes: Any) -> OcpResult:
        return dataclasses.replace(self, **changes)

    @property
    def verified(self) -> bool:
        return self.verification is not None and self.verification.passed

    @property
    def converged(self) -> bool:
        return self.status is Status.CONVERGED

    @property
    def Vp(self) -> float:
        """Mean velocity ``Xp / T``."""
        return self.Xp / self.T if self.T else math.nan

    @property
    def solve_time_s(self) -> float:
        return float(sum(s.wall_time_s for s in self.stages if not s.name.startswith("verify")))

    @property
    def iterations(self) -> int:
        return int(sum(s.iterations for s in self.stages))

    @property
    def Vp_constant_speed(self) -> float:
        """Mean velocity at the constant mean speed: ``Xp_constant_speed * mean_speed / 2 pi``."""
        return self.Xp_constant_speed * self.problem.mean_speed / (2.0 * math.pi)

    @property
    def gain_measure(self) -> str:
        """What ``gain_over_constant_speed`` compares: ``"Xp"`` (fixed period) or ``"Vp"``."""
        return "Vp" if self.problem.free_period else "Xp"

    @property
    def gain_over_constant_speed(self) -> float:
        """The optimum over the constant mean speed, in the objective's measure.

        Fixed period: ``Xp / Xp_constant_speed`` (same period, so equal to the Vp ratio).
        Free period: ``Vp / Vp_constant_speed`` (the optimum's period differs from
        ``2 pi / mean_speed``, so an Xp ratio would compare different periods). NaN
        when the constant speed is inadmissible or at rest.
        """
        if not self.constant_speed_feasible or not self.Xp_constant_speed > 0:
            return math.nan
        if self.problem.free_period:
            return self.Vp / self.Vp_constant_speed
        return self.Xp / self.Xp_constant_speed

    @property
    def gain_over_best_constant_speed(self) -> float:
        """Free period: ``Vp / Vp_best_constant_speed`` (NaN for a fixed period or none > 0)."""
        if not self.Vp_best_constant_speed > 0:
            return math.nan
        return self.Vp / self.Vp_best_constant_speed

    def summary(self) -> dict[str, Any]:
        """The flat figures the CLI prints (``--json``).

        Figures of merit (``Xp``, ``Vp``, ``objective``, gains) are None unless the status
        is ``converged``; a failed solve's last iterate is under ``last_iterate``.
        """
        ver = self.verification
        good = self.converged

        def merit(value: float) -> float | None:
            return value if good else None

        return {
            "status": self.status.value,
            "message": self.message,
            "Xp": merit(self.Xp),
            "Vp": merit(self.Vp),
            "T": self.T,
            "objective": merit(self.objective),
            "last_iterate": None
            if good or not self.tau.size
            else {
                "label": "last iterate of the best candidate: not a result",
                "Xp": self.Xp,
                "modes": [m.value for m in self.modes],
            },
            "Xp_constant_speed": self.Xp_constant_speed,
            "constant_speed_feasible": self.constant_speed_feasible,
            "constant_speed_regime": self.constant_speed_regime,
            "Vp_constant_speed": self.Vp_constant_speed,
            "gain_measure": self.gain_measure,
            "gain_over_constant_speed": merit(self.gain_over_constant_speed),
            "best_constant_speed": self.best_constant_speed,
            "Vp_best_constant_speed": self.Vp_best_constant_speed,
            "gain_over_best_constant_speed": merit(self.gain_over_best_constant_speed),
            "Xp_verified": ver.Xp_from_ocp_state if ver else math.nan,
            "Xp_verified_from_rest": ver.Xp_from_rest if ver else math.nan,
            "verification_error": ver.error if ver else math.nan,
            "verification_passed": ver.passed if ver else False,
            "periodicity_residual": ver.periodicity_residual if ver else math.nan,
            "min_normal_reaction": ver.min_normal_reaction
            if ver
            else (float(np.min(self.N)) if self.N.size else math.nan),
            "origin": self.origin,
            "solve_time_s": self.solve_time_s,
            "iterations": self.iterations,
            "modes": [m.value for m in self.modes],
            "durations": [float(h) for h in self.durations],
            "formulation": self.formulation,
            "degree": self.degree,
            "intervals": self.intervals,
            "floquet_multiplier": ver.floquet_multiplier if ver else math.nan,
            "reached_from_rest": ver.reached_from_rest if ver else False,
            "certificates": ver.certificates.as_dict() if ver and ver.certificates else None,
            "candidates": [c.as_dict() for c in self.candidates],
            "candidate_count": len(self.candidates),
            "stages": [s.as_dict() for s in self.stages],
            "problem": self.problem.as_dict(),
        }


def provenance_attributes() -> dict[str, str]:
    """``capsule.provenance.provenance()`` as NetCDF attributes (same keys, strings)."""
    from capsule.provenance import netcdf_attributes

    return netcdf_attributes()
