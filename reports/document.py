"""The report as a paper: front matter, parts, conclusions, references, appendix.

The sections (``reports.sections``) compute and show results; this module arranges them
the way a reader expects a paper: an abstract with the main findings in numbers, an
introduction, the model, the methods, the reproduction of the source paper, the new
results, conclusions, references and an appendix. Every number in the abstract and the
conclusions comes from the sections' own ``numbers``; a sentence whose numbers a build
lacks is left out, never filled in.

The report numbers its own figures, tables and equations; an item of the source paper is
always named as "the paper's Fig. 10" (or Table 1, Eq. 7), and the appendix maps the
paper's items to the report's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from reports import markup
from reports.sections import Section

# Which part of the paper-like document each section belongs to; a section not listed
# (a custom one) goes to the new results.
PARTS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("model", "Model and derivation", ("derivation",)),
    ("reproduction", "Reproduction of the paper", ("table1", "paper_figures", "maps")),
    ("new", "New results", ("beyond", "steady_atlas", "optimal_control", "energy")),
)
APPENDIX_KEYS = ("provenance",)

BIBLIOGRAPHY_FILE = "references.bib"

# Hayagriva reads BibTeX; the keys are cited as @key in the markup below.
BIBLIOGRAPHY = r"""@article{starosta2025,
  author = {Starosta, Roman and Fritzkowski, Pawe{\l}},
  title = {Inertial Forces and Friction in Propulsion of a Rigid Body},
  journal = {Applied Sciences},
  volume = {15},
  number = {2},
  pages = {517},
  year = {2025},
  doi = {10.3390/app15020517},
}
@article{chernousko2005,
  author = {Chernous'ko, Felix L.},
  title = {On the motion of a body containing a movable internal mass},
  journal = {Doklady Physics},
  volume = {50},
  pages = {593--597},
  year = {2005},
  doi = {10.1134/1.2137795},
}
@book{filippov1988,
  author = {Filippov, Aleksei F.},
  title = {Differential Equations with Discontinuous Righthand Sides},
  publisher = {Kluwer Academic Publishers},
  address = {Dordrecht},
  year = {1988},
  doi = {10.1007/978-94-015-7793-9},
}
@article{karnopp1985,
  author = {Karnopp, Dean},
  title = {Computer simulation of stick-slip friction in mechanical dynamic systems},
  journal = {Journal of Dynamic Systems, Measurement, and Control},
  volume = {107},
  number = {1},
  pages = {100--103},
  year = {1985},
  doi = {10.1115/1.3140698},
}
@book{hairer1996,
  author = {Hairer, Ernst and Wanner, Gerhard},
  title = {Solving Ordinary Differential Equations II: Stiff and Differential-Algebraic Problems},
  edition = {2},
  publisher = {Springer},
  address = {Berlin},
  year = {1996},
  doi = {10.1007/978-3-642-05221-7},
}
@book{hairer1993,
  author = {Hairer, Ernst and N{\o}rsett, Syvert P. and Wanner, Gerhard},
  title = {Solving Ordinary Differential Equations I: Nonstiff Problems},
  edition = {2},
  publisher = {Springer},
  address = {Berlin},
  year = {1993},
  doi = {10.1007/978-3-540-78862-1},
}
@book{biegler2010,
  author = {Biegler, Lorenz T.},
  title = {Nonlinear Programming: Concepts, Algorithms, and Applications to Chemical Processes},
  publisher = {SIAM},
  address = {Philadelphia},
  year = {2010},
  doi = {10.1137/1.9780898719383},
}
@article{andersson2019,
  author = {Andersson, Joel A. E. and Gillis, Joris and Horn, Greg and Rawlings, James B. and Diehl, Moritz},
  title = {{CasADi}: a software framework for nonlinear optimization and optimal control},
  journal = {Mathematical Programming Computation},
  volume = {11},
  pages = {1--36},
  year = {2019},
  doi = {10.1007/s12532-018-0139-4},
}
@article{waechter2006,
  author = {W{\"a}chter, Andreas and Biegler, Lorenz T.},
  title = {On the implementation of an interior-point filter line-search algorithm for large-scale nonlinear programming},
  journal = {Mathematical Programming},
  volume = {106},
  pages = {25--57},
  year = {2006},
  doi = {10.1007/s10107-004-0559-y},
}
@article{meurer2017,
  author = {Meurer, Aaron and Smith, Christopher P. and Paprocki, Mateusz and others},
  title = {{SymPy}: symbolic computing in {Python}},
  journal = {PeerJ Computer Science},
  volume = {3},
  pages = {e103},
  year = {2017},
  doi = {10.7717/peerj-cs.103},
}
@inproceedings{lam2015,
  author = {Lam, Siu Kwan and Pitrou, Antoine and Seibert, Stanley},
  title = {Numba: a {LLVM}-based {Python} {JIT} compiler},
  booktitle = {Proceedings of the Second Workshop on the LLVM Compiler Infrastructure in HPC},
  pages = {7:1--7:6},
  year = {2015},
  doi = {10.1145/2833157.2833162},
}
@misc{typst,
  author = {{Typst GmbH}},
  title = {Typst: a markup-based typesetting system},
  year = {2025},
  url = {https://typst.app},
}
@incollection{keller1977,
  author = {Keller, Herbert B.},
  title = {Numerical solution of bifurcation and nonlinear eigenvalue problems},
  booktitle = {Applications of Bifurcation Theory},
  editor = {Rabinowitz, Paul H.},
  publisher = {Academic Press},
  address = {New York},
  pages = {359--384},
  year = {1977},
}
@book{dibernardo2008,
  author = {di Bernardo, Mario and Budd, Chris J. and Champneys, Alan R. and Kowalczyk, Piotr},
  title = {Piecewise-smooth Dynamical Systems: Theory and Applications},
  publisher = {Springer},
  address = {London},
  year = {2008},
  doi = {10.1007/978-1-84628-708-4},
}
@article{haimes1971,
  author = {Haimes, Yacov Y. and Lasdon, Leon S. and Wismer, David A.},
  title = {On a bicriterion formulation of the problems of integrated system identification and system optimization},
  journal = {IEEE Transactions on Systems, Man, and Cybernetics},
  volume = {SMC-1},
  number = {3},
  pages = {296--297},
  year = {1971},
  doi = {10.1109/TSMC.1971.4308298},
}
@article{gabrielli1950,
  author = {Gabrielli, Giuseppe and von K{\'a}rm{\'a}n, Theodore},
  title = {What price speed? Specific power required for propulsion of vehicles},
  journal = {Mechanical Engineering},
  volume = {72},
  pages = {775--781},
  year = {1950},
}
@article{virtanen2020,
  author = {Virtanen, Pauli and Gommers, Ralf and Oliphant, Travis E. and others},
  title = {{SciPy} 1.0: fundamental algorithms for scientific computing in {Python}},
  journal = {Nature Methods},
  volume = {17},
  pages = {261--272},
  year = {2020},
  doi = {10.1038/s41592-019-0686-2},
}
"""


def part_of(key: str) -> str:
    """The part (``model``, ``reproduction``, ``new``, ``appendix``) a section goes in."""
    if key in APPENDIX_KEYS:
        return "appendix"
    for part, _, keys in PARTS:
        if key in keys:
            return part
    return "new"


def _plural(count: int, singular: str, plural: str | None = None) -> str:
    """``1 check``, ``2 checks``: sentences from data agree with the data."""
    return f"{count} {singular if count == 1 else (plural or singular + 's')}"


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)


def findings(results: Mapping[str, Section]) -> list[str]:
    """The main findings, one sentence each, from the numbers the sections computed."""
    n = markup.number
    items: list[str] = []
    derivation = results.get("derivation")
    if derivation and "checks" in derivation.numbers:
        checks = derivation.numbers["checks"]
        items.append(
            f"The SymPy derivation passes {sum(checks.values())} of "
            f"{_plural(len(checks), 'check')} against the paper's equations and printed "
            "values (@sec-derivation)."
        )
    table1 = results.get("table1")
    if table1 and "table1" in table1.numbers:
        verdict = (
            "reproduces"
            if table1.numbers.get("table1_digits_reproduced")
            else "does *not* reproduce"
        )
        items.append(
            f"The paper's method (smoothed Coulomb friction, $eta = 10^4$) {verdict} every "
            "printed digit of the paper's Table 1 once its rows labelled 1.59 and 1.94 are "
            'run at $Omega_2$ and $Omega_"max"$ unrounded (@tab-table1).'
        )
        figure10 = table1.numbers.get("figure10")
        if figure10:
            items.append(_figure10_finding(figure10))
    beyond = results.get("beyond")
    if beyond and "eta_convergence" in beyond.numbers:
        gap = beyond.numbers["eta_convergence"].get("1.30", {}).get("gap", {}).get("1e+04")
        if _finite(gap):
            items.append(
                "Exact stick-slip against the paper's smoothing: at $Omega = 1.3$ the smoothed "
                f"$X_p$ is off by {n(gap, 4)} at $eta = 10^4$, and below $Omega_1$ the "
                "smoothed box creeps where the real one sticks (@sec-beyond)."
            )
    maps = results.get("maps")
    if maps and "stribeck_gain" in maps.numbers:
        gain = maps.numbers["stribeck_gain"].get("Xp, no backward", {})
        if gain.get("points") and _finite(gain.get("median_ratio")):
            items.append(
                f"Stribeck friction ($delta = 2$) raises $X_p$ by a median "
                f"{n(100 * (gain['median_ratio'] - 1), 0)}~% over the working region and its "
                f"largest value by {n(100 * (gain['max_ratio'] - 1), 0)}~% (the paper: "
                '"about 25%"; @tab-stribeck-gain).'
            )
    static = _static_friction_numbers(results)
    if static:
        items.append(
            f"Static friction above kinetic ($mu_s = {static['mu_static']:g}$, "
            f"$mu = {static['mu']:g}$) delays the start of motion to "
            f"$Omega_1(mu_s) = {n(static['omega1'], 3)}$"
            + (
                ", as the paper's Eq. (11) with $mu_s$ predicts"
                if static["agrees"]
                else " by the paper's Eq. (11) with $mu_s$, which the exact solver does *not* confirm"
            )
            + f", and changes $X_p$ by {n(static['change_1.30'], 1, signed=True)}~% at "
            f"$Omega = 1.3$ and {n(static['change_1.70'], 1, signed=True)}~% at $Omega = 1.7$ "
            "(@tab-static-friction)."
        )
    atlas = _atlas_numbers(results)
    if atlas:
        items.append(
            "The steady state's mode boundaries, continued across the $(Omega, beta)$ and "
            "$(Omega, mu)$ planes, fall on the paper's $Omega_1$, $Omega_2$ and "
            f'$Omega_"max"$ to within {markup.scientific(atlas["worst_gap"])}'
            + (
                f"; below $mu approx {n(atlas['no_stick_mu'], 2)}$ the steady motion never "
                "sticks, where the paper's $k = 5$ maps still show a transient"
                if _finite(atlas.get("no_stick_mu"))
                else ""
            )
            + " (@sec-steady_atlas)."
        )
    ocp = results.get("optimal_control")
    if ocp and "coulomb" in ocp.numbers:
        summary = ocp.numbers["coulomb"].get("summary", {})
        gain = summary.get("gain_over_constant_speed")
        problem = summary.get("problem", {})
        if _finite(gain) and problem:
            verified = "verified" if summary.get("verification_passed") else "*not verified*"
            items.append(
                "A time-varying rotor speed with the same mean "
                f"({problem['omega']:g}) moves the box {n(gain, 2)} times as far per "
                "period as constant speed (Coulomb friction, "
                f"$w <= {problem['w_max']:g}$, $|u| <= {problem['u_max']:g}$; "
                f"{verified} by exact re-simulation from rest, @tab-ocp)."
            )
    energy = _energy_numbers(results)
    if energy:
        items.append(
            "With a DC gear motor as the drive, the cheapest verified gait has a cost of "
            f"transport of {n(energy['cheapest_cot'], 3)} at $V_p = {n(energy['cheapest_vp'], 3)}$, "
            f"against {n(energy['constant_cot'], 3)} for the cheapest constant speed and "
            f"{n(energy['speed_cot'], 3)} for the speed optimum at "
            f"$V_p = {n(energy['speed_vp'], 3)}$ (@sec-energy)."
        )
    return items


def _static_friction_numbers(results: Mapping[str, Section]) -> dict[str, Any]:
    """The largest static coefficient of the static-friction study, with its figures."""
    beyond = results.get("beyond")
    study = beyond.numbers.get("static_friction", {}) if beyond else {}
    by_mu = study.get("by_mu_static") or {}
    if len(by_mu) < 2:
        return {}
    key = max(by_mu, key=float)
    top = by_mu[key]
    change = study.get("Xp_change_percent_at_top", {})
    values = {
        "mu": study.get("mu"),
        "mu_static": float(key),
        "omega1": top.get("omega1"),
        "change_1.30": change.get("1.30"),
        "change_1.70": change.get("1.70"),
    }
    if not all(_finite(v) for v in values.values()):
        return {}
    base = by_mu[min(by_mu, key=float)].get("regime", {}).get("1.70", "")
    stops = "backward" in base and "backward" not in top.get("regime", {}).get("1.70", "")
    return {
        **values,
        "agrees": bool(study.get("onset_agrees_with_omega1")),
        "stops_backward": stops,
    }


def _atlas_numbers(results: Mapping[str, Section]) -> dict[str, Any]:
    """The atlas's largest gap to the paper's limits and the no-stick region's top mu."""
    section = results.get("steady_atlas")
    atlas = section.numbers.get("atlas", {}) if section else {}
    gaps = [
        row["max_gap"]
        for plane in atlas.values()
        for row in plane.get("paper_comparison", [])
        if _finite(row.get("max_gap"))
    ]
    if not gaps:
        return {}
    no_stick = [
        max(curve["mu"])
        for curve in atlas.get("omega,mu", {}).get("curves", [])
        if "+-" in (curve.get("modes_before"), curve.get("modes_after")) and curve.get("mu")
    ]
    return {"worst_gap": max(gaps), "no_stick_mu": max(no_stick) if no_stick else math.nan}


def _energy_numbers(results: Mapping[str, Section]) -> dict[str, Any]:
    """Cost of transport of the cheapest gait, the best constant speed, the speed optimum."""
    section = results.get("energy")
    if not section:
        return {}
    summary = section.numbers.get("summary", {})
    cheapest = section.numbers.get("profiles", {}).get("cheapest", {})
    values = {
        "cheapest_cot": summary.get("min_cost_of_transport"),
        "cheapest_vp": cheapest.get("Vp"),
        "constant_cot": summary.get("constant_speed_best_cost_of_transport"),
        "speed_cot": summary.get("speed_optimum_cost_of_transport"),
        "speed_vp": summary.get("speed_optimum_mean_velocity"),
    }
    return values if all(_finite(v) for v in values.values()) else {}


def _figure10_finding(figure10: Mapping[str, Mapping[str, Any]]) -> str:
    """The finding on the paper's Fig. 10 quotes, from each row's flags."""
    total = len(figure10)
    reproduced = sum(bool(row.get("reproduced")) for row in figure10.values())
    differing = sum(bool(row.get("label_differs")) for row in figure10.values())
    quotes = _plural(total, "quote")
    if reproduced == total:
        text = f"All {quotes} given with the paper's Fig. 10 are reproduced"
        if total == 1:
            text = "The quote given with the paper's Fig. 10 is reproduced"
    else:
        text = f"Only {reproduced} of the {quotes} given with the paper's Fig. 10 are reproduced"
    if differing == 1:
        text += "; 1 of the runs uses a parameter value other than its label names"
    elif differing:
        text += f"; {differing} of the runs use parameter values other than their labels name"
    else:
        text += " at the parameter values their labels name"
    return text + " (@tab-figure10)."


def abstract_markup(results: Mapping[str, Section], gaps: int) -> str:
    """The abstract: what was done, then the main findings in numbers."""
    lead = markup.paragraph(
        "A rigid box on a rough floor is driven by two internal masses revolving in",
        "opposite directions; their inertial forces push the box and modulate the normal",
        "reaction, so that dry friction changes through each revolution and the box walks",
        "forward. We re-derive the model of Starosta and Fritzkowski @starosta2025 with",
        "SymPy, simulate its stick-slip motion both with the paper's smoothed friction and",
        "exactly (true stick phases), map the displacement and mean velocity per period over",
        "the paper's parameter planes, add a static friction coefficient above the kinetic",
        "one, follow the periodic steady state and its mode boundaries through the",
        "parameters, and compute by direct collocation time-varying rotor-speed programs",
        "that maximise the displacement per period without lift-off, or, with a DC motor as",
        "the drive, spend the least battery energy per distance at a given speed.",
    )
    items = findings(results)
    if gaps:
        items.append(
            f"*{_plural(gaps, 'item')} of this build {'is' if gaps == 1 else 'are'} not "
            "available* (#xref(<sec-provenance>))."
        )
    body = lead + "".join(f"- {item}\n" for item in items)
    return "#block(width: 100%, inset: (x: 1.2em))[\n#align(center)[*Abstract*]\n\n" + body + "]\n"


INTRODUCTION = markup.paragraph(
    "Vibration-driven or inertially driven capsule robots move without wheels, legs or",
    "openings: internal masses are moved periodically, and the reaction of the environment",
    "rectifies the oscillation into net motion. The theory goes back to Chernous'ko",
    "@chernousko2005, who studied a body with a movable internal mass on a rough plane and",
    "the optimal motion of that mass. Starosta and Fritzkowski @starosta2025 proposed a",
    "body driven by two particles revolving in opposite directions at a constant speed:",
    "the horizontal inertial force drives the body, the vertical one presses it down or",
    "lifts it, so that friction is low while the body is pushed forward and high while it",
    "is pulled back. They gave the conditions for motion (the characteristic speeds",
    '$Omega_1$, $Omega_2$ and $Omega_"max"$), simulated the motion with smoothed Coulomb',
    "and Stribeck friction, and mapped the displacement per period over the parameter planes.",
) + markup.paragraph(
    "This report is produced by the toolkit `capsule` and does three things. It reproduces",
    "the paper: the equations are derived symbolically and checked against the paper's,",
    "and the paper's tables and figures are regenerated from the derived equations",
    "(#xref(<part-reproduction>)). It extends the model: exact stick-slip in the sense of",
    "Filippov @filippov1988 replaces the smoothed friction and shows where the smoothing",
    "matters; a static friction coefficient above the kinetic one changes when the box",
    "leaves a stick; and the periodic steady state, followed through the parameters by",
    "numerical continuation @keller1977, gives its stability and the boundaries between",
    "its modes of motion @dibernardo2008, to set beside the paper's transient after five",
    "periods and its closed-form limits. And it lets the rotor speed vary in time: an",
    "optimal-control problem, solved by direct collocation with CasADi @andersson2019 and",
    "IPOPT @waechter2006, finds the rotor program that moves the box farthest per period",
    "for a given mean speed and given limits on the speed and the acceleration of the",
    "rotor, and, with a DC gear motor as the drive, the programs that spend the least",
    "energy per distance at each speed (#xref(<part-new>)).",
)

METHODS = "".join(
    [
        "== Equations and code generation\n",
        markup.paragraph(
            "The equations of motion are derived once, by Lagrange's method in SymPy",
            "@meurer2017 (#xref(<sec-derivation>)), and every numerical engine evaluates code",
            "generated from those expressions: numpy and numba @lam2015 for the simulators",
            "and the maps, CasADi for the optimal control. No engine retypes an equation.",
        ),
        "== Smoothed and exact friction\n",
        markup.paragraph(
            'The paper smooths the sign of the velocity, $op("sgn")(V) approx 2/pi',
            "arctan(eta V)$ (the paper's Eqs. 14, 15), and integrates one smooth ODE. The",
            "smoothed equations are stiff for large $eta$; time histories are integrated",
            "with LSODA, and the per-period measures of the tables and maps with a compiled",
            "Radau IIA method of order 5 @hairer1996 with a symbolically derived Jacobian",
            "(the two agree to about $10^(-9)$ in $X_p$). The exact model treats friction as set-valued",
            "@filippov1988: while the box is at rest it stays at rest as long as the",
            "propelling force is within the static-friction limit, $|F_X| <= mu N$, and",
            "otherwise slides against kinetic friction. The exact solver integrates the slip",
            "arcs in closed form for Coulomb friction and with an embedded Runge-Kutta",
            "method of order 8 (DOP853 @hairer1993) for Stribeck friction, and locates the",
            "transitions between stick and slip as events, in the spirit of Karnopp's",
            "stick-slip model @karnopp1985 but without its velocity window.",
        ),
        "== Parameter maps\n",
        markup.paragraph(
            "The maps evaluate the displacement $X_p$ and the mean velocity $V_p$ of one",
            "period at every point of the paper's parameter grids with compiled kernels",
            "(numba), in parallel, and record each point's regime (rest, forward, forward",
            "and backward slip, lift-off), so that lift-off is never shown as a number.",
        ),
        "== Optimal rotor programs\n",
        markup.paragraph(
            "The rotor angle becomes a state with the angular acceleration $u$ as control.",
            "The period is split into phases of stick, forward slip and backward slip with",
            "free durations, each transcribed by Radau collocation @biegler2010; in a stick",
            "phase the box is at rest and the static-friction limit is a constraint, so no",
            "smoothing is needed. The normal reaction is kept non-negative between the",
            "collocation points as well. Several phase sequences and starting points are",
            "solved, and each candidate's rotor program is re-simulated from rest with the",
            "exact solver: only a periodic motion the box actually settles into counts.",
        ),
        "== Steady states, continuation and mode boundaries\n",
        markup.paragraph(
            "A periodic steady state is a fixed point of the period map, which takes the",
            "velocity at the start of a revolution to the velocity one revolution later; it",
            "is computed on the exact stick-slip solutions, and the derivative of that map at",
            "the fixed point is the orbit's Floquet multiplier @dibernardo2008 (0 when the",
            "orbit sticks, since a stick phase forgets the velocity). The steady state is",
            "followed in a parameter by pseudo-arclength continuation @keller1977. Where its",
            "mode sequence changes (a stick, forward or backward slip phase appears or",
            "vanishes: a grazing bifurcation of the piecewise-smooth system) the boundary is",
            "located by a bracketing root finder on the grazing margin, and it is then",
            "continued as a curve in a second parameter, not read off a grid.",
        ),
        "== Energy-optimal gaits\n",
        markup.paragraph(
            "For the energy study the rotor is driven by a DC gear motor: armature",
            "resistance and back-EMF, a gear with its efficiency, and no regeneration, so",
            "that braking costs energy too. The cost of transport, the battery energy per",
            "distance over the total weight @gabrielli1950, is minimised by the same",
            "collocation with the mean velocity imposed as a constraint, lowered step by",
            "step from the speed optimum (the $epsilon$-constraint method @haimes1971); every",
            "point of the front is re-simulated by the exact solver and its energy balance",
            "checked.",
        ),
        "== Typesetting\n",
        markup.paragraph(
            "The report is typeset with Typst @typst; the equations are printed from the",
            "SymPy expressions, and the figures are drawn with matplotlib from the computed",
            "data, which is saved beside the report with the parameters and the version",
            "that made it.",
        ),
    ]
)


def conclusions_markup(results: Mapping[str, Section]) -> str:
    """Conclusions: what the numbers of the sections mean, then the limits of the model."""
    n = markup.number
    points: list[str] = []
    derivation = results.get("derivation")
    table1 = results.get("table1")
    if derivation and "checks" in derivation.numbers and table1 and "table1" in table1.numbers:
        checks = derivation.numbers["checks"]
        passed = sum(checks.values())
        agree = "agree with" if passed == len(checks) else "differ in places from"
        digits = table1.numbers.get("table1_digits_reproduced")
        points.append(
            f"*Reproduction.* The derived equations {agree} the paper's ({passed} of "
            f"{_plural(len(checks), 'check')} pass). "
            + (
                "The paper's printed displacements and velocities follow from its smoothed "
                "friction law, provided the rows labelled 1.59 and 1.94 are read as "
                '$Omega_2$ and $Omega_"max"$ unrounded: the labels are rounded values of the '
                "speeds actually run."
                if digits
                else "The paper's printed Table 1 is not reproduced to every digit "
                "(#xref(<tab-table1>))."
            )
        )
    beyond = results.get("beyond")
    convergence = beyond.numbers.get("eta_convergence", {}).get("1.30", {}) if beyond else {}
    gap = convergence.get("gap", {}).get("1e+04")
    slope = convergence.get("loglog_slope")
    exact_xp = convergence.get("exact_Xp")
    if _finite(gap) and _finite(slope) and _finite(exact_xp) and slope < 0 and exact_xp > 0:
        needed = 1e4 * (1e-4 / gap) ** (1 / slope)
        points.append(
            "*Smoothing matters where the box sticks.* At $Omega = 1.3$, where the box is at "
            "rest for much of the period, the smoothed law with $eta = 10^4$ is off in "
            f"$X_p$ by {n(100 * gap / exact_xp, 1)}~%, because the smoothed box creeps "
            f"instead of sticking. The error falls only as $eta^({n(slope, 2)})$: an error "
            f"of $10^(-4)$ would need $eta approx$ {markup.scientific(needed, 0)}, "
            "where the smoothed equations are very stiff. The exact stick-slip solver has no "
            "such parameter and is also the faster one."
        )
    maps = results.get("maps")
    gain = maps.numbers.get("stribeck_gain", {}).get("Xp, no backward", {}) if maps else {}
    if gain.get("points") and _finite(gain.get("median_ratio")) and _finite(gain.get("max_ratio")):
        points.append(
            "*Stribeck friction helps, more than its peak suggests.* With $delta = 2$ the "
            "largest $X_p$ of the working region rises by "
            f'{n(100 * (gain["max_ratio"] - 1), 0)}~%, the paper\'s "about 25%", but point '
            f"by point the gain is larger: a median of {n(100 * (gain['median_ratio'] - 1), 0)}~% "
            "over the points where the box moves forward only. The peaks, which a reader of "
            "the paper's maps compares, rise least."
        )
    static = _static_friction_numbers(results)
    if static:
        points.append(
            "*Static friction moves the start of motion.* "
            f"A static coefficient $mu_s = {static['mu_static']:g}$ above the kinetic "
            f"$mu = {static['mu']:g}$ moves it to "
            f"$Omega_1(mu_s) = {n(static['omega1'], 3)}$, the paper's Eq. (11) with $mu_s$, "
            f"and changes $X_p$ by {n(static['change_1.30'], 1, signed=True)}~% at "
            f"$Omega = 1.3$ and {n(static['change_1.70'], 1, signed=True)}~% at "
            "$Omega = 1.7$"
            + (", where it stops the backward slip" if static["stops_backward"] else "")
            + f" ({markup.xref('tab-static-friction', 'static friction')})."
        )
    atlas = _atlas_numbers(results)
    if atlas:
        points.append(
            "*The paper's limits are exact boundaries of the steady state.* Continued as "
            "curves, the start of motion, of backward slip and lift-off lie on $Omega_1$, "
            f'$Omega_2$ and $Omega_"max"$ to {markup.scientific(atlas["worst_gap"])} in $Omega$. '
            "The steady state has boundaries the closed-form limits miss"
            + (
                f": below $mu approx {n(atlas['no_stick_mu'], 2)}$ it never sticks, "
                "converges slowly from rest, and the paper's maps after five periods show a "
                "transient there"
                if _finite(atlas.get("no_stick_mu"))
                else ""
            )
            + f" ({markup.xref('sec-steady_atlas', 'the steady-state section')})."
        )
    ocp = results.get("optimal_control")
    summary = ocp.numbers.get("coulomb", {}).get("summary", {}) if ocp else {}
    ratio = summary.get("gain_over_constant_speed")
    if _finite(ratio) and summary.get("problem"):
        problem = summary["problem"]
        points.append(
            "*A varying rotor speed walks much farther.* At the same mean speed "
            f"({problem['omega']:g}) and within $w <= {problem['w_max']:g}$, "
            f"$|u| <= {problem['u_max']:g}$, the optimal rotor program moves the box "
            f"{n(ratio, 2)} times as far per period as constant speed, without lift-off "
            "(#xref(<sec-optimal_control>)). The rotor is a control input worth shaping, not "
            "just a speed to choose."
        )
    energy = _energy_numbers(results)
    if energy and energy["speed_cot"] > 0 and energy["speed_vp"] > 0:
        points.append(
            "*Speed costs energy.* With a DC gear motor, the fastest program costs "
            f"{n(energy['speed_cot'] / energy['cheapest_cot'], 1)} times the energy per "
            "distance of the cheapest verified gait, which gives up "
            f"{n(100 * (1 - energy['cheapest_vp'] / energy['speed_vp']), 0)}~% of the speed; "
            f"the cheapest gait costs {n(energy['cheapest_cot'], 3)} against "
            f"{n(energy['constant_cot'], 3)} at the cheapest admissible constant speed "
            f"({markup.xref('sec-energy', 'the energy section')})."
        )
    out = "".join(f"+ {point}\n" for point in points) + "\n"
    out += markup.paragraph(
        "*Limits of validity.* The box is rigid and moves along one axis without rotation;",
        "the floor is flat and friction is the same in both directions; the results hold",
        "only while the normal reaction is non-negative, and a lift-off is reported as such,",
        "not continued. The speed-optimal rotor programs assume a drive able to follow any",
        "acceleration within its bound; the energy-optimal gaits are those of one DC gear",
        "motor with a quasi-static armature, without regeneration. Stability is that of the",
        "periodic motions at constant speed and of the optimal programs (their Floquet",
        "multipliers); the friction coefficients are constants, not fitted to a surface.",
    )
    return out


def _source_date(provenance: Mapping[str, Any]) -> str:
    """The date printed on the title page: the commit's date, so one commit gives one PDF."""
    date = provenance.get("commit_date")
    return str(date) if date else "undated (not built from a git checkout)"


def document_markup(
    sections: Sequence[Section],
    provenance: Mapping[str, Any],
    *,
    title: str,
    subtitle: str,
    mode: str,
    paper_index: str,
) -> str:
    """The whole Typst document: front matter, the parts with their sections, back matter."""
    results = {section.key: section for section in sections}
    gaps = sum(len(section.missing) for section in sections)
    body = [
        '#import "template.typ": *\n',
        "#show: report.with(",
        f"  title: {markup.string(title)},",
        f"  subtitle: {markup.string(subtitle)},",
        f"  version: {markup.string(provenance.get('version', 'unknown'))},",
        f"  commit: {markup.string(provenance.get('commit_short', 'unknown'))},",
        f"  date: {markup.string(_source_date(provenance))},",
        f"  mode: {markup.string(mode)},",
        ")\n",
        abstract_markup(results, gaps),
        "#outline(depth: 2, indent: auto)\n",
        "= Introduction <sec-introduction>\n",
        INTRODUCTION,
    ]
    by_part: dict[str, list[Section]] = {}
    for section in sections:
        by_part.setdefault(part_of(section.key), []).append(section)
    for part, heading, _ in PARTS:
        members = by_part.get(part, [])
        if not members:
            continue
        if part == "model":
            # One section: it is the part itself, at the top heading level.
            for section in members:
                body.append(f"= {section.title} <sec-{section.key}>\n")
                body.append(section.markup.rstrip() + "\n\n")
            body.append("= Methods <sec-methods>\n")
            body.append(METHODS)
            continue
        # The previous part's floating figures are placed before this part begins.
        body.append("#place.flush()\n")
        body.append(f"= {heading} <part-{part}>\n")
        body.append("#[\n#set heading(offset: 1)\n")
        for index, section in enumerate(members):
            # A section's floating figures stay within it: they may move to the top or the
            # bottom of a page, never past the next section's heading.
            if index:
                body.append("#place.flush()\n")
            body.append(f"= {section.title} <sec-{section.key}>\n")
            body.append(section.markup.rstrip() + "\n\n")
        body.append("]\n")
    if "model" not in by_part:
        body += ["= Methods <sec-methods>\n", METHODS]
    body.append("#place.flush()\n")  # the last section's figures before the conclusions
    body.append("= Conclusions <sec-conclusions>\n")
    body.append(conclusions_markup(results))
    body.append(
        f'#bibliography({markup.string(BIBLIOGRAPHY_FILE)}, title: [References], style: "ieee")\n'
    )
    body.append("#show: appendix\n")
    for section in by_part.get("appendix", []):
        body.append(f"= {section.title} <sec-{section.key}>\n")
        body.append(section.markup.rstrip() + "\n\n")
    body.append("= Where the paper's figures and tables appear <sec-paper-index>\n")
    body.append(paper_index)
    records = [s for s in sections if s.appendix.strip() and part_of(s.key) != "appendix"]
    if records:  # last: what only a reader who reruns the computations needs
        body.append("= How the results were computed <sec-records>\n")
        for section in records:
            body.append(f"== {section.title} <sec-records-{section.key}>\n")
            body.append(section.appendix.rstrip() + "\n\n")
    return "\n".join(body)
