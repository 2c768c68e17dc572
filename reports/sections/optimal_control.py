"""Section: Optimal rotor-speed profiles (placeholder until its capability lands)."""

from __future__ import annotations

from reports.sections import BuildContext, Section, require

KEY = "optimal_control"
TITLE = "Optimal rotor-speed profiles"


def build(ctx: BuildContext) -> Section:
    require("ocp.solve")
    return Section(KEY, TITLE, "")
