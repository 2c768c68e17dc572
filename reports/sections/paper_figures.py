"""Section: The paper's figures regenerated (placeholder until its capability lands)."""

from __future__ import annotations

from reports.sections import BuildContext, Section, require

KEY = "paper_figures"
TITLE = "The paper's figures regenerated"


def build(ctx: BuildContext) -> Section:
    require("capsule.figures")
    return Section(KEY, TITLE, "")
