"""The paper's figures, recomputed from the derivation and the simulator (matplotlib).

One function per figure, ``fig_N(...) -> matplotlib.figure.Figure``, parameters as
arguments with the paper's defaults. Each figure carries ``figure.caption``: a sentence
stating what is drawn and with which parameters. ``save_figure(fig, path)`` writes
deterministic vector files (PDF or SVG: no creation date, fixed SVG ids), so the same
inputs give byte-identical outputs.

No pyplot: figures are plain ``matplotlib.figure.Figure`` objects (no global backend
state, safe in threads and headless runs).

Figures (paper numbering): 3 and 5 forces against the rotor angle with the active
(yellow) and rest (grey) phases; 4 characteristic speeds against mu with the working
region; 6 friction characteristics; 7, 10, 12 time histories; 8 phase portraits.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from capsule.limits import characteristic_limits
from capsule.outputs import attach_caption, save_figure  # noqa: F401  (re-exported)
from capsule.parameters import Parameters
from capsule.simulation import SimulationResult, simulate
from derivation.model import numpy_functions


def number_label(value: float) -> str:
    """A number for a figure label: powers of ten as mathtext ``$10^{4}$``, others ``:g``."""
    if value > 0:
        exponent = round(math.log10(value))
        if abs(exponent) >= 2 and math.isclose(value, 10.0**exponent):
            return f"$10^{{{exponent}}}$"
    return f"{value:g}"


ACTIVE_COLOR = "#f5d76e"  # yellow: active phase (FM, BM)
BACKWARD_COLOR = "#e8a33d"  # orange: the part of the working region with backward motion
REST_COLOR = "#d0d0d0"  # grey: rest phase
BASIC_COLOR = "0.55"  # the basic solution is solid grey in the paper
LINE_STYLES = ("-", "--", ":", "-.")
FX_LABEL = r"$\hat F_X$"  # the propelling force over M g (the paper's Eq. 9)
TMAX_LABEL = r"$\hat T_{\max}$"  # the largest static friction, mu N sgn FX, over M g


def _figure(width: float = 7.0, height: float = 4.0) -> Figure:
    return Figure(figsize=(width, height), layout="constrained")


def _with_caption(fig: Figure, caption: str) -> Figure:
    """Attach the caption and freeze the layout.

    Constrained layout moves things by ~1e-6 pt on every redraw; computing it once and
    switching the engine off makes every later save (PDF, then SVG, ...) byte-identical.
    """
    attach_caption(fig, caption)
    # The layout alone, not a whole draw as ``draw_without_rendering``: the same
    # positions (with the same renderer), in less time (benchmarks/bench_startup.py).
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
    fig.set_layout_engine("none")
    return fig


def _forces_over_angle(mu: float, beta: float, omega: float, samples: int = 721):
    """``alpha``, FX, N and Tmax = mu N sgn(FX) at constant speed (Eq. 9)."""
    alpha = np.linspace(0.0, 2.0 * math.pi, samples)
    fx, normal = numpy_functions()["forces"](alpha, omega, 0.0, beta)
    fx = np.broadcast_to(fx, alpha.shape)
    normal = np.broadcast_to(normal, alpha.shape)
    t_max = mu * normal * np.sign(fx)
    return alpha, fx, normal, t_max


def _shade_phases(ax, alpha, fx, normal, mu) -> None:
    """Yellow where static friction fails (|FX| > mu N: FM or BM), grey where it holds."""
    active = np.abs(fx) > mu * normal + 1e-9  # touching (at Omega1, Omega2) is not active
    edges = np.flatnonzero(np.diff(active.astype(int))) + 1
    bounds = [0, *edges.tolist(), alpha.size - 1]
    spans = list(itertools.pairwise(bounds))
    span_of = alpha[-1] - alpha[0]
    # A tag needs room: on a phase cut by the panel's edge (it continues on the other
    # side, the angle being periodic) or a narrow one, it would be clipped or overlap.
    room = 0.08 * span_of
    for i0, i1 in spans:
        color = ACTIVE_COLOR if active[i0] else REST_COLOR
        ax.axvspan(alpha[i0], alpha[i1], color=color, alpha=0.6, lw=0)
        if active[i0] and alpha[i1] - alpha[i0] >= room:
            label = "FM" if fx[(i0 + i1) // 2] > 0 else "BM"
            ax.text(
                0.5 * (alpha[i0] + alpha[i1]),
                0.92,
                label,
                ha="center",
                va="top",
                transform=ax.get_xaxis_transform(),
                fontsize=8,
            )


def _angle_axis(ax) -> None:
    ax.set_xlim(0.0, 2.0 * math.pi)
    ax.set_xticks(np.arange(5) * 0.5 * math.pi, ["0", "π/2", "π", "3π/2", "2π"])
    ax.set_xlabel(r"$\alpha$")


def fig_3(mu: float = 0.4, beta: float = 0.3, omega: float = 1.7) -> Figure:
    """Fig. 3: propelling force FX and maximum friction Tmax against alpha (Eq. 9)."""
    alpha, fx, normal, t_max = _forces_over_angle(mu, beta, omega)
    fig = _figure(6.0, 3.6)
    ax = fig.add_subplot()
    _shade_phases(ax, alpha, fx, normal, mu)
    ax.plot(alpha, fx, "k-", label=FX_LABEL)
    ax.plot(alpha, t_max, "k--", label=TMAX_LABEL)
    ax.axhline(0.0, color="k", lw=0.5)
    _angle_axis(ax)
    ax.set_ylabel("force / (M g)")
    ax.legend(loc="lower left")
    return _with_caption(
        fig,
        f"Propelling force F̂X and maximum friction force T̂max = μN̂ sgn F̂X against the rotor "
        f"angle (the paper's Eq. 9) for μ = {mu}, β = {beta}, Ω = {omega}; active phase (FM forward, BM "
        "backward motion) yellow, rest phase grey.",
    )


def fig_5(mu: float = 0.4, beta: float = 0.3, omegas: Sequence[float] | None = None) -> Figure:
    """Fig. 5: FX, Tmax, N and G = 1 + 2 beta at Omega1, Omega2, Omegamax and 1.3."""
    limits = characteristic_limits(mu, beta)
    # Panel names only for the default speeds; custom speeds are labelled by value only.
    default_speeds = omegas is None
    if default_speeds:
        omegas = [limits["omega1"], limits["omega2"], limits["omega_max"], 1.3]
    names = [r"$\Omega_1$", r"$\Omega_2$", r"$\Omega_{\max}$", ""] if default_speeds else []
    fig = _figure(8.0, 6.0)
    axes = fig.subplots(2, 2, sharex=True, sharey=True).ravel()
    for i, (ax, omega) in enumerate(zip(axes, omegas, strict=False)):
        if omega is None:
            ax.set_visible(False)
            continue
        alpha, fx, normal, t_max = _forces_over_angle(mu, beta, omega)
        _shade_phases(ax, alpha, fx, normal, mu)
        ax.plot(alpha, fx, "k-", label=FX_LABEL)
        ax.plot(alpha, t_max, "k--", label=TMAX_LABEL)
        ax.plot(alpha, normal, "b-", lw=1.0, label=r"$\hat N$")
        ax.axhline(1.0 + 2.0 * beta, color="b", ls=":", lw=1.0, label=r"$\hat G = 1 + 2\beta$")
        ax.axhline(0.0, color="k", lw=0.5)
        name = names[i] if i < len(names) else ""
        ax.set_title(
            f"({'abcd'[i]}) $\\Omega$ = {omega:.4g}" + (f" = {name}" if name else ""), fontsize=9
        )
        _angle_axis(ax)
    for ax in axes[::2]:
        ax.set_ylabel("force / (M g)")
    for ax in axes[:2]:
        ax.set_xlabel("")  # the shared angle axis is labelled once, under the bottom row
    axes[0].legend(fontsize=7, loc="lower left")
    listed = ", ".join(f"{w:.4g}" for w in omegas if w is not None)
    return _with_caption(
        fig,
        f"Dimensionless forces F̂X, T̂max, N̂ and weight Ĝ = 1 + 2β against α for μ = {mu}, "
        f"β = {beta} at Ω = {listed}"
        + (" (Ω1, Ω2, Ωmax, and 1.3)" if default_speeds else "")
        + "; active phase yellow, rest grey.",
    )


def fig_4(beta: float = 0.3, mu_max: float = 1.0, omega_top: float = 4.0) -> Figure:
    """Fig. 4: Omega1(mu), Omega2(mu), Omegamax against mu; working region shaded."""
    mus = np.linspace(1e-3, mu_max, 500)
    with np.errstate(all="ignore"):
        raw = numpy_functions()["limits"](mus, beta, 1.0)[:3]
    omega1, omega2, omega_max = (np.broadcast_to(np.asarray(v, float), mus.shape) for v in raw)
    omega2 = np.where(mus < 1.0, omega2, np.nan)
    fig = _figure(6.0, 4.0)
    ax = fig.add_subplot()
    # The working region in the paper's two parts: forward motion only (FM) below Omega2,
    # forward and backward motion (FM + BM) between Omega2 and Omegamax (mu < 1/2).
    forward_top = np.fmin(omega2, omega_max)
    ax.fill_between(
        mus,
        omega1,
        forward_top,
        where=forward_top > omega1,
        color=ACTIVE_COLOR,
        alpha=0.6,
        lw=0,
        label=r"FM: $\Omega_1 < \Omega < \min(\Omega_2, \Omega_{\max})$",
    )
    ax.fill_between(
        mus,
        omega2,
        omega_max,
        where=omega2 < omega_max,
        color=BACKWARD_COLOR,
        alpha=0.6,
        lw=0,
        label=r"FM + BM: $\Omega_2 < \Omega < \Omega_{\max}$",
    )
    middle = 0.5 * (omega1 + forward_top)
    at = int(np.argmin(np.abs(mus - 0.75 * mu_max)))
    ax.text(mus[at], middle[at], "FM", ha="center", va="center", fontsize=8)
    ax.text(0.3 * mu_max, 0.5 * (np.interp(0.3 * mu_max, mus, omega2) + omega_max[0]),
            "FM + BM", ha="center", va="center", fontsize=8)  # fmt: skip
    ax.plot(mus, omega1, "k-", label=r"$\Omega_1$")
    ax.plot(mus, omega2, "k--", label=r"$\Omega_2$")
    ax.plot(mus, omega_max, "k:", label=r"$\Omega_{\max}$")
    ax.axvline(0.5, color="0.4", lw=0.5)
    ax.set_xlim(0.0, mu_max)
    ax.set_ylim(0.0, omega_top)
    ax.set_xlabel(r"$\mu$")
    ax.set_ylabel(r"$\Omega$")
    ax.legend(loc="upper left", fontsize=8)
    return _with_caption(
        fig,
        f"Characteristic speeds Ω1 (motion starts), Ω2 (backward motion starts) and Ωmax "
        f"(lift-off) against μ for β = {beta} (the paper's Eqs. 11-12); Ω2 and Ωmax cross at μ = 1/2. "
        "Working region shaded: forward motion only (FM) yellow, forward and backward motion "
        "(FM + BM) orange.",
    )


def _friction_ratio(velocity, eta, delta):
    """T / (mu N) of the smoothed law (Eq. 15; Eq. 14 at delta = 0), from the derivation."""
    from capsule.model import Model

    mu, beta = 1.0, 0.3  # T / (mu N) depends on neither (nor on the rotor state)
    model = Model.create("stribeck", beta=beta, eta=eta, mu=mu, delta=delta)
    smoothed, _, normal = model.friction_force(velocity, 0.0, 0.0, 0.0)
    return smoothed / (mu * normal)


def fig_6(
    etas: Sequence[float] = (1e1, 1e2, 1e4),
    delta_b: float = 3.0,
    deltas: Sequence[float] = (0.0, 1.0, 2.0, 3.0),
    eta_c: float = 1e4,
    v_max: float = 1.0,
) -> Figure:
    """Fig. 6: friction characteristics T/(mu N) against V (Eqs. 13-15)."""
    v = np.linspace(-v_max, v_max, 2001)
    fig = _figure(9.0, 3.2)
    axes = fig.subplots(1, 3, sharey=True)
    for i, eta in enumerate(etas):
        axes[0].plot(
            v, _friction_ratio(v, eta, 0.0), ls=LINE_STYLES[i % 4], label=f"η = {number_label(eta)}"
        )
        axes[1].plot(
            v,
            _friction_ratio(v, eta, delta_b),
            ls=LINE_STYLES[i % 4],
            label=f"η = {number_label(eta)}",
        )
    for i, delta in enumerate(deltas):
        axes[2].plot(
            v, _friction_ratio(v, eta_c, delta), ls=LINE_STYLES[i % 4], label=f"δ = {delta:g}"
        )
    titles = [
        "(a) smoothed Coulomb",
        f"(b) Stribeck, δ = {delta_b:g}",
        f"(c) η = {number_label(eta_c)}",
    ]
    for ax, title in zip(axes, titles, strict=True):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("V")
        ax.axhline(0, color="k", lw=0.4)
        ax.axvline(0, color="k", lw=0.4)
        ax.legend(loc="best", fontsize=7)
    axes[0].set_ylabel("T / (μ N)")
    return _with_caption(
        fig,
        "Friction characteristics T/(μN) against V: (a) Coulomb smoothed with η = "
        f"{', '.join(f'{e:g}' for e in etas)} (the paper's Eq. 14); (b) Stribeck with δ = {delta_b:g} "
        f"and the same η (the paper's Eq. 15); (c) Stribeck with η = {eta_c:g} and δ = "
        f"{', '.join(f'{d:g}' for d in deltas)}.",
    )


def time_history_figure(
    results: Sequence[SimulationResult],
    labels: Sequence[str] | None = None,
    *,
    basic_index: int | None = None,
    velocity: bool = True,
    tau_end: float | None = None,
) -> Figure:
    """X(tau) (and V(tau)) of several simulations; ``basic_index`` is drawn solid grey;
    ``tau_end``: the common end of the time axis (each run drawn up to it)."""
    fig = _figure(7.0, 5.0 if velocity else 3.2)
    axes = fig.subplots(2 if velocity else 1, 1, sharex=True)
    axes = np.atleast_1d(axes)
    labels = labels or [f"Ω = {r.parameters.omega:.4g}" for r in results]
    style = 0
    for i, (result, label) in enumerate(zip(results, labels, strict=True)):
        if i == basic_index:
            kw = {"color": BASIC_COLOR, "ls": "-", "lw": 2.0}
        else:
            kw = {"color": "tab:blue", "ls": LINE_STYLES[style % 4], "lw": 1.2}
            style += 1
        shown = slice(None) if tau_end is None else result.tau <= tau_end * (1 + 1e-12)
        axes[0].plot(result.tau[shown], result.X[shown], label=label, **kw)
        if velocity:
            axes[1].plot(result.tau[shown], result.V[shown], **kw)
    axes[0].set_ylabel("X")
    axes[0].legend(loc="best", fontsize=8)
    if velocity:
        axes[1].set_ylabel("V")
        axes[1].axhline(0, color="k", lw=0.4)
    axes[-1].set_xlabel("τ")
    if tau_end is not None:
        axes[-1].set_xlim(0.0, tau_end)
    first = results[0]
    return _with_caption(
        fig,
        f"Time histories from X(0) = V(0) = 0, {first.solver} solver, "
        f"{first.parameters.friction.value.capitalize()} friction.",
    )


def _power_of_ten_text(value: float) -> str:
    """``10⁴`` for a power of ten (plain text, for captions), else ``:g``."""
    if value > 0:
        exponent = round(math.log10(value))
        if abs(exponent) >= 2 and math.isclose(value, 10.0**exponent):
            return "10" + str(exponent).translate(str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"))
    return f"{value:g}"


def _describe(params: Parameters, solver: str) -> str:
    text = f"μ = {params.mu}, β = {params.beta}, {params.friction.value.capitalize()} friction"
    if params.friction.value == "stribeck":
        text += f" with δ = {params.model.friction_parameters['delta']:g}"
    if solver == "smoothed":
        text += f", smoothed with η = {_power_of_ten_text(params.eta)}"
    else:
        text += ", exact stick-slip"
    return text


def fig_7(
    omegas: Sequence[float] | None = None,
    mu: float = 0.4,
    beta: float = 0.3,
    solver: str = "smoothed",
    periods: int = 3,
) -> Figure:
    """Fig. 7: X(tau), V(tau) at Omega2, Omegamax, 1.3 and the basic 1.7 (Coulomb)."""
    limits = characteristic_limits(mu, beta)
    if omegas is None:
        omegas = [1.7, limits["omega2"], limits["omega_max"], 1.3]
    base = Parameters(mu=mu, beta=beta)
    # One time axis for all: ``periods`` revolutions of the slowest rotor; the faster ones
    # run for as many whole periods as cover it, so that no curve stops short of the others.
    tau_end = periods * 2.0 * math.pi / min(omegas)
    results = [
        simulate(
            base.replace(omega=w),
            solver=solver,
            k=max(periods, math.ceil(tau_end * w / (2.0 * math.pi) - 1e-9)) - 1,
        )
        for w in omegas
    ]
    fig = time_history_figure(
        results,
        [f"Ω = {w:.4g}" for w in omegas],
        basic_index=_basic_index(omegas, 1.7),
        tau_end=tau_end,
    )
    return _with_caption(
        fig,
        f"Displacement X and velocity V against τ for Ω = "
        f"{', '.join(f'{w:.4g}' for w in omegas)}; {_describe(base, solver)}; "
        "zero initial conditions; basic solution (Ω = 1.7) solid grey.",
    )


def _basic_index(values: Sequence[float], basic: float) -> int | None:
    for i, v in enumerate(values):
        if abs(v - basic) < 1e-12:
            return i
    return None


def fig_8(
    omegas: Sequence[float] | None = None,
    mu: float = 0.4,
    beta: float = 0.3,
    solver: str = "smoothed",
    k: int = 2,
) -> Figure:
    """Fig. 8: steady phase portraits (X* = mod(X, Xp), V) of the Table 1 cases."""
    limits = characteristic_limits(mu, beta)
    if omegas is None:
        omegas = [1.3, limits["omega2"], 1.7, limits["omega_max"]]
    base = Parameters(mu=mu, beta=beta)
    fig = _figure(8.0, 6.0)
    axes = fig.subplots(2, 2).ravel()
    for i, (ax, omega) in enumerate(zip(axes, omegas, strict=False)):
        result = simulate(base.replace(omega=omega), solver=solver, k=k, periods=k + 2)
        xp = result.displacement_per_period
        steady = result.tau >= k * result.period
        if math.isfinite(xp) and xp > 0:
            x_star = np.mod(result.X[steady], xp)
            v = result.V[steady].copy()
            # Break the line where X* wraps from Xp back to 0 (the paper's horizontal jumps).
            wraps = np.flatnonzero(np.abs(np.diff(x_star)) > 0.5 * xp) + 1
            x_star, v = np.insert(x_star, wraps, np.nan), np.insert(v, wraps, np.nan)
            ax.plot(x_star, v, "k-", lw=1.0)
        ax.set_title(f"({'abcd'[i]}) Ω = {omega:.4g}, $X_p$ = {xp:.3f}", fontsize=9)
        ax.set_xlabel("X*")
        ax.set_ylabel("V")
        ax.axhline(0, color="k", lw=0.4)
    return _with_caption(
        fig,
        f"Phase portraits of the steady motion, X* = mod(X, Xₚ) against V, for Ω = "
        f"{', '.join(f'{w:.4g}' for w in omegas)}; {_describe(base, solver)}; "
        f"τ > {k} τp.",
    )


def _figure10_runs() -> str:
    """Each Figure 10 quote with the Omega and beta it was actually run at (paper_cases)."""
    from capsule.paper_cases import FIGURE10_CASES

    return "; ".join(
        f"{case.label}: Ω = {case.parameters.omega:g}, β = {case.parameters.beta:g}"
        for case in FIGURE10_CASES
    )


def fig_10(solver: str = "smoothed", periods: int = 3) -> Figure:
    """Fig. 10: modified Omega or beta against the basic dataset (Coulomb)."""
    from capsule.paper_cases import FIGURE10_CASES

    base = Parameters()
    cases = [("basic dataset", base)] + [
        (f"{c.label} (run: Ω = {c.parameters.omega:g}, β = {c.parameters.beta:g})", c.parameters)
        for c in FIGURE10_CASES
    ]
    results = [simulate(p, solver=solver, k=periods - 1) for _, p in cases]
    fig = time_history_figure(results, [label for label, _ in cases], basic_index=0)
    listed = _figure10_runs()
    return _with_caption(
        fig,
        f"X and V against τ for modified Ω or β ({listed}) and the basic dataset (solid "
        f"grey: Ω = {base.omega:g}, {_describe(base, solver)}). The values reproduce the quotes of the paper's Sec. 4 "
        "(see capsule.paper_cases).",
    )


def fig_12(
    omegas: Sequence[float] | None = None,
    delta: float = 2.0,
    solver: str = "smoothed",
    periods: int = 3,
) -> Figure:
    """Fig. 12: Stribeck (delta = 2) displacements: (a) various Omega, (b) modified cases."""
    from capsule.paper_cases import FIGURE10_CASES

    limits = characteristic_limits(0.4, 0.3)
    if omegas is None:
        omegas = [1.7, limits["omega2"], limits["omega_max"], 1.3]
    base = Parameters(friction="stribeck", delta=delta)
    fig = _figure(7.0, 5.0)
    axes = fig.subplots(2, 1, sharex=True)
    style = 0
    for omega in omegas:
        r = simulate(base.replace(omega=omega), solver=solver, k=periods - 1)
        basic = _basic_index([omega], 1.7) == 0
        kw = (
            {"color": BASIC_COLOR, "lw": 2.0}
            if basic
            else {"color": "tab:blue", "ls": LINE_STYLES[style % 4]}
        )
        style += 0 if basic else 1
        axes[0].plot(r.tau, r.X, label=f"Ω = {omega:.4g}", **kw)
    cases = [("basic dataset", base)] + [
        (c.label, base.replace(omega=c.parameters.omega, beta=c.parameters.beta))
        for c in FIGURE10_CASES
    ]
    for i, (label, p) in enumerate(cases):
        r = simulate(p, solver=solver, k=periods - 1)
        kw = (
            {"color": BASIC_COLOR, "lw": 2.0}
            if i == 0
            else {"color": "tab:blue", "ls": LINE_STYLES[(i - 1) % 4]}
        )
        axes[1].plot(r.tau, r.X, label=label, **kw)
    for ax, title in zip(axes, ["(a)", "(b)"], strict=True):
        ax.set_ylabel("X")
        ax.set_title(title, fontsize=9, loc="left")
        ax.legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("τ")
    return _with_caption(
        fig,
        f"Displacement X against τ with Stribeck friction, δ = {delta:g}: (a) Ω = "
        f"{', '.join(f'{w:.4g}' for w in omegas)}; (b) the modified cases of the paper's Fig. 10 ("
        + _figure10_runs()
        + f") and the basic dataset (grey: Ω = 1.7, β = {base.beta:g}); {_describe(base, solver)}"
        + " (β of each (b) case as listed).",
    )


FIGURES = {
    "3": fig_3,
    "4": fig_4,
    "5": fig_5,
    "6": fig_6,
    "7": fig_7,
    "8": fig_8,
    "10": fig_10,
    "12": fig_12,
}
"""The paper's figures by number."""
