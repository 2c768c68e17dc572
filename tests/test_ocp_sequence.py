"""``ocp.solve_sequence``: one NLP per call (one mode sequence, one mesh, one start)."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

from capsule.parameters import ParameterError
from ocp import RotorProblem, solve, solve_sequence
from ocp.problem import Mode
from ocp.solver import SolverOptions

OCP = Path(__file__).resolve().parents[1] / "ocp"


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"modes": "+x-"}, "mode sequence"),
        ({"modes": "00"}, "mode sequence"),
        ({"modes": "+0-", "start": "rest"}, "start"),
        ({"modes": "+0-", "mesh": 8}, "mesh"),
        ({"modes": "+0-", "mesh": (40, 40)}, "mesh"),
    ],
)
def test_bad_input_names_the_parameter(kwargs: dict, name: str) -> None:
    with pytest.raises(ParameterError, match=name):
        solve_sequence(RotorProblem(), **kwargs)


@pytest.mark.slow
def test_reproduces_the_search_optimum_of_its_sequence(search_optimum_w3_u3) -> None:
    """Given the full search's winning sequence (``w_max = 3``, ``u_max = 3``: the search
    the search's own tests read, conftest.py), two calls (24 intervals from constant
    speed, then the full mesh from that optimum) reach the search's refined optimum of
    that sequence to 1e-4 of Xp, verified; the search's answer adds the align stage on
    top, which gains less than 0.5 %."""
    answer = search_optimum_w3_u3
    problem = answer.problem
    assert answer.verified
    code = "".join(
        {Mode.FORWARD: "+", Mode.STICK: "0", Mode.BACKWARD: "-"}[m] for m in answer.modes
    )
    refined = [c for c in answer.candidates if c.sequence == code and c.start.startswith("refine")]
    assert refined
    coarse = solve_sequence(problem, code, mesh=24)
    fine = solve_sequence(problem, code, mesh=200, start=coarse)
    assert fine.verified and fine.verification.passed
    assert tuple(fine.modes) == tuple(answer.modes)
    best_refined = max(c.value for c in refined)
    assert fine.Xp == pytest.approx(best_refined, rel=1e-4)
    assert 0.0 <= answer.Xp - fine.Xp <= 5e-3 * answer.Xp
    assert len(fine.stages) == 1 and fine.upper_bound is not None


@pytest.mark.slow
def test_warm_start_at_a_neighbouring_mu_needs_fewer_iterations() -> None:
    """The optimum at mu = 0.4 warm-starts mu = 0.42 (same sequence, same 100 intervals):
    IPOPT converges in fewer iterations than from the constant-speed start, to a
    verified optimum at least as good (within IPOPT's tolerance)."""
    basic = RotorProblem()
    coarse = solve_sequence(basic, "+0-", mesh=24)
    first = solve_sequence(basic, "+0-", mesh=100, start=coarse)
    rougher = basic.replace(mu=0.42)
    warm = solve_sequence(rougher, "+0-", mesh=100, start=first)
    cold = solve_sequence(rougher, "+0-", mesh=100)
    assert first.verified and warm.verified and cold.verified
    assert warm.problem.mu == 0.42 and first.problem.mu == 0.4
    assert warm.iterations < cold.iterations
    assert warm.Xp >= cold.Xp - 2e-3 * cold.Xp


def test_the_headline_xp_is_the_verified_motion_reached_from_rest() -> None:
    """Verified: ``Xp`` is the exact simulator's periodic motion reached from rest, the
    collocation value beside it as ``Xp_collocation`` (the NLP's objective, within the
    verification's 0.5 %); unverified, both are the collocation value."""
    coarse = solve_sequence(RotorProblem(), "+0-", mesh=24)
    assert coarse.verified
    assert coarse.Xp == coarse.verification.Xp_from_rest
    assert coarse.Xp_collocation == coarse.objective == coarse.verification.Xp_ocp
    assert coarse.Xp != coarse.Xp_collocation
    assert abs(coarse.Xp - coarse.Xp_collocation) <= 0.005 * coarse.Xp_collocation
    summary = coarse.summary()
    assert summary["Xp"] == coarse.Xp and summary["Xp_collocation"] == coarse.Xp_collocation
    assert summary["Xp_verified_from_rest"] == coarse.Xp
    assert coarse.to_xarray().attrs["Xp_collocation"] == coarse.Xp_collocation
    unverified = solve_sequence(
        RotorProblem(), "+0-", mesh=24, options=SolverOptions(verify=False), figures=False
    )
    assert unverified.verification is None
    assert unverified.Xp == unverified.Xp_collocation == unverified.objective
    assert math.isnan(unverified.Xp_constant_speed) and unverified.energy is None


def test_only_solve_sequence_builds_and_solves_an_nlp_of_the_search() -> None:
    """The search is a strategy over ``solve_sequence``: no module of the solve (the
    search, its stages, policy, align, solver, families, verification) builds a
    ``Transcription`` or calls IPOPT itself."""
    strategy = ("search", "pipeline", "policy", "align", "solver", "families", "verify")
    offenders = []
    for name in strategy:
        tree = ast.parse((OCP / f"{name}.py").read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                func = node.func
                called = getattr(func, "id", None) or getattr(func, "attr", None)
                if called in ("Transcription", "nlpsol", "solve_nlp"):
                    offenders.append(f"{name}.py:{node.lineno} {called}")
    assert offenders == []
    source = (OCP / "sequence.py").read_text(encoding="utf-8")
    assert "Transcription(" in source and ".solve(" in source


@pytest.mark.slow
def test_a_warm_start_at_a_neighbouring_mu_solves_its_sequence_without_the_search() -> None:
    """``solve(problem, warm_start=previous)`` at mu + 0.02 re-solves the previous
    answer's own NLP (from its primal and dual solution), certifies it
    (``ocp.pipeline.warm_certificate``) and searches nothing else: a handful of NLPs, and
    the cold search's optimum or better (the re-solve keeps the warm start's aligned
    mesh). Where the optimum changes its mode sequence the certificate fails and the
    solve searches (tests/test_ocp_warm_start.py)."""
    options = SolverOptions(mode_sequences=("+0-", "+0-0", "+-0-0"), grow=0, refine=1)
    basic = RotorProblem()
    first = solve(basic, options)
    rougher = basic.replace(mu=0.42)
    cold = solve(rougher, options)
    warm = solve(rougher, options, warm_start=first)
    assert first.verified and cold.verified and warm.verified
    assert warm.problem.mu == 0.42 and warm.stages[0].name.startswith("warm start +0- re-solved")
    solves = [s for s in warm.stages if s.iterations > 0]
    assert 2 <= len(solves) <= 6 and len(solves) < len([s for s in cold.stages if s.iterations > 0])
    assert not any(s.name.startswith(("refine", "align")) for s in warm.stages)
    assert tuple(warm.modes) == tuple(cold.modes)
    assert warm.Xp >= cold.Xp - 1e-6 * cold.Xp
