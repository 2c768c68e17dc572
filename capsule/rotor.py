"""Rotor-angle profiles ``A(tau)``: the prescribed drive of the two particles.

The paper drives the rotors at constant speed, ``A = alpha0 + Omega tau``
(``ConstantSpeed``). The optimal-control part lets the speed vary over the period;
its optimum is handed over as piecewise-constant angular acceleration
(``PiecewiseAcceleration``), for which ``A`` is piecewise quadratic and exact.

All quantities are dimensionless (paper, Eq. 6): ``tau = omega0 t``, angles in rad,
``A' = dA/dtau`` (speed, same scale as ``Omega``), ``A'' = d^2A/dtau^2``.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from capsule.parameters import ParameterError, check_range

TWO_PI = 2.0 * math.pi


@runtime_checkable
class RotorProfile(Protocol):
    """What the simulator needs from a rotor-angle profile."""

    @property
    def period(self) -> float:
        """Period ``T`` of the speed and acceleration in ``tau``."""

    def angle(self, tau): ...  # A(tau) [rad]

    def speed(self, tau): ...  # A'(tau)

    def acceleration(self, tau): ...  # A''(tau)

    def breakpoints(self, start: float, stop: float) -> np.ndarray:
        """Times in ``(start, stop)`` where ``A''`` jumps (arcs are split there)."""

    @property
    def angle_per_period(self) -> float:
        """``A(tau + T) - A(tau)``; the forces are ``T``-periodic iff it is a multiple of 2 pi."""


@dataclass(frozen=True)
class ConstantSpeed:
    """``A(tau) = alpha0 + omega tau`` (the paper's drive, Sec. 2), ``omega > 0``."""

    omega: float
    alpha0: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "omega", check_range("omega", self.omega, low=0.0, low_inclusive=False)
        )
        object.__setattr__(self, "alpha0", check_range("alpha0", self.alpha0))

    @property
    def period(self) -> float:
        """Period ``T = 2 pi / omega`` of the rotor (units ``1 / omega0``)."""
        return TWO_PI / self.omega

    @property
    def angle_per_period(self) -> float:
        """``2 pi`` [rad]: one revolution per period."""
        return TWO_PI

    def angle(self, tau):
        """Rotor angle ``alpha0 + omega tau`` [rad] at ``tau`` (units ``1 / omega0``)."""
        return self.alpha0 + self.omega * np.asarray(tau, dtype=float)

    def speed(self, tau):
        """Rotor speed ``omega`` (units ``omega0``) at every ``tau``."""
        return np.full_like(np.asarray(tau, dtype=float), self.omega)

    def acceleration(self, tau):
        """Angular acceleration, 0 (units ``omega0^2``) at every ``tau``."""
        return np.zeros_like(np.asarray(tau, dtype=float))

    def breakpoints(self, start: float, stop: float) -> np.ndarray:
        """No jumps of the acceleration: an empty array."""
        return np.empty(0)


@dataclass(frozen=True)
class PiecewiseAcceleration:
    """Periodic profile with piecewise-constant angular acceleration.

    ``A''(tau) = u[i]`` on ``[tau_knots[i], tau_knots[i+1])``; ``A'(tau_knots[0]) = w0``,
    ``A(tau_knots[0]) = alpha0``. ``A'`` is piecewise linear and ``A`` piecewise quadratic,
    both evaluated exactly. The period is ``T = tau_knots[-1] - tau_knots[0]`` and the
    profile repeats with ``A(tau + T) = A(tau) + (A(T) - A(0))``, ``A'(tau + T) = A'(tau)``.

    The speed must return to ``w0`` after a period (``sum(u * h) = 0``) within
    ``speed_tolerance``; otherwise ``A'`` would jump at every period boundary.
    """

    tau_knots: tuple[float, ...]
    u: tuple[float, ...]
    alpha0: float = 0.0
    w0: float = 1.0
    speed_tolerance: float = 1e-6
    _speeds: np.ndarray = field(init=False, repr=False, compare=False)
    _angles: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            knots = np.asarray(self.tau_knots, dtype=float).ravel()
            u = np.asarray(self.u, dtype=float).ravel()
        except (TypeError, ValueError):
            raise ParameterError("tau_knots and u must be sequences of real numbers") from None
        if knots.size < 2:
            raise ParameterError(f"tau_knots needs at least 2 knots, got {knots.size}")
        if u.size != knots.size - 1:
            raise ParameterError(
                f"u needs one value per interval: {knots.size - 1} for {knots.size} knots, "
                f"got {u.size}"
            )
        if not (np.all(np.isfinite(knots)) and np.all(np.isfinite(u))):
            raise ParameterError("tau_knots and u must be finite")
        widths = np.diff(knots)
        if np.any(widths <= 0):
            raise ParameterError("tau_knots must be strictly increasing")
        alpha0 = check_range("alpha0", self.alpha0)
        w0 = check_range("w0", self.w0)
        tol = check_range("speed_tolerance", self.speed_tolerance, low=0.0)
        speeds = w0 + np.concatenate(([0.0], np.cumsum(u * widths)))
        angles = alpha0 + np.concatenate(
            ([0.0], np.cumsum(speeds[:-1] * widths + 0.5 * u * widths**2))
        )
        if abs(speeds[-1] - w0) > tol * (1.0 + abs(w0)):
            raise ParameterError(
                f"the speed must be periodic: A'(T) - A'(0) = {speeds[-1] - w0:.3g} "
                f"exceeds speed_tolerance={tol} (need sum(u * h) = 0)"
            )
        object.__setattr__(self, "tau_knots", tuple(knots.tolist()))
        object.__setattr__(self, "u", tuple(u.tolist()))
        object.__setattr__(self, "alpha0", alpha0)
        object.__setattr__(self, "w0", w0)
        object.__setattr__(self, "_speeds", speeds)
        object.__setattr__(self, "_angles", angles)

    @property
    def period(self) -> float:
        """Period ``T``: the span of the knots (units ``1 / omega0``)."""
        return self.tau_knots[-1] - self.tau_knots[0]

    @property
    def angle_per_period(self) -> float:
        """``A(tau + T) - A(tau)`` [rad]: the angle the rotor turns per period."""
        return float(self._angles[-1] - self._angles[0])

    def _scalar(self, tau: float) -> tuple[int, int, float]:
        """``(period index, interval index, offset)`` of one ``tau``, without numpy (hot path)."""
        knots = self.tau_knots
        period = knots[-1] - knots[0]
        n_period = math.floor((tau - knots[0]) / period)
        local = tau - n_period * period
        i = min(max(bisect.bisect_right(knots, local) - 1, 0), len(self.u) - 1)
        return n_period, i, local - knots[i]

    def _locate(self, tau):
        """Period index, interval index and offset into the interval of each ``tau``."""
        tau = np.asarray(tau, dtype=float)
        knots = np.asarray(self.tau_knots)
        shifted = tau - knots[0]
        n_period = np.floor(shifted / self.period)
        local = shifted - n_period * self.period + knots[0]
        index = np.clip(np.searchsorted(knots, local, side="right") - 1, 0, len(self.u) - 1)
        return n_period, index, local - knots[index]

    def angle(self, tau):
        """Rotor angle ``A(tau)`` [rad] at ``tau`` (units ``1 / omega0``; number or array)."""
        if isinstance(tau, float | int):
            n, i, s = self._scalar(float(tau))
            return (
                float(self._angles[i])
                + float(self._speeds[i]) * s
                + 0.5 * self.u[i] * s * s
                + n * self.angle_per_period
            )
        n_period, i, s = self._locate(tau)
        u = np.asarray(self.u)[i]
        return (
            self._angles[i]
            + self._speeds[i] * s
            + 0.5 * u * s * s
            + n_period * self.angle_per_period
        )

    def speed(self, tau):
        """Rotor speed ``A'(tau)`` (units ``omega0``) at ``tau``."""
        if isinstance(tau, float | int):
            _, i, s = self._scalar(float(tau))
            return float(self._speeds[i]) + self.u[i] * s
        _, i, s = self._locate(tau)
        return self._speeds[i] + np.asarray(self.u)[i] * s

    def acceleration(self, tau):
        """Angular acceleration ``A''(tau)`` (units ``omega0^2``): the interval's constant."""
        if isinstance(tau, float | int):
            return self.u[self._scalar(float(tau))[1]]
        _, i, _ = self._locate(tau)
        return np.asarray(self.u)[i] * np.ones_like(np.asarray(tau, dtype=float))

    def breakpoints(self, start: float, stop: float) -> np.ndarray:
        """Knot times in ``(start, stop)`` (units ``1 / omega0``), where ``A''`` jumps."""
        knots = np.asarray(self.tau_knots)
        first = math.floor((start - knots[0]) / self.period) - 1
        last = math.ceil((stop - knots[0]) / self.period) + 1
        times = (knots[:-1][None, :] + self.period * np.arange(first, last)[:, None]).ravel()
        return np.unique(times[(times > start) & (times < stop)])

    @classmethod
    def from_constant_speed(
        cls, omega: float, alpha0: float = 0.0, intervals: int = 1
    ) -> PiecewiseAcceleration:
        """The constant-speed drive written as a piecewise profile (``u = 0``), for checks."""
        period = TWO_PI / check_range("omega", omega, low=0.0, low_inclusive=False)
        knots = np.linspace(0.0, period, intervals + 1)
        return cls(tuple(knots), tuple([0.0] * intervals), alpha0=alpha0, w0=omega)
