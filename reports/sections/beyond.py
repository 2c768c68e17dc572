"""Section: Beyond the paper (placeholder until its capability lands)."""

from __future__ import annotations

from reports.sections import BuildContext, Section, require

KEY = "beyond"
TITLE = "Beyond the paper"


def build(ctx: BuildContext) -> Section:
    require("capsule.simulate")
    return Section(KEY, TITLE, "")
