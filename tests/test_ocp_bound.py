"""The closed-form upper bound on Xp: above every verified optimum, finite, not loose
beyond a stated factor, monotone under relaxation, and its facts hold on an optimum."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from capsule.cli import main
from ocp.bound import upper_bound
from ocp.problem import RotorProblem
from ocp.solver import SolverOptions, solve

# Independent best-known verified optima (exact multi-phase collocation, several mode
# sequences and starts, re-simulated from rest): mu 0.4, beta 0.3, mean speed 1.7.
BEST_KNOWN = {
    ("coulomb", 0.0, 2.0, 3.0): 1.0959,
    ("coulomb", 0.0, 2.0, 10.0): 1.1823,
    ("coulomb", 0.0, 3.0, 1.0): 1.3010,
    ("coulomb", 0.0, 3.0, 3.0): 1.4735,
    ("stribeck", 2.0, 2.0, 3.0): 1.3290,
    ("stribeck", 2.0, 2.0, 10.0): 1.4099,
}
# Measured gaps (bound - optimum) / bound on these rows: 0.23 to 0.36. Above 0.45 the
# bound would have lost a term of the relaxation.
LOOSEST_GAP = 0.45


@pytest.mark.parametrize("key", sorted(BEST_KNOWN))
def test_bound_is_above_the_best_known_optimum_and_not_absurdly_loose(key):
    friction, delta, w_max, u_max = key
    bound = upper_bound(RotorProblem(friction=friction, delta=delta, w_max=w_max, u_max=u_max))
    best = BEST_KNOWN[key]
    assert math.isfinite(bound.value) and bound.measure == "Xp"
    assert bound.value >= best
    assert bound.gap(best) < LOOSEST_GAP
    assert bound.value <= bound.without_area  # the area fact only tightens it


def test_bound_is_monotone_under_relaxation():
    tight = RotorProblem(w_max=2.0, u_max=1.0, normal_reaction_margin=0.1)
    for relaxed in (
        tight.replace(w_max=3.0),
        tight.replace(u_max=10.0),
        tight.replace(normal_reaction_margin=0.0),
    ):
        assert relaxed.relaxes(tight)
        assert upper_bound(relaxed).value >= upper_bound(tight).value


def test_frictionless_box_has_no_finite_bound_and_free_period_bounds_vp():
    # Without friction any drift velocity is a periodic motion: the OCP is unbounded.
    assert upper_bound(RotorProblem(mu=0.0)).value == math.inf
    free = upper_bound(RotorProblem(free_period=True))
    assert free.measure == "Vp" and 0.0 < free.value < math.inf


@pytest.fixture(scope="module")
def verified_optima():
    options = SolverOptions(intervals=80, mode_sequences=("+0-0", "+0-", "+-0+0"), refine=1)
    problems = [
        RotorProblem(w_max=2.0, u_max=3.0),
        RotorProblem(friction="stribeck", delta=1.0, w_max=2.5, u_max=2.0, mu=0.3),
        RotorProblem(mu=0.6, beta=0.2, omega=1.8, w_max=2.5, u_max=5.0),
    ]
    return [solve(p, options) for p in problems]


@pytest.mark.slow
def test_every_verified_optimum_is_below_its_bound_with_the_gap_reported(verified_optima):
    for r in verified_optima:
        assert r.converged and r.verified, r.message
        bound = r.upper_bound
        assert bound is not None and math.isfinite(bound.value)
        assert bound.value >= r.Xp and bound.value >= r.verification.Xp_from_rest
        s = r.summary()
        assert s["upper_bound"] == bound.value and s["upper_bound_measure"] == "Xp"
        assert s["optimality_gap"] == pytest.approx((bound.value - r.Xp) / bound.value)
        assert 0.0 <= s["optimality_gap"] < LOOSEST_GAP


@pytest.mark.slow
def test_the_relaxations_facts_hold_on_an_optimum(verified_optima):
    # Two facts the bound rests on, checked on an optimum's own profile: the negative
    # part of y = w cos(alpha + pi/4) integrates to 2 over a period (a half turn of
    # |cos|), and the time with V > 0 is within the bound's forward time S.
    r = verified_optima[0]
    tau = np.linspace(0.0, r.T, 40_001)
    alpha = np.interp(tau, r.tau, r.alpha)
    w = np.interp(tau, r.tau, r.w)
    y = w * np.cos(alpha + math.pi / 4)
    negative = np.maximum(-y, 0.0)
    area = np.sum(0.5 * (negative[1:] + negative[:-1]) * np.diff(tau))
    assert area == pytest.approx(2.0, rel=2e-3)
    forward = np.sum(np.diff(r.tau) * (r.V[1:] > 1e-6))  # stick V is 0 to ~1e-8
    assert 0.0 < forward <= r.upper_bound.forward_time


@pytest.mark.slow
def test_cli_json_reports_bound_and_gap(capsys):
    code = main(["ocp", "--quick", "--w-max", "2", "--u-max", "3", "--modes", "+0-0", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == 0 and out["status_name"] == "converged"
    assert out["upper_bound"] >= out["Xp"] and out["optimality_gap"] > 0.0
    assert out["upper_bound_detail"]["method"].startswith("closed-form relaxation")
