"""A periodic trajectory and an initial guess: plain data, below every NLP module.

``Trajectory`` samples one period of a motion (a simulation, a previous optimum, a
pumped rotor program); ``Trajectory.guess`` makes the ``Guess`` a transcription starts
from (``ocp.transcription.Transcription.initial_vector``).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass
class Guess:
    """An initial guess: phase durations and the trajectory as a function of tau."""

    durations: np.ndarray  # one per phase
    X: object  # callables tau -> value (numpy-vectorised)
    V: object
    alpha: object
    w: object
    u: object


@dataclass
class Trajectory:
    """A periodic trajectory sampled on one period, with a piecewise-constant control."""

    tau: np.ndarray
    X: np.ndarray
    V: np.ndarray
    alpha: np.ndarray
    w: np.ndarray
    knots: np.ndarray
    u: np.ndarray
    T: float

    def shifted(self, start: float) -> Trajectory:
        """The same periodic motion with the time origin moved to ``start``."""
        T = self.T
        n = len(self.tau)
        base = self.tau[:-1] if np.isclose(self.tau[-1] - self.tau[0], T) else self.tau
        k = len(base)
        tau = np.concatenate([base, base + T])
        Xp = self.X[-1] - self.X[0] if n > 1 else 0.0
        X = np.concatenate([self.X[:k], self.X[:k] + Xp])
        V = np.concatenate([self.V[:k], self.V[:k]])
        alpha = np.concatenate([self.alpha[:k], self.alpha[:k] + 2 * np.pi])
        w = np.concatenate([self.w[:k], self.w[:k]])
        s = start % T
        keep = (tau >= s - 1e-12) & (tau <= s + T + 1e-12)
        tau, X, V, alpha, w = tau[keep] - s, X[keep], V[keep], alpha[keep], w[keep]
        X = X - np.interp(0.0, tau, X)
        knots = np.concatenate([self.knots[:-1], self.knots[:-1] + T, [self.knots[-1] + T]])
        u = np.concatenate([self.u, self.u])
        kk = (knots >= s - 1e-12) & (knots <= s + T + 1e-12)
        knots_s = np.unique(np.concatenate([[s], knots[kk], [s + T]]))
        u_s = np.array(
            [
                u[min(np.searchsorted(knots, 0.5 * (a + b), "right") - 1, len(u) - 1)]
                for a, b in itertools.pairwise(knots_s)
            ]
        )
        return Trajectory(tau, X, V, alpha, w, knots_s - s, u_s, T)

    def guess(self, durations: Sequence[float]) -> Guess:
        tau = self.tau

        def interp(values):
            return lambda t: np.interp(np.asarray(t, float), tau, values)

        def control(t):
            t = np.asarray(t, float)
            i = np.clip(np.searchsorted(self.knots, t, "right") - 1, 0, len(self.u) - 1)
            return self.u[i]

        return Guess(
            np.asarray(durations, float),
            interp(self.X),
            interp(self.V),
            interp(self.alpha),
            interp(self.w),
            control,
        )
