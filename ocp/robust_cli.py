"""``capsule ocp --robust worst|mean``: one rotor program for a friction range.

Examples::

    capsule ocp --mu 0.3:0.5 --robust worst --json --out robust.nc
    capsule ocp --mu 0.3,0.4,0.5 --robust mean --json
    capsule ocp --friction stribeck --delta 1:3 --robust worst --json

``--mu LO:HI`` is an interval, ``--mu a,b,c`` a list (likewise ``--delta`` and
``--mu-static`` for the laws that have them); a single number is exact as before.
Prints the usual keys of ``capsule ocp`` with ``Xp`` the verified worst case, and
``robust``, ``worst_case_Xp``, ``worst_case_mu``, ``check_mu``, ``check_Xp`` (the
curve re-simulated from rest), ``scenario_mu``, ``nominal_Xp``,
``constant_speed_Xp``, ``regret``, ``nominal_dXp_dmu`` (the nominal optimum's
sensitivity) (``ocp.robust.RobustResult.summary``). ``--out``
writes the program and the curve as NetCDF and FILE.png, the curves. Bad ranges exit
2 with a one-line message naming the parameter.
"""

from __future__ import annotations

import argparse

UNCERTAIN = ("mu", "delta", "mu_static")
"""Law parameters that may be given as a range on the command line."""


def add_uncertain_arguments(parser: argparse.ArgumentParser) -> None:
    """``--mu``, ``--delta``, ``--mu-static`` taking a value, ``LO:HI`` or ``a,b,c``."""
    from capsule.model import all_law_parameters, friction_laws

    laws = friction_laws()
    for name in UNCERTAIN:
        p = all_law_parameters()[name]
        defaults = []
        for law in laws.values():
            for own in law.parameters:
                if own.name == name:
                    shown = f"--{own.default_from}" if own.default_from else f"{own.default:g}"
                    defaults.append((shown, law.name))
        if len({shown for shown, _ in defaults}) == 1:  # as capsule.model's options
            default_text = defaults[0][0]
        else:
            default_text = ", ".join(f"{shown} for {law}" for shown, law in defaults)
        parser.add_argument(
            p.flag,
            type=str,
            default=None,
            help=(
                f"{p.doc} ({p.range_text()}; a value, LO:HI an interval or a,b,c a list "
                f"with --robust; default {default_text})"
            ),
        )
    parser.add_argument(
        "--robust",
        choices=("worst", "mean"),
        default=None,
        help=(
            "one rotor program for a friction range (--mu LO:HI or a,b,c): maximise the "
            "worst case or the mean of Xp over scenarios the solver picks; verified "
            "from rest on 21 points of the range"
        ),
    )


def law_values(values: dict) -> dict:
    """The flags' values: numbers as floats, ranges as their text (``RotorProblem`` parses)."""
    from ocp.uncertain import is_uncertain

    out = dict(values)
    for name in UNCERTAIN:
        value = out.get(name)
        if isinstance(value, str) and not is_uncertain(value):
            try:
                out[name] = float(value)
            except ValueError:
                from capsule.model import ParameterError

                raise ParameterError(
                    f"--{name.replace('_', '-')} must be a number, LO:HI or a,b,c; got {value!r}"
                ) from None
    return out


def run(args: argparse.Namespace, problem) -> int:
    """The robust solve of ``capsule ocp`` (``--robust``)."""
    import sys

    from capsule.cli import to_json
    from capsule.model import ParameterError
    from capsule.outputs import result_and_figure_paths, write_files
    from ocp.robust import RobustSettings, solve_robust

    if not problem.uncertain:
        raise ParameterError("--robust needs a range: --mu LO:HI or --mu a,b,c (or --delta ...)")
    if args.robust is None:
        names = ", ".join(f"--{k.replace('_', '-')}" for k, _ in problem.uncertain)
        raise ParameterError(f"{names} is a range: pass --robust worst or --robust mean")
    if args.formulation != "exact" or args.free_period:
        raise ParameterError("--robust needs --formulation exact and a fixed period")
    changes = {}
    if args.intervals is not None:
        changes["mesh"] = args.intervals
    elif args.quick:
        changes["mesh"] = 24
    if args.modes:
        if len(args.modes) > 1:
            raise ParameterError("--robust takes one --modes sequence (the nominal optimum's)")
        changes["modes"] = args.modes[0]
    settings = RobustSettings(**changes)
    out_path, plot_path = result_and_figure_paths(args.out, overwrite=args.overwrite)
    result = solve_robust(problem, args.robust, settings=settings)
    summary = result.summary()
    write_error = None
    if out_path is not None and result.optimum.tau.size:
        write_error = write_files(
            summary,
            [
                ("out", lambda: write_netcdf(result, out_path)),
                ("plot", lambda: write_plot(result, plot_path)),
            ],
        )
    if args.json:
        print(to_json(summary))
    else:
        for key in (
            "status_name",
            "message",
            "robust",
            "Xp",
            "worst_case_Xp",
            *(f"worst_case_{n}" for n in result.names),
            *(f"scenario_{n}" for n in result.names),
            "nominal_worst_case_Xp",
            "constant_speed_worst_case_Xp",
            "max_regret",
            "price_of_robustness",
            "out",
            "plot",
            "write_error",
        ):
            if key in summary:
                print(f"{key:>30}: {summary[key]}")
    if write_error is not None:
        print(f"capsule ocp: error: --out {args.out}: {write_error}", file=sys.stderr)
        return 1
    return 0


def write_plot(result, path):
    """``RobustResult.figure`` as PNG (the curves over the range); returns the path."""
    import matplotlib.pyplot as plt

    from capsule.outputs import save_figure

    figure = result.figure()
    try:
        return save_figure(figure, path)
    finally:
        plt.close(figure)


def write_netcdf(result, path):
    """The robust program (as ``ocp.cli.write_netcdf``) and its verified curve, atomically."""
    from pathlib import Path

    from capsule.outputs import atomic_output

    path = Path(path)
    ds = result.to_xarray()
    with atomic_output(path) as temporary:
        ds.to_netcdf(temporary, engine="h5netcdf")
    return path
