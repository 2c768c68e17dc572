"""Section: Table 1 and the Figure 10 quotes, paper against smoothed against exact.

Table 1 (paper, Sec. 4): Coulomb friction, mu = 0.4, beta = 0.3, zero initial
conditions, k = 2, smoothed with eta = 1e4. Its rows labelled 1.59 and 1.94 are
Omega2 and Omegamax unrounded (their tau_p, 3.96 and 3.24, say so); both the labelled
and the unrounded speeds are simulated here, so the reader sees which one the paper ran.
The Figure 10 quotes come from ``capsule.paper_cases`` (the simulator's record of what
parameters the paper's runs used).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from typing import Any

from capsule.limits import characteristic_limits
from capsule.parameters import Parameters
from derivation import paper
from reports import markup
from reports.sections import BuildContext, Section

KEY = "table1"
TITLE = "The paper's Table 1 and the quotes with its Fig. 10"

BASIC = Parameters()  # the paper's basic dataset (Eq. 8): Coulomb, mu 0.4, beta 0.3
K = 2


def _run(simulate: Any, params: Parameters, solver: str, k: int = K) -> dict[str, Any]:
    result = simulate(params, solver=solver, k=k, record=False)
    return {
        "tau_p": result.tau_p,
        "Xp": result.Xp,
        "Vp": result.Vp,
        "regime": None if result.regime is None else result.regime.value,
        "status": result.status,
        "message": result.message,
    }


def _diff(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)):
        return None
    return a - b


def table1_rows(simulate: Any) -> list[dict[str, Any]]:
    """Each paper row: the speed it was labelled with and the speed it was run at."""
    limits = characteristic_limits(BASIC.mu, BASIC.beta)
    actual = {1.30: 1.3, 1.59: limits["omega2"], 1.70: 1.7, 1.94: limits["omega_max"]}
    rows = []
    for label, (tau_p, xp, vp) in sorted(paper.TABLE1.items()):
        omega = float(actual[label])
        params = BASIC.replace(omega=omega)
        row: dict[str, Any] = {
            "label": label,
            "omega": omega,
            "omega_name": {1.59: "Omega2", 1.94: "Omegamax"}.get(label, f"{label}"),
            "paper": {"tau_p": tau_p, "Xp": xp, "Vp": vp},
            "smoothed": _run(simulate, params, "smoothed"),
            "exact": _run(simulate, params, "exact"),
        }
        if not math.isclose(omega, label):
            labelled = BASIC.replace(omega=label)
            row["smoothed_at_label"] = _run(simulate, labelled, "smoothed")
        rows.append(row)
    return rows


def _table1_markup(rows: list[dict[str, Any]]) -> str:
    n = markup.number
    main_rows = []
    for row in rows:
        p, s, e = row["paper"], row["smoothed"], row["exact"]
        if row["label"] in (1.30, 1.70):
            omega_cell = n(row["omega"], 2)
        else:
            name = "Omega_2" if row["label"] == 1.59 else 'Omega_"max"'
            omega_cell = f"{n(row['omega'], 6)} (${name}$)"
        main_rows.append(
            [
                n(row["label"], 2),
                omega_cell,
                n(p["tau_p"], 2),
                n(s["tau_p"], 4),
                n(p["Xp"], 3),
                n(s["Xp"], 4),
                n(e["Xp"], 4),
                n(p["Vp"], 3),
                n(s["Vp"], 4),
                n(e["Vp"], 4),
            ]
        )
    header = ["label", "run at", "paper", "here"] + ["paper", "smoothed", "exact"] * 2
    groups = [("$Omega$", 2), ("$tau_p$", 2), ("$X_p$", 3), ("$V_p$", 3)]
    out = markup.table(
        header,
        main_rows,
        groups=groups,
        caption="Table 1 of the paper reproduced: Coulomb friction, $mu = 0.4$, "
        "$beta = 0.3$, $X(0) = V(0) = 0$, $alpha_0 = 0$, measured period $k = 2$ (the paper's Eq. 16). "
        "Smoothed: the paper's Eq. (14) with $eta = 10^4$ (the paper's method); exact: stick-slip "
        "(Filippov), the limit $eta -> infinity$.",
        label="tab-table1",
    )
    # The smoothed values rounded to the paper's digits: a column of zeros says nothing a
    # sentence cannot, so the table shows the difference only where one is left.
    paper_differences = [
        (_diff(round(r["smoothed"]["Xp"], 3), r["paper"]["Xp"]),
         _diff(round(r["smoothed"]["Vp"], 3), r["paper"]["Vp"]))
        for r in rows
    ]  # fmt: skip
    all_digits = all(d == 0 for pair in paper_differences for d in pair)
    diff_rows = []
    for row, (xp_paper, vp_paper) in zip(rows, paper_differences, strict=True):
        s_, e = row["smoothed"], row["exact"]
        at_label = row.get("smoothed_at_label")
        cells = [n(row["label"], 2)]
        if not all_digits:
            cells += [n(xp_paper, 3, signed=True), n(vp_paper, 3, signed=True)]
        cells += [
            markup.scientific(_diff(e["Xp"], s_["Xp"])),
            markup.scientific(_diff(e["Vp"], s_["Vp"])),
            n(at_label["tau_p"], 2) if at_label else "(same)",
            n(at_label["Xp"], 3) if at_label else "(same)",
        ]
        diff_rows.append(cells)
    header = ["label", "$X_p$", "$V_p$", "$tau_p$", "$X_p$"]
    groups = [("", 1), ("exact − smoothed", 2), ("at the label", 2)]
    if all_digits:
        lead = (
            "Differences. The smoothed values, rounded to the paper's digits, equal the "
            "paper's in every row (a difference of 0 in $X_p$ and $V_p$); "
        )
    else:
        header[1:1] = ["$X_p$", "$V_p$"]
        groups[1:1] = [("smoothed − paper", 2)]
        lead = "Differences. The smoothed values rounded to the paper's digits, minus the paper's; "
    out += markup.table(
        header,
        diff_rows,
        groups=groups,
        caption=lead + "exact minus smoothed (the cost of the smoothing: the smoothed box "
        "creeps where the exact one sticks); and, for the rows labelled 1.59 and 1.94, the "
        "smoothed run at the labelled speed itself, to compare with the paper's $tau_p$ and "
        "$X_p$.",
        label="tab-table1-diff",
    )
    return out


def _figure10_markup(ctx: BuildContext, simulate: Any) -> tuple[str, dict[str, Any]]:
    """The Figure 10 quotes, with the parameters ``capsule.paper_cases`` found they need."""
    from capsule.paper_cases import FIGURE10_CASES

    n = markup.number
    rows, numbers, notes = [], {}, []
    for case in FIGURE10_CASES:
        params = case.parameters
        smoothed = _run(simulate, params, "smoothed", case.k)
        exact = _run(simulate, params, "exact", case.k)
        at_label = _at_label(simulate, case)
        named = _label_value(case)
        label_differs = named is not None and not math.isclose(
            named[1], getattr(params, named[0]), abs_tol=1e-12
        )
        numbers[case.label] = {
            "parameters": params.as_dict(),
            "k": case.k,
            "paper": {"Xp": case.Xp, "Vp": case.Vp},
            "smoothed": smoothed,
            "exact": exact,
            "at_label": at_label,
            "note": case.note,
            # The smoothed run (the paper's method) gives every quoted digit.
            "reproduced": all(
                _rounds_to(smoothed[key], quoted)
                for key, quoted in (("Xp", case.Xp), ("Vp", case.Vp))
                if quoted is not None
            ),
            "label_names": None if named is None else {named[0]: named[1]},
            "label_differs": label_differs,
        }
        # The list under the verdict names exactly the runs the verdict counts.
        if case.note and label_differs:
            notes.append(f"- {markup.caption_symbols(case.label)}: {markup.symbols(case.note)}\n")
        label_cell = "–"
        if at_label is not None:
            label_cell = (
                "lift-off"
                if at_label["Xp"] is None or not math.isfinite(at_label["Xp"])
                else n(at_label["Xp"], 3)
            )
        rows.append(
            [
                markup.caption_symbols(case.label),
                f"{n(params.omega, 2)}, {n(params.beta, 2)}",
                n(case.Xp, 3),
                n(smoothed["Xp"], 4),
                n(exact["Xp"], 4),
                n(case.Vp, 3),
                n(smoothed["Vp"], 4),
                n(exact["Vp"], 4),
                label_cell,
            ]
        )
    out = markup.table(
        ["quote", "$Omega$, $beta$ run", *(["paper", "smoothed", "exact"] * 2), "$X_p$"],
        rows,
        groups=[("", 2), ("$X_p$", 3), ("$V_p$", 3), ("at label", 1)],
        caption="The values quoted with the paper's Fig. 10 (its Sec. 4) and the parameters that "
        "reproduce them (found by the simulator, `capsule.paper_cases`): Coulomb, "
        f"$mu = 0.4$, smoothed with $eta = 10^4$, $k = {FIGURE10_CASES[0].k}$. The last "
        "column runs the value the label names (for $beta_2 approx 0.24$ that is the value run).",
        label="tab-figure10",
    )
    out += markup.paragraph(_figure10_verdict(numbers))
    out += "".join(notes) + "\n"
    ctx.paper_item("Fig. 10 quotes", "tab-figure10")
    return out, numbers


def _rounds_to(value: float | None, quoted: float) -> bool:
    """``value`` printed with the quoted number of decimals equals ``quoted``."""
    if value is None or not math.isfinite(value):
        return False
    text = repr(float(quoted))
    decimals = len(text.split(".")[1]) if "." in text else 0
    return round(value, decimals) == quoted


def _label_value(case: Any) -> tuple[str, float] | None:
    """The parameter and value a label names ("Ωmax ≈ 1.94" -> ("omega", 1.94)), if any."""
    match = re.match(r"\s*([ΩβΩ])\S*\s*≈\s*([0-9.]+)", case.label)
    if match is None:
        return None
    return ("omega" if match.group(1) in "ΩΩ" else "beta"), float(match.group(2))


def _at_label(simulate: Any, case: Any) -> dict[str, Any] | None:
    """Run the value the label names ("Ωmax ≈ 1.94" -> Omega = 1.94), if it names one."""
    named = _label_value(case)
    if named is None:
        return None
    params = case.parameters.replace(**{named[0]: named[1]})
    return _run(simulate, params, case.solver, case.k)


def _figure10_verdict(numbers: dict[str, dict[str, Any]]) -> str:
    """What the Figure 10 rows show, from their ``reproduced``/``label_differs`` flags."""
    total = len(numbers)
    reproduced = [label for label, row in numbers.items() if row["reproduced"]]
    differing = [label for label, row in numbers.items() if row["label_differs"]]
    if len(reproduced) == total:
        first = f"The smoothed runs reproduce all {total} quotes to the printed digits"
    else:
        missed = [label for label in numbers if label not in reproduced]
        first = (
            f"The smoothed runs reproduce {len(reproduced)} of the {total} quotes to the "
            f"printed digits (not: {markup.text(', '.join(missed))})"
        )
    if differing:
        second = (
            f"; for {len(differing)} of them the run uses a value other than the one its "
            "label names (the label's own value is in the last column):"
        )
    else:
        second = "; every run uses the value its label names:"
    return first + second


def _kernel_settings() -> dict[str, Any]:
    """How the tables' smoothed measures are computed (``BuildContext.kernel_measures``);
    the simulator's LSODA (``smoothed`` settings) draws the time histories."""
    from capsule.kernels import smoothed

    return {
        "method": "Radau IIA, order 5 (capsule.kernels)",
        "rtol": smoothed.RTOL,
        "atol": smoothed.ATOL,
    }


def build(ctx: BuildContext) -> Section:
    from capsule.simulation import simulate
    from capsule.solvers.exact import current_default_options
    from capsule.solvers.smoothed import SmoothedOptions

    rows = table1_rows(functools.partial(ctx.measure, simulate))
    mismatches = [
        f"{row['label']:.2f}"
        for row in rows
        for key, digits in (("tau_p", 2), ("Xp", 3), ("Vp", 3))
        if row["smoothed"][key] is None or round(row["smoothed"][key], digits) != row["paper"][key]
    ]
    if mismatches:
        verdict = (
            "The smoothed solver here does *not* reproduce every printed digit: rows "
            + ", ".join(sorted(set(mismatches)))
            + " differ (see @tab-table1-diff)."
        )
    else:
        verdict = (
            "The smoothed solver here reproduces every printed digit of $tau_p$, $X_p$ and "
            "$V_p$ when the rows labelled 1.59 and 1.94 are run at $Omega_2$ and "
            '$Omega_"max"$ unrounded.'
        )
    differing = []
    for row in rows:
        at_label = row.get("smoothed_at_label")
        if at_label is None:
            continue
        names = [
            name
            for key, digits, name in (("tau_p", 2, "$tau_p$"), ("Xp", 3, "$X_p$"))
            if at_label[key] is None or round(at_label[key], digits) != row["paper"][key]
        ]
        differing.append(
            f"at {row['label']:.2f} "
            + (
                " and ".join(names) + (" differ" if len(names) > 1 else " differs")
                if names
                else "all agree"
            )
        )
    at_label_text = (
        "Run at the labelled speeds themselves, the printed digits are not all reproduced ("
        + "; ".join(differing)
        + "; last two columns of @tab-table1-diff)."
    )
    out = [
        markup.paragraph(
            "The paper integrates its Eq. (7) with the smoothed Coulomb law (its Eq. 14) and",
            "$eta = 10^4$ from rest, and measures the third period ($k = 2$).",
            verdict,
            at_label_text,
        ),
        _table1_markup(rows),
    ]
    ctx.paper_item("Table 1", "tab-table1")
    out.append("== The quotes with the paper's Fig. 10\n")
    fig10, fig10_numbers = _figure10_markup(ctx, functools.partial(ctx.measure, simulate))
    out.append(fig10)
    numbers = {
        "table1": {f"{row['label']:.2f}": row for row in rows},
        "table1_digits_reproduced": not mismatches,
        "figure10": fig10_numbers,
        "figure10_all_reproduced": bool(fig10_numbers)
        and all(row["reproduced"] for row in fig10_numbers.values()),
        "figure10_labels_differing": [
            label for label, row in fig10_numbers.items() if row["label_differs"]
        ],
        "settings": {
            "k": K,
            "eta": 1e4,
            "smoothed": dataclasses.asdict(SmoothedOptions()),
            "smoothed_measures": _kernel_settings(),
            "exact": dataclasses.asdict(current_default_options()),
        },
    }
    return Section(KEY, TITLE, "".join(out), numbers=numbers)
