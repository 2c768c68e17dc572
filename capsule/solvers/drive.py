"""The forced system seen by the solvers: rotor profile + the model's functions.

``Drive`` evaluates the propelling force ``FX``, normal reaction ``N``, the static
bound and the slip accelerations along the rotor profile, through the ``Model`` and its
friction law (generated from the derivation, the one source of equations), and
supplies the *segments* on which the solvers bracket their roots:

* constant speed: ``FX(A)`` is a sinusoid in the angle (Eq. 9a), so between two
  consecutive extrema of ``FX`` every quantity that is affine in ``FX`` -- the
  velocity-independent slip accelerations, ``FX -+ bound(N)`` -- is monotone. Segment ends are
  those extrema, found from ``FX`` at two angles (a test checks the sinusoid form).
  Root brackets built on them can never miss two sign changes.
* a prescribed profile: its breakpoints (where ``A''`` jumps) plus a uniform grid
  of ``grid_per_period`` (32) points per period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from capsule.model import Model
from capsule.rotor import ConstantSpeed, RotorProfile
from derivation.generated_numpy import numpy_functions

STICK, FORWARD, BACKWARD = 0, 1, -1
LIFT_OFF_TOLERANCE = 1e-9
"""``min N < -LIFT_OFF_TOLERANCE`` is lift-off (Eq. 12); ``N`` only touching zero, as at
Omega = Omegamax, is not. Shared by the simulator, the sweep kernels and the sweep files."""


@dataclass(frozen=True)
class Drive:
    """A model and a rotor profile, with the model's functions bound to them."""

    model: Model
    rotor: RotorProfile
    grid_per_period: int = 32
    mirror: bool = False  # the mirror-image robot: FX -> -FX with N unchanged (x -> -x)
    _f: dict = field(init=False, repr=False, compare=False)
    _phase: float = field(init=False, repr=False, compare=False)
    _amplitude: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        f = numpy_functions()
        object.__setattr__(self, "_f", f)
        if self.constant_speed:
            # FX(A) = R sin(A + phi) at constant speed: R sin(phi) = FX(0), R cos(phi) = FX(pi/2).
            w = self.rotor.omega
            fx0 = float(f["forces"](0.0, w, 0.0, self.model.beta)[0])
            fx90 = float(f["forces"](0.5 * math.pi, w, 0.0, self.model.beta)[0])
            object.__setattr__(self, "_phase", math.atan2(fx0, fx90))
            object.__setattr__(self, "_amplitude", math.hypot(fx0, fx90))
        else:
            object.__setattr__(self, "_phase", math.nan)
            object.__setattr__(self, "_amplitude", math.nan)

    # -- properties -------------------------------------------------------------------
    @property
    def constant_speed(self) -> bool:
        return isinstance(self.rotor, ConstantSpeed)

    @property
    def sign(self) -> float:
        return -1.0 if self.mirror else 1.0

    @property
    def period(self) -> float:
        return float(self.rotor.period)

    @property
    def closed_form(self) -> bool:
        """Slip arcs at constant speed have the law's closed form (``coulomb_arc``)."""
        return self.constant_speed and self.model.closed_form

    @property
    def forces_periodic(self) -> bool:
        """The forces repeat with the rotor period iff the angle advances by k 2 pi."""
        turns = self.rotor.angle_per_period / (2.0 * math.pi)
        return abs(turns - round(turns)) < 1e-9

    @property
    def fx_phase(self) -> float:
        """``phi`` in ``FX = R sin(A + phi)`` (constant speed only)."""
        return self._phase

    @property
    def fx_amplitude(self) -> float:
        return self._amplitude

    # -- model evaluation -------------------------------------------------------------
    def kinematics(self, tau):
        return self.rotor.angle(tau), self.rotor.speed(tau), self.rotor.acceleration(tau)

    def forces(self, tau):
        """``(FX, N)`` at ``tau`` (Eqs. 9a, 9b with ``A''``)."""
        a, w, u = self.kinematics(tau)
        fx, n = self._f["forces"](a, w, u, self.model.beta)
        return (-fx if self.mirror else fx), n

    def static_margins(self, tau):
        """``(FX - bound, FX + bound)`` with the law's static bound (``mu N`` for Coulomb):
        stick holds while the first <= 0 <= the second (Eq. 4)."""
        fx, n = self.forces(tau)
        bound = self.model.static_bound(n)
        return fx - bound, fx + bound

    def forward_margin(self, tau) -> float:
        return float(self.static_margins(tau)[0])

    def backward_margin(self, tau) -> float:
        return float(self.static_margins(tau)[1])

    def slip_acceleration(self, tau, velocity, slip: int):
        """``X''`` in kinetic slip with direction ``slip`` (the law's kinetic friction).

        Mirror image: ``x -> -x`` maps the mirrored robot onto the original, so its
        acceleration is ``-a(-V, -slip)`` of the original (friction is odd in ``V``).
        """
        a, w, u = self.kinematics(tau)
        s = self.sign
        return s * self.model.slip_acceleration(s * velocity, a, w, u, s * slip)[0]

    def smoothed_acceleration(self, tau, velocity):
        """``X''`` with the smoothed law (Eqs. 14-15); mirrored as ``slip_acceleration``."""
        a, w, u = self.kinematics(tau)
        s = self.sign
        return s * self.model.smoothed_acceleration(s * velocity, a, w, u)[0]

    def coulomb_arc(self, tau, tau0: float, x0: float, v0: float, slip: int):
        """Closed-form slip arc (``closed_form`` laws) from ``(tau0, x0, v0)``; ``(X, V, X'')`` at ``tau``.

        Evaluated in local time ``tau - tau0`` with the phase reduced mod 2 pi, so the
        polynomial terms of the closed form stay small however long the run.
        """
        w = self.rotor.omega
        phase = math.fmod(self.rotor.alpha0 + w * tau0, 2.0 * math.pi)
        local = np.asarray(tau, dtype=float) - tau0
        return self.model.coulomb_arc(local, 0.0, x0, v0, slip, w, phase)

    # -- segments ---------------------------------------------------------------------
    def segment_ends(self, start: float, stop: float) -> np.ndarray:
        """Sorted times in ``(start, stop)`` splitting it into monotone (or fine) pieces."""
        if self.constant_speed:
            w, a0 = self.rotor.omega, self.rotor.alpha0
            # Extrema of FX: A + phi = pi/2 + n pi.
            base = 0.5 * math.pi - self._phase - a0
            n0 = math.floor((w * start - base) / math.pi)
            n1 = math.ceil((w * stop - base) / math.pi)
            times = (base + math.pi * np.arange(n0, n1 + 1)) / w
        else:
            step = self.period / self.grid_per_period
            j0 = math.floor(start / step)
            j1 = math.ceil(stop / step)
            grid = step * np.arange(j0, j1 + 1)
            times = np.concatenate((grid, self.rotor.breakpoints(start, stop)))
        times = np.unique(times[(times > start) & (times < stop)])
        # Drop ends within rounding of the interval's own ends (no zero-width pieces).
        scale = 1e-13 * max(1.0, abs(stop))
        return times[(times - start > scale) & (stop - times > scale)]

    def normal_reaction_min(self, start: float, stop: float) -> tuple[float, float]:
        """``(min N, tau at the min)`` over ``[start, stop]``.

        Constant speed: ``N`` is affine in ``FX``, so its extremes sit at the extrema of
        ``FX`` (exact). Profiles: a dense sample refined by bounded minimisation.
        """
        if self.constant_speed:
            candidates = np.concatenate(
                ([start, stop], self.segment_ends(start, min(stop, start + 2.0 * self.period)))
            )
        else:
            from scipy.optimize import minimize_scalar

            samples = max(16, math.ceil((stop - start) / self.period * 1024))
            grid = np.unique(
                np.concatenate(
                    (np.linspace(start, stop, samples + 1), self.rotor.breakpoints(start, stop))
                )
            )
            values = self.forces(grid)[1]
            i = int(np.argmin(values))
            lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
            best = minimize_scalar(
                lambda t: float(self.forces(t)[1]),
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": 1e-12},
            )
            candidates = np.array([grid[i], best.x])
        values = np.asarray(self.forces(candidates)[1], dtype=float)
        i = int(np.argmin(values))
        return float(values[i]), float(candidates[i])
