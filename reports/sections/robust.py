"""Section: gaits for an uncertain floor — one rotor program for a range of mu.

The basic dataset's bounds (``w_max = 3``, ``u_max = 10``, mean rotor speed 1.7) with
the friction coefficient known only to lie in ``[0.3, 0.5]``: ``ocp.robust.solve_robust``
maximises the worst case of Xp over scenarios it picks, and everything shown is
re-simulated from rest (exact stick-slip) on 21 evenly spaced values of mu: the robust
program, the nominal optimum at the midpoint ``mu = 0.4``, the constant speed, and
each value's own optimum (for the regret). The solves use the robust default's coarse
mesh (24 intervals, sequence ``+0-``) in both builds; the quick build skips the 21
own optima (their continuation is most of the cost), so it shows no regret, and
stops adding scenarios at 0.5 % (``QUICK_TOLERANCE``). The solve runs in the build's
background worker (its result kept by ``reports.cache`` for a later build of the same code).
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from reports import markup
from reports.sections import BuildContext, Section

KEY = "robust"
TITLE = "Gaits for an uncertain floor"
MU_RANGE = (0.3, 0.5)
QUICK_TOLERANCE = 5e-3
"""The quick build's scenario tolerance (the worst case over the check grid within 0.5 %
of the scenarios'; the full build uses the solver's default, 0.1 %)."""


def compute(quick: bool) -> dict[str, Any]:
    """The robust solve and its comparisons as plain data (picklable; worker side)."""
    import numba

    from ocp.problem import RotorProblem
    from ocp.robust import RobustSettings, solve_robust

    numba.set_num_threads(1)
    problem = RotorProblem(mu=MU_RANGE)
    # The quick build skips each point's own optimum (21 more solves: the regret) and
    # stops adding scenarios at a looser tolerance (fewer, smaller scenario NLPs).
    settings = (
        RobustSettings(own_optima=False, tolerance=QUICK_TOLERANCE) if quick else RobustSettings()
    )
    result = solve_robust(problem, "worst", settings=settings)
    summary = result.summary()
    return {
        "summary": {k: v for k, v in summary.items() if k not in ("stages", "candidates")},
        "mesh": settings.mesh,
        "tolerance": settings.tolerance,
        "modes": settings.modes,
        "robust_profile": _profile(result.optimum),
        "nominal_profile": _profile(result.nominal),
        "nominal_sensitivity": float(result.nominal.dXp_dmu),
    }


def _profile(result) -> dict[str, Any]:
    return {
        "tau": np.asarray(result.tau, float).tolist(),
        "w": np.asarray(result.w, float).tolist(),
        "T": float(result.T),
    }


def prefetch(ctx: BuildContext) -> None:
    ctx.submit(KEY, compute, ctx.quick, lane="energy")  # after the front, same kernels


def _curves_figure(summary: dict[str, Any]):
    mu = summary["check_mu"]
    fig, ax = plt.subplots(figsize=(3.6, 3.0), layout="constrained")
    if "own_optimum_Xp" in summary:
        ax.plot(mu, summary["own_optimum_Xp"], ":", color="0.35", label="own optimum")
    ax.plot(mu, summary["check_Xp"], "-o", ms=2.5, label="robust (worst case)")
    ax.plot(mu, summary["nominal_Xp"], "--", label=r"nominal ($\mu = 0.4$)")
    ax.plot(mu, summary["constant_speed_Xp"], "-.", label="constant speed")
    # The scenarios the solver chose are points of the check grid: marked on the curve.
    chosen = [i for i, m in enumerate(mu) if any(np.isclose(m, v) for v in summary["scenario_mu"])]
    ax.plot(
        [mu[i] for i in chosen],
        [summary["check_Xp"][i] for i in chosen],
        "k^",
        ms=5,
        label="scenarios",
    )
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel(r"friction coefficient $\mu$")
    ax.set_ylabel(r"$X_p$ (units of $r$)")
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", ncol=3, fontsize=6.5, frameon=False)
    return fig


def _profiles_figure(robust: dict[str, Any], nominal: dict[str, Any]):
    fig, ax = plt.subplots(figsize=(3.6, 3.0), layout="constrained")
    for name, p, style in (("robust", robust, "-"), ("nominal", nominal, "--")):
        ax.plot(np.asarray(p["tau"]) / p["T"], p["w"], style, label=name)
    ax.set_xlabel(r"$\tau / T$")
    ax.set_ylabel(r"rotor speed $w = \alpha'$")
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", ncol=2, fontsize=6.5, frameon=False)
    return fig


def build(ctx: BuildContext) -> Section:
    data = ctx.result(KEY, compute, ctx.quick)
    s = data["summary"]
    n = markup.number
    if not s["success"] or s["worst_case_Xp"] is None:
        raise RuntimeError(f"robust solve failed: {s['message']}")
    lo, hi = MU_RANGE
    mu = np.asarray(s["check_mu"])
    middle = len(mu) // 2
    robust_mid, nominal_mid = s["check_Xp"][middle], s["nominal_Xp"][middle]
    worst = {
        "robust": s["worst_case_Xp"],
        "nominal": s["nominal_worst_case_Xp"],
        "constant": s["constant_speed_worst_case_Xp"],
    }
    figure = ctx.figure_row(
        [
            (_curves_figure(s), "robust-curves"),
            (_profiles_figure(data["robust_profile"], data["nominal_profile"]), "robust-profiles"),
        ],
        caption=(
            f"(a) Displacement per period $X_p$ (units of $r$) against the friction "
            f"coefficient $mu$ in $[{n(lo, 1)}, {n(hi, 1)}]$, each point re-simulated "
            "from rest with the exact stick-slip model: the robust program (maximising the "
            "worst case), the nominal optimum for $mu = 0.4$, constant speed "
            "$Omega = 1.7$"
            + (", and each value's own optimum (dotted)" if "own_optimum_Xp" in s else "")
            + "; triangles: the scenarios the solver chose. The robust curve is flatter: it "
            "gives up some $X_p$ at the nominal floor to lift its lowest point. (b) Rotor speed $w = alpha'$ over one period $T$ of the "
            "robust and the nominal program. Basic dataset $beta = 0.3$, "
            '$0 <= w <= w_"max" = 3$, $abs(u) <= u_"max" = 10$, '
            f"{data['mesh']} collocation intervals, sequence {markup.text(data['modes'])}."
        ),
    )
    rows = [
        [name, n(worst[key], 4), n(xp_mid, 4)]
        for name, key, xp_mid in (
            ("robust program", "robust", robust_mid),
            ("nominal optimum ($mu = 0.4$)", "nominal", nominal_mid),
            ("constant speed $Omega = 1.7$", "constant", s["constant_speed_Xp"][middle]),
        )
    ]
    table = markup.table(
        ["program", "worst case of $X_p$", "$X_p$ at $mu = 0.4$"],
        rows,
        caption=(
            f"Worst case of $X_p$ (units of $r$) over {len(mu)} evenly spaced values of "
            f"$mu in [{n(lo, 1)}, {n(hi, 1)}]$ and the value at the nominal $mu = 0.4$, "
            "all re-simulated from rest. The robust program's worst case is the highest; "
            "the nominal optimum is best only near its own floor."
        ),
        label="tab-robust",
    )
    price = nominal_mid - robust_mid
    gain = worst["robust"] - worst["nominal"]
    text = markup.paragraph(
        "A floor's friction coefficient is rarely known to better than a range. Here",
        f"$mu$ lies anywhere in $[{n(lo, 1)}, {n(hi, 1)}]$; one rotor program must serve",
        "all of it. The robust problem shares the program between scenarios (values of",
        "$mu$ chosen by the solver: the ends, then interior values where the worst case",
        "is found), each with its own periodic box motion, and maximises the smallest",
        f"$X_p$. Scenarios used: $mu = $ {', '.join(n(v, 3) for v in s['scenario_mu'])}.",
        f"Over the range the robust program keeps $X_p >= {n(worst['robust'], 4)}$ (at",
        f"$mu = {n(s['worst_case_mu'], 3)}$), against {n(worst['nominal'], 4)} for the",
        f"nominal optimum and {n(worst['constant'], 4)} at constant speed",
        f"({markup.xref('fig-robust-curves', 'the figure below')},",
        f"{markup.xref('tab-robust', 'the table below')}): a worst-case",
        f"gain of {n(100 * gain / worst['nominal'], 1)} % over the nominal program. The",
        f"price of robustness at the nominal floor is {n(price, 4)}",
        f"({n(100 * price / nominal_mid, 2)} % of the nominal optimum's $X_p$).",
        "The nominal optimum's sensitivity",
        f"$d X_p \\/ d mu = {n(data['nominal_sensitivity'], 3)}$ (envelope theorem, from",
        "the NLP's multipliers) says how fast the nominal value moves with the floor.",
    )
    if "max_regret" in s:
        text += markup.paragraph(
            "Against each value's own optimum (the best program had $mu$ been known) the",
            f"robust program's regret is at most {n(s['max_regret'], 4)} over the range.",
        )
    else:
        text += markup.paragraph(
            "This quick build stops adding scenarios once the worst case over the check",
            f"points is within {n(100 * data['tolerance'], 1)} % of the scenarios' (the full",
            "build: 0.1 %), and it does not solve each value's own optimum, so it shows",
            "no regret; the full build does.",
        )
    numbers = {
        "summary": {k: v for k, v in s.items() if k != "problem"},
        "price_of_robustness": price,
        "worst_case": worst,
    }
    if not math.isfinite(worst["robust"]):
        raise RuntimeError("no verified worst case for the robust section")
    return Section(KEY, TITLE, text + figure + table, numbers=numbers)
