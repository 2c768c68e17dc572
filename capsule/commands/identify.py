"""``capsule identify``: friction parameters with 95 % confidence intervals from a measured run.

Examples::

    capsule simulate --omega 1.5 --periods 4 --csv run.csv --samples-per-period 100 \\
        --noise 1e-3 --seed 1
    capsule identify run.csv --beta 0.3 --json                 # Coulomb mu
    capsule identify run.csv --beta 0.3 --friction auto --json # the law of least BIC
    capsule identify run_si.csv --beta 0.3 --r 0.2 --omega 1.5 # columns t [s], x [m]

The record is a CSV file with a header: columns ``tau`` and ``X`` (dimensionless, Eq. 6)
or ``t`` [s] and ``x`` [m] (with ``--r``, ``--g``), and the drive as an ``alpha`` column
(rotor angle, constant speed), ``--omega`` or ``--rotor FILE.nc`` (an optimal-control
program). Lines starting with ``#`` are comments. A bad record (missing columns, time not
increasing, NaN rows, fewer than two periods, a box that never moves) is refused with a
one-line message (exit status 2); nothing is fitted to it.
"""

from __future__ import annotations

import argparse
import sys

from capsule.progress import running


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "identify",
        help="fit the stick-slip model to a measured run: mu, delta, mu_static with 95%% intervals",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("data", metavar="DATA.csv", help="the record: tau, X (or t, x); alpha")
    p.add_argument("--beta", type=float, required=True, help="mass ratio m/M (known)")
    p.add_argument(
        "--friction",
        choices=("coulomb", "stribeck", "static", "auto"),
        default="coulomb",
        help="law fitted: coulomb (mu), stribeck (mu, delta), static (mu, mu_static), or "
        "auto (the least BIC of the three; default coulomb)",
    )
    p.add_argument("--omega", type=float, default=None, help="constant rotor speed Omega")
    p.add_argument(
        "--alpha0", type=float, default=0.0, help="rotor angle at tau = 0 with --omega [rad]"
    )
    p.add_argument("--rotor", metavar="FILE.nc", help="rotor program: a capsule ocp --out file")
    p.add_argument("--r", type=float, default=None, help="rotor radius [m] for columns t, x")
    p.add_argument("--g", type=float, default=None, help="gravity [m/s^2] (default 9.81)")
    p.add_argument(
        "--intervals",
        choices=("profile", "wald"),
        default="profile",
        help="confidence intervals from the profile likelihood (default) or the Fisher "
        "information (Wald)",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", metavar="FILE.nc", help="write the record, fit and profiles (NetCDF)")
    p.set_defaults(handler=_identify)


def _identify(args: argparse.Namespace) -> int:
    from capsule.cli import to_json
    from capsule.identification import identify
    from capsule.parameters import STANDARD_GRAVITY

    out = None
    if args.out:
        from capsule.outputs import check_output_path

        out = check_output_path(args.out, "--out", suffixes=(".nc",), inputs=(args.data,))
    with running("identify"):
        result = identify(
            args.data,
            beta=args.beta,
            friction=args.friction,
            omega=args.omega,
            alpha0=args.alpha0,
            rotor=args.rotor,
            r=args.r,
            g=STANDARD_GRAVITY if args.g is None else args.g,
            intervals=args.intervals,
            profile_curves=out is not None,
        )
    if out is not None:
        result.to_xarray().to_netcdf(out)
        print(f"capsule identify: wrote {args.out}", file=sys.stderr)
    data = result.summary()
    if args.json:
        print(to_json(data))
    else:
        for key in ("law", "mu", "mu_ci", "delta", "delta_ci", "mu_static", "mu_static_ci"):
            if data[key] is not None:
                print(f"{key:>14}: {data[key]}")
        for key in ("v0", "x0", "residual_rms", "noise_sigma", "samples", "periods", "message"):
            print(f"{key:>14}: {data[key]}")
        for name, verdict in data["identifiable"].items():
            flag = "yes" if verdict["identifiable"] else "no"
            print(f"{'identifiable':>14}: {name}: {flag} ({verdict['reason']})")
        if data["model_selection"]:
            print(f"{'selection':>14}: {data['model_selection']['verdict']}")
        if data["closed_form"].get("applies"):
            print(f"{'mu (energy)':>14}: {data['closed_form']['mu_energy']}")
    return 0 if result.success else 1
