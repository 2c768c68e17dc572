"""``capsule continue``: follow the periodic steady state in one parameter.

Examples::

    capsule continue --param omega --from 0.5 --to 2.5 --json --out branch.nc
    capsule continue --param delta --from 0 --to 3 --friction stribeck --mu 0.1 --omega 1.8

Pseudo-arclength continuation of the fixed point of the period map (constant rotor
speed, exact stick-slip), with ``Xp``, ``Vp``, the mode sequence and the Floquet
multiplier at every point, and the parameter values where the mode sequence changes
(``boundaries``: ``stick_appears``, ``stick_vanishes``, ``backward_appears``,
``motion_starts``, ``lift_off``, ``fold``, ...), located to 1e-8 or better.

The branch is a success when it reaches ``--to``, lift-off or turns back past ``--from``
after a fold; one cut at ``--max-points`` or whose step fell below its minimum is a
failure (``success: false``, the message says where and why; exit status 1).
"""

from __future__ import annotations

import argparse
import sys

from capsule.model import add_friction_arguments, all_law_parameters

PARAMETERS = ("omega", "beta", *all_law_parameters())
# Kept here as numbers (not imported from capsule.continuation): registering the command
# must not import the numerical modules. tests check they agree.
MAX_POINTS = 20_000
MAX_POINTS_LIMIT = 1_000_000
POINTS_LIMIT = 100_000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "continue",
        help="continuation of the periodic steady state in omega, beta or a friction "
        "parameter: branch, Floquet multiplier, mode boundaries",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument(
        "--param",
        choices=PARAMETERS,
        required=True,
        help="the parameter varied (a friction parameter must be one of the chosen law's)",
    )
    p.add_argument("--from", dest="start", type=float, required=True, help="first value")
    p.add_argument("--to", dest="stop", type=float, required=True, help="last value")
    p.add_argument("--beta", type=float, default=0.3, help="mass ratio m/M (default 0.3)")
    p.add_argument(
        "--omega", type=float, default=1.7, help="rotor speed Omega when not varied (default 1.7)"
    )
    add_friction_arguments(p)
    p.add_argument(
        "--points",
        type=int,
        default=100,
        help="largest step = |to - from| / points in the (param, V*) plane "
        f"(default 100; 2 to {POINTS_LIMIT}, below --max-points)",
    )
    p.add_argument(
        "--max-points",
        type=int,
        default=MAX_POINTS,
        help=f"the branch stops, as a failure, after this many points (default {MAX_POINTS}; "
        f"at most {MAX_POINTS_LIMIT})",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--out",
        metavar="FILE.nc",
        help="write the branch as NetCDF; an existing file is kept unless --overwrite",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(handler=_continue)


def _continue(args: argparse.Namespace) -> int:
    from capsule.cli import CommandError, to_json
    from capsule.model import friction_values
    from capsule.parameters import Parameters
    from capsule.progress import running, step

    if not 2 <= args.max_points <= MAX_POINTS_LIMIT:
        raise CommandError(
            f"--max-points must be an integer from 2 to {MAX_POINTS_LIMIT}, got {args.max_points}"
        )
    if not 2 <= args.points <= POINTS_LIMIT:
        raise CommandError(
            f"--points must be an integer from 2 to {POINTS_LIMIT}, got {args.points}"
        )
    if args.points >= args.max_points:
        raise CommandError(
            f"--points must be below --max-points {args.max_points} (steps of |to - from| / "
            f"points make more branch points than that), got {args.points}"
        )
    values = {**vars(args), args.param: args.start}  # the model at the branch's start
    physics = Parameters(
        beta=values["beta"],
        omega=values["omega"],
        friction=args.friction,
        **friction_values(args.friction, values),
    )
    out = None
    if args.out:
        from capsule.outputs import check_result_path

        out = check_result_path(args.out, "--out", overwrite=args.overwrite)
    from capsule.continuation import continue_steady_state
    from capsule.provenance import provenance

    step(f"continue: {args.param} from {args.start:g} to {args.stop:g}")
    with running("continue"):
        branch = continue_steady_state(
            physics.model, args.param, args.start, args.stop,
            omega=None if args.param == "omega" else physics.omega,
            max_step=abs(args.stop - args.start) / args.points, max_points=args.max_points,
        )  # fmt: skip
    step(f"continue: {len(branch)} points, {len(branch.boundaries)} boundaries; {branch.end}")
    data = {**branch.as_dict(), "provenance": provenance()}
    write_error = None
    if out is not None:  # a file that cannot be written does not lose the printed branch
        from capsule.continuation import write_branch
        from capsule.outputs import write_files

        write_error = write_files(data, [("out", lambda: write_branch(branch, out) or out)])
    if args.json:
        print(to_json(data))
    else:
        from capsule.results import number

        print(f"{len(branch)} points; {branch.end}")
        for b in branch.boundaries:
            print(f"{b['kind']:>18} at {b['param']} = {number(b['value'])}: "
                  f"{b['modes_before']} -> {b['modes_after']}")  # fmt: skip
    if write_error is not None:
        print(f"capsule continue: error: --out {args.out}: {write_error}", file=sys.stderr)
        return 1
    if out is not None:
        print(f"capsule continue: wrote {args.out}", file=sys.stderr)
    return 0 if branch.success else 1
