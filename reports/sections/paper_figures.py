"""Section: the paper's figures regenerated (Figs. 3-8, 10, 12; the maps 9, 11, 13 are in
the maps section), from ``capsule.figures`` (the simulator's figure functions).

Each figure is drawn with the paper's parameters (the defaults of its ``fig_N``) and
captioned with the sentence ``capsule.figures`` attaches (``figure.caption``), which
states those parameters. A figure whose function is missing or fails stands as a
labelled "not available" paragraph.
"""

from __future__ import annotations

import inspect
import math
from typing import Any

from reports import markup
from reports.sections import BuildContext, Section

KEY = "paper_figures"
TITLE = "The paper's figures regenerated"

# Widths in the text column: narrower where a figure would otherwise fill a little more
# than half a page and leave the rest of it empty (two fit on a page instead of one).
WIDTHS = {"4": "70%", "7": "80%", "8": "85%", "10": "80%", "12": "80%"}

# What each figure shows in the paper (its caption, shortened), for the heading.
PAPER_CAPTIONS = {
    "3": "propelling force and maximum friction force; active and rest phases",
    "4": "characteristic speeds against the friction coefficient; working region",
    "5": "the forces at Omega1, Omega2, Omegamax and Omega = 1.3",
    "6": "friction characteristics smoothed with various eta and delta",
    "7": "time histories for various speeds, Coulomb friction",
    "8": "phase portraits of the Table 1 cases",
    "10": "time histories for modified Omega or beta, Coulomb friction",
    "12": "time histories with Stribeck friction",
}


def _caption(number: str, fig: Any, solver: str = "smoothed") -> str:
    from capsule.outputs import caption_of

    described = (
        _fig10_caption(solver) if number == "10" else markup.caption_symbols(caption_of(fig))
    )
    return f"*Paper Fig. {number}* regenerated. {described}"


def _fig10_runs() -> str:
    """Each case's label (the limit it is named after) and the values it is run at."""
    from capsule.paper_cases import FIGURE10_CASES

    return "; ".join(
        f"{markup.caption_symbols(case.label)}: run at $Omega = {case.parameters.omega:g}$, "
        f"$beta = {case.parameters.beta:g}$"
        for case in FIGURE10_CASES
    )


def _fig10_caption(solver: str) -> str:
    """Fig. 10's runs with each one's own Omega and beta (``capsule.paper_cases``).

    The legend names each case as the paper does, by the limit it approaches
    (``beta_max ~ 0.48``); the run itself sits just below it (``beta = 0.47``: at 0.48 the
    box would lift off). The caption says both, so that a label and the value it is run at
    are not read as two values of one parameter.
    """
    from capsule.paper_cases import FIGURE10_CASES
    from capsule.parameters import Parameters

    base = Parameters()
    runs = _fig10_runs()
    exponent = round(math.log10(base.eta))
    eta = f"10^({exponent})" if math.isclose(base.eta, 10.0**exponent) else f"{base.eta:g}"
    method = f"smoothed with $eta = {eta}$" if solver == "smoothed" else "exact stick-slip"
    changed_beta = sum(case.parameters.beta != base.beta for case in FIGURE10_CASES)
    return (
        f"$X$ and $V$ against $tau$, Coulomb friction, $mu = {base.mu:g}$, {method}, from "
        f"rest: the basic dataset (solid grey: $Omega = {base.omega:g}$, $beta = {base.beta:g}$) "
        f"and the {len(FIGURE10_CASES)} cases of the paper's Sec. 4. Each case is labelled, as in "
        "the paper, by the characteristic value it approaches and is run at the value beside "
        f"the label, just short of it ({runs}): {changed_beta} of them change $beta$, the others "
        f"keep $beta = {base.beta:g}$ and change $Omega$. Their measures against the paper's "
        f"quotes: {markup.xref('tab-figure10', 'the Table 1 section')}."
    )


def _quick_arguments(function: Any) -> dict[str, Any]:
    """``--quick``: time histories from the exact solver (fast); the caption says so."""
    parameters = inspect.signature(function).parameters
    return {"solver": "exact"} if "solver" in parameters else {}


def build(ctx: BuildContext) -> Section:
    from capsule.figures import FIGURES
    from capsule.outputs import caption_of

    out = [
        markup.paragraph(
            "Each figure below is recomputed by `capsule.figures` from the derivation and the",
            "simulator with the parameters the paper states; the caption gives them. Time",
            "histories use the paper's method (smoothed friction, $eta = 10^4$) unless the",
            "caption says otherwise"
            + (" (this quick build draws them with the exact solver)." if ctx.quick else "."),
            f"The maps (the paper's Figs. 9, 11, 13) are in {markup.xref('sec-maps', 'the maps section')}.",
        )
    ]
    numbers: dict[str, Any] = {"figures": {}}
    for number in sorted(PAPER_CAPTIONS, key=int):
        function = FIGURES[number]  # every paper figure has its function (tested)
        kwargs = _quick_arguments(function) if ctx.quick else {}
        fig = function(**kwargs)
        out.append(
            ctx.figure(
                fig,
                f"paper-fig{int(number):02d}",
                _caption(number, fig, kwargs.get("solver", "smoothed")),
                paper_item=f"Fig. {number}",
                width=WIDTHS.get(number, "100%"),
            )
        )
        numbers["figures"][number] = {"caption": caption_of(fig)}
    return Section(KEY, TITLE, "".join(out), numbers=numbers)
