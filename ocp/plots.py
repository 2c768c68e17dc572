"""Figures of an optimal rotor profile against the constant-speed motion."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ocp.result import OcpResult


def constant_speed_profiles(result: OcpResult) -> dict[str, np.ndarray]:
    """Steady constant-speed motion at the same mean speed, on one period (exact simulator)."""
    from derivation.model import numpy_functions
    from ocp.solve import constant_speed_reference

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


def plot_result(result: OcpResult, path: str | Path, constant: dict | None = None) -> Path:
    """Six panels (w, u, FX, N, V, X against tau) of the optimum and the constant speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    if constant is None:
        constant = constant_speed_profiles(result)
    fig, axes = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    panels = [
        ("w", "rotor speed w = alpha'"),
        ("u", "angular acceleration u = alpha''"),
        ("FX", "propelling force FX / (M g)"),
        ("N", "normal reaction N / (M g)"),
        ("V", "velocity V"),
        ("X", "displacement X"),
    ]
    for ax, (name, label) in zip(axes.ravel(), panels, strict=True):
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
        ax.plot(constant["tau"], constant[name], "--", label="constant speed")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[1, 1].axhline(result.problem.normal_reaction_margin, color="k", lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("tau")
    axes[0, 0].legend(fontsize=8)
    p = result.problem
    fig.suptitle(
        f"{p.friction.value} mu={p.mu} beta={p.beta} delta={p.friction_exponent} "
        f"w_max={p.w_max} u_max={p.u_max}: Xp={result.Xp:.4f} "
        f"(constant speed {result.Xp_constant_speed:.4f}), {result.status.value}",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
