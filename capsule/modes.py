"""The one mode alphabet: a contact mode per letter, and cyclic mode sequences.

``+`` forward slip (``V > 0``), ``0`` stick (``V = 0``, Eq. 4), ``-`` backward slip
(``V < 0``). A cyclic sequence of one period is written in its canonical rotation:
starting with a forward slip, then the smallest under ``- < 0 < +`` (``"+0-0"``: forward
slip, stick, backward slip, stick). The steady states (``capsule.steady_state``), the
continuation's boundaries, the optimal control (``ocp``), the result files and the
report all use these letters.
"""

from __future__ import annotations

from collections.abc import Iterable

LETTERS = {1: "+", 0: "0", -1: "-"}
"""The letter of each direction of motion (the sign of ``V``; 0: stick)."""

# Canonical rotation order: - < 0 < +.
_RANK = {"-": 0, "0": 1, "+": 2}


def rotations(code: str) -> list[str]:
    """Every rotation of a cyclic sequence, starting with itself."""
    return [code[k:] + code[:k] for k in range(len(code))]


def canonical(code: str) -> str:
    """The rotation starting with ``+`` that is smallest under ``- < 0 < +``.

    A sequence without a forward slip: its smallest rotation. ``"-0+0"`` -> ``"+0-0"``.
    """
    if not code:
        return code
    starts = [r for r in rotations(code) if r[0] == "+"] or rotations(code)
    return min(starts, key=lambda r: [_RANK[c] for c in r])


def cyclic_code(directions: Iterable[int]) -> str:
    """The canonical code of one period's arcs given by direction (``1``, ``0``, ``-1``).

    Consecutive arcs of one mode are merged, cyclically too.
    """
    merged: list[str] = []
    for direction in directions:
        letter = LETTERS[int(direction)]
        if not merged or merged[-1] != letter:
            merged.append(letter)
    if len(merged) > 1 and merged[0] == merged[-1]:
        merged.pop()
    return canonical("".join(merged))
