"""Section: beyond the paper — exact against smoothed friction, steady state against the
k = 5 transient, and the Stribeck comparison, all from ``capsule.simulate``.

* eta convergence: the smoothed solver's Xp approaches the exact stick-slip Xp as eta
  grows; the gap is measured for eta = 1e2 .. 1e6 and its slope fitted (log-log);
* creep below Omega1: from rest the exact box never moves (Xp = 0 exactly), the
  smoothed box creeps because Eqs. (14)-(15) give no friction at V = 0;
* steady state: at small mu the box never sticks and k = 5 is still a transient; the
  periodic steady state (fixed point of the period map) is compared with it;
* Stribeck against Coulomb (paper, Sec. 4 and Fig. 13: "from about 50% for Omega = 1.3
  to about 20% for Omega ~ 1.94" for delta = 2);
* static friction above kinetic (law ``static``, mu_static >= mu): the start of motion
  moves to Omega1 of Eq. (11) with mu_static, checked on the exact solver's Xp over Omega.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from capsule.figures import number_label
from capsule.limits import characteristic_limits
from capsule.parameters import Parameters
from reports import markup
from reports.sections import BuildContext, Section

KEY = "beyond"
TITLE = "Beyond the paper: exact stick-slip, steady states, Stribeck, static friction"

ETAS = (1e2, 1e3, 1e4, 1e5, 1e6)
BASIC = Parameters()  # the paper's basic dataset (Eq. 8): Coulomb, mu 0.4, beta 0.3
STRIBECK_CASES = {
    delta: BASIC.replace(friction="stribeck", delta=float(delta)) if delta else BASIC
    for delta in (0, 1, 2, 3)
}
"""Coulomb (delta = 0) and the Stribeck decays of the paper's Fig. 13."""


def _eta_convergence(ctx: BuildContext, simulate: Any) -> tuple[str, dict[str, Any]]:
    n = markup.number
    limits = characteristic_limits(BASIC.mu, BASIC.beta)
    speeds = (1.3,) if ctx.quick else (1.0, 1.3, 1.7)
    etas = ETAS[:3] if ctx.quick else ETAS
    k = 5
    data: dict[str, Any] = {}
    rows = []
    fig, ax = plt.subplots(figsize=(5.2, 3.2))
    for omega in speeds:
        exact = simulate(BASIC.replace(omega=omega), solver="exact", k=k, record=False)
        gaps, values = [], []
        for eta in etas:
            smoothed = simulate(
                BASIC.replace(omega=omega, eta=eta), solver="smoothed", k=k, record=False
            )
            values.append(smoothed.Xp)
            gaps.append(abs(smoothed.Xp - exact.Xp))
        slope = float(np.polyfit(np.log10(etas), np.log10(gaps), 1)[0])
        data[f"{omega:.2f}"] = {
            "exact_Xp": exact.Xp,
            "exact_regime": exact.regime.value,
            "smoothed_Xp": dict(zip([f"{e:.0e}" for e in etas], values, strict=True)),
            "gap": dict(zip([f"{e:.0e}" for e in etas], gaps, strict=True)),
            "loglog_slope": slope,
            "gap_decreasing": bool(np.all(np.diff(gaps) < 0)),
        }
        ax.loglog(etas, gaps, marker="o", label=f"Ω = {omega:g} (slope {slope:.2f})")
        for eta, value, gap in zip(etas, values, gaps, strict=True):
            rows.append(
                [
                    n(omega, 2),
                    markup.scientific(eta, 0),
                    n(value, 6),
                    n(exact.Xp, 6),
                    markup.scientific(gap),
                ]
            )
    ax.set_xlabel("smoothing η")
    ax.set_ylabel("$|X_p^{smoothed} - X_p^{exact}|$")
    ax.grid(True, which="both", linewidth=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    figure = ctx.figure(
        fig,
        "eta-convergence",
        caption="Gap between the smoothed (the paper's Eq. 14) and the exact stick-slip displacement "
        "per period against $eta$: Coulomb, $mu = 0.4$, $beta = 0.3$, $k = 5$, from rest. "
        f"$Omega = 1.0 < Omega_1 = {n(limits['omega1'], 4)}$ is pure creep (exact "
        "$X_p = 0$).",
        width="75%",
    )
    slopes = ", ".join(f"{data[f'{o:.2f}']['loglog_slope']:.2f}" for o in speeds)
    monotone = all(v["gap_decreasing"] for v in data.values())
    trend = "shrinks steadily (at every step)" if monotone else "does *not* shrink at every step"
    text = markup.paragraph(
        "The smoothed laws (14)-(15) are the paper's method; the exact solver treats stick",
        "as a set-valued friction force (Filippov) and is their limit $eta -> infinity$. The",
        f"gap {trend} as $eta$ grows; fitted log-log slopes {slopes} for",
        f"$Omega = {', '.join(f'{o:g}' for o in speeds)}$ (a slope of $-1$ is a gap",
        "proportional to $1 \\/ eta$).",
    )
    table = markup.table(
        ["$Omega$", "$eta$", "$X_p$ smoothed", "$X_p$ exact", "gap"],
        rows,
        caption="Convergence of the smoothed solver to the exact one (Coulomb, "
        "$mu = 0.4$, $beta = 0.3$, $k = 5$).",
        label="tab-eta-convergence",
    )
    return text + table + figure, data


def _creep(ctx: BuildContext, simulate: Any) -> tuple[str, dict[str, Any]]:
    omega = 1.0
    periods = 6
    fig, ax = plt.subplots(figsize=(5.2, 3.0))
    data = {}
    for eta in (1e2, 1e3, 1e4):
        result = simulate(
            BASIC.replace(omega=omega, eta=eta),
            solver="smoothed",
            k=periods - 1,
            samples_per_period=200,
        )
        ax.plot(result.tau, result.X, label=f"smoothed, η = {number_label(eta)}")
        data[f"{eta:.0e}"] = {"Xp": result.Xp, "X_end": float(result.X[-1])}
    exact = simulate(
        BASIC.replace(omega=omega), solver="exact", k=periods - 1, samples_per_period=200
    )
    ax.plot(exact.tau, exact.X, color="black", linewidth=1.5, label="exact (sticks)")
    data["exact"] = {"Xp": exact.Xp, "X_end": float(exact.X[-1]), "regime": exact.regime.value}
    ax.set_xlabel("τ")
    ax.set_ylabel("X")
    ax.legend(loc="best")
    fig.tight_layout()
    figure = ctx.figure(
        fig,
        "creep-below-omega1",
        caption="Creep below $Omega_1$: $X(tau)$ from rest at $Omega = 1.0$, Coulomb, "
        "$mu = 0.4$, $beta = 0.3$, six periods. The exact box stays at rest "
        f"(regime {markup.text(exact.regime.value)}, $X_p = {markup.number(exact.Xp, 1)}$); "
        f"the smoothed box drifts by about ${markup.number(data['1e+04']['Xp'] * 1e4, 1)} \\/ eta$ "
        "per period.",
        width="75%",
    )
    n = markup.number
    drifts = ", ".join(n(data[f"{eta:.0e}"]["Xp"], 5) for eta in (1e2, 1e3, 1e4))
    text = markup.paragraph(
        f"At $Omega = {omega:g}$, below $Omega_1 = {n(characteristic_limits(BASIC.mu, BASIC.beta)['omega1'], 4)}$,",
        "the propelling force never exceeds the static-friction limit $mu N$, so the exact box",
        f"started from rest stays at rest: $X_p = {n(exact.Xp, 1)}$ (regime",
        f"{markup.text(exact.regime.value.replace('_', ' '))}). The smoothed laws give no friction at $V = 0$",
        f"and the smoothed box creeps: $X_p =$ {drifts} for $eta = 10^2, 10^3, 10^4$, smaller",
        "as $eta$ grows but never zero (@fig-creep-below-omega1). On the paper's maps this",
        "creep is a small positive $X_p$ where the box does not move at all.",
    )
    return text + figure, data


def _steady_state(ctx: BuildContext, simulate: Any) -> tuple[str, dict[str, Any]]:
    n = markup.number
    mus = (0.02, 0.05, 0.4) if ctx.quick else (0.02, 0.03, 0.05, 0.1, 0.2, 0.4)
    rows, data = [], {}
    for mu in mus:
        result = simulate(
            BASIC.replace(mu=mu), solver="exact", k=5, steady_state=True, record=False
        )
        steady_xp = result.steady_displacement_per_period
        data[f"{mu:g}"] = {
            "Xp_k5": result.Xp,
            "Xp_k4": result.previous_displacement_per_period,
            "steady_Xp": steady_xp,
            "steady": result.steady,
            "periods_to_steady": result.steady_periods,
            "stick_fraction": result.stick_fraction,
            "regime": result.regime.value,
        }
        gap = None if steady_xp is None else result.Xp - steady_xp
        rows.append(
            [
                n(mu, 2),
                n(result.Xp, 4),
                n(steady_xp, 4),
                markup.scientific(gap),
                n(result.stick_fraction, 3),
                "yes" if result.steady else "*no*",
            ]
        )
    fig, ax = plt.subplots(figsize=(5.2, 3.0))
    for mu in (0.02, 0.05, 0.1):
        result = simulate(
            BASIC.replace(mu=mu), solver="exact", k=29 if ctx.quick else 59, record=False
        )
        per_period = np.diff(result.boundary_X)
        ax.plot(np.arange(per_period.size), per_period, marker=".", label=f"μ = {mu:g}")
    ax.axvline(5, color="grey", linestyle=":", linewidth=1)
    ax.set_xlabel("period index k")
    ax.set_ylabel("X((k+1)τp) − X(kτp)")
    ax.legend(loc="best")
    fig.tight_layout()
    figure = ctx.figure(
        fig,
        "transient-small-mu",
        caption="Displacement of each period from rest, exact Coulomb solver, "
        "$beta = 0.3$, $Omega = 1.7$: at small $mu$ the box never sticks and the motion "
        "settles slowly; the dotted line is $k = 5$, the paper's measured period.",
        width="75%",
    )
    table = markup.table(
        [
            "$mu$",
            "$X_p$ at $k = 5$",
            "steady $X_p$",
            "$k = 5$ − steady",
            "stick fraction",
            "steady at $k = 5$",
        ],
        rows,
        caption="The $k = 5$ measure against the periodic steady state (fixed point of the "
        "period map), exact Coulomb, $beta = 0.3$, $Omega = 1.7$.",
        label="tab-steady",
    )
    text = markup.paragraph(
        "The paper measures the sixth period ($k = 5$) on its maps. Where the box sticks",
        "once per period the motion forgets its start and $k = 5$ is steady; at small",
        "$mu$ it never sticks, velocity carries over from period to period, and $k = 5$",
        "is still a transient:",
    )
    return text + table + figure, data


def _stribeck(ctx: BuildContext, simulate: Any) -> tuple[str, dict[str, Any]]:
    n = markup.number
    limits = characteristic_limits(BASIC.mu, BASIC.beta)
    speeds = (
        (1.3, limits["omega_max"])
        if ctx.quick
        else (1.3, limits["omega2"], 1.7, limits["omega_max"])
    )
    k = 2
    rows, data = [], {}
    for omega in speeds:
        reference: dict[str, float] = {}
        for delta, case in STRIBECK_CASES.items():
            params = case.replace(omega=omega)
            smoothed = simulate(params, solver="smoothed", k=k, record=False)
            exact = simulate(params, solver="exact", k=k, record=False)
            if delta == 0:
                reference = {"smoothed": smoothed.Xp, "exact": exact.Xp}
            gain_s = 100 * (smoothed.Xp / reference["smoothed"] - 1)
            gain_e = 100 * (exact.Xp / reference["exact"] - 1)
            data[f"omega={omega:.6f},delta={delta}"] = {
                "smoothed_Xp": smoothed.Xp,
                "exact_Xp": exact.Xp,
                "smoothed_gain_percent": gain_s,
                "exact_gain_percent": gain_e,
            }
            rows.append(
                [
                    n(omega, 4),
                    str(delta),
                    n(smoothed.Xp, 4),
                    n(gain_s, 1),
                    n(exact.Xp, 4),
                    n(gain_e, 1),
                ]
            )
    gain_13 = data[f"omega={1.3:.6f},delta=2"]["smoothed_gain_percent"]
    gain_max = data[f"omega={limits['omega_max']:.6f},delta=2"]["smoothed_gain_percent"]
    spread = max(abs(v["smoothed_gain_percent"] - v["exact_gain_percent"]) for v in data.values())
    text = markup.paragraph(
        "The paper (its Sec. 4) compares Stribeck friction with Coulomb friction on the",
        'speeds of its Table 1 and finds, for $delta = 2$, relative differences "from about 50%',
        'for $Omega = 1.3$ to about 20% for $Omega approx 1.94$". Recomputed with the',
        f"paper's method: {n(gain_13, 1)} % at $Omega = 1.3$ and {n(gain_max, 1)} % at",
        f'$Omega_"max"$; over the whole table the exact solver\'s gains differ from the smoothed ones by at most {n(spread, 1)}',
        "percentage points.",
    )
    table = markup.table(
        ["$Omega$", "$delta$", "$X_p$ smoothed", "vs Coulomb [%]", "$X_p$ exact", "vs Coulomb [%]"],
        rows,
        caption="Stribeck ($delta = 1, 2, 3$) against Coulomb ($delta = 0$) friction: "
        "$mu = 0.4$, $beta = 0.3$, $k = 2$ as in the paper's Table 1, smoothed with $eta = 10^4$ and "
        "exact.",
        label="tab-stribeck",
    )
    return text + table, data


REGIME_WORDS = {"forward_backward": "forward and backward slip", "forward": "forward slip only"}
MU_STATIC = (0.4, 0.5, 0.6)
"""Static coefficients against the kinetic mu = 0.4 (the first: static = kinetic, Coulomb)."""


def _static_friction(ctx: BuildContext, simulate: Any) -> tuple[str, dict[str, Any]]:
    """Static friction above kinetic (law ``static``): the exact solver over Omega."""
    n = markup.number
    omega_max = characteristic_limits(BASIC.mu, BASIC.beta)["omega_max"]
    step = 0.05 if ctx.quick else 0.01
    omegas = np.round(np.arange(0.9, omega_max, step), 6)
    samples = (1.3, 1.7)
    fig, ax = plt.subplots(figsize=(5.2, 3.0))
    data: dict[str, Any] = {"mu": BASIC.mu, "beta": BASIC.beta, "k": 5, "by_mu_static": {}}
    rows = []
    for index, mu_static in enumerate(MU_STATIC):
        law = {"friction": "static", "mu_static": mu_static}

        def run(omega: float, law: dict[str, Any] = law) -> Any:
            return simulate(
                BASIC.replace(omega=float(omega), **law), solver="exact", k=5, record=False
            )

        results = [run(omega) for omega in omegas]
        xp = np.array([r.Xp for r in results])
        limits = characteristic_limits(mu_static, BASIC.beta)
        moving = omegas[xp > 0]
        at = {f"{omega:.2f}": run(omega) for omega in samples}
        entry = {
            "omega1": limits["omega1"],
            "omega2": limits["omega2"],
            "first_moving_omega": float(moving[0]) if moving.size else None,
            "omega_step": step,
            "Xp": {key: r.Xp for key, r in at.items()},
            "regime": {key: r.regime.value for key, r in at.items()},
        }
        data["by_mu_static"][f"{mu_static:g}"] = entry
        colour = f"C{index}"
        label = rf"$\mu_s$ = {mu_static:g}" + (" (= μ, Coulomb)" if mu_static == BASIC.mu else "")
        ax.plot(omegas, xp, color=colour, label=label)
        ax.axvline(limits["omega1"], color=colour, linestyle=":", linewidth=0.8)
        omega2 = limits["omega2"]
        backward = omega2 is not None and omega2 < omega_max
        rows.append(
            [
                n(mu_static, 2),
                n(limits["omega1"], 4),
                n(omega2, 4) if backward else 'none below $Omega_"max"$',
                *(n(at[f"{omega:.2f}"].Xp, 4) for omega in samples),
                markup.text(REGIME_WORDS.get(at["1.70"].regime.value, at["1.70"].regime.value)),
            ]
        )
    ax.set_xlabel("Ω")
    ax.set_ylabel("$X_p$ (exact, $k = 5$)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    fig.tight_layout()
    figure = ctx.figure(
        fig,
        "static-friction",
        caption="Static friction above kinetic: $X_p$ against $Omega$ by the exact solver, "
        f"kinetic $mu = {BASIC.mu:g}$, static $mu_s = {', '.join(f'{m:g}' for m in MU_STATIC)}$, "
        f"$beta = {BASIC.beta:g}$, $k = 5$, from rest; dotted: $Omega_1$ of the paper's Eq. (11) "
        "with $mu_s$ in place of $mu$.",
        width="75%",
    )
    table = markup.table(
        ["$mu_s$", "$Omega_1(mu_s)$", "$Omega_2(mu_s)$", "$X_p$ at $Omega = 1.3$",
         "$X_p$ at $Omega = 1.7$", "regime at $Omega = 1.7$"],
        rows,
        caption=f"Static friction $mu_s >= mu = {BASIC.mu:g}$ (exact solver, $beta = {BASIC.beta:g}$, $k = 5$): "
        "the speeds at which the box starts to move and to slip backward out of a stick, "
        "from the paper's Eq. (11) with $mu_s$, and the displacement per period.",
        label="tab-static-friction",
    )  # fmt: skip
    base, top = (data["by_mu_static"][f"{m:g}"] for m in (MU_STATIC[0], MU_STATIC[-1]))
    agree = all(
        e["first_moving_omega"] is not None
        and 0 <= e["first_moving_omega"] - e["omega1"] <= e["omega_step"] + 1e-9
        for e in data["by_mu_static"].values()
    )
    data["onset_agrees_with_omega1"] = agree
    change = {key: 100 * (top["Xp"][key] / base["Xp"][key] - 1) for key in base["Xp"]}
    data["Xp_change_percent_at_top"] = change

    def regime(entry: dict[str, Any]) -> str:
        value = entry["regime"]["1.70"]
        return markup.text(REGIME_WORDS.get(value, value.replace("_", " ")))

    text = markup.paragraph(
        "The law `static` keeps the kinetic coefficient $mu$ for sliding and lets the box",
        "stick while $|F_X| <= mu_s N$ with a static coefficient $mu_s >= mu$. Leaving a",
        "stick is then decided by $mu_s$: motion starts at $Omega_1$ and backward slip out",
        "of a stick at $Omega_2$ of the paper's Eq. (11) with $mu_s$ in place of $mu$. The",
        "exact solver's first moving speed on the grid "
        + ("agrees with $Omega_1(mu_s)$ for every $mu_s$" if agree else "does *not* agree with $Omega_1(mu_s)$")
        + f" (to the grid step {n(step, 2)}; @tab-static-friction).",
        f"At $Omega = 1.3$ the box leaves the stick later in the revolution: $mu_s = {MU_STATIC[-1]:g}$",
        f"changes $X_p$ by {n(change['1.30'], 1, signed=True)}~%. At $Omega = 1.7$",
        (
            "the higher limit holds the box where it slipped back with $mu_s = mu$ "
            f"({regime(base)} becomes {regime(top)})"
            if base["regime"]["1.70"] != top["regime"]["1.70"]
            else f"the regime stays {regime(top)}"
        ),
        f"and $X_p$ changes by {n(change['1.70'], 1, signed=True)}~%.",
    )  # fmt: skip
    return text + table + figure, data


def build(ctx: BuildContext) -> Section:
    from capsule.simulation import simulate

    out, numbers = [], {}
    parts = (
        ("Exact against smoothed friction", "eta_convergence", _eta_convergence),
        ("Creep below $Omega_1$", "creep", _creep),
        ("Steady state against the $k = 5$ transient", "steady_state", _steady_state),
        ("Stribeck against Coulomb friction", "stribeck", _stribeck),
        ("Static friction above kinetic", "static_friction", _static_friction),
    )
    for heading, key, part in parts:
        out.append(f"== {heading}\n")
        body, data = part(ctx, functools.partial(ctx.measure, simulate))
        out.append(body)
        numbers[key] = data
    numbers["settings"] = {"etas": list(ETAS), "k_eta_convergence": 5, "k_stribeck": 2}
    finite = all(math.isfinite(v["exact_Xp"]) for v in numbers["eta_convergence"].values())
    if not finite:
        raise RuntimeError("the exact solver returned a non-finite Xp on the basic dataset")
    return Section(KEY, TITLE, "".join(out), numbers=numbers)
