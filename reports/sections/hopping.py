"""Section: when the box hops — the motion above Omegamax with lift-off allowed.

The paper's model ends at Omegamax (Eq. 12): above it the normal reaction would become
negative. With the box free to fly and land (``capsule.solvers.hopping``: stick-slip on
the floor, take-off where ``N = 0``, closed-form flight, landing with restitution ``e``
and a friction impulse) the motion goes on. Everything here is the periodic steady state
of the hopping period map (``capsule.atlas.hopping_orbit``; below Omegamax the planar
steady state) or a run of ``capsule.simulate(..., allow_lift_off=True)``:

* ``Xp``, flight fraction and highest hop against ``Omega`` from below Omegamax to twice
  it, for a plastic landing (``e = 0``) and a bouncing one (``e = E_BOUNCE``);
* a hopping run from rest, ``X`` and ``Y`` against ``tau``, its flights shaded;
* the map over ``(Omega, beta)`` at ``mu = 0.4``: ``Xp`` and flight fraction, with the
  take-off boundary Omegamax(beta).

* the hopping optimum (full builds only): the rotor program of largest verified ``Xp``
  with flight phases allowed (``ocp.hopping.compare_with_no_lift_off``) beside the
  no-lift-off optimum at the same bounds, solved in a background worker.

The hopping engine is plain Python on generated closed forms (no compiled kernels to
load): the quick build uses coarse grids (18 speeds, a 7 x 4 map), the full build finer
ones (30 speeds, an 11 x 7 map) and adds the optimum.
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from capsule.limits import characteristic_limits
from capsule.parameters import Parameters
from reports import markup
from reports.sections import BuildContext, Section

KEY = "hopping"
TITLE = "When the box hops"

BASIC = Parameters()  # the paper's basic dataset (Eq. 8): Coulomb, mu 0.4, beta 0.3
OMEGA_MAX = characteristic_limits(BASIC.mu, BASIC.beta)["omega_max"]
E_BOUNCE = 0.2
"""The bouncing landing's restitution (the other curve is plastic, ``e = 0``)."""
RESTITUTIONS = (0.0, E_BOUNCE)
MAX_MULTIPLE = 4
"""Longest periodic motion looked for, in rotor periods."""
TABLE_MULTIPLES = (1.25, 1.5, 1.75, 2.0)
"""Speeds of the table, in units of Omegamax."""
TRAJECTORY = {"omega": 2.8, "restitution": 0.0, "k": 3}
"""The run drawn from rest: four periods at Omega = 2.8 (1.44 Omegamax), plastic."""


OPTIMUM_BOUNDS = {"w_max": 3.0, "u_max": 3.0}
"""The optimal-control bounds of the hopping optimum (the basic dataset, mean speed 1.7)."""
OPTIMUM_SEQUENCES = {"no_lift_off": "+0-", "hopping": "+0-^"}
"""The mode sequences the section solves: the optima of the full searches at
``OPTIMUM_BOUNDS`` (``ocp.solve``: ``+0-``, verified ``Xp = 1.47825``; ``ocp.hopping``'s
default search: ``+0-^``, a flight after the backward slip, 1.74531 on 200 intervals).
Solved alone: the same verified 1.47825 without lift-off, and 1.74522 with it on
``OPTIMUM_MESH`` intervals (no refinement); the searches take several more NLPs."""
OPTIMUM_MESH = 120
"""Collocation intervals of the hopping NLP (``ocp.hopping.DEFAULT_MESH``; the search's
refinement on 200 changes the verified ``Xp`` by about 1e-4)."""
OPTIMUM_JOB = "hopping:optimum"


def compute_optimum() -> dict[str, Any]:
    """The hopping optimum beside the no-lift-off one at ``OPTIMUM_BOUNDS`` (plain data;
    worker side). Both verified from rest: the exact simulator without lift-off, the
    hopping simulator with it."""
    import numba

    from ocp.hopping import compare_with_no_lift_off
    from ocp.options import SolverOptions
    from ocp.problem import RotorProblem
    from ocp.solver import solve

    numba.set_num_threads(1)
    problem = RotorProblem(**OPTIMUM_BOUNDS)
    options = SolverOptions(
        workers=1, mode_sequences=(OPTIMUM_SEQUENCES["no_lift_off"],), max_iter=400,
        pumped_start=False, grow=0, refine=1,
    )  # fmt: skip
    no_lift_off = solve(problem, options)
    comparison = compare_with_no_lift_off(
        problem, no_lift_off=no_lift_off, sequences=(OPTIMUM_SEQUENCES["hopping"],),
        mesh=OPTIMUM_MESH, refine_mesh=None,
    )  # fmt: skip
    best = comparison.hopping.best
    verification = no_lift_off.verification
    return {
        **comparison.as_dict(),
        "period": float(problem.T),
        "mean_speed": float(problem.omega),
        "verified_hopping": bool(best is not None and best.verification.passed),
        "verified_no_lift_off": bool(verification is not None and verification.passed),
        "landings_hopping": int(best.verification.landings) if best is not None else 0,
        "intervals": {"no_lift_off": options.intervals, "hopping": OPTIMUM_MESH},
    }


def prefetch(ctx: BuildContext) -> None:
    if not ctx.quick:  # the two NLPs cost more than the rest of the section
        ctx.submit(OPTIMUM_JOB, compute_optimum, lane="hopping")


AFTER = {"+": "after the forward slip", "-": "after the backward slip", "0": "after a stick"}


def _flight_place(code: str) -> str:
    """Where the flight of a hopping sequence is: after which contact phase."""
    index = code.index("^")
    return AFTER[code[index - 1]]


def _optimum(ctx: BuildContext) -> tuple[str, dict[str, Any]]:
    n = markup.number
    data = ctx.result(OPTIMUM_JOB, compute_optimum)
    if not (data["verified_hopping"] and data["verified_no_lift_off"]):
        raise RuntimeError("the hopping optimum or the no-lift-off optimum did not verify")
    period = data["period"]
    rows = [
        ["no lift-off ($N >= 0$)", markup.raw(data["modes_no_lift_off"]),
         n(data["Xp_no_lift_off"], 4), n(data["Xp_no_lift_off"] / period, 4), n(0.0, 3)],
        ["lift-off allowed", markup.raw(data["modes_hopping"]), n(data["Xp_hopping"], 4),
         n(data["Xp_hopping"] / period, 4), n(data["flight_share"], 3)],
    ]  # fmt: skip
    text = markup.paragraph(
        "The optimal-control problem with flight phases (`^` in a mode sequence: take-off",
        "at $N <= 0$, the ballistic flight, a plastic Coulomb landing) asks how far the box",
        "gets per period when the rotor program may lift it. At the bounds",
        f"$w <= {OPTIMUM_BOUNDS['w_max']:g}$, $abs(u) <= {OPTIMUM_BOUNDS['u_max']:g}$ and the",
        f"mean speed ${data['mean_speed']:g}$ (period $T = {n(period, 4)}$) the best program flies",
        f"{n(100 * data['flight_share'], 0)} % of the period, {_flight_place(data['modes_hopping'])}, and",
        f"gives $X_p = {n(data['Xp_hopping'], 4)}$ against ${n(data['Xp_no_lift_off'], 4)}$",
        f"without lift-off: {n(100 * (data['gain'] - 1), 1)} % more (@tab-hopping-optimum).",
        "Both are verified from rest, by the hopping simulator and by the exact one.",
    )
    table = markup.table(
        ["", "mode sequence", "$X_p$", "$V_p$", "flight fraction"],
        rows,
        caption="The optimal rotor program with and without lift-off at the same bounds "
        f"(Coulomb, $mu = {BASIC.mu:g}$, $beta = {BASIC.beta:g}$, $w <= "
        f"{OPTIMUM_BOUNDS['w_max']:g}$, $abs(u) <= {OPTIMUM_BOUNDS['u_max']:g}$, mean speed "
        f"{data['mean_speed']:g}, plastic landings): $X_p$ verified from rest (units of $r$), $V_p = X_p \\/ T$ "
        "(units of $r omega_0$); the sequences: `+` forward, `-` backward slip, `0` stick, "
        "`^` flight.",
        label="tab-hopping-optimum",
    )
    return text + table, data


def settings(quick: bool) -> dict[str, Any]:
    """Grids and limits of the build (``quick``: coarse)."""
    step = 0.2 if quick else 0.1
    return {
        "omega_curve": (1.5, 3.9, step),
        # Plastic landings settle within ~80 periods where they settle at all; the
        # bouncing ones that settle do so within ~40, and the rest never do (their
        # period maps are the cost): a shorter limit for them.
        "max_periods": {"0": 100, f"{E_BOUNCE:g}": 60},
        "map_omega": (1.0, 4.0, 0.5 if quick else 0.3),
        "map_beta": (0.1, 1.0, 0.3 if quick else 0.15),
        "map_restitution": 0.0,
        "max_multiple": MAX_MULTIPLE,
        "restitutions": list(RESTITUTIONS),
        "trajectory": dict(TRAJECTORY),
    }


def _grid(spec: tuple[float, float, float]) -> np.ndarray:
    low, high, step = spec
    count = round((high - low) / step) + 1
    return np.round(low + step * np.arange(count), 6)


def curve_speeds(quick: bool) -> np.ndarray:
    """The speeds of the curves: the grid, Omegamax and the table's multiples of it."""
    grid = _grid(settings(quick)["omega_curve"])
    extra = [OMEGA_MAX, *(m * OMEGA_MAX for m in TABLE_MULTIPLES)]
    return np.unique(np.concatenate([grid, np.asarray(extra)]))


def _orbit(params: Parameters, restitution: float, max_periods: int):
    from capsule.atlas import hopping_orbit

    return hopping_orbit(  # no multiplier: the section does not show it
        params, restitution=restitution, max_periods=max_periods, max_multiple=MAX_MULTIPLE,
        multiplier=False,
    )  # fmt: skip


def _value(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def compute_curves(quick: bool) -> dict[str, Any]:
    """The steady state against Omega for each restitution (plain data, None: no orbit)."""
    options = settings(quick)
    omegas = curve_speeds(quick)
    out: dict[str, Any] = {"omega": omegas.tolist(), "by_restitution": {}}
    for e in RESTITUTIONS:
        rows = {k: [] for k in ("Xp", "flight_fraction", "max_hop_height",
                                "landing_loss_per_period", "multiple", "state")}  # fmt: skip
        for omega in omegas:
            limit = options["max_periods"][f"{e:g}"]
            orbit = _orbit(BASIC.replace(omega=float(omega)), e, limit)
            ok = orbit.merit_valid
            rows["Xp"].append(_value(orbit.Xp) if ok else None)
            rows["flight_fraction"].append(_value(orbit.flight_fraction) if ok else None)
            rows["max_hop_height"].append(_value(orbit.max_hop_height) if ok else None)
            rows["landing_loss_per_period"].append(
                _value(orbit.landing_loss_per_period) if ok else None
            )
            rows["multiple"].append(int(orbit.multiple))
            rows["state"].append(list(orbit.state) if ok else None)
        out["by_restitution"][f"{e:g}"] = rows
    return out


def _as_array(values) -> np.ndarray:
    return np.array([math.nan if v is None else v for v in values], dtype=float)


def _curves_figure(curves: dict[str, Any]):
    omegas = np.asarray(curves["omega"])
    # Fixed margins: a layout engine costs more CPU than the rest of a figure.
    fig, axes = plt.subplots(3, 1, figsize=(5.2, 4.8), sharex=True)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.98, bottom=0.09, hspace=0.1)
    names = (
        ("Xp", r"$X_p$ (units of $r$)"),
        ("flight_fraction", "flight fraction"),
        ("max_hop_height", r"highest hop $Y$ (units of $r$)"),
    )
    for e, style in zip(RESTITUTIONS, ("-o", "--s"), strict=True):
        rows = curves["by_restitution"][f"{e:g}"]
        for ax, (name, _) in zip(axes, names, strict=True):
            values = _as_array(rows[name])
            ax.plot(omegas, values, style, ms=2.5, lw=1.0, label=f"$e = {e:g}$")
            longer = np.asarray(rows["multiple"]) > 1
            if np.any(longer):  # motions of several rotor periods: their mean
                ax.plot(omegas[longer], values[longer], "k+", ms=6)
    for ax, (_, label) in zip(axes, names, strict=True):
        ax.axvline(OMEGA_MAX, color="0.4", linestyle=":", linewidth=1.0)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].text(OMEGA_MAX, 0.02, r" $\Omega_{max}$", transform=axes[0].get_xaxis_transform(),
                 fontsize=8, color="0.3")  # fmt: skip
    axes[-1].set_xlabel(r"rotor speed $\Omega$")
    axes[0].legend(loc="upper left", fontsize=7)
    return fig


def _trajectory(simulate) -> tuple[Any, dict[str, Any]]:
    from capsule.solvers.hopping import FLIGHT

    params = BASIC.replace(omega=TRAJECTORY["omega"])
    run = simulate(
        params, k=TRAJECTORY["k"], allow_lift_off=True,
        restitution=TRAJECTORY["restitution"], samples_per_period=200, energy=False,
    )  # fmt: skip
    flights = [(a.start, a.stop) for a in run.arcs if a.mode == FLIGHT and a.stop > a.start]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(5.2, 3.6), sharex=True)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.97, bottom=0.12, hspace=0.1)
    top.plot(run.tau, run.X, color="C0")
    bottom.plot(run.tau, run.Y, color="C1")
    for ax in (top, bottom):
        for a, b in flights:
            ax.axvspan(a, b, color="C1", alpha=0.15, linewidth=0)
        for j in range(1, TRAJECTORY["k"] + 1):
            ax.axvline(j * run.period, color="0.6", linestyle=":", linewidth=0.8)
        ax.grid(alpha=0.3)
    landings = [h.tau for h in run.hopping.impacts]
    orbit = _orbit(params, TRAJECTORY["restitution"], 100)
    steps = np.diff(run.boundary_X)
    settled = [j for j in range(steps.size) if np.all(np.abs(steps[j:] - orbit.Xp) <= 1e-9)]
    bottom.plot(landings, np.zeros(len(landings)), "kv", ms=3.5, label="landing")
    bottom.legend(loc="upper right", fontsize=7)
    top.set_ylabel(r"$X$ (units of $r$)")
    bottom.set_ylabel(r"$Y$ (units of $r$)")
    bottom.set_xlabel(r"$\tau$")
    data = {
        "omega": params.omega,
        "restitution": TRAJECTORY["restitution"],
        "periods": TRAJECTORY["k"] + 1,
        "Xp_per_period": np.diff(run.boundary_X).tolist(),
        "flights": len(flights),
        "landings": len(landings),
        "flight_fraction_last": float(run.hopping.flight_fraction),
        "max_hop_height_last": float(run.hopping.max_hop_height),
        "Xp_last": float(run.Xp),
        "orbit_Xp": float(orbit.Xp),
        "orbit_sticks": bool(orbit.sticks),
        "settled_from_period": settled[0] + 1 if settled else None,
    }
    return fig, data


def compute_map(quick: bool) -> dict[str, Any]:
    """``Xp`` and flight fraction of the steady state over ``(Omega, beta)``, ``mu = 0.4``."""
    options = settings(quick)
    omegas, betas = _grid(options["map_omega"]), _grid(options["map_beta"])
    shape = (len(betas), len(omegas))
    xp, flight = np.full(shape, math.nan), np.full(shape, math.nan)
    for i, beta in enumerate(betas):
        for j, omega in enumerate(omegas):
            params = BASIC.replace(beta=float(beta), omega=float(omega))
            limit = options["max_periods"][f"{options['map_restitution']:g}"]
            orbit = _orbit(params, options["map_restitution"], limit)
            if orbit.merit_valid:
                xp[i, j], flight[i, j] = orbit.Xp, orbit.flight_fraction
    return {
        "omega": omegas.tolist(),
        "beta": betas.tolist(),
        "Xp": [[_value(v) for v in row] for row in xp],
        "flight_fraction": [[_value(v) for v in row] for row in flight],
    }


def _edges(centres: np.ndarray) -> np.ndarray:
    step = centres[1] - centres[0]
    return np.concatenate([centres - 0.5 * step, [centres[-1] + 0.5 * step]])


def _map_figure(plane: dict[str, Any]):
    """Both panels in one figure (one file: a full build's font subset is written once)."""
    omegas, betas = np.asarray(plane["omega"]), np.asarray(plane["beta"])
    fine = np.linspace(max(betas[0] - 0.5 * (betas[1] - betas[0]), 0.02), betas[-1], 60)
    take_off = np.array(  # Omegamax(beta), Eq. 12, from the derivation
        [characteristic_limits(BASIC.mu, float(b))["omega_max"] for b in fine]
    )
    fig, axes = plt.subplots(1, 2, figsize=(7.4, 2.9))
    fig.subplots_adjust(left=0.07, right=0.92, top=0.91, bottom=0.15, wspace=0.5)
    panels = (
        ("Xp", r"$X_p$ (units of $r$)", "viridis", "(a)"),
        ("flight_fraction", "flight fraction", "magma", "(b)"),
    )
    for ax, (name, label, cmap, letter) in zip(axes, panels, strict=True):
        values = np.ma.masked_invalid(_as_array([v for row in plane[name] for v in row]))
        values = values.reshape(len(betas), len(omegas))
        mesh = ax.pcolormesh(_edges(omegas), _edges(betas), values, cmap=cmap, shading="flat")
        fig.colorbar(mesh, ax=ax, label=label, fraction=0.08, pad=0.03)
        keep = take_off <= omegas[-1] + 0.5 * (omegas[1] - omegas[0])
        ax.plot(take_off[keep], fine[keep], "w--", linewidth=1.2,
                label=r"take-off $\Omega_{max}(\beta)$")  # fmt: skip
        ax.legend(loc="lower right", fontsize=6.5, framealpha=0.85)
        ax.set_title(letter, loc="left")
        ax.set_xlabel(r"$\Omega$")
        ax.set_ylabel(r"$\beta$")
    return fig


def _best(omegas: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    index = int(np.nanargmax(values))
    return float(omegas[index]), float(values[index])


def build(ctx: BuildContext) -> Section:
    from capsule.simulation import simulate

    n = markup.number
    options = settings(ctx.quick)
    curves = compute_curves(ctx.quick)
    omegas = np.asarray(curves["omega"])
    plastic = curves["by_restitution"]["0"]
    xp0 = _as_array(plastic["Xp"])
    at_max = float(xp0[np.argmin(np.abs(omegas - OMEGA_MAX))])
    best_omega, best_xp = _best(omegas, xp0)
    twice = float(xp0[np.argmin(np.abs(omegas - 2.0 * OMEGA_MAX))])
    longer = {
        f"{e:g}": [
            (float(w), m)
            for w, m in zip(omegas, curves["by_restitution"][f"{e:g}"]["multiple"], strict=True)
            if m > 1
        ]
        for e in RESTITUTIONS
    }
    first = next(
        (float(w) for w, f in zip(omegas, plastic["flight_fraction"], strict=True) if f and f > 0),
        None,
    )
    out = ["== Displacement, flight and hop height against $Omega$\n"]
    unsettled = {
        e: [float(w) for w, v in zip(omegas, rows["Xp"], strict=True) if v is None]
        for e, rows in ((e, curves["by_restitution"][f"{e:g}"]) for e in RESTITUTIONS)
    }

    def where(speeds: list[float]) -> str:
        if len(speeds) == 1:
            return f"$Omega = {n(speeds[0], 2)}$"
        return f"between $Omega = {n(min(speeds), 2)}$ and ${n(max(speeds), 2)}$"

    parts = [
        f"for $e = {e:g}$ within {options['max_periods'][f'{e:g}']} periods from rest at "
        f"{len(speeds)} of the {len(omegas)} speeds ({where(speeds)})"
        for e, speeds in unsettled.items()
        if speeds
    ]
    gaps = (
        f"No motion of up to {MAX_MULTIPLE} rotor periods settles {' and '.join(parts)}: "
        "the bounces stay irregular there, and the curves have gaps."
        if parts
        else "Every speed settles on a periodic motion."
    )
    twice_multiple = plastic["multiple"][int(np.argmin(np.abs(omegas - 2.0 * OMEGA_MAX)))]
    out.append(
        markup.paragraph(
            "With lift-off allowed the box leaves the floor where the normal reaction",
            "reaches zero, flies along the closed-form ballistic arc of the derivation and",
            "lands with restitution $e$ (an impact with a friction impulse along the",
            "floor). Each point is the periodic steady state: the fixed point of the",
            "one-period map of the hopping engine on $(V, Y, W)$ at the start of a rotor",
            "period, iterated from rest (Newton's method where the iteration converges slowly)",
            "(@fig-hopping-curves). The box flies at the grid's first speed above",
            f'$Omega_"max" = {n(OMEGA_MAX, 4)}$, $Omega = {n(first, 2)}$; at $Omega_"max"$ the planar model',
            f"ends with $X_p = {n(at_max, 4)}$. With plastic landings ($e = 0$) $X_p$ keeps",
            f"growing past it, to ${n(best_xp, 4)}$ at $Omega = {n(best_omega, 2)}$",
            f"({n(100 * (best_xp / at_max - 1), 0)} % above the last planar value), and is",
            f'${n(twice, 4)}$ at $2 Omega_"max"$'
            + (
                f", where the motion repeats only every {twice_multiple} rotor periods"
                " (marked +; $X_p$ is then the mean per period)."
                if twice_multiple > 1
                else "."
            ),
            gaps,
        )
    )
    out.append(
        ctx.figure(
            _curves_figure(curves),
            "hopping-curves",
            caption="The steady state with lift-off allowed against the rotor speed: "
            "displacement per period $X_p$, share of the period in flight and highest hop "
            f"$Y$, for plastic ($e = 0$) and bouncing ($e = {E_BOUNCE:g}$) landings. "
            f"Coulomb, $mu = {BASIC.mu:g}$, $beta = {BASIC.beta:g}$; dotted: "
            f'$Omega_"max" = {n(OMEGA_MAX, 4)}$ (Eq. 12), below it the planar steady state; '
            "+: a motion of several rotor periods (mean per period); gaps: no periodic "
            f"motion of up to {MAX_MULTIPLE} periods.",
            width="80%",
        )
    )
    rows = []
    for multiple in TABLE_MULTIPLES:
        index = int(np.argmin(np.abs(omegas - multiple * OMEGA_MAX)))
        for e in RESTITUTIONS:
            r = curves["by_restitution"][f"{e:g}"]
            rows.append([
                n(multiple, 2), n(omegas[index], 4), n(e, 1), n(r["Xp"][index], 4),
                n(r["flight_fraction"][index], 3), n(r["max_hop_height"][index], 4),
                n(r["landing_loss_per_period"][index], 4),
                str(r["multiple"][index]) if r["Xp"][index] is not None else "–",
            ])  # fmt: skip
    out.append(
        markup.table(
            ["$Omega \\/ Omega_\"max\"$", "$Omega$", "$e$", "$X_p$", "flight fraction",
             "highest $Y$", "landing loss", "period [rotor periods]"],
            rows,
            caption="The hopping steady state above $Omega_\"max\"$ (Coulomb, "
            f"$mu = {BASIC.mu:g}$, $beta = {BASIC.beta:g}$): $X_p$ and the highest hop in "
            "units of $r$, the landings' energy loss per rotor period in units of "
            "$(M + 2m) g r$; a dash: no periodic motion found.",
            label="tab-hopping",
        )
    )  # fmt: skip

    out.append("== A hopping run\n")
    fig, trajectory = _trajectory(lambda p, **kw: ctx.simulate(simulate, p, **kw))
    steps = trajectory["Xp_per_period"]
    out.append(
        markup.paragraph(
            f"@fig-hopping-run shows the run from rest at $Omega = {n(TRAJECTORY['omega'], 1)}$",
            f"($e = {TRAJECTORY['restitution']:g}$): the box takes off in the first",
            f"revolution and lands {trajectory['landings']} times in {trajectory['periods']}",
            "periods (triangles), each landing followed by",
            f"{'stick-slip' if trajectory['orbit_sticks'] else 'slip'} on the floor until the",
            f"next take-off. Its displacement per period is {', '.join(n(s, 4) for s in steps)}",
            (
                f"(units of $r$): from period {trajectory['settled_from_period']} on it is the "
                f"steady state's ${n(trajectory['orbit_Xp'], 4)}$ to $10^(-9)$,"
                if trajectory["settled_from_period"]
                else f"(units of $r$), not yet the steady state's ${n(trajectory['orbit_Xp'], 4)}$;"
            ),
            f"the box in flight {n(100 * trajectory['flight_fraction_last'], 0)} % of the last",
            "period.",
        )
    )
    out.append(
        ctx.figure(
            fig,
            "hopping-run",
            caption=f"A hopping run from rest, $Omega = {n(TRAJECTORY['omega'], 1)}$ "
            f'($approx {n(TRAJECTORY["omega"] / OMEGA_MAX, 2)} Omega_"max"$), '
            f"$e = {TRAJECTORY['restitution']:g}$, Coulomb, $mu = {BASIC.mu:g}$, "
            f"$beta = {BASIC.beta:g}$: position $X$ and height $Y$ (units of $r$) against "
            "$tau$; shaded: the flights, triangles: the landings, dotted: the period ends.",
            width="80%",
        )
    )

    out.append('== The map beyond $Omega_"max"$\n')
    plane = compute_map(ctx.quick)
    xp_map = _as_array([v for row in plane["Xp"] for v in row])
    flights = _as_array([v for row in plane["flight_fraction"] for v in row])
    points = xp_map.size
    hopping_points = int(np.sum(flights > 0))
    map_best = float(np.nanmax(xp_map))
    where = np.unravel_index(int(np.nanargmax(xp_map)), (len(plane["beta"]), len(plane["omega"])))
    out.append(
        markup.paragraph(
            "Over the plane of rotor speed and mass ratio the take-off boundary",
            '$Omega_"max" (beta)$ of Eq. (12) no longer ends the map; it separates the',
            f"planar motion from hopping (@fig-hopping-map). Of the {points} grid points,",
            f"{hopping_points} hop; the largest $X_p$ on the grid, ${n(map_best, 3)}$, is at",
            f"$Omega = {n(plane['omega'][where[1]], 2)}$, $beta = {n(plane['beta'][where[0]], 2)}$,",
            f"in flight {n(100 * flights[int(np.nanargmax(xp_map))], 0)} % of the period. Heavier",
            "rotors (larger $beta$) lift the box at lower speed.",
        )
    )
    out.append(
        ctx.figure(
            _map_figure(plane),
            "hopping-map",
            caption="The steady state over $(Omega, beta)$ with lift-off allowed: (a) "
            "$X_p$ (units of $r$), (b) the share of the period in flight; Coulomb, "
            f"$mu = {BASIC.mu:g}$, plastic landings ($e = 0$); dashed: the take-off "
            'boundary $Omega_"max" (beta)$ (Eq. 12); blank cells: no periodic motion of up '
            f"to {MAX_MULTIPLE} rotor periods.",
        )
    )
    optimum = None
    if not ctx.quick:
        out.append("== The hopping optimum\n")
        body, optimum = _optimum(ctx)
        out.append(body)
    numbers = {
        "optimum": optimum,
        "omega_max": OMEGA_MAX,
        "curves": curves,
        "first_flying_omega": first,
        "planar_Xp_at_omega_max": at_max,
        "best_plastic": {"omega": best_omega, "Xp": best_xp},
        "Xp_at_twice_omega_max": twice,
        "unsettled_omegas": {f"{e:g}": v for e, v in unsettled.items()},
        "longer_motions": longer,
        "trajectory": trajectory,
        "map": plane,
        "settings": {
            **options,
            "table_multiples": list(TABLE_MULTIPLES),
            **(
                {}
                if ctx.quick
                else {
                    "optimum_bounds": dict(OPTIMUM_BOUNDS),
                    "optimum_sequences": dict(OPTIMUM_SEQUENCES),
                    "optimum_mesh": OPTIMUM_MESH,
                }
            ),
        },
    }
    return Section(KEY, TITLE, "".join(out), numbers=numbers)
