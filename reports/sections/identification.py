"""Section: friction from motion — the stick-slip model fitted back to a noisy record.

A synthetic run with static friction above kinetic (``mu = 0.35``, ``mu_static = 0.5``,
``beta = 0.3``, ``Omega = 1.5``, from rest) is sampled with Gaussian noise on ``X`` and
handed to ``capsule.identification`` with ``friction="auto"``: Coulomb, Stribeck and static
friction are each fitted (exact stick-slip model, least squares on ``X``, the initial
velocity and offset estimated too) and compared by BIC; the chosen law's parameters
come with 95 % profile-likelihood intervals, drawn as curves beside the Wald intervals of
the Fisher information. The closed-form energy cross-check (``W / X = mu / (1 + mu)``
of a forward-only Coulomb gait) is run on a second record. ``--quick`` uses a shorter
record; both cost a few seconds.
"""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from reports import markup
from reports.sections import BuildContext, Section

KEY = "identification"
TITLE = "Friction from motion"
TRUTH = {"mu": 0.35, "mu_static": 0.5}
OMEGA, BETA, NOISE, SEED = 1.5, 0.3, 1e-3, 1
FULL = {"periods": 4, "samples": 80}
QUICK = {"periods": 3, "samples": 40}
ENERGY_CASE = {"mu": 0.4, "omega": 1.3, "periods": 4, "samples": 100}


def compute(quick: bool) -> dict[str, Any]:
    """The fits as plain data (picklable)."""
    from capsule import Parameters, simulate
    from capsule.identification import identify, synthetic_record

    settings = QUICK if quick else FULL
    params = Parameters(omega=OMEGA, beta=BETA, friction="static", **TRUTH)
    run = simulate(params, k=settings["periods"] - 1)
    tau, x, alpha = synthetic_record(run, settings["samples"], NOISE, SEED)
    fit = identify({"tau": tau, "X": x, "alpha": alpha}, beta=BETA, friction="auto")
    energy_run = simulate(
        Parameters(mu=ENERGY_CASE["mu"], omega=ENERGY_CASE["omega"], beta=BETA),
        k=ENERGY_CASE["periods"] - 1,
    )
    e_tau, e_x, e_alpha = synthetic_record(energy_run, ENERGY_CASE["samples"])
    energy_fit = identify({"tau": e_tau, "X": e_x, "alpha": e_alpha}, beta=BETA, intervals="wald")
    return {
        "settings": settings,
        "summary": {k: v for k, v in fit.summary().items() if k != "provenance"},
        "tau": fit.tau,
        "X": fit.X,
        "X_fit": fit.X_fit,
        "profiles": fit.profiles,
        "energy": {
            "mu_fit": energy_fit.estimates["mu"],
            **energy_fit.closed_form,
        },
    }


def _figures(data: dict[str, Any]):
    fit_fig, ax = plt.subplots(figsize=(3.6, 3.0))
    ax.plot(data["tau"], data["X"], ".", ms=2.5, color="0.45", label="record (noisy)")
    ax.plot(data["tau"], data["X_fit"], "-", lw=1.0, color="C0", label="fitted model")
    ax.set_xlabel(r"$\tau$")
    ax.set_ylabel("$X$")
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
    fit_fig.tight_layout()
    profiles = data["profiles"]
    prof_fig, axes = plt.subplots(1, max(len(profiles), 1), figsize=(3.6, 3.0), sharey=True)
    axes = np.atleast_1d(axes)
    summary = data["summary"]
    for axis, (name, curve) in zip(axes, profiles.items(), strict=False):
        axis.plot(curve["value"], curve["statistic"], "o-", ms=2.5, lw=1.0, color="C0")
        axis.axhline(curve["threshold"], color="C3", lw=0.8, ls="--")
        low, high = summary.get(f"{name}_ci") or (None, None)
        for edge in (low, high):
            if edge is not None:
                axis.axvline(edge, color="C3", lw=0.6, ls=":")
        if name in TRUTH:
            axis.axvline(TRUTH[name], color="0.2", lw=0.8)
        axis.set_xlabel({"mu": r"$\mu$", "mu_static": r"$\mu_s$", "delta": r"$\delta$"}[name])
        axis.tick_params(axis="x", labelrotation=30)
        axis.grid(alpha=0.3)
    axes[0].set_ylabel(r"$(RSS - RSS_{min}) / s^2$")
    prof_fig.tight_layout()
    return fit_fig, prof_fig


LAW_NAMES = {
    "coulomb": "Coulomb friction",
    "stribeck": "Stribeck friction",
    "static": "static friction above kinetic",
}
"""The friction laws as the text names them (``derivation.friction``'s registry keys)."""


def _law(name: str) -> str:
    return markup.text(LAW_NAMES.get(name, name))


def build(ctx: BuildContext) -> Section:
    data = ctx.result(KEY, compute, ctx.quick)
    n = markup.number
    summary = data["summary"]
    settings = data["settings"]
    selection = summary["model_selection"]
    fit_fig, prof_fig = _figures(data)
    figures = ctx.figure_row(
        [(fit_fig, "identification-fit"), (prof_fig, "identification-profiles")],
        caption=(
            f"(a) A synthetic record ({settings['periods']} periods, {settings['samples']} "
            f"samples per period, noise $sigma = {NOISE:g}$ on $X$) of static friction "
            f"$mu = {TRUTH['mu']}$, $mu_s = {TRUTH['mu_static']}$ ($beta = {BETA}$, "
            f"$Omega = {OMEGA}$, from rest) and the exact stick-slip model fitted to it. "
            "(b) Profile likelihood of the chosen law's parameters: the statistic "
            '$("RSS"(theta_i = c) - "RSS"_min) / s^2$ with the other parameters '
            "re-fitted; dashed: the 95 % threshold $t^2$; dotted: the interval; solid: "
            "the truth."
        ),
    )
    rows = []
    for law, score in selection["scores"].items():
        rows.append(
            [
                _law(law),
                str(score["parameters"]),
                markup.scientific(score["rss"], 3),
                n(score["aic"], 1),
                n(score["bic"], 1),
                n(score["bic"] - selection["scores"][selection["chosen"]]["bic"], 1),
            ]
        )
    law_table = markup.table(
        ["law", "k", "RSS", "AIC", "BIC", "$Delta$BIC"],
        rows,
        caption=(
            "The three laws fitted to the record of (a): $k$ free parameters (the law's, the "
            "initial velocity and offset, the noise level), residual sum of squares, AIC and "
            "BIC; the law of least BIC is kept."
        ),
        label="tab-identification-laws",
    )
    estimate_rows = []
    for name in ("mu", "delta", "mu_static"):
        value = summary[name]
        if value is None:
            continue
        low, high = summary[f"{name}_ci"]
        w_low, w_high = summary["wald_ci"][name]
        estimate_rows.append(
            [
                markup.symbols(name) if name != "mu_static" else "$mu_s$",
                n(TRUTH.get(name), 4) if name in TRUTH else "--",
                n(value, 5),
                f"[{n(low, 5)}, {n(high, 5)}]",
                f"[{n(w_low, 5)}, {n(w_high, 5)}]",
            ]
        )
    estimate_table = markup.table(
        ["parameter", "truth", "estimate", "95 % profile", "95 % Wald"],
        estimate_rows,
        caption=(
            f"Estimates of the chosen law ({_law(summary['law'])}) with 95 % intervals "
            "from the profile likelihood and from the Fisher information (Wald)."
        ),
        label="tab-identification-estimates",
    )
    energy = data["energy"]
    text = markup.paragraph(
        "The way back from motion to friction: `capsule identify` fits the exact stick-slip",
        "model to a position record by least squares on $X$, with the initial velocity and an",
        "offset of $X$ unknown, and gives the friction parameters with 95 % intervals.",
        "Of the three laws the Bayesian information criterion (BIC: the misfit plus a",
        "penalty per free parameter) keeps, on the record of the figure,",
        f"{_law(selection['chosen'])} (over {_law(selection['runner_up'])} by $Delta$BIC =",
        f"{n(selection['delta_bic'], 1)}); the residual rms is",
        f"{markup.scientific(summary['residual_rms'], 2)} against the noise",
        f"{markup.scientific(NOISE, 0)}.",
    )
    if energy.get("applies"):
        text += markup.paragraph(
            "Closed-form cross-check: on a forward-only Coulomb gait the work of the",
            "propelling force per distance is $W slash X = mu slash (1 + mu)$. From a noiseless",
            f"record ($mu = {ENERGY_CASE['mu']}$, $Omega = {ENERGY_CASE['omega']}$,",
            f"{ENERGY_CASE['samples']} samples per period) the work gives",
            f"$mu = {n(energy['mu_energy'], 6)}$, the fit $mu = {n(energy['mu_fit'], 6)}$.",
        )
    if ctx.quick:
        text += markup.paragraph(
            "This quick build uses a shorter record; the coverage of the intervals over",
            "replicas is measured by `benchmarks/bench_identify.py`.",
        )
    numbers = {
        "settings": settings,
        "truth": TRUTH,
        "law": summary["law"],
        "estimates": {k: summary[k] for k in ("mu", "delta", "mu_static", "v0", "x0")},
        "intervals": {k: summary[f"{k}_ci"] for k in ("mu", "delta", "mu_static")},
        "model_selection": selection,
        "residual_rms": summary["residual_rms"],
        "energy_cross_check": energy,
    }
    return Section(KEY, TITLE, text + figures + law_table + estimate_table, numbers=numbers)
