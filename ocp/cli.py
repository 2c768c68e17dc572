"""``capsule ocp``: the optimal rotor-speed profile, and the OCP result file.

Examples::

    capsule ocp --json                                   # basic dataset, exact Coulomb
    capsule ocp --friction stribeck --w-max 2 --u-max 3 --json
    capsule ocp --quick --json                           # coarser meshes, same search
    capsule ocp --modes +0- --modes +-0+- --json         # search these sequences only
    capsule ocp --out results/optimum.nc                 # NetCDF + optimum.png plot
    capsule ocp --mu 0.3:0.5 --robust worst --json       # one program for a mu range

Prints ``status`` (the integer code of ``ocp.Status``; ``status_name`` is its name), ``Xp``, ``Vp``, ``Xp_constant_speed``, ``Xp_verified``,
``verification_error``, ``min_normal_reaction``, ``solve_time_s`` and more. ``Xp`` is
the motion the box reaches from rest, verified by the exact simulator;
``Xp_collocation`` is the collocation NLP's value.
``Xp_constant_speed`` is null when the constant mean speed lifts off
(``constant_speed_regime: "lift_off"``, ``--omega`` above Omegamax): the planar model
gives no valid number there. ``gain_over_constant_speed`` is in the objective's measure
(``gain_measure``): Xp for a fixed period, Vp = Xp / T with ``--free-period``, which
also reports ``best_constant_speed``, ``Vp_best_constant_speed`` and
``gain_over_best_constant_speed`` (``--omega`` only seeds the guess there). A failed or
infeasible solve is a result (exit 0, ``status`` says so, figures of merit null), not an
error; bad options exit 2 (``--out`` is checked before the solve: it ends in ``.nc``,
and an existing FILE.nc or FILE.png is kept unless ``--overwrite``); Ctrl-C exits 130
with no result. A file that cannot be written after the solve (a full disk) does not
lose the result: it is printed all the same, naming only the files written, with
``write_error``, and the exit status is 1. ``candidates`` lists every solve of the
search with its fate. ``dXp_dmu``, ``dXp_dbeta`` (and ``dXp_ddelta``, ``dXp_dmu_static``
for the laws that have them) are the optimum's sensitivities (``ocp.sensitivity``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from capsule.model import add_friction_arguments, friction_values

# Upper limit of --intervals without --allow-large-mesh (ocp.solver.MAX_INTERVALS; kept
# here as a literal so that building the parser imports no solver modules).
MAX_INTERVALS = 1000


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``capsule ocp`` to the ``capsule`` parser."""
    p = sub.add_parser(
        "ocp",
        help="optimal rotor-speed profile maximising Xp (exact stick-slip collocation, IPOPT)",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("--beta", type=float, default=0.3, help="mass ratio m/M (default 0.3)")
    p.add_argument(
        "--omega",
        type=float,
        default=1.7,
        help="rotor speed Omega, the period mean of w (default 1.7)",
    )
    p.add_argument("--w-max", type=float, default=3.0, help="rotor speed bound (default 3)")
    p.add_argument(
        "--u-max", type=float, default=10.0, help="angular acceleration bound (default 10)"
    )
    p.add_argument(
        "--margin", type=float, default=0.0, help="normal reaction margin N >= margin (default 0)"
    )
    from ocp.robust_cli import UNCERTAIN, add_uncertain_arguments

    add_friction_arguments(p, skip=UNCERTAIN)
    add_uncertain_arguments(p)  # --mu etc. also as LO:HI or a,b,c, and --robust
    p.add_argument(
        "--eta", type=float, default=1e4, help="arctan steepness of --formulation smoothed"
    )
    p.add_argument(
        "--formulation",
        choices=("exact", "smoothed"),
        default="exact",
        help="exact multi-phase stick/slip (default) or smoothed arctan law at --eta",
    )
    p.add_argument(
        "--free-period",
        action="store_true",
        help=(
            "maximise Vp = Xp / T over the period T too (--omega then only seeds the "
            "guess); gains are in Vp, over the constant mean speed and over the best "
            "admissible constant speed (Omega <= min(w_max, Omegamax))"
        ),
    )
    p.add_argument("--period", type=float, default=None, help="period T (default 2 pi / Omega)")
    p.add_argument("--alpha0", type=float, default=None, help="fix alpha(0) (default free)")
    p.add_argument(
        "--intervals",
        type=int,
        default=None,
        help=f"collocation intervals of the full mesh, 8..{MAX_INTERVALS} (default 200)",
    )
    p.add_argument(
        "--allow-large-mesh",
        action="store_true",
        help=f"accept --intervals above {MAX_INTERVALS} (memory and time grow fast)",
    )
    p.add_argument(
        "--workers", type=int, default=2, help="processes for the candidate search (default 2)"
    )
    p.add_argument("--degree", type=int, default=3, help="Radau degree (default 3)")
    p.add_argument(
        "--modes",
        action="append",
        default=None,
        metavar="SEQ",
        help=(
            "search only this cyclic mode sequence, e.g. +0-0 (+ forward slip, 0 stick, "
            "- backward slip) or stick,forward,stick,backward (repeatable; default: all "
            "sequences of up to five phases)"
        ),
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="coarser meshes (60 intervals, screening at 20), one refinement; same sequences",
    )
    p.add_argument(
        "--no-verify",
        action="store_true",
        help="skip the exact re-simulation (no candidate is then confirmed: figures null)",
    )
    p.add_argument(
        "--allow-lift-off",
        action="store_true",
        help="let the box hop: flight phases (^ in --modes) between contact phases, every "
        "optimum verified by the hopping simulator from rest, printed beside the "
        "no-lift-off optimum (ocp.hopping; Coulomb, fixed period)",
    )
    p.add_argument(
        "--restitution",
        type=float,
        default=0.0,
        help="with --allow-lift-off: restitution e of the landings, 0..1 (default 0: "
        "plastic; e > 0 admits only landings with W- = 0, since a bounce is no phase)",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--out",
        metavar="FILE.nc",
        help="save NetCDF (FILE.nc) and FILE.png, the plot; an existing file is kept "
        "unless --overwrite",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace an existing --out file and its FILE.png"
    )
    p.set_defaults(handler=_ocp)
    from ocp.pareto_cli import register as register_pareto

    register_pareto(sub)


def problem_from_args(args: argparse.Namespace):
    from ocp.problem import RotorProblem
    from ocp.robust_cli import law_values

    return RotorProblem(
        beta=args.beta,
        friction=args.friction,
        **friction_values(args.friction, law_values(vars(args))),
        eta=args.eta,
        omega=args.omega,
        period=args.period,
        free_period=args.free_period,
        w_max=args.w_max,
        u_max=args.u_max,
        normal_reaction_margin=args.margin,
        alpha0=args.alpha0,
    )


def options_from_args(args: argparse.Namespace):
    from ocp.problem import parse_mode_sequence
    from ocp.solver import QUICK, SolverOptions

    base = QUICK if args.quick else SolverOptions()
    changes = {
        "formulation": args.formulation,
        "degree": args.degree,
        "verify": not args.no_verify,
        "workers": args.workers,
        "allow_large_mesh": args.allow_large_mesh,
    }
    if args.intervals is not None:
        if args.intervals > MAX_INTERVALS and not args.allow_large_mesh:
            raise ValueError(
                f"--intervals must be in [8, {MAX_INTERVALS}], got {args.intervals} "
                "(pass --allow-large-mesh to go beyond)"
            )
        changes["intervals"] = args.intervals
    if args.modes:
        changes["mode_sequences"] = tuple(parse_mode_sequence(m) for m in args.modes)
    from dataclasses import replace

    return replace(base, **changes)


def write_netcdf(result, path: str | Path) -> Path:
    """The optimum on its solution grid (``tau`` includes both period ends), with provenance.

    Written atomically (``capsule.outputs.atomic_output``). A result that is not
    ``converged`` is saved as its last iterate, labelled in the ``status`` and
    ``content`` attributes, with no ``Xp`` attribute. The Dataset is
    ``OcpResult.to_xarray()``.
    """
    from capsule.outputs import atomic_output

    path = Path(path)
    ds = result.to_xarray()
    with atomic_output(path) as temporary:
        ds.to_netcdf(temporary, engine="h5netcdf")
    return path


def _ocp(args: argparse.Namespace) -> int:
    import sys

    from capsule.cli import to_json
    from capsule.outputs import result_and_figure_paths, write_files
    from ocp.solver import solve

    problem = problem_from_args(args)
    if args.allow_lift_off:
        from ocp.hopping_cli import run as run_hopping

        # The no-lift-off search it compares with: the command's options, all sequences
        # (--modes then names the hopping sequences, with ^ for flight).
        planar = options_from_args(argparse.Namespace(**{**vars(args), "modes": None}))
        return run_hopping(args, problem, planar)
    if args.restitution != 0.0:
        raise ValueError("--restitution needs --allow-lift-off")
    if args.robust or problem.uncertain:
        from ocp.robust_cli import run

        return run(args, problem)
    options = options_from_args(args)
    out_path, plot_path = result_and_figure_paths(args.out, overwrite=args.overwrite)
    result = solve(problem, options)
    if args.quick:
        result = result.marked_coarse()
    summary = result.summary()
    write_error = None
    if out_path is not None and result.tau.size:
        from ocp.plots import plot_result

        write_error = write_files(
            summary,
            [
                ("out", lambda: write_netcdf(result, out_path)),
                ("plot", lambda: plot_result(result, plot_path)),
            ],
        )
    if args.json:
        print(to_json(summary))
    else:
        keys = (
            "status",
            "status_name",
            "message",
            "Xp",
            "Xp_collocation",
            "Vp",
            "Xp_constant_speed",
            "constant_speed_regime",
            "gain_measure",
            "gain_over_constant_speed",
            "best_constant_speed",
            "Vp_best_constant_speed",
            "gain_over_best_constant_speed",
            "Xp_verified",
            "verification_error",
            "verification_passed",
            "min_normal_reaction",
            "upper_bound",
            "optimality_gap",
            "solve_time_s",
            "modes",
            "durations",
            "effective_modes",
            "effective_durations",
            "control_total_variation",
            "control_switches",
            "candidate_count",
            "out",
            "plot",
            "write_error",
        )
        from capsule.results import text_lines

        print("\n".join(text_lines(summary, keys)))
    if write_error is not None:
        print(f"capsule ocp: error: --out {args.out}: {write_error}", file=sys.stderr)
        return 1
    return 0
