"""The paper's numbers: Table 1 and the Figure 10 quotes (Sec. 4), to the printed digits.

The parameter values that reproduce them are documented in ``capsule.paper_cases``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from capsule.kernels import KernelOptions, compute_points
from capsule.limits import characteristic_limits
from capsule.paper_cases import (
    FIGURE10_CASES,
    OMEGA2,
    OMEGA_MAX,
    TABLE1_CASES,
    TABLE1_ROUNDED,
    evaluate,
    rounds_to,
)
from capsule.simulation import simulate


@pytest.mark.slow
@pytest.mark.parametrize("case", TABLE1_CASES, ids=lambda c: c.label)
def test_table1_smoothed_reproduces_the_printed_digits(case):
    row = evaluate(case, "smoothed")
    assert rounds_to(row["tau_p"], case.tau_p)
    assert rounds_to(row["Xp"], case.Xp), row
    assert rounds_to(row["Vp"], case.Vp), row


@pytest.mark.slow
def test_table1_labels_are_the_unrounded_characteristic_speeds():
    assert rounds_to(2 * math.pi / OMEGA2, 3.96) and not rounds_to(2 * math.pi / 1.59, 3.96)
    assert rounds_to(2 * math.pi / OMEGA_MAX, 3.24)
    # The rounded labels do not reproduce Xp: 1.59 -> 0.634 (paper 0.629), 1.94 -> 0.978 (0.979).
    published = {1.59: 0.629, 1.94: 0.979}
    for params in TABLE1_ROUNDED:
        xp = simulate(params, solver="smoothed", k=2, record=False).displacement_per_period
        assert not rounds_to(xp, published[params.omega]), (params.omega, xp)


@pytest.mark.slow
def test_table1_exact_differs_from_smoothed_where_the_box_sticks_long():
    # At Omega = 1.3 the box sticks ~57 % of the period; the smoothed law creeps then.
    case = TABLE1_CASES[0]
    exact = evaluate(case, "exact")
    # Independent method: the sweep kernel's event-located DOP853 integration of the
    # same Coulomb law (Stribeck path with delta = 0), not the simulator's closed-form arcs.
    p = case.parameters
    integrated = compute_points(
        p.mu, p.beta, np.array([p.omega]), KernelOptions(friction="stribeck", k=case.k), delta=0.0
    )["Xp"][0]
    assert exact["Xp"] == pytest.approx(integrated, abs=1e-8)
    assert not rounds_to(exact["Xp"], case.Xp)  # 0.2380 vs the paper's smoothed 0.242
    # At Omega = 1.7 the stick phase is short and both agree to 4e-5.
    basic = TABLE1_CASES[2]
    assert evaluate(basic, "exact")["Xp"] == pytest.approx(
        evaluate(basic, "smoothed")["Xp"], abs=4e-5
    )


@pytest.mark.slow
@pytest.mark.parametrize("case", FIGURE10_CASES, ids=lambda c: c.note)
def test_figure10_quotes_are_reproduced(case):
    row = evaluate(case, "smoothed")
    assert row["reproduced"], row
    assert row["regime"] != "lift_off"


@pytest.mark.slow
def test_figure10_vp_over_xp_reveals_the_speed():
    """The quote labelled Omegamax ~ 1.94 was computed at Omega = 1.90: its printed
    Xp / Vp is tau_p of a simulation at 1.90, not at Omegamax (characteristic_limits)."""
    case = FIGURE10_CASES[0]
    result = simulate(case.parameters, solver="smoothed", k=case.k, record=False)
    assert rounds_to(result.Xp, case.Xp) and rounds_to(result.Vp, case.Vp)
    printed_tau = case.Xp / case.Vp
    # Half a unit in the last printed digit of Xp and Vp bounds the printed ratio's error.
    uncertainty = printed_tau * (0.0005 / case.Xp + 0.0005 / case.Vp)
    assert abs(printed_tau - result.period) <= uncertainty
    assert abs(printed_tau - result.Xp / result.Vp) <= uncertainty
    omega_max = characteristic_limits(0.4, 0.3)["omega_max"]
    assert abs(printed_tau - 2 * math.pi / omega_max) > 5 * uncertainty


def test_figure10_beta_048_would_lift_off():
    case = FIGURE10_CASES[1]
    assert simulate(case.parameters.replace(beta=0.48)).regime.value == "lift_off"
