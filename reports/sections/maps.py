"""Section: Parameter maps (placeholder until its capability lands)."""

from __future__ import annotations

from reports.sections import BuildContext, Section, require

KEY = "maps"
TITLE = "Parameter maps"


def build(ctx: BuildContext) -> Section:
    require("capsule.maps")
    return Section(KEY, TITLE, "")
