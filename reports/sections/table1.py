"""Section: Table 1 and the Figure 10 quotes (placeholder until its capability lands)."""

from __future__ import annotations

from reports.sections import BuildContext, Section, require

KEY = "table1"
TITLE = "Table 1 and the Figure 10 quotes"


def build(ctx: BuildContext) -> Section:
    require("capsule.simulate")
    return Section(KEY, TITLE, "")
