"""What the public OCP calls hand back: every converged answer of ``ocp.solve`` and
``ocp.solve_sequence`` carries its sensitivities, and a ``QUICK`` answer says it is coarse."""

from __future__ import annotations

import dataclasses
import math

import pytest

from ocp import QUICK, RotorProblem, solve, solve_sequence
from ocp.sensitivity import sensitivities


def test_a_solved_sequence_carries_its_sensitivities() -> None:
    optimum = solve_sequence(RotorProblem(), "+0-", mesh=24)
    assert optimum.converged
    # The same numbers as computing them afresh from the optimum (ocp.sensitivity; they
    # are checked against finite differences of re-solves in tests/test_ocp_robust.py).
    fresh = sensitivities(optimum)
    assert math.isfinite(optimum.dXp_dmu) and optimum.dXp_dmu == fresh["mu"]
    assert math.isfinite(optimum.dXp_dbeta) and optimum.dXp_dbeta == fresh["beta"]


@pytest.mark.slow
def test_a_quick_answer_says_it_is_coarse_and_carries_sensitivities() -> None:
    result = solve(RotorProblem(), dataclasses.replace(QUICK, workers=1))
    assert result.converged
    assert "coarse answer" in result.message
    assert math.isfinite(result.dXp_dmu) and math.isfinite(result.dXp_dbeta)
    full_mesh = dataclasses.replace(QUICK, workers=1, align_switches=True)
    assert "coarse answer" not in solve(RotorProblem(), full_mesh).message
