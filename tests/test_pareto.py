"""The speed-energy Pareto front (ocp.pareto): verified points, monotone, NetCDF, CLI errors.

Reference for optimality: the exact simulator's steady state at the constant mean speed
(the same period, the same motor): its rotor program is admissible for the energy
problem, so a front point at least as fast must cost no more.
"""

from __future__ import annotations

import math

import pytest

from capsule.cli import main
from capsule.energy import BALANCE_TOLERANCE
from capsule.motor import DCMotor
from capsule.parameters import ParameterError, Parameters
from capsule.simulation import simulate
from ocp.pareto import pareto_front, write_front
from ocp.problem import RotorProblem
from ocp.solver import SolverOptions

MOTOR = DCMotor().groups(total_mass_kg=1.6, r=0.2)
# A small mesh and one mode sequence: the continuation, not the search, is under test.
OPTIONS = SolverOptions(
    intervals=40,
    screen_intervals=20,
    mode_sequences=("+0-+0",),
    grow=0,
    refine=1,
    workers=1,
    pumped_start=False,
)


@pytest.fixture(scope="module")
def front():
    problem = RotorProblem(motor=MOTOR)
    return pareto_front(problem, points=3, options=OPTIONS, low_fraction=0.6, constant_points=4)


@pytest.mark.slow
def test_front_points_are_verified_and_monotone(front) -> None:
    assert len(front.verified_points) == 3
    assert front.monotone
    for point in front.points:
        assert point.mean_velocity == pytest.approx(point.target_mean_velocity, rel=1e-5)
        assert point.energy_balance_residual <= BALANCE_TOLERANCE
    # Slower is cheaper on this branch, and every point is faster than the cheapest.
    costs = [p.cost_of_transport for p in front.points]
    assert costs == sorted(costs, reverse=True)
    assert front.speed_optimum_cost_of_transport > costs[0]


@pytest.mark.slow
def test_front_summary_has_the_status_convention(front) -> None:
    summary = front.summary()
    verified = sum(p.verified for p in front.points)
    assert summary["success"] is (verified > 0) and summary["merit_valid"] is (verified == 3)
    assert summary["status"] == (0 if verified == 3 else 1 if verified else -1)
    assert summary["message"] == f"{verified} of 3 points verified by exact re-simulation"


@pytest.mark.slow
def test_front_dominates_constant_speed_at_the_same_period(front) -> None:
    # Some point of the front is at least as fast as constant-speed operation at the same
    # period and cheaper: the constant speed is not on the front.
    constant = simulate(Parameters(omega=1.7), k=20, record=False, motor=MOTOR)
    dominating = [
        p
        for p in front.points
        if p.mean_velocity >= constant.Vp
        and p.cost_of_transport < constant.energy.cost_of_transport
    ]
    assert dominating


@pytest.mark.slow
def test_front_file(front, tmp_path) -> None:
    import xarray as xr

    path = write_front(front, tmp_path / "front.nc")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert ds["mean_velocity"].dims == ("point",)
        assert ds["cost_of_transport"].dims == ("point",)
        assert ds.sizes["point"] == 3
        assert {"version", "commit", "model"} <= set(ds.attrs)
        assert ds.attrs["problem_motor"] == "dc_motor"
        assert ds.attrs["status"] == front.status and ds.attrs["message"] == front.message
        assert ds.attrs["success"] == int(front.success)
        assert ds.attrs["merit_valid"] == int(front.merit_valid)
        assert math.isclose(float(ds["cost_of_transport"][0]), front.points[0].cost_of_transport)


def test_energy_objective_needs_a_target() -> None:
    with pytest.raises(ParameterError, match="target_mean_velocity"):
        RotorProblem(objective="energy")
    with pytest.raises(ParameterError, match="objective must be one of"):
        RotorProblem(objective="speed")


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--gear-efficiency", "1.5"], "gear_efficiency"),
        (["--box-mass", "0"], "--box-mass"),
        (["--resistance", "-2"], "resistance"),
    ],
)
def test_pareto_cli_rejects_bad_motor_data(capsys, argv, words) -> None:
    assert main(["pareto", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1


@pytest.mark.slow
def test_weighted_objective_trades_speed_for_energy(front) -> None:
    # Weighted sums: maximising Xp - w E can only lower E and Xp against the speed
    # optimum (w = 0); both re-simulated exactly.
    from ocp.solver import solve

    fastest = front.speed_optimum
    problem = front.problem.replace(objective="weighted", energy_weight=0.2)
    weighted = solve(problem, OPTIONS, warm_start=fastest)
    assert weighted.converged and fastest.converged
    assert weighted.energy.balance_closed
    assert weighted.Xp <= fastest.Xp + 1e-9
    assert (
        weighted.energy.electrical_energy_per_period < fastest.energy.electrical_energy_per_period
    )
    assert weighted.objective == pytest.approx(
        weighted.Xp - 0.2 * weighted.energy.electrical_energy_per_period, rel=0.02
    )
