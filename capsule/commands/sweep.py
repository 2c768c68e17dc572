"""``capsule sweep``: compute a parameter map over a grid and save it as NetCDF."""

from __future__ import annotations

import argparse
import sys
import time

from capsule.cli import CommandError, to_json
from capsule.model import add_friction_arguments, friction_values


def register(sub: argparse._SubParsersAction) -> None:
    from capsule.parameters import PERIOD_LIMIT
    from capsule.sweep import (
        BYTES_PER_POINT,
        DEFAULT_CHUNK_SIZE,
        POINT_LIMIT,
        SCHEDULER_CONNECT_TIMEOUT_S,
        TABLE2_GRID,
    )

    p = sub.add_parser(
        "sweep",
        help="parameter map over a (mu, beta, omega[, delta, alpha0]) grid -> NetCDF",
        description=(
            "Compute Xp, Vp, regime, steady flag, min normal reaction and stick fraction on a "
            "grid (each axis A:B:STEP inclusive, or one value). Finished chunks are kept in "
            "OUT.parts/ so an interrupted sweep resumes where it stopped. Each chunk records "
            "the package version, derivation hash and git commit that computed it; on resume, "
            "chunks computed by any other code version are named on stderr, discarded and "
            "recomputed (never mixed into one file). A truncated, damaged or misplaced chunk "
            "(each records its index, grid hash and checksum) is named, discarded and "
            "recomputed."
        ),
    )
    p.add_argument(
        "--mu", default=TABLE2_GRID["mu"], help=f"A:B:STEP or value (default {TABLE2_GRID['mu']})"
    )
    p.add_argument(
        "--beta",
        default=TABLE2_GRID["beta"],
        help=f"A:B:STEP or value (default {TABLE2_GRID['beta']})",
    )
    p.add_argument(
        "--omega",
        default=TABLE2_GRID["omega"],
        help=f"A:B:STEP or value (default {TABLE2_GRID['omega']})",
    )
    add_friction_arguments(p, value_type=str, skip=("mu",))
    p.add_argument(
        "--alpha0", default=None, help="initial rotor angle [rad], value or A:B:STEP (default 0)"
    )
    p.add_argument("--solver", default="exact", choices=("exact", "smoothed"))
    p.add_argument(
        "--eta", type=float, default=1e4, help="smoothing steepness (smoothed solver), default 1e4"
    )
    p.add_argument(
        "--k", type=int, default=5, help="measured period [k tau_p, (k+1) tau_p], default 5"
    )
    p.add_argument("--v0", type=float, default=0.0, help="initial velocity V(0), default 0")
    p.add_argument("--steady", action="store_true", help="also compute the steady periodic Xp, Vp")
    p.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, help="points per chunk")
    p.add_argument(
        "--max-points",
        type=int,
        default=POINT_LIMIT,
        help=f"refuse grids of more points (default {POINT_LIMIT}, about "
        f"{POINT_LIMIT * BYTES_PER_POINT / 2**20:.0f} MiB); raise it to allow a larger grid",
    )
    p.add_argument(
        "--max-periods",
        type=int,
        default=PERIOD_LIMIT,
        help=f"refuse k + 1 above it (default {PERIOD_LIMIT}); raise it to allow a larger --k",
    )
    p.add_argument(
        "--out",
        required=True,
        help="output NetCDF file (FILE.nc); an existing file of the same grid is recomputed "
        "and replaced, any other file is kept unless --overwrite. OUT.lock marks a running "
        "sweep: a second sweep on the same OUT exits with status 2",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing OUT (and OUT.parts/) that holds another grid or another file",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, help="run on a local Dask cluster of N worker processes (127.0.0.1)"
    )
    where.add_argument(
        "--scheduler",
        help="address of an existing Dask scheduler, e.g. tcp://10.0.0.1:8786. Dask's "
        "protocol trusts the scheduler: it can run code in this process and receives the "
        "sweep's data, so use only a scheduler you control (a warning is printed for one "
        f"that is not on this machine); an unreachable address fails after "
        f"{SCHEDULER_CONNECT_TIMEOUT_S} s",
    )
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: when a terminal)",
    )
    p.add_argument(
        "--allow-lift-off",
        action="store_true",
        help="continue the map above Omegamax: every lift-off point simulated again with the "
        "box free to fly and land (regime hopping; adds flight_fraction, max_hop_height, "
        "landing_loss_per_period; exact solver; this pass is not resumable)",
    )
    p.add_argument(
        "--restitution",
        type=float,
        default=0.0,
        help="restitution e of the landings with --allow-lift-off, 0 <= e <= 1 (default 0)",
    )
    p.add_argument("--keep-parts", action="store_true", help="keep OUT.parts/ after writing OUT")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(handler=_sweep)


MAX_WORKERS = 64
"""Most local Dask worker processes (as ``capsule ocp --workers``); more use --scheduler."""


def _check_axis_numbers(args: argparse.Namespace) -> None:
    """Each number of the axis options (``A:B:STEP`` or ``A``) passes ``check_number``:
    a subnormal STEP or a value whose products overflow is refused as the flags are."""
    from capsule.cli import check_number

    axes = ["mu", "beta", "omega", "alpha0", *_law_axis_names()]
    for name in axes:
        text = getattr(args, name, None)
        if not isinstance(text, str):
            continue
        for part in text.split(":"):
            try:
                number = float(part)
            except ValueError:
                continue  # not a number: capsule.sweep.parse_axis names the malformed range
            check_number(f"--{name.replace('_', '-')}", number)


def _law_axis_names() -> list[str]:
    """The friction law parameters that are sweep axes (``--delta``, ``--mu-static``)."""
    from capsule.model import all_law_parameters

    return [name for name in all_law_parameters() if name != "mu"]


def _sweep(args: argparse.Namespace) -> int:
    import numpy as np

    from capsule.kernels import KernelOptions
    from capsule.outputs import RESULT_SUFFIX, check_output_path
    from capsule.results import Regime
    from capsule.sweep import (
        finished_chunks,
        grid_from_strings,
        merit_valid,
        point_status,
        status_summary,
        write_sweep,
    )

    if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
        raise CommandError(
            f"--workers must be an integer in [1, {MAX_WORKERS}], got {args.workers}"
        )
    _check_axis_numbers(args)
    # Before computing: a bad --out must not waste the sweep. Whether an existing file may
    # be replaced is write_sweep's decision (a file of the same grid, or --overwrite).
    out = check_output_path(args.out, "--out", suffixes=(RESULT_SUFFIX,))
    if args.scheduler is not None:
        from capsule.sweep import remote_scheduler_warning

        warning = remote_scheduler_warning(args.scheduler)
        if warning:
            print(f"capsule sweep: warning: {warning}", file=sys.stderr)
    if args.allow_lift_off:
        from capsule.parameters import check_range

        check_range("restitution", args.restitution, low=0.0, high=1.0)
        if args.solver != "exact":
            raise CommandError(f"--allow-lift-off needs --solver exact, got {args.solver}")
    law_ranges = friction_values(args.friction, vars(args))
    law_ranges.pop("mu", None)
    options = KernelOptions(
        friction=args.friction,
        solver=args.solver,
        eta=args.eta,
        k=args.k,
        v0=args.v0,
        steady_values=args.steady,
    )
    spec = grid_from_strings(
        mu=args.mu,
        beta=args.beta,
        omega=args.omega,
        alpha0=args.alpha0,
        **law_ranges,
        options=options,
        chunk_size=args.chunk_size,
        max_points=args.max_points,
        max_periods=args.max_periods,
    )

    resumed = len(finished_chunks(spec, out))
    start = time.perf_counter()
    results = write_sweep(
        spec,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=args.progress,
        keep_parts=args.keep_parts,
        overwrite=args.overwrite,
    )
    if args.allow_lift_off:
        from capsule.hopping_map import continue_above_lift_off
        from capsule.sweep import open_sweep, write_netcdf

        hopping = continue_above_lift_off(
            open_sweep(out), args.restitution, progress=bool(args.progress)
        )
        write_netcdf(hopping, out)
        results = {name: hopping[name].values for name in ("regime", "Xp", "steady")}
        results["failed"] = hopping["status"].values < 0
    elapsed = time.perf_counter() - start
    codes = results["regime"].ravel()
    counts = {r.value: int(np.sum(codes == i)) for i, r in enumerate(Regime)}
    counts["failed"] = int(np.sum(codes < 0))
    sweep_status = status_summary(results["regime"], results["failed"])
    valid = merit_valid(point_status(results["regime"], results["failed"]), results["Xp"])
    summary = {
        "success": bool(sweep_status["success"]),
        "status": sweep_status["status"],
        "message": sweep_status["message"],
        # Every point's Xp and Vp may be quoted (no lift-off, no failure); per point in the file.
        "merit_valid": bool(valid.all()),
        "merit_valid_points": int(valid.sum()),
        "out": str(args.out),
        "dims": dict(zip(spec.dims, spec.shape, strict=True)),
        "points": spec.n_points,
        "chunks": spec.n_chunks,
        "chunks_resumed": resumed,
        "seconds": round(elapsed, 3),
        "regimes": counts,
        "steady_points": int(results["steady"].sum()),
    }
    if args.json:
        print(to_json(summary))
    else:
        dims = " x ".join(f"{d}={n}" for d, n in summary["dims"].items())
        print(
            f"wrote {args.out}: {dims} = {spec.n_points} points in {elapsed:.2f} s "
            f"({resumed} of {spec.n_chunks} chunks resumed)"
        )
        print("regimes: " + ", ".join(f"{k} {v}" for k, v in counts.items()), file=sys.stdout)
    return 0
