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
    ("new", "New results", ("beyond", "optimal_control")),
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
    return items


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
        "the paper's parameter planes, and compute time-varying rotor-speed programs that",
        "maximise the displacement per period without lift-off by direct collocation.",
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
    "(#xref(<part-reproduction>)). It replaces the smoothed friction by exact stick-slip in the",
    "sense of Filippov @filippov1988, which shows where the smoothing matters, and adds the",
    "periodic steady state to the paper's transient after five periods. And it lets the",
    "rotor speed vary in time: an optimal-control problem, solved by direct collocation",
    "with CasADi @andersson2019 and IPOPT @waechter2006, finds the rotor program that",
    "moves the box farthest per period for a given mean speed and given limits on the",
    "speed and the acceleration of the rotor (#xref(<part-new>)).",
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
    out = "".join(f"+ {point}\n" for point in points) + "\n"
    out += markup.paragraph(
        "*Limits of validity.* The box is rigid and moves along one axis without rotation;",
        "the floor is flat and friction is the same in both directions; the results hold",
        "only while the normal reaction is non-negative, and a lift-off is reported as such,",
        "not continued. The rotor programs assume a drive able to follow any acceleration",
        "within its bound; a motor's torque, voltage and current limits, and the energy a",
        "program costs, are not modelled here, nor is the stability of the periodic motions",
        "beyond checking that the box settles into them from rest.",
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
        body.append(f"= {heading} <part-{part}>\n")
        body.append("#[\n#set heading(offset: 1)\n")
        for section in members:
            # A section's floating figures stay within it: they may move to the top or the
            # bottom of a page, never past the next section's heading.
            body.append("#place.flush()\n")
            body.append(f"= {section.title} <sec-{section.key}>\n")
            body.append(section.markup.rstrip() + "\n\n")
        body.append("]\n")
    if "model" not in by_part:
        body += ["= Methods <sec-methods>\n", METHODS]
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
    return "\n".join(body)
