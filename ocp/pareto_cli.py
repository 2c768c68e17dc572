"""``capsule pareto``: the speed-energy Pareto front of the rotor program.

Examples::

    capsule pareto --json --out front.nc          # default motor and robot, 24 points
    capsule pareto --points 20 --voltage 12 --json --out front.nc

The drive is a DC gear motor in SI units (``capsule.motor.DCMotor``; defaults documented
there) on a robot of box mass ``--box-mass``, particle mass ``--particle-mass`` and arm
radius ``--radius`` (their ratio is ``beta``). Prints the front (mean velocity ``Vp`` in
``r omega0`` and m/s, cost of transport ``E / ((M + 2m) g d)``), which points are
verified by exact re-simulation and which are Pareto-optimal (``pareto_optimal``: no
verified point is as fast and cheaper), and the constant-speed curve; ``--out`` writes
NetCDF (variables ``mean_velocity``, ``cost_of_transport``, ``pareto_optimal`` along
``point``) and the figure next to it (``FILE.png``). Bad options exit 2 (``--out`` is
checked before the work: it ends in ``.nc``, and an existing FILE.nc or FILE.png is kept
unless ``--overwrite``); a file that cannot be written afterwards is named in
``write_error`` (exit 1), the front is printed all the same.
"""

from __future__ import annotations

import argparse

from capsule.commands.design import add_motor_arguments, add_robot_arguments, motor_from_args


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``capsule pareto`` to the ``capsule`` parser."""
    p = sub.add_parser(
        "pareto",
        help="speed-energy Pareto front: mean velocity vs cost of transport (DC motor drive)",
        description=__doc__.split("\n\n")[0],
    )
    add_robot_arguments(p)
    p.add_argument(
        "--omega",
        type=float,
        default=1.7,
        help="rotor speed Omega, the period mean of w (default 1.7)",
    )
    p.add_argument(
        "--free-period",
        action="store_true",
        help="let each point choose its period too (--omega then seeds the guess)",
    )
    p.add_argument("--w-max", type=float, default=3.0, help="rotor speed bound (default 3)")
    p.add_argument("--u-max", type=float, default=10.0, help="angular acceleration bound")
    add_motor_arguments(p)
    p.add_argument(
        "--points",
        type=int,
        default=24,
        help="Pareto-optimal points sought (default 24); the trace stops a little past the "
        "cheapest point, dominated points are marked pareto_optimal = 0",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--out",
        metavar="FILE.nc",
        help="save NetCDF (FILE.nc) and FILE.png, the figure; an existing file is kept "
        "unless --overwrite",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace an existing --out file and its FILE.png"
    )
    p.set_defaults(handler=_pareto)


def problem_from_args(args: argparse.Namespace):
    from capsule.parameters import STANDARD_GRAVITY, check_range
    from ocp.problem import RotorProblem

    box = check_range("--box-mass", args.box_mass, low=0.0, low_inclusive=False)
    particle = check_range("--particle-mass", args.particle_mass, low=0.0, low_inclusive=False)
    motor = motor_from_args(args)
    groups = motor.groups(total_mass_kg=box + 2 * particle, r=args.radius, g=STANDARD_GRAVITY)
    return RotorProblem(
        mu=args.mu,
        beta=particle / box,
        w_max=args.w_max,
        u_max=args.u_max,
        omega=args.omega,
        free_period=args.free_period,
        motor=groups,
    ), motor


def _pareto(args: argparse.Namespace) -> int:
    import math
    import sys

    from capsule.cli import to_json
    from capsule.outputs import result_and_figure_paths, write_files
    from capsule.provenance import provenance
    from ocp.pareto import front_figure, pareto_front, write_front

    problem, motor = problem_from_args(args)
    out_path, figure_path = result_and_figure_paths(args.out, overwrite=args.overwrite)
    front = pareto_front(problem, points=args.points)
    summary = front.summary()
    speed_scale = args.radius * math.sqrt(9.81 / args.radius)
    summary["mean_velocity_m_s"] = [v * speed_scale for v in summary["mean_velocity"]]
    summary["motor"] = motor.as_dict()
    summary["constant_speed"] = {
        "omega": front.constant_omega.tolist(),
        "mean_velocity": front.constant_mean_velocity.tolist(),
        "cost_of_transport": front.constant_cost_of_transport.tolist(),
        "admissible": front.constant_admissible.tolist(),
    }
    summary["provenance"] = provenance()
    write_error = None
    if out_path is not None:
        from capsule.figures import save_figure

        write_error = write_files(
            summary,
            [
                ("out", lambda: write_front(front, out_path)),
                ("plot", lambda: save_figure(front_figure(front), figure_path)),
            ],
        )
    if args.json:
        print(to_json(summary))
    else:
        from capsule.results import text_lines

        keys = ("points", "verified_points", "pareto_points", "monotone",
                "min_cost_of_transport", "speed_optimum_mean_velocity",
                "constant_speed_best_cost_of_transport", "out", "plot", "write_error")  # fmt: skip
        print("\n".join(text_lines(summary, keys)))
    if write_error is not None:
        print(f"capsule pareto: error: --out {args.out}: {write_error}", file=sys.stderr)
        return 1
    return 0
