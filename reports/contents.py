"""The report's table of contents: its default sections, in the PDF's order.

Apart from the section API (``reports.sections``), so that the sections, which import
that API, and the list of them do not import each other.
"""

from __future__ import annotations

from reports.sections import SectionBuilder


def default_sections() -> list[SectionBuilder]:
    """The report's sections, in order."""
    from reports.sections import (
        beyond,
        derivation,
        energy,
        hopping,
        identification,
        maps,
        optimal_control,
        paper_figures,
        provenance,
        robust,
        steady_atlas,
        table1,
    )

    return [
        derivation.build,
        table1.build,
        paper_figures.build,
        maps.build,
        beyond.build,
        steady_atlas.build,
        hopping.build,
        optimal_control.build,
        robust.build,
        energy.build,
        identification.build,
        provenance.build,
    ]
