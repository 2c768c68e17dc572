"""``capsule limits``: characteristic speeds and mass ratios (paper, Eqs. 11-12)."""

from __future__ import annotations

import argparse

from capsule.cli import to_json


def register(sub: argparse._SubParsersAction) -> None:
    limits = sub.add_parser(
        "limits", help="characteristic speeds Omega1, Omega2, Omegamax (Eqs. 11-12)"
    )
    limits.add_argument("--mu", type=float, required=True, help="friction coefficient, >= 0")
    limits.add_argument("--beta", type=float, required=True, help="mass ratio m/M, > 0")
    limits.add_argument(
        "--omega", type=float, help="rotor speed Omega > 0: adds beta1, beta2, beta_max"
    )
    limits.add_argument("--json", action="store_true", help="print one JSON object")
    limits.set_defaults(handler=_limits)


def _limits(args: argparse.Namespace) -> int:
    from capsule.limits import characteristic_limits

    result = characteristic_limits(args.mu, args.beta, args.omega)
    if args.json:
        print(to_json(result))
    else:
        from capsule.results import text_lines

        print("\n".join(text_lines(result)))
    return 0
