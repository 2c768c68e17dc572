"""Section: energy-optimal gaits — the speed-energy Pareto front of a DC-motor drive.

The default drive (``capsule.motor.DCMotor`` on a 1 kg box with two 0.3 kg particles on
0.2 m arms, the paper's basic dataset ``mu = 0.4``, ``beta = 0.3``, mean rotor speed
1.7) is traced by ``ocp.pareto.pareto_front``: the least battery energy per distance at
each mean velocity, every point re-simulated exactly, beside constant-speed operation.
Three representative programs (the fastest traced, a middle one and the cheapest) are
shown with their energy split, against the speed-optimal gait.
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from reports import markup
from reports.sections import BuildContext, Section

KEY = "energy"
TITLE = "Energy-optimal gaits: the speed-energy Pareto front"

FULL = {"points": 20, "constant_points": 40}
QUICK_SETTINGS = {"points": 3, "constant_points": 8}
QUICK_SEQUENCE = "+0-+0"
"""The one mode sequence of the quick build's solves (the full build searches them all)."""


def compute(quick: bool) -> dict[str, Any]:
    """The front and its representative profiles as plain data (picklable)."""
    from capsule.design import RobotDesign
    from ocp.pareto import front_figure, pareto_front
    from ocp.problem import RotorProblem
    from ocp.solver import QUICK, SolverOptions

    design = RobotDesign()
    problem = RotorProblem(mu=design.mu, beta=design.beta, motor=design.motor_groups())
    settings = QUICK_SETTINGS if quick else FULL
    options = (
        SolverOptions(
            intervals=40,
            screen_intervals=20,
            mode_sequences=(QUICK_SEQUENCE,),
            grow=0,
            refine=1,
            workers=1,
            pumped_start=False,
        )
        if quick
        else QUICK
    )
    front = pareto_front(
        problem,
        points=settings["points"],
        options=options,
        constant_points=settings["constant_points"],
    )
    verified = [i for i, p in enumerate(front.points) if p.verified]
    picks = {}
    if verified:
        cheapest = min(verified, key=lambda i: front.points[i].cost_of_transport)
        picks = {
            "fastest": verified[0],
            "middle": verified[len(verified) // 2],
            "cheapest": cheapest,
        }
    profiles = {}
    fastest = front.speed_optimum
    sources = {"speed optimum": fastest, **{k: front.profiles[i] for k, i in picks.items()}}
    for name, result in sources.items():
        e = result.energy
        profiles[name] = {
            "tau": np.asarray(result.tau, float),
            "w": np.asarray(result.w, float),
            "T": float(result.T),
            "Vp": float(result.Vp),
            "modes": [m.value for m in result.modes],
            "energy": None if e is None else e.as_dict(),
        }
    return {
        "summary": front.summary(),
        "points": [p.__dict__ for p in front.points],
        "figure": front_figure(front),
        "profiles": profiles,
        "scales": {
            "velocity_m_s": design.velocity_scale_m_s,
            "energy_j": design.energy_scale_j,
        },
        "constant": {
            "mean_velocity": front.constant_mean_velocity.tolist(),
            "cost_of_transport": front.constant_cost_of_transport.tolist(),
            "admissible": front.constant_admissible.tolist(),
        },
    }


def prefetch(ctx: BuildContext) -> None:
    ctx.submit(KEY, compute, ctx.quick, lane="energy")


def _profile_figure(profiles: dict[str, Any]):
    fig, ax = plt.subplots(figsize=(3.6, 3.2), layout="constrained")
    for name, data in profiles.items():
        ax.plot(data["tau"] / data["T"], data["w"], label=f"{name} ($V_p$ = {data['Vp']:.3f})")
    ax.set_xlabel(r"$\tau / T$")
    ax.set_ylabel(r"rotor speed $w = \alpha'$")
    # Below the axes: inside, the legend would cover the curves.
    fig.legend(loc="outside lower center", ncol=2, fontsize=6.5, frameon=False)
    ax.grid(alpha=0.3)
    return fig


def build(ctx: BuildContext) -> Section:
    data = ctx.result(KEY, compute, ctx.quick)
    n = markup.number
    summary = data["summary"]
    profiles = data["profiles"]
    scales = data["scales"]
    out = []
    front = data["figure"]
    front.set_size_inches(3.6, 3.2)  # half the text width, beside the profiles
    figures_markup = ctx.figure_row(
        [(front, "energy-front"), (_profile_figure(profiles), "energy-profiles")],
        caption=(
            "(a) Cost of transport $E slash ((M + 2m) g d)$ (battery energy per distance over "
            "the total weight) against the mean velocity $V_p$ (units of $r omega_0$): "
            "energy-optimal rotor programs at the mean rotor speed 1.7 (each re-simulated "
            "exactly), constant-speed operation at every admissible speed, and the "
            "speed optimum. (b) Rotor speed over one period: the speed optimum and three "
            "points of the front. Default DC gear motor on the basic dataset "
            "($mu = 0.4$, $beta = 0.3$; 1 kg box, $r = 0.2$ m)."
        ),
    )
    rows = []
    for name, p in profiles.items():
        e = p["energy"]
        if e is None:
            continue
        rows.append(
            [
                markup.text(name),
                n(p["Vp"], 4),
                n(p["Vp"] * scales["velocity_m_s"], 3),
                n(e["cost_of_transport"], 3),
                n(e["electrical_energy_per_period"], 3),
                n(e["mechanical_work_per_period"], 3),
                n(e["copper_loss_per_period"], 3),
                n(e["gear_loss_per_period"], 3),
                n(e["braking_loss_per_period"], 3),
                markup.scientific(e["energy_balance_residual"]),
            ]
        )
    table = markup.table(
        [
            "gait",
            "$V_p$",
            "m/s",
            "CoT",
            '$E_"el"$',
            "$W$ = friction",
            "copper",
            "gear",
            "braking",
            "balance",
        ],
        rows,
        caption=(
            "Energy split per period (units of $(M + 2m) g r$) of the speed optimum and three "
            'points of the front: battery energy $E_"el"$, the drive\'s work $W$ (equal to the '
            "friction dissipation on the periodic orbit), copper, gear and braking losses "
            "(no regeneration); balance: relative residual of $W - D - Delta E$."
        ),
        label="tab-energy-split",
    )
    speed = profiles.get("speed optimum", {}).get("energy")
    cheapest = profiles.get("cheapest", {}).get("energy")
    verified = summary["verified_points"]
    text = markup.paragraph(
        f"Of the {summary['points']} points traced on the front",
        f"{'all are' if verified == summary['points'] else f'{verified} are'} verified by exact",
        f"re-simulation and {summary['pareto_points']} Pareto-optimal; along its upper branch",
        "the cost of transport"
        + (
            " rises monotonically with speed."
            if summary["monotone"]
            else " does *not* rise monotonically with speed."
        ),
        f"The speed optimum reaches $V_p = {n(summary['speed_optimum_mean_velocity'], 4)}$ at a cost of",
        f"transport {n(summary['speed_optimum_cost_of_transport'], 3)}; the cheapest gait",
        f"costs {n(summary['min_cost_of_transport'], 3)}, and the best admissible constant",
        f"speed {n(summary['constant_speed_best_cost_of_transport'], 3)}.",
    )
    if ctx.quick:
        text += markup.paragraph(
            "This quick build traces the front at",
            f"{QUICK_SETTINGS['points']} mean velocities on a coarse mesh and solves the",
            f"speed optimum for the one mode sequence {markup.text(QUICK_SEQUENCE)} (forward",
            "slip, stick, backward slip, forward slip, stick); the full build searches every",
            "mode sequence.",
        )
    if speed and cheapest and cheapest["cost_of_transport"] > 0:
        ratio = speed["cost_of_transport"] / cheapest["cost_of_transport"]

        def swing(name: str) -> float:
            w = profiles[name]["w"]
            return float(np.max(w) - np.min(w))

        def loss_share(e: dict[str, Any]) -> float:
            return 1.0 - e["mechanical_work_per_period"] / e["electrical_energy_per_period"]

        text += markup.paragraph(
            "Against the speed-optimal gait, the cheapest one gives up",
            f"{n(100 * (1 - profiles['cheapest']['Vp'] / profiles['speed optimum']['Vp']), 0)} %",
            f"of the speed and cuts the energy per distance by a factor {n(ratio, 2)}. Its",
            f"rotor-speed swing over the period is {n(swing('cheapest'), 2)} against",
            f"{n(swing('speed optimum'), 2)} for the speed optimum. The motor's losses",
            "(copper, gear, braking) take",
            f"{n(100 * loss_share(speed), 0)} % of the battery energy of the speed optimum and",
            f"{n(100 * loss_share(cheapest), 0)} % of the cheapest gait's; the rest is the",
            "friction work that moves the box.",
        )
    out.append(text)
    # The figure before the table: called after it, the float lands below the next
    # heading (the conclusions) on the table's page.
    out.append(figures_markup)
    out.append(table)
    numbers = {
        "summary": {k: v for k, v in summary.items() if k != "problem"},
        "points": data["points"],
        "profiles": {k: {"Vp": v["Vp"], "energy": v["energy"]} for k, v in profiles.items()},
    }
    if not math.isfinite(summary["speed_optimum_mean_velocity"]):
        raise RuntimeError("no speed optimum for the energy section")
    return Section(KEY, TITLE, "".join(out), numbers=numbers)
