"""Continuation of the steady state and its mode boundaries, against the paper's limits."""

from __future__ import annotations

import json

import numpy as np
import pytest

from capsule.cli import main
from capsule.continuation import continue_steady_state
from capsule.model import Model
from capsule.parameters import Parameters
from capsule.simulation import simulate
from capsule.steady_state import steady_orbit


@pytest.fixture(scope="module")
def omega_branch():
    return continue_steady_state(Parameters(), "omega", 0.5, 2.5)


@pytest.fixture(scope="module")
def derived_limits():
    # The symbolic limits of the derivation (Eqs. 11-12), evaluated by SymPy.
    from derivation.limits import limit_expressions
    from derivation.mechanics import beta, mu

    limits = limit_expressions()
    at = {mu: 0.4, beta: 0.3}
    return {
        name: float(getattr(limits, name).subs(at)) for name in ("omega1", "omega2", "omega_max")
    }


def _by_kind(branch, kind):
    return [b for b in branch.boundaries if b["kind"] == kind]


def test_backward_slip_appears_at_omega2_and_the_branch_ends_at_omegamax(
    omega_branch, derived_limits
):
    (backward,) = _by_kind(omega_branch, "backward_appears")
    assert abs(backward["value"] - derived_limits["omega2"]) < 1e-8
    assert backward["modes_before"] == "+0" and "-" in backward["modes_after"]
    (lift,) = _by_kind(omega_branch, "lift_off")
    assert abs(lift["value"] - derived_limits["omega_max"]) < 1e-8
    assert abs(omega_branch.values[-1] - derived_limits["omega_max"]) < 1e-8
    assert omega_branch.end.startswith("lift-off")
    (start,) = _by_kind(omega_branch, "motion_starts")
    assert abs(start["value"] - derived_limits["omega1"]) < 1e-8


def test_each_boundary_separates_the_modes_it_names(omega_branch):
    # Independent check: the steady state reached from rest just before and just after.
    for b in omega_branch.boundaries:
        if b["kind"] == "lift_off":
            continue
        below = steady_orbit(Parameters(), b["value"] - 1e-8)
        above = steady_orbit(Parameters(), b["value"] + 1e-8)
        assert below.modes == b["modes_before"] and above.modes == b["modes_after"], b


def test_no_branch_point_is_repeated(omega_branch):
    # The parameter rises monotonically along this branch (no fold in Coulomb friction).
    assert omega_branch.values[0] == 0.5
    assert all(np.diff(omega_branch.values) > 0.0)
    pairs = list(zip(omega_branch.values, omega_branch.velocity, strict=True))
    assert len(set(pairs)) == len(pairs) == len(omega_branch)


def test_branch_status_says_why_it_ended(omega_branch):
    # Ends at Omegamax (Eq. 12): lift-off, a finding (status 1), not a failure.
    assert omega_branch.status == 1 and str(omega_branch.status) == "lift_off"
    assert omega_branch.success and omega_branch.merit_valid
    assert omega_branch.message == omega_branch.end and omega_branch.message.startswith("lift-off")
    data = omega_branch.as_dict()
    assert data["status"] == 1 and data["status_name"] == "lift_off" and data["success"] is True
    inside = continue_steady_state(Parameters(), "omega", 1.0, 1.2)
    assert inside.status == 0 and inside.success and inside.message == "reached omega = 1.2"
    capped = continue_steady_state(Parameters(), "omega", 1.0, 1.2, max_points=5)
    # Cut before --to: not a success, and the message names the limit.
    assert len(capped) == 5 and capped.status == -1 and not capped.success
    assert (
        capped.message.startswith("stopped after 5 points") and "max_points = 5" in capped.message
    )


def test_branch_points_match_the_simulator_steady_state(omega_branch):
    assert len(omega_branch) > 50
    for i in (5, len(omega_branch) // 2, len(omega_branch) - 3):
        omega = omega_branch.values[i]
        result = simulate(Parameters(omega=omega), steady_state=True, record=False)
        assert omega_branch.Xp[i] == pytest.approx(result.steady_displacement_per_period, abs=1e-9)
        assert omega_branch.multiplier[i] == 0.0  # mu = 0.4: every orbit sticks


def test_stribeck_branch_in_delta_with_multiplier_checked_against_differences():
    from capsule.steady_state import PeriodMap, period_map_derivative_fd

    model = Model.create("stribeck", mu=0.1, beta=0.3, delta=0.0)
    branch = continue_steady_state(model, "delta", 0.0, 3.0, omega=1.8)
    assert branch.end == "reached delta = 3"
    for i in (0, len(branch) // 2, len(branch) - 1):
        pmap = PeriodMap(model.replace(delta=branch.values[i]), 1.8)
        v1, _, _ = pmap(branch.velocity[i])
        assert v1 == pytest.approx(branch.velocity[i], abs=1e-11)  # on the fixed point
        fd = period_map_derivative_fd(pmap, branch.velocity[i])
        assert branch.multiplier[i] == pytest.approx(fd, rel=1e-6)


@pytest.mark.slow
def test_continue_command_json_and_netcdf(tmp_path, capsys):
    out = tmp_path / "branch.nc"
    code = main(
        ["--quiet", "continue", "--param", "mu", "--from", "0.05", "--to", "0.6",
         "--omega", "1.7", "--json", "--out", str(out)]
    )  # fmt: skip
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["points"] == len(data["branch"]["mu"]) > 10
    for b in data["boundaries"]:
        assert set(b) >= {"param", "value", "kind", "modes_before", "modes_after"}
        assert b["param"] == "mu" and 0.05 < b["value"] < 0.6
    kinds = {b["kind"] for b in data["boundaries"]}
    assert "stick_appears" in kinds  # small mu slips without stick, large mu sticks
    # Backward slip ends where Omega2(mu) = 1.7: the derivation's Omega2 solved for mu.
    import sympy as sp

    from derivation.limits import limit_expressions
    from derivation.mechanics import beta, mu

    (root,) = sp.solve(sp.Eq(limit_expressions().omega2.subs(beta, 0.3) ** 2, 1.7**2), mu)
    (vanishes,) = [b for b in data["boundaries"] if b["kind"] == "backward_vanishes"]
    assert abs(vanishes["value"] - float(root)) < 1e-8
    import xarray as xr

    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.sizes["point"] == data["points"]
        assert ds.attrs["param"] == "mu" and float(ds.attrs["omega"]) == 1.7
        # The branch reaches mu = 0.6 inside the planar regime: traced, status 0.
        assert ds.attrs["status"] == data["status"] == 0 and ds.attrs["status_name"] == "success"
        assert ds.attrs["message"] == data["message"] == data["end"] == "reached mu = 0.6"
        assert ds.attrs["success"] == 1 and data["success"] is True
        assert list(ds["boundary_kind"].values) == [b["kind"] for b in data["boundaries"]]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--param", "omega", "--from", "2.2", "--to", "2.5"], "lifts off"),
        (["--param", "beta", "--from", "-1", "--to", "1"], "beta must"),
        (["--param", "delta", "--from", "0", "--to", "1"], "delta"),
        (["--param", "omega", "--from", "1", "--to", "1"], "must differ"),
    ],
)
def test_continue_bad_input_exits_2(argv, needle, capsys):
    assert main(["--quiet", "continue", *argv]) == 2
    assert needle in capsys.readouterr().err


class _FoldFamily:
    """A period map with a fold: P(V; p) = V + k (p - V^2), fixed points V = +-sqrt(p),
    P'(V) = 1 - 2 k V (stable for V > 0, unstable for V < 0), a fold at p = 0."""

    param = "p"
    k = 0.25

    def valid(self, p):
        return True

    def residual(self, v, p):
        return self.k * (p - v * v), -2.0 * self.k * v

    def residual_dp(self, v, p):
        return self.k

    def orbit_at(self, p, v):
        from capsule.steady_state import Orbit

        return Orbit(Model.create(), 1.0, 0, velocity=v, Xp=v,
                     multiplier=1.0 - 2.0 * self.k * v, modes="+", margin=1.0)  # fmt: skip

    def orbit(self, p, guess):
        v = guess
        for _ in range(50):
            f, d = self.residual(v, p)
            v -= f / d
        return self.orbit_at(p, v)

    def lift_off_value(self):
        return None


def test_pseudo_arclength_passes_a_fold_and_locates_it():
    from capsule.continuation import Branch, _follow

    family = _FoldFamily()
    branch = _follow(family, Branch("p", {}, "coulomb"), 1.0, -1.0, family.orbit(1.0, 1.0),
                     0.05, 1e-9, 2000)  # fmt: skip
    assert branch.end.startswith("turned back past p = 1")
    assert min(branch.values) == pytest.approx(0.0, abs=1e-3)
    assert branch.velocity[-1] == pytest.approx(-1.0, abs=1e-9)  # the other sheet
    assert branch.multiplier[0] < 1.0 < branch.multiplier[-1]  # stable sheet to unstable sheet
    (fold,) = [b for b in branch.boundaries if b["kind"] == "fold"]
    assert abs(fold["value"]) < 1e-10 and abs(fold["V_star"]) < 1e-6


class _WallFamily(_FoldFamily):
    """The fold family with no valid point below p = 0.5: the corrector cannot pass it."""

    def valid(self, p):
        return p >= 0.5


def test_a_failed_continuation_has_status_minus_one():
    from capsule.continuation import Branch, _follow

    family = _WallFamily()
    branch = _follow(family, Branch("p", {}, "coulomb"), 1.0, -1.0, family.orbit(1.0, 1.0),
                     0.05, 1e-6, 2000)  # fmt: skip
    assert branch.end.startswith("continuation failed near p = 0.5")
    assert branch.status == -1 and not branch.success and not branch.merit_valid
    assert branch.as_dict()["status"] == -1 and branch.as_dict()["success"] is False


def test_stribeck_branch_boundaries(derived_limits):
    # Omega1 and Omega2 come from static friction (mu N at V = 0), the same for Stribeck.
    stribeck = Parameters(friction="stribeck", delta=2.0)
    branch = continue_steady_state(stribeck, "omega", 0.5, 2.5)
    (start,) = _by_kind(branch, "motion_starts")
    (backward,) = _by_kind(branch, "backward_appears")
    assert abs(start["value"] - derived_limits["omega1"]) < 1e-8
    assert abs(backward["value"] - derived_limits["omega2"]) < 1e-8
    for b in branch.boundaries:
        if b["kind"] == "lift_off":
            continue
        below = steady_orbit(stribeck, b["value"] - 1e-8)
        above = steady_orbit(stribeck, b["value"] + 1e-8)
        assert below.modes == b["modes_before"] and above.modes == b["modes_after"], b


def test_branch_in_a_law_parameter_of_the_registry():
    # Static friction above kinetic, continued in mu_static at a fixed speed: the box
    # stops moving where the static limit's Omega1 (Eq. 11 with mu_static) reaches 1.3.
    from scipy.optimize import brentq

    from capsule.limits import characteristic_limits

    static = Model.create("static", mu=0.4, mu_static=0.4)
    branch = continue_steady_state(static, "mu_static", 0.4, 0.9, omega=1.3)
    assert branch.end == "reached mu_static = 0.9"
    coulomb = steady_orbit(Parameters(), 1.3)  # mu_static = mu: the Coulomb law
    assert branch.Xp[0] == pytest.approx(coulomb.Xp, abs=1e-12)
    (stops,) = _by_kind(branch, "motion_stops")
    root = brentq(lambda m: characteristic_limits(m, 0.3)["omega1"] - 1.3, 0.4, 1.0, xtol=1e-15)
    assert abs(stops["value"] - root) < 1e-9


def test_a_model_and_its_parameters_give_the_same_branch():
    from capsule.parameters import ParameterError

    params = Parameters(mu=0.1, friction="stribeck", delta=1.0)
    by_params = continue_steady_state(params, "omega", 1.0, 1.5)
    by_model = continue_steady_state(params.model, "omega", 1.0, 1.5)
    assert by_params.Xp == by_model.Xp and by_params.values == by_model.values
    with pytest.raises(ParameterError, match="physics must be"):
        continue_steady_state({"mu": 0.1}, "omega", 1.0, 1.5)
    with pytest.raises(ParameterError, match="omega"):
        continue_steady_state(params.model, "mu", 0.1, 0.2)  # a Model holds no speed
    # Parameters hold the fixed speed; an explicit omega overrides it.
    held = continue_steady_state(params.replace(omega=1.3), "mu", 0.1, 0.12)
    given = continue_steady_state(params.replace(omega=1.9), "mu", 0.1, 0.12, omega=1.3)
    assert held.fixed["omega"] == given.fixed["omega"] == 1.3 and held.Xp == given.Xp
