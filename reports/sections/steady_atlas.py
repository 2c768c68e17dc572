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

from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch

from capsule.parameters import Parameters
from capsule.results import REGIME_CODES
from reports import markup
from reports.sections import BuildContext, Section

KEY = "steady_atlas"
TITLE = "The steady state: stability, mode boundaries, atlas"
BASIC = Parameters()  # the paper's basic dataset (Eq. 8), Coulomb friction
SMALL_MU = BASIC.replace(mu=0.1)  # slips without sticking: positive multipliers
STRIBECK = BASIC.replace(friction="stribeck", delta=2.0)

# How a located boundary (``capsule.continuation.boundary_kind``) reads in the text.
BOUNDARY_NAMES = {
    "lift_off": "lift-off",
    "motion_starts": "motion starts",
    "motion_stops": "motion stops",
    "fold": "fold",
    "mode_change": "mode change",
}
PHASE_NAMES = {"backward": "backward-slip", "forward": "forward-slip", "stick": "stick"}
# The regimes after k = 5 periods from rest, as the atlases' legend names them.
REGIME_NAMES = {
    "rest": "rest",
    "forward": "forward slip",
    "forward_backward": "forward and backward slip",
    "backward": "backward slip",
    "lift_off": "lift-off",
}


def boundary_name(kind: str) -> str:
    """``stick_vanishes`` -> "a stick phase vanishes": a located boundary in words."""
    if kind in BOUNDARY_NAMES:
        return BOUNDARY_NAMES[kind]
    phase, _, change = kind.rpartition("_")
    if phase in PHASE_NAMES and change in ("appears", "vanishes"):
        return f"a {PHASE_NAMES[phase]} phase {change}"
    return kind.replace("_", " ")


def modes_name(modes: str) -> str:
    """A cyclic mode sequence (``+0-0``) or ``lift_off`` as the text names it; "any" where
    the boundary does not depend on the modes before it (lift-off, Eq. 12)."""
    return "lift-off" if modes == "lift_off" else (modes or "any")


def _diagram(ctx, continuation, limits):
    n = markup.number
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(5.6, 4.6), sharex=True)
    data, rows = {}, []
    for case, colour in ((BASIC, "C0"), (SMALL_MU, "C1")):
        mu = case.mu
        branch = ctx.result(*_branch_job(case))
        ax.plot(branch.values, branch.Vp, color=colour, label=f"μ = {mu:g}")
        bx.plot(branch.values, branch.multiplier, color=colour)
        for b in branch.boundaries:
            ax.axvline(b["value"], color=colour, linewidth=0.4, linestyle=":")
            rows.append([n(mu, 2), markup.text(boundary_name(b["kind"])), n(b["value"], 10),
                         markup.text(f"{modes_name(b['modes_before'])} → "
                                     f"{modes_name(b['modes_after'])}")])  # fmt: skip
        data[f"mu={mu:g}"] = {"points": len(branch), "end": branch.end,
                              "boundaries": branch.boundaries}  # fmt: skip
    lim = limits(BASIC.mu, BASIC.beta)
    for name, style in (("omega1", "--"), ("omega2", "-."), ("omega_max", "-")):
        ax.axvline(lim[name], color="grey", linewidth=0.8, linestyle=style)
    ax.set_ylabel("$V_p$ (steady)")
    ax.legend(loc="best")
    bx.set_ylabel("Floquet multiplier")
    bx.set_xlabel("Ω")
    fig.tight_layout()
    figure = ctx.figure(
        fig, "steady-bifurcation",
        caption="Steady state continued in $Omega$ (Coulomb, $beta = 0.3$): mean velocity "
        "and Floquet multiplier of the period map; dotted: located mode boundaries; grey: "
        "the paper's $Omega_1$ (dashed), $Omega_2$ (dash-dot), $Omega_\"max\"$ (solid) for $mu = 0.4$.",
        width="80%",
    )  # fmt: skip
    basic = data[f"mu={BASIC.mu:g}"]["boundaries"]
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
        ["$mu$", "boundary", "$Omega$", "modes"], rows,
        caption="Mode boundaries of the steady state along $Omega$ ($beta = 0.3$, Coulomb).",
        label="tab-steady-boundaries",
    )  # fmt: skip
    return text + figure + table, data


def _stability(ctx, atlas, kernels):
    _, _, _, omegas, mus, _ = _stability_job(ctx.quick)
    result = ctx.result(*_stability_job(ctx.quick))
    w, m = np.meshgrid(omegas, mus)
    k5 = kernels.compute_points(m, np.full_like(w, BASIC.beta), w, kernels.KernelOptions())
    gap = np.abs(k5["Vp"] - result["Vp"])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(7.2, 3.2), sharey=True)
    mesh = ax.pcolormesh(omegas, mus, result["multiplier"], shading="nearest", vmin=0, vmax=1)
    fig.colorbar(mesh, ax=ax, label="Floquet multiplier")
    shown = np.log10(np.maximum(gap, 1e-12))
    mesh = bx.pcolormesh(omegas, mus, shown, shading="nearest", vmin=-12, vmax=0, cmap="magma")
    fig.colorbar(mesh, ax=bx, label=r"$\log_{10}|V_p^{(k=5)} - V_p^{\mathrm{steady}}|$")
    for axis in (ax, bx):
        axis.set_xlabel("Ω")
    ax.set_ylabel("μ")
    fig.tight_layout()
    figure = ctx.figure(
        fig, "steady-stability-map",
        caption="Left: Floquet multiplier of the steady state over $(Omega, mu)$, Coulomb, "
        "$beta = 0.3$ (blank: lift-off); zero wherever the orbit sticks. Right: distance "
        "between the mean velocity after $k = 5$ periods from rest (the paper's maps) and "
        "the steady state's (floored at $10^(-12)$).",
        width="95%",
    )  # fmt: skip
    finite = result["multiplier"][np.isfinite(result["multiplier"])]
    valid = np.isfinite(gap)
    worst = np.unravel_index(np.nanargmax(np.where(valid, gap, -1.0)), gap.shape)
    large = valid & (gap > 1e-3)
    data = {
        "max_multiplier": float(finite.max()),
        "grid": [len(omegas), len(mus)],
        "max_gap_k5_steady": float(gap[worst]),
        "max_gap_at": {"omega": float(omegas[worst[1]]), "mu": float(mus[worst[0]])},
        "largest_mu_with_gap_above_1e-3": float(mus[np.any(large, axis=1)].max())
        if np.any(large) else None,
    }  # fmt: skip
    omegas_c = np.linspace(0.6, 2.4, 6 if ctx.quick else 10)
    mus_c = np.linspace(0.02, 0.8, 4 if ctx.quick else 8)
    counts = {}
    for name, case in (("coulomb", BASIC), ("stribeck", STRIBECK)):
        count = atlas.coexistence_map(case, omegas_c, mus_c, "mu", velocities=5, phases=2)
        counts[name] = {"max": int(count.max()), "points": int(np.count_nonzero(count))}
    data["coexisting"] = counts
    n = markup.number
    gap_max = data["max_gap_k5_steady"]
    text = markup.paragraph(
        "The Floquet multiplier is the derivative of the once-per-period velocity map at",
        "the steady state: 0 where the orbit sticks, positive where it only slips (small",
        f"$mu$), at most {n(data['max_multiplier'], 3)} here; every steady state is stable.",
        "At small $mu$ the motion after $k = 5$ periods is still a transient: the mean",
        "velocity differs from the steady one by up to",
        n(gap_max, 2) if gap_max >= 0.01 else markup.scientific(gap_max),
        f"(at $mu = {n(data['max_gap_at']['mu'], 2)}$, $Omega = {n(data['max_gap_at']['omega'], 2)}$).",
        "Counting the attracting steady states reached from rest and from a grid of initial",
        "velocities and phases gives at most",
        f"{counts['coulomb']['max']} (Coulomb, as the contraction of its period map",
        f"guarantees) and {counts['stribeck']['max']} (Stribeck, $delta = 2$) over",
        f"$Omega$ from 0.6 to 2.4 and $mu$ from 0.02 to 0.8 ({counts['stribeck']['points']} grid points",
        "below lift-off).",
    )
    return text + figure, data


def _atlas(ctx, atlas, kernels):
    data = {}
    # The two planes side by side, one legend: a boundary has one colour in both panels,
    # and the regime colours are one categorical scale.
    fig, axes = plt.subplots(1, 2, figsize=(7.4, 3.5), layout="constrained")
    codes = sorted(REGIME_CODES.items(), key=lambda item: item[1])
    palette = plt.get_cmap("Pastel1")
    colours = ListedColormap([palette(i) for i in range(len(codes))])
    patches = [Patch(color=palette(code), label=f"k = 5: {REGIME_NAMES.get(r.value, r.value)}")
               for r, code in codes]  # fmt: skip
    lines: dict[str, Any] = {}
    planes = (("omega,beta", "beta", "β"), ("omega,mu", "mu", "μ"))
    for ax, (plane, other, label) in zip(axes, planes, strict=True):
        key, function, physics, plane, options = _curves_job(plane, ctx.quick)
        curves = ctx.result(key, function, physics, plane, **options)
        others = np.linspace(*((0.05, 1.5) if other == "beta" else (0.02, 1.0)), 40)
        omegas = np.linspace(0.5, 2.5, 41)
        w, x = np.meshgrid(omegas, others)
        args = {"mu": np.full_like(w, BASIC.mu), "beta": np.full_like(w, BASIC.beta)}
        args[other] = x
        k5 = kernels.compute_points(args["mu"], args["beta"], w, kernels.KernelOptions())
        ax.pcolormesh(w, x, k5["regime"], shading="nearest", cmap=colours,
                      vmin=-0.5, vmax=len(codes) - 0.5)  # fmt: skip
        for curve in curves:
            if curve.omega:
                name = f"{modes_name(curve.modes_before)} → {modes_name(curve.modes_after)}"
                colour = f"C{list(lines).index(name) if name in lines else len(lines)}"
                (line,) = ax.plot(curve.omega, curve.other_values, linewidth=1.4, color=colour)
                lines.setdefault(name, line)
        paper = atlas.paper_limits(BASIC, other, others)
        for name, style in (("omega1", "--"), ("omega2", "-."), ("omega_max", ":")):
            ax.plot(paper[name], others, color="black", linewidth=0.8, linestyle=style)
        ax.set_xlim(0.5, 2.5)
        ax.set_xlabel("Ω")
        ax.set_ylabel(label)
        ax.set_title(
            f"({'ab'[len(data)]}) "
            + (f"μ = {BASIC.mu:g}" if other == "beta" else f"β = {BASIC.beta:g}")
        )
        data[plane] = {
            "curves": [c.as_dict() for c in curves],
            "paper_comparison": atlas.compare_with_paper(curves, BASIC),
        }
    fig.legend(list(lines.values()) + patches, list(lines) + [p.get_label() for p in patches],
               loc="outside lower center", ncol=4, fontsize=7, frameon=False)  # fmt: skip
    figures = [
        ctx.figure(
            fig, "steady-atlas",
            caption="Mode atlases, Coulomb friction: (a) over $(Omega, beta)$ at "
            f"$mu = {BASIC.mu:g}$, (b) over $(Omega, mu)$ at $beta = {BASIC.beta:g}$. Coloured lines: the "
            "steady state's mode boundaries continued in the second parameter, named by the "
            "mode sequences on either side as $Omega$ rises (S stick, F forward, B backward "
            "slip); black: the paper's $Omega_1$ (dashed), $Omega_2$ (dash-dot), "
            '$Omega_"max"$ (dotted); background: the regime after $k = 5$ periods from rest.',
        )
    ]  # fmt: skip
    planes = {"omega,beta": "$(Omega, beta)$", "omega,mu": "$(Omega, mu)$"}
    papers = {"omega1": "$Omega_1$", "omega2": "$Omega_2$", "omega_max": '$Omega_"max"$'}
    rows = [
        [planes[plane],
         markup.text(" → ".join(modes_name(m) for m in r["modes"].split("->"))),
         papers[r["paper"]],
         str(r["points"]), markup.scientific(r["max_gap"])]
        for plane, d in data.items() for r in d["paper_comparison"]
    ]  # fmt: skip
    worst = max((r["max_gap"] for d in data.values() for r in d["paper_comparison"]), default=0.0)
    no_stick = [c for c in data["omega,mu"]["curves"] if c["modes_after"] == "+-"
                or c["modes_before"] == "+-"]  # fmt: skip
    text = markup.paragraph(
        "Each boundary is continued as a curve in the plane (predictor along the curve,",
        "corrector by root finding on the grazing margin across it), not read off a grid.",
        "The start of motion, the start of backward slip out of a stick phase and lift-off",
        'fall on the paper\'s $Omega_1$, $Omega_2$ and $Omega_"max"$ to at most',
        f"{markup.scientific(worst)} in $Omega$ ({markup.xref('tab-steady-atlas', 'table below')}).",
        "The steady state has two",
        "boundaries the paper's limits do not give: the stick phase after the backward slip",
        "vanishes (+0-0 to +-0), then the last one (+-0 to +-)"
        + (
            f", below $mu approx {markup.number(max(max(c['mu']) for c in no_stick), 2)}$;"
            if no_stick
            else ";"
        ),
        "beyond it the box never sticks, its steady state is reached only slowly (multiplier",
        f"above 0, {markup.xref('fig-steady-stability-map', 'stability map')}), and the regime",
        "after $k = 5$ periods from rest (background) is still a transient.",
    )
    table = markup.table(
        ["plane", "boundary", "paper", "points", "max gap"], rows,
        caption="Largest distance in $Omega$ between the continued boundary curves and the "
        "paper's closed-form limits (the paper's Eqs. 11-12).",
        label="tab-steady-atlas",
    )  # fmt: skip
    return text + table + "".join(figures), data


# The section's computations run in a background worker of their own ("atlas" lane),
# started before the first section is built: the PDF's order puts this section after the
# maps, whose sweeps the build waits for, and the main process would otherwise compute
# it alone at the end. ``ctx.result`` computes a job here if it was never submitted.
ATLAS_LANE = "atlas"


def _branch_job(case: Parameters) -> tuple[Any, ...]:
    from capsule.continuation import continue_steady_state

    return f"atlas:branch mu={case.mu:g}", continue_steady_state, case, "omega", 0.5, 2.5


def _stability_job(quick: bool) -> tuple[Any, ...]:
    from capsule.atlas import stability_map

    omegas = np.linspace(0.5, 2.5, 21 if quick else 61)
    mus = np.linspace(0.02, 1.0, 12 if quick else 50)
    return "atlas:stability", stability_map, BASIC, omegas, mus, "mu"


def _curves_job(plane: str, quick: bool) -> tuple[Any, ...]:
    from capsule.atlas import boundary_curves

    options = {"samples": 16 if quick else 60, "seeds": 4 if quick else 8}
    return f"atlas:curves {plane}", boundary_curves, BASIC, plane, options


def prefetch(ctx: BuildContext) -> None:
    """Start the continuations, the stability map and the boundary curves in the
    background, in the order the section uses them."""
    for case in (BASIC, SMALL_MU):
        ctx.submit(*_branch_job(case), lane=ATLAS_LANE)
    ctx.submit(*_stability_job(ctx.quick), lane=ATLAS_LANE)
    for plane in ("omega,beta", "omega,mu"):
        key, function, physics, plane, options = _curves_job(plane, ctx.quick)
        ctx.submit(key, function, physics, plane, lane=ATLAS_LANE, **options)


def build(ctx: BuildContext) -> Section:
    import capsule.atlas as atlas
    import capsule.continuation as continuation
    import capsule.kernels as kernels
    from capsule.limits import characteristic_limits as limits

    out, numbers = [], {}
    body, numbers["diagram"] = _diagram(ctx, continuation, limits)
    out += ["== Bifurcation diagram\n", body]
    body, numbers["stability"] = _stability(ctx, atlas, kernels)
    out += ["== Stability map\n", body]
    body, numbers["atlas"] = _atlas(ctx, atlas, kernels)
    out += ["== Mode atlas\n", body]
    return Section(KEY, TITLE, "".join(out), numbers=numbers)
