"""``capsule map``: filled contour maps of a sweep file (paper, Figs. 9 and 11)."""

from __future__ import annotations

import argparse
import sys

from capsule.cli import CommandError, to_json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "map",
        help="contour map of Xp / Vp from a sweep file, with the limit curves (Figs. 9, 11)",
    )
    p.add_argument("file", help="sweep NetCDF file written by `capsule sweep`")
    p.add_argument(
        "--plane",
        default="omega,beta",
        help="omega,beta | mu,omega | mu,beta | all (the 3 x 2 layout of Figs. 9/11)",
    )
    p.add_argument(
        "--variable",
        default="both",
        choices=(
            "Xp",
            "Vp",
            "both",
            "flight_fraction",
            "max_hop_height",
            "landing_loss_per_period",
        ),
        help="what to draw; the last three need a sweep made with --allow-lift-off",
    )
    p.add_argument(
        "--at",
        default="",
        help="values of the other parameters, e.g. mu=0.4,beta=0.3 (nearest grid value; "
        "default: the basic dataset mu=0.4, beta=0.3, omega=1.7)",
    )
    p.add_argument(
        "--steady", action="store_true", help="draw the steady values (sweep made with --steady)"
    )
    p.add_argument(
        "--no-hatch", action="store_true", help="do not hatch points that are not steady at k"
    )
    p.add_argument("--out", required=True, help="figure file (.pdf, .svg or .png)")
    p.add_argument("--json", action="store_true", help="print a JSON summary (file, caption)")
    p.set_defaults(handler=_map)


def _parse_at(text: str) -> dict[str, float]:
    at: dict[str, float] = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        name, sep, value = item.partition("=")
        if not sep:
            raise CommandError(f"--at: expected NAME=VALUE, got {item!r}")
        try:
            at[name.strip()] = float(value)
        except ValueError:
            raise CommandError(f"--at: {name.strip()} must be a number, got {value!r}") from None
    return at


def _map(args: argparse.Namespace) -> int:
    from capsule.outputs import FIGURE_SUFFIXES, check_output_path
    from capsule.progress import step

    # Never onto the sweep file it reads (a sweep file named like a figure, s.png).
    out = check_output_path(args.out, "--out", suffixes=FIGURE_SUFFIXES, inputs=(args.file,))
    at = _parse_at(args.at)
    from capsule import maps

    ds = maps.read_sweep(args.file)

    unknown = set(at) - set(maps.BASIC_POINT)
    if unknown:
        raise CommandError(f"--at: unknown parameter {sorted(unknown)[0]!r}")
    if args.variable not in ("Xp", "Vp", "both") and args.variable not in ds:
        raise CommandError(
            f"--variable {args.variable}: {args.file} has none; make it with capsule sweep "
            "--allow-lift-off"
        )
    hatch = not args.no_hatch
    planes = tuple(maps.PLANES) if args.plane == "all" else (maps.parse_plane(args.plane),)
    for plane in planes:  # bad --at values or axes: one error line, before any progress line
        maps.select_plane(ds, plane, at)
    step(f"map: drawing {'every plane' if args.plane == 'all' else args.plane} of {args.file}")
    if args.plane == "all" or args.variable == "both":
        fig = maps.map_figure(ds, at=at, use_steady=args.steady, mark_unsteady=hatch, planes=planes)
    else:
        fig = maps.plane_map(
            ds, planes[0], args.variable, at=at, use_steady=args.steady, mark_unsteady=hatch
        )
    for panel in getattr(fig, "empty_panels", []):
        print(
            f"capsule map: warning: {panel} has no finite value (lift-off or solver failure "
            "at every point); the panel is empty",
            file=sys.stderr,
        )
    from capsule.figures import save_figure

    step(f"map: writing {out}")
    path = save_figure(fig, out)
    if args.json:
        print(to_json({"out": str(path), "caption": fig.caption}))
    else:
        print(f"wrote {path}")
        print(fig.caption)
    return 0
