"""Optimal rotor-speed profile for the basic dataset, exact stick-slip friction.

Objective: maximise the displacement per period ``Xp = X(T) - X(0)`` of the periodic
steady state, ``T = 2 pi / 1.7`` (one rotor revolution per period: the rotor speed
``w`` varies about its period mean ``omega = 1.7``).
Constants: ``mu = 0.4``, ``beta = 0.3`` (paper, Eq. 8), Coulomb friction, rotor speed
``0 <= w <= 2``, angular acceleration ``|u| <= 3``, no lift-off (``N >= 0``).
States: ``X, V`` (box position, velocity), ``alpha, w`` (rotor angle, speed);
control ``u = alpha''``, piecewise constant on 80 Radau collocation intervals. For a
few seconds' run the search is restricted to two cyclic mode sequences (``+0-0``:
forward slip, stick, backward slip, stick; ``+-0+0``: two thrust strokes); ``capsule ocp``
searches all fifteen of up to five phases.

Run: ``MPLBACKEND=Agg python examples/ocp_basic.py`` (a few seconds); writes
``ocp_basic.png`` in the current directory. With ``CAPSULE_EXAMPLES_SMALL=1`` (the
examples smoke test) it uses 40 intervals.
"""

from __future__ import annotations

import os

from capsule import Parameters
from ocp.plots import plot_result
from ocp.problem import RotorProblem
from ocp.solver import SolverOptions, solve


def main() -> None:
    physics = Parameters(mu=0.4, beta=0.3, omega=1.7)  # the same as for simulate()
    problem = RotorProblem.from_parameters(physics, w_max=2.0, u_max=3.0)
    intervals = 40 if os.environ.get("CAPSULE_EXAMPLES_SMALL") else 80
    options = SolverOptions(intervals=intervals, mode_sequences=("+0-0", "+-0+0"))
    result = solve(problem, options)
    summary = result.summary()
    for key in (
        "success",
        "status",
        "status_name",
        "merit_valid",
        "Xp",
        "Xp_constant_speed",
        "gain_over_constant_speed",
        "Xp_verified",
        "verification_error",
        "min_normal_reaction",
        "solve_time_s",
        "modes",
        "durations",
        "candidate_count",
    ):
        print(f"{key:>26}: {summary[key]}")
    print(f"{'plot':>26}: {plot_result(result, 'ocp_basic.png')}")


if __name__ == "__main__":
    main()
