"""One mode alphabet (``capsule.modes``: ``+`` forward, ``0`` stick, ``-`` backward) in the
steady states, the optimal control, the result files and the report."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from capsule.modes import canonical, cyclic_code
from capsule.parameters import Parameters
from capsule.steady_state import steady_orbit

ROOT = Path(__file__).resolve().parents[1]


def test_canonical_rotation() -> None:
    assert canonical("-0+0") == "+0-0" and canonical("0+") == "+0" and canonical("0") == "0"
    assert cyclic_code([0, 1, 1, 0, -1, -1, 0]) == "+0-0"  # the cyclic repeats merged


@pytest.mark.slow
@pytest.mark.parametrize(("omega", "expected"), [(1.2, "+0"), (1.7, "+0-0")])
def test_steady_orbit_and_ocp_name_one_motion_alike(omega: float, expected: str) -> None:
    """The steady orbit (``capsule.steady_state``) and the OCP's constant-speed reference
    (``ocp.baselines``, simulated apart) give one code for the same motion. Between
    Omega1 = 1.08 and Omega2 = 1.59 of the basic dataset (Eq. 11) the box slips forward
    and sticks; above Omega2 it also slips backward, each slip followed by a stick."""
    from ocp.baselines import constant_speed_steady_state
    from ocp.guesses import contact_segments
    from ocp.problem import RotorProblem

    orbit = steady_orbit(Parameters(omega=omega), omega)
    reference = constant_speed_steady_state(RotorProblem(omega=omega, w_max=3.0))
    segments = contact_segments(reference.trajectory.tau, reference.trajectory.V)
    direction = {"forward": 1, "stick": 0, "backward": -1}
    ocp_code = cyclic_code(direction[m.value] for m, a, b in segments if b - a > 1e-9)
    assert orbit.modes == ocp_code == expected


def test_no_other_alphabet_in_the_sources() -> None:
    """No module spells a cyclic mode sequence in letters B, S, F (the old alphabet)."""
    pattern = re.compile(r"""["'](?:[BSF]{2,5})["']|modes[^\n]*["'][BSF]["']""")
    found = []
    for folder in ("capsule", "ocp", "reports"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                if pattern.search(line):
                    found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert not found, found
