"""The control polish (``ocp.polish``) on the report's optimal-control cases.

For the basic problem (mu 0.4, beta 0.3, mean speed 1.7, w_max 3, u_max 10) with
Coulomb and Stribeck (delta 2) friction, under the quick options (``QUICK`` from one
start, as the quick report) and the default ones, prints: the unpolished and polished
Xp and their relative change, the chattering measures (``control_switches``,
``control_total_variation``) before and after, the polish's status, IPOPT iterations and
wall time (solve and its verification), and the load average.

Run: ``nice python benchmarks/bench_ocp_polish.py [--quick-only]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os

from ocp.polish import polish_answer
from ocp.problem import RotorProblem
from ocp.solver import QUICK, SolverOptions, solve

CASES = {
    "coulomb": {},
    "stribeck2": {"friction": "stribeck", "delta": 2.0},
}
OPTIONS = {
    "quick": dataclasses.replace(QUICK, pumped_start=False, max_iter=400),
    "default": SolverOptions(max_iter=400),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick-only", action="store_true")
    args = parser.parse_args()
    print(f"load average at start: {os.getloadavg()}")
    header = (
        f"{'case':<20}{'Xp before':>11}{'Xp after':>11}{'rel. change':>13}"
        f"{'switches':>10}{'tot. var.':>13}{'status':>9}{'iter':>6}{'polish s':>10}"
        f"{'verify s':>10}"
    )
    print(header)
    for option_name, options in OPTIONS.items():
        if args.quick_only and option_name != "quick":
            continue
        for case, changes in CASES.items():
            plain = solve(
                RotorProblem(**changes), dataclasses.replace(options, polish_control=False)
            )
            polished, listed = polish_answer(plain, options, [])
            report = polished.polish
            verify_s = sum(
                s.wall_time_s for s in listed if getattr(s, "name", "").startswith("verify")
            )
            b, a = report.before, report.after or {}
            print(
                f"{case + ' ' + option_name:<20}{report.Xp_before:>11.6f}{report.Xp_after:>11.6f}"
                f"{report.relative_change:>13.2e}"
                f"{b['control_switches']:>4} -> {a.get('control_switches', '-'):>2}"
                f"{b['control_total_variation']:>6.2f} -> {a.get('control_total_variation', float('nan')):>4.2f}"
                f"{report.status:>9}{report.iterations:>6}{report.wall_time_s:>10.2f}"
                f"{verify_s:>10.2f}"
            )
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
