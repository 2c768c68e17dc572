"""Every result type is scriptable the same way: ``to_xarray()`` with units and provenance,
``plot(ax=...)`` into given Axes without touching their title, a short ``repr``, a
``summary()`` that prints as a short text, and pickling; small instances of each.

The simulation, steady orbit, branch, atlas and a Pareto front built from given points run
in the fast subset; the optimal-control result and family (real solves) are slow.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from capsule import (
    Parameters,
    boundary_curves,
    continue_steady_state,
    simulate,
    steady_orbit,
)
from capsule.results import REPR_LIMIT, Summary

BASIC = Parameters(omega=1.7)


def _simulation():
    return simulate(BASIC, steady_state=True)


def _orbit():
    return steady_orbit(BASIC)


def _branch():
    return continue_steady_state(Parameters(omega=1.3), "mu", 0.40, 0.44, max_step=0.01)


def _atlas():
    return boundary_curves(
        BASIC, omega_range=(1.0, 1.6), other_range=(0.2, 0.4), samples=4, seeds=1
    )


def _front():
    """A front of four given points: two Pareto-optimal, one dominated, one unverified."""
    from ocp.pareto import ParetoFront, ParetoPoint
    from ocp.problem import RotorProblem

    def point(vp, cost, verified=True):
        return ParetoPoint(
            target_mean_velocity=vp, mean_velocity=vp, cost_of_transport=cost,
            electrical_energy_per_period=cost, mechanical_work_per_period=0.5 * cost,
            friction_dissipation_per_period=0.4 * cost, copper_loss_per_period=0.1 * cost,
            period=3.7, energy_balance_residual=1e-9, converged=True, verified=verified,
            message="verified" if verified else "not verified", modes="+0-0",
        )  # fmt: skip

    points = [point(0.30, 1.2), point(0.25, 0.9), point(0.20, 1.0), point(0.15, 0.1, False)]
    speeds = np.array([1.0, 1.5])
    return ParetoFront(
        problem=RotorProblem(), points=points, constant_omega=speeds,
        constant_mean_velocity=np.array([0.1, 0.2]), constant_cost_of_transport=np.array([2.0, 3.0]),
        constant_admissible=np.array([True, False]), speed_optimum_mean_velocity=0.32,
        speed_optimum_cost_of_transport=1.5,
    )  # fmt: skip


@pytest.fixture(scope="module")
def fixed_rotor():
    """A converged optimal-control result: the fixed-rotor BVP on a small mesh."""
    from ocp import RotorProblem, SolverOptions, solve_fixed_rotor

    return solve_fixed_rotor(
        RotorProblem(w_max=3.0, u_max=10.0), options=SolverOptions(intervals=20)
    )


MAKERS = {
    "simulation": _simulation,
    "orbit": _orbit,
    "branch": _branch,
    "atlas": _atlas,
    "pareto_front": _front,
}


@pytest.fixture(scope="module")
def made():
    return {}


def _result(name, made, request):
    if name == "ocp_result":
        return request.getfixturevalue("fixed_rotor")
    if name == "ocp_family":
        from ocp import OcpFamily, RotorProblem, SolverOptions, solve_fixed_rotor

        if name not in made:
            options = SolverOptions(intervals=20)
            members = [
                solve_fixed_rotor(RotorProblem(w_max=3.0, u_max=10.0), w, options)
                for w in (1.5, 1.7)
            ]
            made[name] = OcpFamily(members, param="omega")
        return made[name]
    if name not in made:
        made[name] = MAKERS[name]()
    return made[name]


SLOW = pytest.mark.slow
TYPES = [*MAKERS, pytest.param("ocp_result", marks=SLOW), pytest.param("ocp_family", marks=SLOW)]


@pytest.mark.parametrize("name", TYPES)
def test_to_xarray_has_units_and_provenance(name, made, request) -> None:
    ds = _result(name, made, request).to_xarray()
    assert {"version", "commit", "model"} <= set(ds.attrs), name
    assert "status" in ds.attrs and "message" in ds.attrs
    numeric = [v for v in ds.data_vars if ds[v].dtype.kind == "f"]
    assert numeric, name
    for variable in numeric:
        assert "units" in ds[variable].attrs, f"{name}: {variable} has no units"


@pytest.mark.parametrize("name", TYPES)
def test_plot_draws_into_given_axes_and_keeps_the_title(name, made, request) -> None:
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    ax.set_title("my title")
    returned = _result(name, made, request).plot(ax=ax)
    assert returned is fig and ax.get_title() == "my title"
    assert ax.lines, f"{name}: nothing drawn"


@pytest.mark.parametrize("name", TYPES)
def test_repr_is_short_and_summary_is_a_short_text(name, made, request) -> None:
    result = _result(name, made, request)
    text = repr(result)
    assert len(text) < REPR_LIMIT and "\n" not in text, text
    summary = result.summary()
    assert isinstance(summary, Summary) and isinstance(summary, dict)
    lines = str(summary).splitlines()
    assert 2 <= len(lines) <= 12, str(summary)
    assert "None" not in str(summary) and "{" not in str(summary)


@pytest.mark.parametrize("name", TYPES)
def test_every_result_pickles(name, made, request) -> None:
    result = _result(name, made, request)
    copy = pickle.loads(pickle.dumps(result))
    assert type(copy) is type(result)
    assert str(copy.summary()) == str(result.summary())
    assert copy.to_xarray().equals(result.to_xarray())


def test_a_simulation_carries_its_floquet_multiplier() -> None:
    from capsule.steady_state import PeriodMap, period_map_derivative_fd

    # Small mu: the steady state never sticks (+-), so P'(V*) is a product of reversal
    # factors in (0, 1), not the 0 of a stick; checked against a finite difference.
    params = Parameters(mu=0.05, omega=1.7)
    result = simulate(params, steady_state=True)
    fd = period_map_derivative_fd(PeriodMap(params.model, 1.7), result.steady_velocity)
    assert 0.0 < result.floquet_multiplier < 1.0
    assert result.floquet_multiplier == pytest.approx(fd, abs=1e-6)
    assert result.floquet_multiplier == pytest.approx(steady_orbit(params).multiplier, abs=1e-9)
    assert simulate(params).floquet_multiplier is None  # no steady state asked for
    assert result.summary()["floquet_multiplier"] == result.floquet_multiplier


def test_an_orbit_is_one_period_of_its_simulation() -> None:
    orbit = _orbit()
    ds = orbit.to_xarray()
    # The displacement over the simulated period is the orbit's Xp (the period map's own).
    assert float(ds.X[-1] - ds.X[0]) == pytest.approx(orbit.Xp, abs=1e-9)
    assert float(ds.tau[-1]) == pytest.approx(orbit.period, rel=1e-12)
    assert ds.attrs["floquet_multiplier"] == orbit.multiplier == 0.0  # it sticks: +0-0


def test_the_front_file_marks_the_dominated_points() -> None:
    front = _front()
    ds = front.to_xarray()
    # (0.20, 1.0) is slower and costlier than (0.25, 0.9); (0.15, 0.1) is not verified.
    assert ds["pareto_optimal"].values.tolist() == [1, 1, 0, 0]
    assert front.summary()["pareto_points"] == 2 == ds.attrs["pareto_points"]


def _ocp_with_a_vanished_phase():
    from ocp.problem import Mode, RotorProblem
    from ocp.result import OcpResult, Status

    return OcpResult(
        RotorProblem(), Status.CONVERGED, "IPOPT: Solve_Succeeded", 0.7, 0.7, 3.7,
        modes=(Mode.FORWARD, Mode.STICK, Mode.BACKWARD, Mode.STICK),
        durations=np.array([1.2, 0.0, 1.0, 1.5]),
    )  # fmt: skip


def test_zero_length_phases_never_appear_in_modes() -> None:
    result = _ocp_with_a_vanished_phase()
    summary = result.summary()
    assert summary["modes"] == ["forward", "backward", "stick"]
    assert summary["durations"] == [1.2, 1.0, 1.5]
    assert "modes=+-0" in repr(result)
    assert result.attributes()["modes"] == "forward,backward,stick"
    # The solved sequence itself is kept (warm starts rebuild the NLP from it).
    assert len(result.modes) == 4


def test_a_quick_answer_says_it_is_coarse() -> None:
    result = _ocp_with_a_vanished_phase().replace(intervals=60)
    coarse = result.marked_coarse()
    assert "coarse" in coarse.message and coarse.message.startswith(result.message)
    assert coarse.marked_coarse().message == coarse.message  # said once
    assert "coarse" not in result.message


@SLOW
def test_capsule_ocp_quick_says_coarse(capsys) -> None:
    import json

    from capsule.cli import main

    main(["--quiet", "ocp", "--quick", "--modes", "+0-0", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert "coarse" in data["message"]
    assert all(h > 0 for h in data["durations"]) and len(data["modes"]) == len(data["durations"])


def test_lift_off_results_are_reported_not_numbers() -> None:
    result = simulate(Parameters(omega=2.2), steady_state=True)
    assert result.floquet_multiplier is None and math.isnan(result.Xp)
    assert "lift" in str(result.summary())
    orbit = steady_orbit(Parameters(omega=2.2))
    assert not orbit.merit_valid and orbit.to_xarray().sizes["tau"] == 0
