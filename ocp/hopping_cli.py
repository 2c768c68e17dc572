"""``capsule ocp --allow-lift-off``: the rotor OCP with flight phases (``ocp.hopping``).

Runs the no-lift-off search (``ocp.solve`` with the command's options: the optimum the
hopping one is compared with, and its start), then the hopping candidates (``--modes``
with ``^`` for flight, e.g. ``--modes +0-^``; default ``ocp.hopping.default_sequences``)
with landings of restitution ``--restitution`` (default 0, plastic). Prints ``Xp`` (the
hopping optimum verified from rest by the hopping simulator), ``Xp_collocation``,
``modes``, ``durations``, ``flight_time``, ``Xp_no_lift_off`` and ``gain_over_no_lift_off``,
the verification's ``periods_from_rest`` and ``verification_gap``, and each candidate.
No candidate verified: ``Xp`` is null and ``status`` is ``"not verified"`` (exit 0).
"""

from __future__ import annotations

import argparse
import math


def check_arguments(args: argparse.Namespace) -> None:
    """One-line errors for options the hopping OCP does not take."""
    from capsule.parameters import ParameterError

    e = args.restitution
    if not (isinstance(e, float) and 0.0 <= e <= 1.0):
        raise ParameterError(f"--restitution must be in [0, 1], got {e!r}")
    if args.formulation != "exact":
        raise ParameterError("--allow-lift-off needs --formulation exact")
    if args.free_period:
        raise ParameterError("--allow-lift-off needs a fixed period (no --free-period)")
    if args.out:
        raise ParameterError("--allow-lift-off writes no --out file (print with --json)")


def summary(comparison) -> dict:
    """The printed keys of a ``ocp.hopping.HoppingComparison``."""
    best = comparison.hopping.best
    verification = best.verification if best is not None else None
    data = {
        "status": "verified" if best is not None else "not verified",
        "Xp": comparison.Xp_hopping,
        "Xp_collocation": best.Xp_collocation if best is not None else math.nan,
        "modes": comparison.code_hopping,
        "durations": [float(h) for h in best.durations] if best is not None else [],
        "flight_time": comparison.flight_time,
        "restitution": comparison.restitution,
        "periods_from_rest": verification.periods if verification else None,
        "verification_gap": verification.gap if verification else math.nan,
        "max_hop_height": verification.max_height if verification else math.nan,
        "landing_speed": verification.landing_speed if verification else math.nan,
        "Xp_no_lift_off": comparison.Xp_no_lift_off,
        "modes_no_lift_off": comparison.code_no_lift_off,
        "gain_over_no_lift_off": comparison.gain,
        "candidates": [
            {
                "modes": c.code,
                "intervals": int(c.u.size),
                "ipopt_status": c.ipopt_status,
                "Xp_collocation": c.Xp_collocation,
                "Xp_verified": c.Xp,
                "verified": c.verified,
                "message": c.verification.message if c.verification else "",
            }
            for c in comparison.hopping.candidates
        ],
    }
    return data


def run(args: argparse.Namespace, problem, options) -> int:
    """Solve, compare and print (``capsule ocp --allow-lift-off``); ``options``: the
    ``ocp.SolverOptions`` of the no-lift-off search."""
    from capsule.cli import to_json
    from capsule.results import text_lines
    from ocp.hopping import DEFAULT_MESH, check_hopping_code, compare_with_no_lift_off
    from ocp.solver import solve

    check_arguments(args)
    sequences = tuple(check_hopping_code(m) for m in args.modes) if args.modes else None
    no_lift_off = solve(problem, options)
    comparison = compare_with_no_lift_off(
        problem,
        no_lift_off=no_lift_off,
        restitution=args.restitution,
        sequences=sequences,
        mesh=DEFAULT_MESH,
    )
    data = summary(comparison)
    if args.json:
        print(to_json(data))
    else:
        keys = [k for k in data if k != "candidates"]
        print("\n".join(text_lines(data, keys)))
    return 0
