"""Build a report with a section of your own next to the toolkit's sections.

A section is a function ``build(ctx) -> Section``: it saves figures through
``ctx.figure(fig, name, caption)`` (vector PDF beside the report, deterministic),
returns Typst markup and the numbers of its tables (they go to the JSON beside the PDF).
This one plots the propelling force and the normal reaction over one revolution at
constant speed (basic dataset, Eq. 9) for three speeds, from the generated model
functions, and tabulates their extremes.

Run: ``python examples/custom_report_section.py [OUT.pdf]`` (default
``custom_report.pdf``); with ``CAPSULE_EXAMPLES_SMALL=1`` (the smoke test) the report
has the custom section alone: the toolkit's sections are tested by the report's own tests,
and rebuilding them here would only repeat that work.
"""

from __future__ import annotations

import os
import sys

import matplotlib.pyplot as plt
import numpy as np

from derivation.model import numpy_functions
from reports import markup
from reports.build import build_report
from reports.contents import default_sections
from reports.sections import BuildContext, Section


def forces_section(ctx: BuildContext) -> Section:
    """Propelling force and normal reaction against the rotor angle, Eq. (9)."""
    beta = 0.3
    speeds = (1.3, 1.7, 1.94)
    alpha = np.linspace(0.0, 2 * np.pi, 721)
    forces = numpy_functions()["forces"]
    fig, ax = plt.subplots(figsize=(6, 3))
    rows, numbers = [], {}
    for omega in speeds:
        fx, normal = forces(alpha, omega, 0.0, beta)
        ax.plot(alpha, fx, label=f"$F_X$, Ω = {omega}")
        ax.plot(alpha, normal, linestyle="--", label=f"$N$, Ω = {omega}")
        numbers[f"omega={omega}"] = {"max_FX": float(fx.max()), "min_N": float(normal.min())}
        rows.append(
            [markup.number(omega, 2), markup.number(fx.max(), 4), markup.number(normal.min(), 4)]
        )
    ax.set_xlabel("rotor angle α [rad]")
    ax.set_ylabel("force / (M g)")
    ax.legend(loc="best", ncol=3, fontsize=7)
    body = markup.paragraph(
        "Forces over one revolution at constant speed, from the generated model."
    )
    body += ctx.figure(
        fig,
        "custom-forces",
        caption="$F_X$ and $N$ against $alpha$ for $beta = 0.3$ and three speeds (Eq. 9).",
    )
    body += markup.table(
        ["$Omega$", "max $F_X$", "min $N$"],
        rows,
        caption="Extremes of the forces.",
        label="tab-custom-forces",
    )
    return Section(
        "custom_forces", "A custom section: forces over a revolution", body, numbers=numbers
    )


def main() -> None:
    out = sys.argv[1] if len(sys.argv) > 1 else "custom_report.pdf"
    small = os.environ.get("CAPSULE_EXAMPLES_SMALL") == "1"
    sections = [] if small else default_sections()
    result = build_report(out, quick=small, sections=[*sections, forces_section])
    print(f"wrote {result.pdf} ({result.pages} pages); numbers in {result.json_path}")
    print(f"section status: {result.status}")
    if result.failed:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
