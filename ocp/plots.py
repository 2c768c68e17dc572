"""Figures of an optimal rotor profile against the constant-speed motion."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ocp.result import OcpResult


def constant_speed_profiles(result: OcpResult) -> dict[str, np.ndarray]:
    """Steady constant-speed motion at the same mean speed, on one period (exact simulator)."""
    from derivation.numeric import numpy_functions
    from ocp.reference import constant_speed_reference

    traj, _, _ = constant_speed_reference(result.problem)
    fx, normal = numpy_functions()["forces"](
        traj.alpha, traj.w, 0.0 * traj.tau, result.problem.beta
    )
    return {
        "tau": traj.tau,
        "X": traj.X,
        "V": traj.V,
        "w": traj.w,
        "u": 0.0 * traj.tau,
        "FX": np.broadcast_to(fx, traj.tau.shape),
        "N": np.broadcast_to(normal, traj.tau.shape),
    }


def result_figure(result: OcpResult, constant: bool | dict | None = True, axes=None):
    """Six panels (w, u, FX, N, V, X against tau) of the optimum and the constant speed.

    ``constant``: True (or None) computes the constant-speed reference, a dict gives it
    (``constant_speed_profiles``), False draws none. ``axes``: six Axes to draw into
    (default: a new ``matplotlib.figure.Figure``, no pyplot). Returns the Figure.
    """
    from matplotlib.figure import Figure

    if constant is True or constant is None:
        constant = constant_speed_profiles(result)
    if axes is None:
        fig = Figure(figsize=(10, 8))
        grid = fig.subplots(3, 2, sharex=True)
    else:
        grid = np.asarray(list(axes), dtype=object).reshape(3, 2)
        fig = grid[0, 0].figure
    panels = [
        ("w", "rotor speed w = alpha'"),
        ("u", "angular acceleration u = alpha''"),
        ("FX", "propelling force FX / (M g)"),
        ("N", "normal reaction N / (M g)"),
        ("V", "velocity V"),
        ("X", "displacement X"),
    ]
    for ax, (name, label) in zip(grid.ravel(), panels, strict=True):
        values = getattr(result, name)
        if name == "u":
            ax.step(
                result.knots,
                np.append(result.u_intervals, result.u_intervals[-1]),
                where="post",
                label="optimal",
            )
        else:
            ax.plot(result.tau, values, label="optimal")
        if constant:
            ax.plot(constant["tau"], constant[name], "--", label="constant speed")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    grid[1, 1].axhline(result.problem.normal_reaction_margin, color="k", lw=0.8)
    _mark_phases(grid, result)
    for ax in grid[-1]:
        ax.set_xlabel("tau")
    grid[0, 0].legend(loc="best", fontsize=8)
    p = result.problem
    law_values = dict(p.model.friction_parameters)
    delta = law_values.pop("delta", 0.0)
    friction_text = " ".join(f"{name}={value}" for name, value in law_values.items())
    value = (
        f"Xp={result.Xp:.4f}"
        if result.converged
        else f"last iterate Xp={result.Xp:.4f}, not a result"
    )
    fig.suptitle(
        f"{p.friction.value} {friction_text} beta={p.beta} delta={delta} "
        f"w_max={p.w_max} u_max={p.u_max}: {value} "
        f"(constant speed {result.Xp_constant_speed:.4f}), {result.status.value}",
        fontsize=9,
    )
    if axes is None:
        fig.tight_layout()
    return fig


def plot_result(result: OcpResult, path: str | Path, constant: dict | None = None) -> Path:
    """``result_figure`` written to ``path`` as PNG (120 dpi); returns the path.

    Kept for scripts written before ``OcpResult.plot(path=...)``, which returns the Figure.
    """
    from capsule.outputs import atomic_output

    path = Path(path)
    fig = result_figure(result, constant=True if constant is None else constant)
    with atomic_output(path) as temporary:
        fig.savefig(temporary, dpi=120, format="png")
    return path


PHASE_COLOURS = {"stick": "0.85", "forward": "#cfe8cf", "backward": "#f3d3d3"}


VANISHED_PHASE = 2e-3
"""A phase shorter than this share of the period has vanished from the optimum."""


def phase_intervals(
    modes: list[str], durations: list[float], period: float
) -> list[tuple[str, float, float]]:
    """``(mode, start, end)`` of an optimum's phases, from tau = 0.

    Vanished phases are dropped and the neighbours they separated, if of one mode, are one
    phase: the transcription's cyclic sequence may hold more phases than the motion.
    """
    phases: list[tuple[str, float, float]] = []
    start = 0.0
    for mode, duration in zip(modes, durations, strict=True):
        if duration > VANISHED_PHASE * period:
            if phases and phases[-1][0] == mode and math.isclose(phases[-1][2], start):
                phases[-1] = (mode, phases[-1][1], start + duration)
            else:
                phases.append((mode, start, start + duration))
        start += duration
    return phases


def _mark_phases(axes, result: OcpResult) -> None:
    """Shade the phases (stick grey, forward green, backward red) and N = 0 arcs (hatched)."""
    modes = [mode.value for mode in result.modes]
    for mode, start, end in phase_intervals(modes, list(result.durations), result.T):
        for ax in axes.ravel():
            ax.axvspan(start, end, color=PHASE_COLOURS[mode], lw=0)
    flat = np.asarray(result.N) < 1e-6 + result.problem.normal_reaction_margin
    if flat.any():
        tau = np.asarray(result.tau)
        axes[1, 1].fill_between(
            tau,
            0,
            1,
            where=flat,
            transform=axes[1, 1].get_xaxis_transform(),
            hatch="//",
            facecolor="none",
            edgecolor="k",
            lw=0,
            label="N = 0 arc",
        )
