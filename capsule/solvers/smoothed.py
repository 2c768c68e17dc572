"""The paper's method: arctan-smoothed friction (Eqs. 14, 15) integrated as one smooth ODE.

``X'' = smoothed_acceleration(V, A, A', A'', mu, beta, eta, delta)`` from the derivation;
near ``V = 0`` the friction slope ``(2/pi) mu N eta`` makes the system stiff, so an
stiff-switching method (LSODA, default) or Radau is used. The default tolerances
(``rtol = 1e-10``, ``atol = 1e-12``) keep the 6th significant digit of ``Xp`` fixed at
``eta = 1e4`` (measured: tests and ``benchmarks/``).

The smoothed laws never stick (``V = 0`` carries zero friction); for the mode fractions
a sample counts as stick (creep) by ``capsule.solvers.creep.motion_mode``: static friction
could hold it (``|FX| <= mu N``) and ``|V|`` is within a multiple of the quasi-static creep
speed ``tan(pi |FX| / (2 mu N)) / eta``. The sweep kernel uses the same function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from capsule.progress import advance
from capsule.solvers.creep import BACKWARD, FORWARD, STICK, motion_mode
from capsule.solvers.drive import Drive
from capsule.solvers.trajectory import EngineFailure, Trajectory


@dataclass(frozen=True)
class SmoothedOptions:
    """Integrator settings of the smoothed solver.

    method: ``Radau``, ``LSODA`` or ``BDF`` (stiff-capable scipy methods).
    rtol, atol: integrator tolerances.
    stick_velocity: a fixed ``|V|`` stick band for the mode fractions instead of the creep
        rule (``None``, default: ``capsule.solvers.creep.motion_mode``).
    samples_per_period: samples used for fractions and histories.
    """

    method: str = "LSODA"
    rtol: float = 1e-10
    atol: float = 1e-12
    stick_velocity: float | None = None
    samples_per_period: int = 2000

    def __post_init__(self) -> None:
        if self.method not in ("Radau", "LSODA", "BDF"):
            raise ValueError(f"method must be Radau, LSODA or BDF, got {self.method!r}")
        if not (self.rtol > 0 and self.atol > 0):
            raise ValueError("rtol and atol must be > 0")


class SmoothedFailure(EngineFailure):
    """The smoothed integration failed (reported as a result status, not raised out)."""


class SmoothedSolver:
    """The smoothed law integrated as one ODE (``capsule.solvers.trajectory``)."""

    steady_tolerance = 1e-7
    fixed_point_tolerance = 1e-10

    def __init__(self, drive: Drive, options: SmoothedOptions | None = None) -> None:
        self.drive = drive
        self.options = options or SmoothedOptions()

    def trajectory(
        self,
        x0: float,
        v0: float,
        periods: int,
        window: tuple[float, float],
        record: bool = True,
        samples_per_period: int = 400,
    ) -> Trajectory:
        """``periods`` periods from ``(x0, v0)`` at 0; mode fractions over ``window``."""
        (tau, x, v), (bx, bv) = self.run(0.0, x0, v0, periods)
        stick, forward, backward = self.fractions(tau, v, *window)
        if not record:
            return Trajectory(bx, bv, stick, forward, backward)
        step = max(1, self.options.samples_per_period // samples_per_period)
        return Trajectory(bx, bv, stick, forward, backward, tau[::step], x[::step], v[::step])

    def period_map(self, velocity: float) -> tuple[float, float]:
        """One period from ``V = velocity`` at phase 0: ``(V after, displacement)``."""
        _, (bx, bv) = self.run(0.0, 0.0, velocity, 1, record=False)
        return float(bv[-1]), float(bx[-1] - bx[0])

    def modes(self, tau: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Stick (0) / forward (+1) / backward (-1) of each sample (``motion_mode``)."""
        fixed = self.options.stick_velocity
        if fixed is not None:
            return np.where(np.abs(velocity) <= fixed, STICK, np.sign(velocity)).astype(int)
        fx, normal = self.drive.forces(np.asarray(tau, dtype=float))
        fx = np.broadcast_to(fx, np.shape(tau))
        normal = np.broadcast_to(normal, np.shape(tau))
        model = self.drive.model
        hold = np.broadcast_to(model.static_bound(normal), np.shape(tau))
        return np.array(
            [
                motion_mode(float(v), float(f), float(h), model.eta)
                for v, f, h in zip(velocity, fx, hold, strict=True)
            ],
            dtype=int,
        )

    def _rhs(self):
        drive = self.drive

        def rhs(t, y):
            return np.array([y[1], float(drive.smoothed_acceleration(t, y[1]))])

        return rhs

    def run(self, start: float, x0: float, v0: float, periods: int, record: bool = True):
        """Integrate ``periods`` periods; samples ``(tau, X, V)`` and boundary states."""
        # Imported on use, so that importing the simulators (every ``capsule simulate``)
        # does not import SciPy's integrate package.
        from scipy.integrate import solve_ivp

        opt, drive = self.options, self.drive
        rhs = self._rhs()
        period = drive.period
        n = opt.samples_per_period
        taus, xs, vs = [], [], []
        bx, bv = [x0], [v0]
        y = np.array([x0, v0], dtype=float)
        for j in range(periods):
            a, b = start + j * period, start + (j + 1) * period
            grid = np.linspace(a, b, n + 1)
            sol = solve_ivp(
                rhs,
                (a, b),
                y,
                method=opt.method,
                rtol=opt.rtol,
                atol=opt.atol,
                t_eval=grid,
                first_step=min(1e-6, period * 1e-6),
            )
            if sol.status < 0 or sol.t.size != grid.size:
                raise SmoothedFailure(f"integration failed in period {j}: {sol.message}")
            y = sol.y[:, -1].copy()
            bx.append(float(y[0]))
            bv.append(float(y[1]))
            advance("{}/{} periods", j + 1, periods)
            keep = slice(None) if j == 0 else slice(1, None)
            taus.append(sol.t[keep])
            xs.append(sol.y[0, keep])
            vs.append(sol.y[1, keep])
        return (np.concatenate(taus), np.concatenate(xs), np.concatenate(vs)), (
            np.array(bx),
            np.array(bv),
        )

    def fractions(self, tau: np.ndarray, velocity: np.ndarray, start: float, stop: float):
        """Fractions of ``[start, stop]`` in stick / forward / backward (sampled, trapezoid)."""
        mask = (tau >= start - 1e-12) & (tau <= stop + 1e-12)
        t, v = tau[mask], velocity[mask]
        if t.size < 2:
            return math.nan, math.nan, math.nan
        w = np.diff(t)
        mode = self.modes(0.5 * (t[:-1] + t[1:]), 0.5 * (v[:-1] + v[1:]))
        total = stop - start
        return (
            float(w[mode == STICK].sum() / total),
            float(w[mode == FORWARD].sum() / total),
            float(w[mode == BACKWARD].sum() / total),
        )
