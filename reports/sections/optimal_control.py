"""Section: the optimal rotor-speed profile (beyond the paper), from ``ocp``.

The rotor speed ``w = alpha'`` may vary over the period; its mean stays the basic
dataset's ``Omega = 1.7`` (period ``T = 2 pi / 1.7``, one revolution per period).
``ocp.solve`` maximises Xp under ``N >= 0``, ``0 <= w <= w_max``, ``|u| <= u_max``
(``u = w'``) and re-simulates the optimum with the exact stick-slip simulator
(verification). Shown for Coulomb and Stribeck (delta = 2) friction: the optimum, its
verification, the gain over constant speed, and the profiles against constant speed.

The solves run in the background worker (``prefetch``); wall times are
machine-dependent and go to the JSON only (IPOPT iteration counts are in the PDF).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from capsule.parameters import BASIC_DATASET, Parameters
from reports import markup
from reports.sections import BuildContext, Section

KEY = "optimal_control"
TITLE = "Optimal rotor-speed profiles"

CASES = {
    "coulomb": BASIC_DATASET,
    "stribeck2": BASIC_DATASET.replace(friction="stribeck", delta=2.0),
}
"""The physics of each case (the basic dataset); the bounds are ``RotorProblem``'s defaults."""
MAX_ITER = 400
QUICK_SEQUENCES = {"coulomb": "+-0-0", "stribeck2": "+0-0-"}
"""The one mode sequence the quick build solves per case (the full build searches every
sequence of up to five phases, also from pumped rotor programs). These are the optima of
that search on the quick build's meshes (``ocp.solver.QUICK``, with or without the
pumped starts): solved alone, each gives the same optimum, X_p and verification to the
last digit as the search, which costs several times as much."""
CASE_NAMES = {"coulomb": "Coulomb", "stribeck2": "Stribeck, δ = 2"}


CASE_MARKUP = {"coulomb": "Coulomb", "stribeck2": "Stribeck, #box[$delta = 2$]"}
"""``CASE_NAMES`` as Typst markup: ``delta = 2`` typeset, in a box so that a narrow table
column does not break it at the equals sign."""


def case_markup(key: str) -> str:
    return CASE_MARKUP[key]


def _array(values: Any) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=float).ravel()]


def solve_case(
    physics: Parameters, quick: bool, verify: bool = True, sequence: str | None = None
) -> dict[str, Any]:
    """Solve one case's problem and return plain data (picklable; worker side).

    ``sequence``: solve that mode sequence only (the quick build; ``QUICK_SEQUENCES``)
    instead of searching every one.
    """
    import numba

    from ocp.problem import RotorProblem
    from ocp.solver import QUICK, SolverOptions, constant_speed_reference, solve

    numba.set_num_threads(1)
    problem = RotorProblem.from_parameters(physics)
    # An iteration cap (deterministic, unlike a wall-time limit) keeps one stuck mode
    # sequence from holding the build: the search keeps the best converged candidate.
    options = SolverOptions(max_iter=MAX_ITER)
    if quick:  # coarser meshes (``ocp.solver.QUICK``), started from constant speed only
        options = dataclasses.replace(
            QUICK, max_iter=min(QUICK.max_iter, MAX_ITER), pumped_start=False
        )
    if sequence is not None:
        options = dataclasses.replace(options, mode_sequences=(sequence,))
    options = dataclasses.replace(options, verify=options.verify and verify)
    result = solve(problem, options)
    summary = result.summary()
    reference, xp_constant, feasible = constant_speed_reference(problem)
    from ocp.baselines import best_constant_speed

    # Could the box simply run faster at constant speed? The best admissible constant
    # speed (any period, w <= w_max, Omega <= Omegamax) compares by mean velocity Vp.
    # A scan of exact steady states, costly with Stribeck friction: full builds only.
    best_speed, best_vp = (
        (math.nan, math.nan) if quick else best_constant_speed(problem, samples=24)
    )
    from derivation.model import numpy_functions

    fx_ref, n_ref = numpy_functions()["forces"](
        np.asarray(reference.alpha), np.asarray(reference.w), 0.0, problem.beta
    )
    return {
        "summary": summary,
        "best_constant_speed": {"speed": best_speed, "Vp": best_vp},
        "options": {
            "formulation": str(options.formulation),
            "degree": options.degree,
            "max_iter": options.max_iter,
            "intervals": options.intervals,
            "tol": options.tol,
            "verify_periods": options.verify_periods,
            "verify": options.verify,
            "max_phases": options.max_phases,
            "sequences": len(options.sequences),
            "pumped_start": options.pumped_start,
            # None: every sequence of up to max_phases phases is searched.
            "mode_sequences": list(options.mode_sequences) if options.mode_sequences else "all",
            "searched_sequences": len(dataclasses.replace(options, mode_sequences=None).sequences),
        },
        "profiles": {
            name: _array(getattr(result, name))
            for name in ("tau", "X", "V", "alpha", "w", "u", "FX", "N")
        },
        "knots": _array(result.knots),
        "u_intervals": _array(result.u_intervals),
        "reference": {
            "tau": _array(reference.tau),
            "X": _array(reference.X),
            "V": _array(reference.V),
            "w": _array(reference.w),
            "FX": _array(np.broadcast_to(fx_ref, np.shape(reference.tau))),
            "N": _array(np.broadcast_to(n_ref, np.shape(reference.tau))),
            "Xp": xp_constant,
            "feasible": feasible,
        },
    }


def _verify(ctx: BuildContext, key: str) -> bool:
    """Every case is verified (the compiled re-simulation takes well under a second)."""
    return True


def _sequence(ctx: BuildContext, key: str) -> str | None:
    return QUICK_SEQUENCES[key] if ctx.quick else None


def prefetch(ctx: BuildContext) -> None:
    # At normal priority: with the kernels cached the solves are among the longest chains
    # of the build, so holding them back only leaves a core idle at its end. Each case has
    # its own worker (one after the other they would finish last, alone on one core).
    for key, physics in CASES.items():
        ctx.submit(
            f"ocp:{key}",
            solve_case,
            physics,
            ctx.quick,
            _verify(ctx, key),
            _sequence(ctx, key),
            lane=f"ocp:{key}",
        )


def _profile_figure(data: dict[str, dict[str, Any]]) -> Any:
    fig, axes = plt.subplots(3, 2, figsize=(9.0, 7.2), sharex=True, layout="constrained")
    panels = (
        ("w", "rotor speed w = α′"),
        ("u", "rotor acceleration u = α″"),
        ("FX", "propelling force F̂X"),
        ("N", "normal reaction N̂"),
        ("V", "velocity V"),
        ("X", "displacement X"),
    )
    colors = {"coulomb": "tab:blue", "stribeck2": "tab:orange"}
    for ax, (name, label) in zip(axes.ravel(), panels, strict=True):
        for key, case in data.items():
            p = case["profiles"]
            if name == "u" and case["knots"]:
                ax.stairs(
                    case["u_intervals"],
                    case["knots"],
                    color=colors[key],
                    label=f"optimal, {CASE_NAMES[key]}",
                )
            elif p[name]:
                ax.plot(p["tau"], p[name], color=colors[key], label=f"optimal, {CASE_NAMES[key]}")
        references = [case["reference"] for case in data.values()]
        if name == "u" or not all(ref.get(name) for ref in references):
            ax.axhline(0.0, color="0.5", linestyle=":", linewidth=1.0)
        elif _same_reference(references, name):
            # The constant-speed w, F_X and N do not depend on the friction law: one curve.
            ax.plot(
                references[0]["tau"], references[0][name], color="0.35", linestyle=":",
                linewidth=1.2, label="constant speed, both laws",
            )  # fmt: skip
        else:
            for key, ref in zip(data, references, strict=True):
                ax.plot(
                    ref["tau"], ref[name], color=colors[key], linestyle=":", linewidth=1.0,
                    label=f"constant speed, {CASE_NAMES[key]}",
                )  # fmt: skip
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[1, 1].axhline(0.0, color="k", linewidth=0.5)
    _mark_phases(axes, next(iter(data.values())))
    for ax in axes[-1]:
        ax.set_xlabel("τ")
    handles = {}
    for ax in axes.ravel():  # each label once; the per-law references are on V's and X's axes
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label.startswith(("optimal", "constant speed")):  # N = 0: the phase legend's
                handles.setdefault(label, handle)
    axes[0, 0].legend(handles.values(), handles.keys(), loc="lower left", fontsize=7)
    _phase_legend(axes[2, 1], next(iter(data.values())))
    return fig


def _same_reference(references: list[dict[str, Any]], name: str) -> bool:
    """Whether every case's constant-speed curve ``name`` is the same function of time,
    each read (linearly interpolated) on the first case's time points: equal to 1e-3 of
    its range, far below what the plot resolves and far above the interpolation error."""
    tau = np.asarray(references[0]["tau"], dtype=float)
    first = np.asarray(references[0][name], dtype=float)
    scale = max(float(np.ptp(first)), 1.0)
    for ref in references[1:]:
        other_tau = np.asarray(ref["tau"], dtype=float)
        if other_tau.size < 2 or other_tau[0] > tau[0] + 1e-9 or other_tau[-1] < tau[-1] - 1e-9:
            return False
        other = np.interp(tau, other_tau, np.asarray(ref[name], dtype=float))
        if np.max(np.abs(other - first)) > 1e-3 * scale:
            return False
    return True


def _phase_legend(ax: Any, case: dict[str, Any]) -> None:
    """Name the shaded phases (and the hatched N = 0 arcs) of the marked case."""
    from matplotlib.patches import Patch

    from ocp.plots import PHASE_COLOURS

    names = {"forward": "forward slip", "stick": "stick", "backward": "backward slip"}
    shown = dict.fromkeys(mode for mode, _, _ in _phases(case["summary"]))
    handles = [Patch(color=PHASE_COLOURS[mode], label=names[mode]) for mode in shown]
    if (np.asarray(case["profiles"]["N"]) < N_ZERO).any():
        handles.append(Patch(facecolor="none", edgecolor="0.3", hatch="//", label="N̂ = 0"))
    ax.legend(handles=handles, loc="lower right", fontsize=7, title="Coulomb optimum",
              title_fontsize=7)  # fmt: skip


def _phases(summary: dict[str, Any]) -> list[tuple[str, float, float]]:
    """``(mode, start, end)`` of the optimum's phases (``ocp.plots.phase_intervals``)."""
    from ocp.plots import phase_intervals

    return phase_intervals(summary["modes"], summary["durations"], summary["T"])


def _mark_phases(axes: Any, case: dict[str, Any]) -> None:
    """Shade one case's phases on every panel; hatch its N = 0 arcs on the N panel."""
    from ocp.plots import PHASE_COLOURS

    for mode, start, end in _phases(case["summary"]):
        for ax in axes.ravel():
            ax.axvspan(start, end, color=PHASE_COLOURS[mode], lw=0, zorder=0)
    tau, normal = (np.asarray(case["profiles"][name]) for name in ("tau", "N"))
    if tau.size:
        axes[1, 1].fill_between(
            tau, 0, 1, where=normal < N_ZERO, transform=axes[1, 1].get_xaxis_transform(),
            hatch="//", facecolor="none", edgecolor="0.3", lw=0, label="N = 0",
        )  # fmt: skip


def sequence_text(summary: dict[str, Any]) -> str:
    """The effective mode sequence (vanished phases dropped, neighbours of one mode merged)
    with its durations, then the sequence as solved when it differs."""
    effective = summary.get("effective_modes", summary["modes"])
    lengths = summary.get("effective_durations", summary["durations"])
    text = (
        f"mode sequence {' → '.join(effective) or '–'} "
        f"(durations {', '.join(f'{d:.3f}' for d in lengths)})"
    )
    if list(effective) != list(summary["modes"]):
        solved = " → ".join(summary["modes"])
        durations = ", ".join(f"{d:.3f}" for d in summary["durations"])
        text += f", solved as {solved} (durations {durations})"
    return text


N_ZERO = 1e-3
"""``N`` below this (units of M g) is an arc on the edge of lift-off."""


def stroke_description(case: dict[str, Any], u_max: float) -> str:
    """What the optimal stroke does, phase by phase, from the optimum's own profiles."""
    n = markup.number
    summary = case["summary"]
    phases = _phases(summary)
    if not phases or len(case["profiles"]["tau"]) == 0:
        return ""
    p = {name: np.asarray(values) for name, values in case["profiles"].items()}
    period = summary["T"]
    names = {"forward": "forward slip", "backward": "backward slip", "stick": "stick"}
    shares = [100 * (end - start) / period for _, start, end in phases]
    sequence = ", ".join(
        f"{names[mode]} ({n(share, 1 if share < 10 else 0)}~%)"
        for (mode, _, _), share in zip(phases, shares, strict=True)
    )
    parts = [f"Over one period the box goes through {sequence} of the period, in this order."]
    forward = p["V"] > 1e-9
    lifted = forward & (p["N"] < N_ZERO)
    if forward.any() and lifted.any():
        parts.append(
            f"For {n(100 * lifted.sum() / forward.sum(), 0)}~% of the forward slip the box is on "
            "the edge of lift-off, $N = 0$: friction vanishes and the box is driven by the "
            f"inertial force alone, while the rotor speeds up to $w = {n(p['w'].max(), 2)}$."
        )
    knots, u = np.asarray(case["knots"]), np.asarray(case["u_intervals"])
    if knots.size > 1 and u.size:
        braking = 100 * float(np.sum(np.diff(knots)[u < -0.99 * u_max])) / period
        # A share that rounds to 0 % at the printed digits is not a braking stroke to describe.
        if braking >= 0.05:
            parts.append(
                f"The rotor then brakes at the bound $u = -{u_max:g}$ for "
                f"{n(braking, 1 if braking < 10 else 0)}~% of the period, which presses the box down "
                f"(the normal reaction reaches {n(p['N'].max(), 2)} $M g$, against "
                f"{n(1 + 2 * summary['problem']['beta'], 2)} $M g$ at rest) so that friction is high "
                "while the box is pulled back."
            )
    stuck = np.abs(p["V"]) <= 1e-9
    if stuck.any() and any(mode == "stick" for mode, _, _ in phases):
        mu = summary["problem"]["mu"]
        held = stuck & (np.abs(np.abs(p["FX"]) - mu * p["N"]) <= 1e-3 * np.maximum(p["N"], 1e-12))
        parts.append(
            "While the box sticks, the propelling force is held "
            + (
                f"on the static-friction limit $|F_X| = mu N$ for {n(100 * held.sum() / stuck.sum(), 0)}~% of the stick"
                if held.any()
                else "below the static-friction limit, $|F_X| < mu N$"
            )
            + ": the rotor resets without letting the box slide back."
        )
    return " ".join(parts)


def bang_switching(knots: np.ndarray, u: np.ndarray, u_max: float) -> tuple[float, float, int]:
    """The stretch ``(start, end, switches)`` where the control jumps between its two
    bounds (within 10 % of ``u_max``) most often in a row; ``switches`` 0 if nowhere."""
    level = np.where(u >= 0.9 * u_max, 1, np.where(u <= -0.9 * u_max, -1, 0))
    best = (math.nan, math.nan, 0)
    start, last, switches = None, 0, 0
    for index, side in enumerate(level):
        if side == 0:
            continue
        # A new run after an interval of positive width inside the bounds (the mesh has
        # intervals of zero width at phase boundaries: they do not end a run).
        if start is None or knots[index] - knots[last + 1] > 1e-9 * (knots[-1] - knots[0]):
            start, switches = index, 0
        elif side != level[last]:
            switches += 1
        last = index
        if switches > best[2]:
            best = (float(knots[start]), float(knots[index + 1]), switches)
    return best


def ramp_replacement(knots: np.ndarray, u: np.ndarray, start: float, end: float) -> np.ndarray:
    """``u`` with its intervals inside ``[start, end]`` replaced by a straight ramp with
    the same integral and first moment: the same rotor speed and angle after the
    stretch, the rest of the period unchanged."""
    inside = (knots[:-1] >= start - 1e-12) & (knots[1:] <= end + 1e-12)
    a, b = knots[:-1][inside], knots[1:][inside]
    middle, width, moment = (a + b) / 2, b - a, (b**2 - a**2) / 2
    # The control stays constant on each interval (as the OCP's): value c0 + c1 * middle,
    # with c0, c1 such that the integral and first moment are those of ``u``.
    moments = np.array(
        [[np.sum(width), np.sum(middle * width)], [np.sum(moment), np.sum(middle * moment)]]
    )
    target = np.array([np.sum(u[inside] * width), np.sum(u[inside] * moment)])
    c0, c1 = np.linalg.solve(moments, target)
    ramp = u.copy()
    ramp[inside] = c0 + c1 * middle
    return ramp


def switching_sentence(case: dict[str, Any], physics: Parameters, u_max: float) -> str:
    """Where the optimum's acceleration jumps between its bounds several times, what a
    smooth ramp in its place (same speed and angle after it) costs in X_p: one period
    of the exact simulation from the optimum's own state."""
    from ocp.problem import RotorProblem
    from ocp.verify import run_kernel

    knots, u = np.asarray(case["knots"], float), np.asarray(case["u_intervals"], float)
    p = case["profiles"]
    if knots.size < 3 or not p["tau"]:
        return ""
    start, end, switches = bang_switching(knots, u, u_max)
    if switches < 3:
        return ""
    ramp = ramp_replacement(knots, u, start, end)
    if np.abs(ramp).max() > u_max * (1 + 1e-9):
        return ""  # no admissible ramp to compare with
    problem = RotorProblem.from_parameters(physics)
    state = (p["alpha"][0], p["w"][0], p["V"][0])
    xp = [float(run_kernel(problem, knots, c, *state, 1)[1][0, 0]) for c in (u, ramp)]
    n = markup.number
    change = 100 * (xp[1] - xp[0]) / xp[0]
    forward_ends = [
        stop for mode, _, stop in _phases(case["summary"]) if mode == "forward"
    ]  # where the box stops sliding forward
    stops = any(abs(stop - end) <= 0.02 * case["summary"]["T"] for stop in forward_ends)
    return (
        f"Between $tau = {n(start, 2)}$ and {n(end, 2)} the acceleration jumps between its "
        f"bounds {switches} times"
        + (", up to where the forward slip ends and the box comes to rest; " if stops else "; ")
        + "$F_X$ and $N$, linear in $alpha''$, swing with it. A straight ramp in its place, "
        "with the same rotor speed and angle at its end and within the same bound, changes "
        f"$X_p$ over one period from the optimum's state by {n(change, 3, signed=True)}~% "
        "(exact simulation)"
        + (
            ": along this stretch $X_p$ hardly depends on how the acceleration is "
            "distributed (a nearly singular arc), and the switching is the solver's choice "
            "among almost equal controls, not a feature the stroke needs."
            if abs(change) <= 0.1
            else ": the switching is worth that much of the stroke."
        )
    )


# The certificate's checks not already in the verification table (periodicity, least N).
CERTIFICATES = (
    ("fx_period_mean", "mean $F_X$"),
    ("impulse_balance_residual", "impulse balance"),
)


def _gains_and_certificates(data: dict[str, dict[str, Any]]) -> str:
    """The gains, the reachability and the certificate of each optimum, as one table."""
    n = markup.number
    rows = []
    for key, case in data.items():
        s = case["summary"]
        certificates = s.get("certificates") or {}

        def gain(value: Any) -> str:
            return "–" if value is None or not math.isfinite(value) else f"×{n(value, 3)}"

        best = case.get("best_constant_speed", {})
        over_best = (s.get("Vp") or math.nan) / best["Vp"] if best.get("Vp", 0) > 0 else math.nan
        rows.append(
            [
                case_markup(key),
                gain(s.get("gain_over_constant_speed")),
                gain(over_best)
                + (f" ($Omega = {n(best['speed'], 3)}$)" if math.isfinite(over_best) else ""),
                "yes" if s.get("reached_from_rest") else "*no*",
                n(s.get("floquet_multiplier"), 3),
                *(markup.scientific(certificates.get(name)) for name, _ in CERTIFICATES),
                ("passed" if certificates.get("passed") else "*failed*") if certificates else "–",
            ]
        )
    return markup.table(
        ["friction", "same mean", "best", "from rest", "multiplier"]
        + [label for _, label in CERTIFICATES]
        + ["certificate"],
        rows,
        groups=[("", 1), ("gain over constant speed", 2), ("reachability", 2), ("certificate", 3)],
        caption="Gains of the optimal programs over constant speed at the same mean speed (in "
        "$X_p$) and, in the mean velocity $V_p$, over the best constant speed the bounds admit "
        'at any period ($Omega <= min(w_max, Omega_"max")$, no lift-off; computed in full builds only); whether the box, started from rest, settles '
        "into the optimal periodic motion, and the Floquet multiplier of that motion's "
        "once-per-period velocity map (0 with a stick phase; below 1: stable); the certificate's "
        "checks on the motion re-simulated at 20 000 points per period: the period mean of "
        "$F_X$ (zero for a periodic rotor) and the balance of the friction impulse against the "
        "change of momentum, with the periodicity and the least $N$ of @tab-ocp.",
        label="tab-ocp-certificates",
    )


def _searched(options: dict[str, Any]) -> str:
    """What the mode-sequence search covered, in words."""
    every = (
        f"every mode sequence of up to {options['max_phases']} phases, "
        f"{options['searched_sequences']} sequences"
    )
    if options.get("mode_sequences") not in (None, "all"):
        codes = ", ".join(markup.text(code) for code in options["mode_sequences"])
        return (
            f"the mode sequence {codes} only, started from the constant-speed steady state: "
            f"the best of a search over {every} on this quick build's meshes; the full "
            "build searches them all, also from pumped rotor programs"
        )
    text = every
    if not options["pumped_start"]:
        text += ", each started from the constant-speed steady state only"
    return text


def collocation_xp(summary: dict[str, Any]) -> float | None:
    """The OCP's (collocation) X_p of a summary; its headline ``Xp`` is the motion the
    box reaches from rest."""
    value = summary.get("Xp_collocation")
    return value if value is not None else summary.get("Xp")


def solver_message(summary: dict[str, Any]) -> str:
    """The solver's closing message as prose: IPOPT's return status as code, the
    candidates that the exact re-simulation rejected counted, not listed."""
    message = str(summary.get("message", ""))
    status, _, _ = message.partition(";")
    solver, _, code = status.partition(": ")
    text = f"{markup.text(solver)} returned {markup.raw(code)}" if code else markup.raw(status)
    rejected = [
        c
        for c in summary.get("candidates") or []
        if c.get("status") == "rejected"
        and (c.get("value") or -math.inf) > (collocation_xp(summary) or 0)
    ]
    if rejected:
        settled = [c["Xp_from_rest"] for c in rejected if isinstance(c.get("Xp_from_rest"), float)]
        text += (
            f"; {len(rejected)} candidate {'orbit' if len(rejected) == 1 else 'orbits'} with "
            f"a larger $X_p$ (up to {markup.number(max(c['value'] for c in rejected), 4)}) "
            f"{'was' if len(rejected) == 1 else 'were'} rejected: started from rest, the box "
            "does not reach "
            + ("it" if len(rejected) == 1 else "them")
            + (
                f" and settles on $X_p = {markup.number(min(settled), 3)}$"
                + (
                    f" to {markup.number(max(settled), 3)}"
                    if max(settled) - min(settled) >= 5e-4
                    else ""
                )
                if settled
                else ""
            )
        )
    return text


def bound_sentence(data: dict[str, dict[str, Any]]) -> str:
    """The closed-form upper bound on X_p and how much of it each optimum reaches."""
    n = markup.number
    parts = []
    for key, case in data.items():
        s = case["summary"]
        bound, gap = s.get("upper_bound"), s.get("optimality_gap")
        if (
            isinstance(bound, float)
            and math.isfinite(bound)
            and isinstance(gap, float)
            and math.isfinite(gap)
        ):
            parts.append(
                f"{case_markup(key)}: $X_p <= {n(bound, 3)}$, of which the optimum "
                f"reaches {n(100 * (1 - gap), 0)}~%"
            )
    if not parts:
        return ""
    return markup.paragraph(
        "A relaxation of the problem that keeps $N >= 0$, the speed bound and static",
        "friction in a stick but frees the rotor's motion has a closed-form optimum: an",
        "upper bound on what any admissible program reaches. " + "; ".join(parts) + ".",
    )


def build(ctx: BuildContext) -> Section:
    n = markup.number
    data = {
        key: ctx.result(
            f"ocp:{key}", solve_case, physics, ctx.quick, _verify(ctx, key), _sequence(ctx, key)
        )
        for key, physics in CASES.items()
    }
    first = next(iter(data.values()))
    problem = first["summary"]["problem"]
    opts = first["options"]
    out = [
        markup.paragraph(
            "The paper turns the rotors at constant speed. Here the speed may vary within",
            "the period: maximise $X_p$ over periodic rotor profiles with one revolution per",
            f"period $T = 2 pi \\/ {problem['omega']:g} = {n(problem['T'], 4)}$ (the basic",
            "dataset's mean speed), subject to $N >= 0$ everywhere (no lift-off, with the",
            "$alpha''$ terms of the derived $N$), $0 <= w = alpha' <=",
            f"{problem['w_max']:g}$ and $abs(u) = abs(alpha'') <= {problem['u_max']:g}$.",
            "The period mean of $F_X$ is zero, so the objective alone is bounded only",
            "through these constraints. Solved by direct collocation (`ocp`: CasADi,",
            "IPOPT) with stick and slip phases of free durations, then re-simulated by the",
            "exact stick-slip simulator; the solver's records are in",
            f"{markup.xref('sec-records-optimal_control', 'the appendix')}.",
        ),
        markup.paragraph(
            "Why a varying speed helps: the derived reactions give $N = 1 + 2 beta - F_X$,",
            "so the forward push of the rotating masses also lightens the box and lowers the",
            "friction limit $mu N$, while a backward push presses it down and raises the limit.",
            "At constant speed both pushes grow together with $Omega^2$ and the backward one",
            "sets the speed at which the box starts to slip back ($Omega_2$). A rotor that",
            "turns fast through the half revolution of forward push and slowly through the half",
            "of backward push slides the box forward hard and holds it still on the way back;",
            "the terms in $alpha''$ add a push of their own, forward or backward with the sign of",
            "$alpha''(sin alpha - cos alpha)$. Lift-off ($N >= 0$) caps the forward push, the",
            "bounds on $w$ and $u$ cap how fast the speed can change.",
        ),
    ]
    rows = []
    numbers: dict[str, Any] = {}
    for key, case in data.items():
        s = case["summary"]
        gain = s["gain_over_constant_speed"]
        passed = s["verification_passed"]
        rows.append(
            [
                case_markup(key),
                n(collocation_xp(s), 4),
                n(s["Xp_verified"], 4),
                n(s["Xp_verified_from_rest"], 4),
                markup.scientific(s["verification_error"]),
                markup.scientific(s["periodicity_residual"]),
                markup.scientific(s["min_normal_reaction"]),
                n(s["Xp_constant_speed"], 4),
                "–" if gain is None or not math.isfinite(gain) else f"×{n(gain, 3)}",
                ("passed" if passed else "*failed*")
                if case["options"]["verify"]
                else "not run (quick build)",
            ]
        )
        numbers[key] = {
            "summary": s,
            "options": case["options"],
            "reference_Xp": case["reference"]["Xp"],
            "best_constant_speed": case["best_constant_speed"],
        }
    out.append(
        markup.table(
            [
                "friction",
                "OCP",
                "replay",
                "from rest",
                "error",
                "period.",
                "min $N$",
                "const. speed",
                "gain",
                "verified",
            ],
            rows,
            groups=[("", 1), ("$X_p$", 3), ("verification", 3), ("", 3)],
            caption="Optimal rotor-speed profiles: $mu = 0.4$, $beta = 0.3$, mean speed "
            f"{problem['omega']:g}, $w <= {problem['w_max']:g}$, "
            f"$abs(u) <= {problem['u_max']:g}$. Verified $X_p$: the exact simulator replays "
            "the optimal control for several periods, from the OCP's initial state and from "
            "rest (replay: from the OCP's state); error: the larger relative mismatch with the OCP's $X_p$ (failed above 0.5%, "
            "for an orbit not reached from rest or unstable, or at lift-off); period.: periodicity residual; min $N$ on a dense grid. Gain: $X_p$ over the constant-speed "
            "$X_p$ at the same mean speed.",
            label="tab-ocp",
        )
    )
    out.append("== What the optimal stroke does\n")
    for key, case in data.items():
        description = stroke_description(case, problem["u_max"])
        switching = switching_sentence(case, CASES[key], problem["u_max"])
        description = f"{description} {switching}".strip()
        if description:
            out.append(markup.paragraph(f"*{case_markup(key)}.*", description))
    out.append(bound_sentence(data))
    out.append(_gains_and_certificates(data))
    for key, case in data.items():
        s = case["summary"]
        xp, replay, rest = collocation_xp(s), s["Xp_verified"], s["Xp_verified_from_rest"]
        if None in (xp, replay, rest) or not all(map(math.isfinite, (xp, replay, rest))):
            continue
        if abs(replay - xp) <= 0.005 * abs(xp) < abs(rest - xp):
            out.append(
                markup.paragraph(
                    f"{case_markup(key)}: replayed from the OCP's own initial state the",
                    f"optimal control gives $X_p = {n(replay, 4)}$, within 0.5 % of the optimum; started",
                    f"from rest, the last of {case['options']['verify_periods']} simulated periods gives",
                    f"$X_p = {n(rest, 4)}$: within that time the box does not reach the optimal",
                    "periodic motion from rest, and the verification, which requires both, fails.",
                )
            )
    out.append(
        ctx.figure(
            _profile_figure(data),
            "ocp-profiles",
            "The optimal profiles over one period (solid) against constant speed "
            f"$Omega = {problem['omega']:g}$ (dotted: one grey curve where it does not depend "
            "on the friction law, coloured where it does), Coulomb and Stribeck ($delta = 2$) "
            "friction, $mu = 0.4$, $beta = 0.3$: rotor speed and acceleration, propelling "
            "force and normal reaction (scaled by $M g$), velocity and displacement of the box. "
            "Shaded: the phases of the Coulomb optimum (green forward slip, grey stick, red "
            "backward slip); hatched: its arcs on the edge of lift-off, $N = 0$.",
            width="95%",
        )
    )
    numbers["settings"] = {"ocp": opts}
    return Section(KEY, TITLE, "".join(out), numbers=numbers, appendix=solver_records(data))


def solver_records(data: dict[str, dict[str, Any]]) -> str:
    """The optimal-control solves' bookkeeping (appendix): the transcription, and per case
    the solver's status, the mode sequence found, the search and the IPOPT iterations."""
    opts = next(iter(data.values()))["options"]
    rows = []
    for key, case in data.items():
        s = case["summary"]
        rows.append(
            [
                case_markup(key),
                markup.symbols(s["status_name"]),
                str(s.get("candidate_count", 0)),
                str(s["iterations"]),
                str(len(s["stages"])),
            ]
        )
    details = "".join(
        f"- {case_markup(key)}: {markup.text(sequence_text(case['summary']))}; "
        f"searched {_searched(case['options'])}; {solver_message(case['summary'])}.\n"
        for key, case in data.items()
    )
    return (
        markup.paragraph(
            f"Radau collocation of degree {opts['degree']} on {opts['intervals']} intervals,",
            f"{markup.text(opts['formulation'])} formulation, IPOPT with at most",
            f"{opts['max_iter']} iterations per solve; each candidate mode sequence is solved",
            "in stages (coarse to fine meshes) and the best verified candidate is kept.",
        )
        + markup.table(
            ["friction", "status", "candidates", "IPOPT iterations", "stages"],
            rows,
            caption="The optimal-control solves of @sec-optimal_control: the solver's status, "
            "the candidate mode sequences solved, and the IPOPT iterations over all stages.",
            label="tab-ocp-solver",
        )
        + details
        + "\n"
    )
