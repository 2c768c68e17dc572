"""Mode-sequence codes of the rotor OCP: ``+`` forward slip, ``0`` stick, ``-`` backward.

With lift-off allowed (``ocp.hopping``, ``capsule ocp --allow-lift-off``) a fourth letter,
``^`` (``FLIGHT_LETTER``), is a flight phase: the box off the floor (``N = T = 0``), from
a take-off at its start (``Y = W = 0``, ``N <= 0``) to a landing at its end (``Y = 0``,
the impact of ``derivation.hopping``). ``is_hopping_sequence`` checks such codes.

Pure helpers below every solver module of ``ocp`` (``ocp.sequence``, ``ocp.options``,
``ocp.search`` use them): the letters of a sequence, its modes, and the cyclic
sequences the search covers (``capsule.modes.canonical`` identifies rotations).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

from capsule.modes import canonical
from ocp.problem import SEQUENCE_LETTERS, Mode

LETTERS = SEQUENCE_LETTERS  # the one alphabet (capsule.modes): + forward, 0 stick, - backward
CODES = {mode: letter for letter, mode in LETTERS.items()}
_RANK = {"-": 0, "0": 1, "+": 2}  # the canonical order of capsule.modes, for sorting


def code_of(modes: Sequence[Mode]) -> str:
    return "".join(CODES[Mode(m)] for m in modes)


def modes_of(code: str) -> tuple[Mode, ...]:
    return tuple(LETTERS[c] for c in code)


def is_cyclic_sequence(code: str) -> bool:
    """No two cyclically adjacent phases of the same mode, at least one slip phase."""
    n = len(code)
    return (
        n >= 1
        and set(code) <= set(LETTERS)
        and any(c != "0" for c in code)
        and (n == 1 or all(code[i] != code[(i + 1) % n] for i in range(n)))
    )


def cyclic_sequences(max_phases: int = 5) -> tuple[str, ...]:
    """All cyclic sequences of 2..``max_phases`` phases with a forward slip, canonical."""
    found = set()
    for n in range(2, max_phases + 1):
        for letters in itertools.product("+0-", repeat=n):
            code = "".join(letters)
            if "+" in code and is_cyclic_sequence(code):
                found.add(canonical(code))
    return tuple(sorted(found, key=lambda c: (len(c), [_RANK[x] for x in c])))


FLIGHT_LETTER = "^"
"""The flight phase's letter in hopping mode sequences (``ocp.hopping``)."""


def is_hopping_sequence(code: str) -> bool:
    """Letters ``+ 0 - ^``, no two cyclically adjacent phases of the same mode (so no two
    flights in a row: a bounce is not a phase), at least one phase that is not a stick."""
    n = len(code)
    return (
        n >= 1
        and set(code) <= {*LETTERS, FLIGHT_LETTER}
        and any(c != "0" for c in code)
        and (n == 1 or all(code[i] != code[(i + 1) % n] for i in range(n)))
    )
