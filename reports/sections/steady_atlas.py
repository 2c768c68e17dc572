"""Section: the steady state's dynamics -- a bifurcation diagram, the stability map, the atlas.

* bifurcation diagram: the periodic steady state continued in Omega
  (``capsule.continuation``) at the basic dataset and at small mu, with its mode
  boundaries against the paper's Omega1, Omega2, Omegamax (Eqs. 11-12);
* stability map: the Floquet multiplier of the steady state over (Omega, mu)
  (``capsule.atlas.stability_map``; 0 wherever the orbit sticks);
* atlas: the mode-boundary curves over (Omega, beta) and (Omega, mu), each continued
  in the second parameter (``capsule.atlas.boundary_curves``), drawn over the regime map
  after k = 5 periods from rest (``capsule.kernels.compute_points``).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from reports import markup
from reports.sections import BuildContext, Section, require

KEY = "steady_atlas"
TITLE = "The steady state: stability, mode boundaries, atlas"
MU, BETA = 0.4, 0.3


def _diagram(ctx, continuation, limits):
    n = markup.number
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(5.6, 4.6), sharex=True)
    data, rows = {}, []
    for mu, colour in ((MU, "C0"), (0.1, "C1")):
        branch = continuation.continue_steady_state("omega", 0.5, 2.5, mu=mu, beta=BETA)
        ax.plot(branch.values, branch.Vp, color=colour, label=f"μ = {mu:g}")
        bx.plot(branch.values, branch.multiplier, color=colour)
        for b in branch.boundaries:
            ax.axvline(b["value"], color=colour, linewidth=0.4, linestyle=":")
            rows.append([n(mu, 2), markup.text(b["kind"]), n(b["value"], 10),
                         markup.text(f"{b['modes_before']} → {b['modes_after']}")])  # fmt: skip
        data[f"mu={mu:g}"] = {"points": len(branch), "end": branch.end,
                              "boundaries": branch.boundaries}  # fmt: skip
    lim = limits(MU, BETA)
    for name, style in (("omega1", "--"), ("omega2", "-."), ("omega_max", "-")):
        ax.axvline(lim[name], color="grey", linewidth=0.8, linestyle=style)
    ax.set_ylabel("$V_p$ (steady)")
    ax.legend()
    bx.set_ylabel("Floquet multiplier")
    bx.set_xlabel("Ω")
    fig.tight_layout()
    figure = ctx.figure(
        fig, "steady-bifurcation",
        caption="Steady state continued in $Omega$ (Coulomb, $beta = 0.3$): mean velocity "
        "and Floquet multiplier of the period map; dotted: located mode boundaries; grey: "
        "the paper's $Omega_1$ (dashed), $Omega_2$ (dash-dot), $Omega_\"max\"$ for $mu = 0.4$.",
        width="80%",
    )  # fmt: skip
    basic = data[f"mu={MU:g}"]["boundaries"]
    gaps = {}
    for kind, name in (("motion_starts", "omega1"), ("backward_appears", "omega2"),
                       ("lift_off", "omega_max")):  # fmt: skip
        values = [b["value"] for b in basic if b["kind"] == kind]
        if values:
            gaps[name] = abs(values[0] - lim[name])
    data["gaps_to_paper"] = gaps
    text = markup.paragraph(
        "The periodic steady state is followed in $Omega$ by pseudo-arclength continuation;",
        "its mode sequence (S stick, F forward, B backward slip) changes at the boundaries",
        "located by root finding on the grazing margin. At $mu = 0.4$ the box starts to move",
        f"at $Omega_1$ (gap {markup.scientific(gaps.get('omega1', float('nan')))}), slips",
        f"backward from $Omega_2$ (gap {markup.scientific(gaps.get('omega2', float('nan')))})",
        f'and the branch ends at $Omega_"max"$ (gap {markup.scientific(gaps.get("omega_max", float("nan")))}).',
        "Every orbit with a stick phase has multiplier 0; at $mu = 0.1$ the box never sticks",
        "and the multiplier is positive, below 1 (unique and stable, as Coulomb friction",
        "without lift-off guarantees).",
    )
    table = markup.table(
        ["$mu$", "kind", "$Omega$", "modes"], rows,
        caption="Mode boundaries of the steady state along $Omega$ ($beta = 0.3$, Coulomb).",
        label="tab-steady-boundaries",
    )  # fmt: skip
    return text + figure + table, data


def _stability(ctx, atlas):
    omegas = np.linspace(0.5, 2.5, 21 if ctx.quick else 61)
    mus = np.linspace(0.02, 1.0, 12 if ctx.quick else 50)
    result = atlas.stability_map(omegas, mus, "mu", beta=BETA)
    fig, ax = plt.subplots(figsize=(5.2, 3.4))
    mesh = ax.pcolormesh(omegas, mus, result["multiplier"], shading="nearest", vmin=0, vmax=1)
    fig.colorbar(mesh, ax=ax, label="Floquet multiplier")
    ax.set_xlabel("Ω")
    ax.set_ylabel("μ")
    fig.tight_layout()
    figure = ctx.figure(
        fig, "steady-stability-map",
        caption="Floquet multiplier of the steady state over $(Omega, mu)$, Coulomb, "
        "$beta = 0.3$ (blank: lift-off). Zero wherever the orbit sticks.",
        width="70%",
    )  # fmt: skip
    finite = result["multiplier"][np.isfinite(result["multiplier"])]
    data = {"max_multiplier": float(finite.max()), "grid": [len(omegas), len(mus)]}
    return figure, data


def _atlas(ctx, atlas, kernels):
    samples = 16 if ctx.quick else 60
    data, figures = {}, []
    for plane, other, label in (("omega,beta", "beta", "β"), ("omega,mu", "mu", "μ")):
        curves = atlas.boundary_curves(plane, samples=samples, seeds=4 if ctx.quick else 8,
                                       mu=MU, beta=BETA)  # fmt: skip
        others = np.linspace(*((0.05, 1.5) if other == "beta" else (0.02, 1.0)), 40)
        omegas = np.linspace(0.5, 2.5, 41)
        w, x = np.meshgrid(omegas, others)
        args = {"mu": np.full_like(w, MU), "beta": np.full_like(w, BETA)}
        args[other] = x
        k5 = kernels.compute_points(args["mu"], args["beta"], w, kernels.KernelOptions())
        fig, ax = plt.subplots(figsize=(5.4, 3.8))
        ax.pcolormesh(w, x, k5["regime"], shading="nearest", cmap="Pastel1", alpha=0.8)
        for curve in curves:
            if curve.omega:
                ax.plot(curve.omega, curve.other_values, linewidth=1.4,
                        label=f"{curve.modes_before or '·'}→{curve.modes_after}")  # fmt: skip
        paper = atlas.paper_limits(other, others, mu=MU, beta=BETA)
        for name, style in (("omega1", "--"), ("omega2", "-."), ("omega_max", ":")):
            ax.plot(paper[name], others, color="black", linewidth=0.8, linestyle=style)
        ax.set_xlim(0.5, 2.5)
        ax.set_xlabel("Ω")
        ax.set_ylabel(label)
        ax.legend(fontsize=6, loc="upper right")
        fig.tight_layout()
        fixed = f"$mu = {MU}$" if other == "beta" else f"$beta = {BETA}$"
        figures.append(
            ctx.figure(
                fig, f"steady-atlas-{other}",
                caption=f"Mode atlas over $(Omega, {other})$, Coulomb, {fixed}: coloured lines, "
                "the steady state's mode boundaries continued in the second parameter; black, "
                "the paper's $Omega_1$ (dashed), $Omega_2$ (dash-dot), $Omega_\"max\"$ (dotted); "
                "background, the regime after $k = 5$ periods from rest.",
                width="75%",
            )
        )  # fmt: skip
        data[plane] = {
            "curves": [c.as_dict() for c in curves],
            "paper_comparison": atlas.compare_with_paper(curves, mu=MU, beta=BETA),
        }
    rows = [
        [markup.text(plane), markup.text(r["modes"]), markup.text(r["paper"]), str(r["points"]),
         markup.scientific(r["max_gap"])]
        for plane, d in data.items() for r in d["paper_comparison"]
    ]  # fmt: skip
    text = markup.paragraph(
        "The boundaries are continued as curves, not read off a grid. Where the steady state",
        "sticks, they fall on the paper's limits to rounding; at small $mu$ the steady state",
        "never sticks, its backward slip begins without a stick phase, and the regime after",
        "$k = 5$ periods from rest (background) is still a transient there.",
    )
    table = markup.table(
        ["plane", "boundary", "paper", "points", "max gap"], rows,
        caption="Largest distance in $Omega$ between the continued boundary curves and the "
        "paper's closed-form limits (Eqs. 11-12).",
        label="tab-steady-atlas",
    )  # fmt: skip
    return text + "".join(figures) + table, data


def build(ctx: BuildContext) -> Section:
    continuation = require("capsule.continuation", "continue_steady_state")
    atlas = require("capsule.atlas", "boundary_curves", "stability_map", "paper_limits")
    kernels = require("capsule.kernels", "compute_points", "KernelOptions")
    limits = require("capsule.limits", "characteristic_limits").characteristic_limits
    out, numbers = [], {}
    body, numbers["diagram"] = _diagram(ctx, continuation, limits)
    out += ["== Bifurcation diagram\n", body]
    body, numbers["stability"] = _stability(ctx, atlas)
    out += ["== Stability map\n", body]
    body, numbers["atlas"] = _atlas(ctx, atlas, kernels)
    out += ["== Mode atlas\n", body]
    return Section(KEY, TITLE, "".join(out), numbers=numbers)
