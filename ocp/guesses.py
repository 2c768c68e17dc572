"""Initial guesses of the rotor OCP: periodic trajectories, their contact segments, and
the phase durations a mode sequence takes from them.

A guess is a periodic motion sampled over one period (``Trajectory``); a mode sequence
gets its phase durations by matching its phases to the motion's contact segments
(``durations_for``), with the time origin at a chosen segment (the phase offset).
Sources: the constant-speed steady state (``ocp.baselines``), a "pumped" rotor program
(``pumped_trajectory``: the speed oscillating about its mean, simulated to its steady
state, a non-rest motion even where the constant speed leaves the box at rest) and a
previous optimum (``trajectory_of``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ocp.problem import Mode, RotorProblem
from ocp.trajectory import Trajectory

if TYPE_CHECKING:
    from ocp.result import OcpResult


def contact_segments(
    tau: np.ndarray, V: np.ndarray, tol: float = 1e-9
) -> list[tuple[Mode, float, float]]:
    """Run-length encode a sampled velocity into (mode, start, end) segments."""
    modes = np.where(V > tol, 1, np.where(V < -tol, -1, 0))
    segments = []
    start = tau[0]
    for i in range(1, len(tau)):
        if modes[i] != modes[i - 1]:
            if modes[i] == 0:  # slip ends at the first sample at rest
                boundary = tau[i]
            elif modes[i - 1] == 0:  # slip starts at the last sample at rest
                boundary = tau[i - 1]
            else:  # direct reversal between two samples
                boundary = 0.5 * (tau[i - 1] + tau[i])
            segments.append((modes[i - 1], start, boundary))
            start = boundary
    segments.append((modes[-1], start, tau[-1]))
    names = {1: Mode.FORWARD, -1: Mode.BACKWARD, 0: Mode.STICK}
    merged: list[list] = []
    for m, a, b in segments:
        if merged and merged[-1][0] is names[m]:
            merged[-1][2] = b
        else:
            merged.append([names[m], a, b])
    return [(m, a, b) for m, a, b in merged if b - a > 0 or m is not Mode.STICK]


def durations_for(
    sequence: Sequence[Mode], segments, T: float, offset: int | None = None
) -> tuple[np.ndarray, float]:
    """Phase durations for ``sequence`` from a reference's segments, and a time shift.

    The shift puts the time origin at the start of a reference segment: by default the
    one whose greedy match to the sequence covers the most time; ``offset = k`` starts
    at segment ``k`` (mod the segment count) instead, a different phase offset of the
    same motion. Phases with no match get a small duration (they may grow or vanish).
    """
    ref = [(m, b - a, a) for m, a, b in segments if b - a > 1e-9]
    if not ref:
        return np.full(len(sequence), T / len(sequence)), 0.0
    # cyclic merge of first and last segment of the same mode
    if len(ref) > 1 and ref[0][0] is ref[-1][0]:
        m, h, a = ref[-1]
        ref = [(m, h + ref[0][1], a), *ref[1:-1]]
    best = None
    starts = range(len(ref)) if offset is None else [offset % len(ref)]
    for start in starts:
        order = ref[start:] + ref[:start]
        durations = np.zeros(len(sequence))
        j = 0
        matched = 0.0
        for i, mode in enumerate(sequence):
            if j < len(order) and order[j][0] is mode:
                durations[i] = order[j][1]
                matched += order[j][1]
                j += 1
        score = matched
        if best is None or score > best[0] + 1e-12:
            best = (score, durations, order[0][2])
    _, durations, shift = best
    small = 0.04 * T
    durations = np.where(durations > 0, durations, small)
    durations *= T / durations.sum()
    return durations, shift


def trajectory_of(result: OcpResult) -> Trajectory:
    return Trajectory(
        result.tau,
        result.X,
        result.V,
        result.alpha,
        result.w,
        result.knots,
        result.u_intervals,
        result.T,
    )


def pumped_program(
    problem: RotorProblem, harmonic: int, phase: float, intervals: int = 96
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """A rotor program whose speed oscillates about the mean: ``(knots, u, alpha0, w0)``.

    ``w = Omega + A cos(harmonic (theta - phase))`` at the knots (``theta = 2 pi
    tau / T``), linear between them (piecewise-constant ``u``); the amplitude keeps
    ``0 <= w <= w_max`` and ``|u| <= u_max`` (80 % of the room). The trapezoid mean of
    the knot speeds is the mean speed exactly, so one period is one revolution.
    """
    T = problem.T
    # One revolution in the guess's period T: 2 pi / T when a period is given.
    mean = problem.omega if problem.period is None else 2.0 * math.pi / T
    room = min(mean, problem.w_max - mean, problem.u_max * T / (2.0 * math.pi * harmonic))
    amplitude = 0.8 * max(room, 0.0)
    knots = np.linspace(0.0, T, intervals + 1)
    theta = 2.0 * math.pi * knots / T
    w = mean + amplitude * np.cos(harmonic * (theta - phase))
    u = np.diff(w) / np.diff(knots)
    alpha0 = 0.0 if problem.alpha0 is None else problem.alpha0
    return knots, u, alpha0, float(w[0])


def pumped_trajectory(problem: RotorProblem, harmonic: int, phase: float) -> Trajectory:
    """The steady motion of the box under ``pumped_program`` (exact kernel), one period.

    A start that is not at rest even where the constant mean speed leaves the box at
    rest (mean speed below the stick-exit speed Omega_1).
    """
    from ocp.verify import rotor_states, run_kernel

    knots, u, alpha0, w0 = pumped_program(problem, harmonic, phase)
    _, _, samples = run_kernel(problem, knots, u, alpha0, w0, 0.0, 200, settle=1e-9, trace=True)
    tau, X, V = samples[:, 0], samples[:, 1], samples[:, 2]
    alpha, w, _, _ = rotor_states(knots, u, alpha0, w0, tau)
    return Trajectory(tau, X, V, alpha, w, knots, u, problem.T)
