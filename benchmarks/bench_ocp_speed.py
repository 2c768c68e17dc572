"""CPU time of the OCP search against a baseline commit, and warm start against cold.

Prints, in one run:

1. the basic problem (``RotorProblem()``: mu 0.4, beta 0.3, mean speed 1.7, Coulomb,
   w_max 3, u_max 10): the full ``ocp.solve`` of this tree and of a baseline checkout
   (``--baseline /tmp/ocp-base``, a ``git worktree`` of the baseline commit, run with
   ``PYTHONPATH`` set to it), ``--repeat`` alternate runs of each, each run in a fresh
   process after a warm-up solve (imports and compiled kernels outside the timing); CPU
   time is ``time.process_time()`` plus the CPU of the finished children (the search's
   workers). Then this tree's full search against one single-sequence solve (the
   answer's sequence from the constant speed, same mesh, one refinement, no grow, no
   pumped start, no align), run alternately, with the ratio of every run;
2. with ``--warm``: the same problem at ``mu + --step`` solved cold and warm-started
   from the optimum at ``mu`` (``solve(problem, warm_start=previous)``: the warm start
   re-solved and certified, ``SolverOptions.warm_first``), in one process after a
   warm-up solve, ``--repeat`` cold and warm solves alternately: CPU times, each pair's
   ratio and that of the sums (target at least 3), the relative difference
   of the two headline Xp (target: the warm Xp at least the cold one, or within 1e-6),
   the certificate's verdict and the warm path's NLPs; and, as the yardstick of "the
   same optimum", the cold search one float of ``mu`` below and above (its floats move
   by up to 1e-4 of Xp there: other paths of its coarse solves, other meshes).

Run: ``nice python benchmarks/bench_ocp_speed.py [--baseline /tmp/ocp-base] [--repeat 3]
[--warm] [--only-warm] [--step 0.02]`` (``--only-warm``: the warm comparison alone).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
TREE = os.path.dirname(HERE)


def cpu_seconds() -> float:
    """``time.process_time()`` of this process plus the CPU of its finished children."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def child(kind: str, step: float, repeat: int = 3) -> dict:
    """One measured run in this process (``kind``: full, single or warm; warm: ``repeat``
    cold and warm solves, alternately)."""
    from ocp.problem import RotorProblem
    from ocp.solver import SolverOptions, solve

    problem = RotorProblem()
    solve(problem, SolverOptions(intervals=40, mode_sequences=("+0",), refine=1, grow=0))
    letters = {"forward": "+", "stick": "0", "backward": "-"}
    if kind == "warm":
        neighbour = problem.replace(mu=problem.mu + step)
        previous = solve(problem)
        pairs = []
        for _ in range(repeat):  # alternately, so that a change of load hits both
            started, cpu = time.perf_counter(), cpu_seconds()
            cold = solve(neighbour)
            cold_cpu, cold_wall = cpu_seconds() - cpu, time.perf_counter() - started
            started, cpu = time.perf_counter(), cpu_seconds()
            warm = solve(neighbour, warm_start=previous)
            warm_cpu, warm_wall = cpu_seconds() - cpu, time.perf_counter() - started
            pairs.append((cold_cpu, cold_wall, warm_cpu, warm_wall))
        # The cold search's own spread: the same step to the floats of mu next to it (its
        # coarse solves take other paths there, and its mesh and answer move with them).
        nudged = [
            solve(neighbour.replace(mu=math.nextafter(neighbour.mu, side)))
            for side in (-math.inf, math.inf)
        ]
        return {
            "pairs": pairs, "cold_Xp": cold.Xp, "warm_Xp": warm.Xp,
            "cold_modes": "".join(letters[m.value] for m in cold.modes),
            "warm_modes": "".join(letters[m.value] for m in warm.modes),
            "warm_stages": [s.name for s in warm.stages if not s.name.startswith("verify")],
            "cold_work": nlp_work(cold), "warm_work": nlp_work(warm),
            "nudged_Xp": [r.Xp for r in nudged], "mu": neighbour.mu,
        }  # fmt: skip
    options = SolverOptions()
    if kind == "single":
        sequence = os.environ["BENCH_OCP_SEQUENCE"]
        options = SolverOptions(
            mode_sequences=(sequence,), grow=0, refine=1, pumped_start=False,
            align_switches=False,
        )  # fmt: skip
    started, cpu = time.perf_counter(), cpu_seconds()
    result = solve(problem, options)
    return {
        "cpu": cpu_seconds() - cpu,
        "wall": time.perf_counter() - started,
        "Xp": result.Xp,
        "status": result.status.value,
        "modes": "".join(letters[m.value] for m in result.modes),
        **nlp_work(result),
    }


def nlp_work(result) -> dict:
    """The load-independent measure of a solve's work: its NLPs and the sum over them
    of IPOPT iterations times collocation intervals (the CPU time of a loaded machine
    varies by tens of per cent from run to run)."""
    import re

    solved = [s for s in result.stages if s.iterations > 0]
    sizes = [re.search(r"\((\d+) intervals", s.name) for s in solved]
    work = sum(
        s.iterations * (int(m.group(1)) if m else 60) for s, m in zip(solved, sizes, strict=True)
    )
    return {"nlps": len(solved), "iteration_intervals": work}


def run(tree: str, kind: str, step: float = 0.02, sequence: str = "", repeat: int = 3) -> dict:
    env = dict(os.environ, PYTHONPATH=tree, BENCH_OCP_SEQUENCE=sequence)
    out = subprocess.run(
        [sys.executable, os.path.abspath(__file__), "--child", kind, "--step", str(step),
         "--repeat", str(repeat)],
        env=env, cwd=tree, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="/tmp/ocp-base")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--warm", action="store_true")
    parser.add_argument("--step", type=float, default=0.02)
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--skip-baseline", action="store_true")
    parser.add_argument("--only-warm", action="store_true", help="the warm comparison alone")
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.step, max(args.repeat, 1))))
        return 0
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    sections_repeat = args.repeat
    if args.only_warm:
        args.skip_baseline, args.warm, sections_repeat = True, True, 0
    if not args.skip_baseline:
        print(f"full search, this tree ({TREE}) against the baseline ({args.baseline})")
        rows = []
        for k in range(sections_repeat):
            new = run(TREE, "full")
            base = run(args.baseline, "full")
            rows.append((new, base))
            print(
                f"  run {k + 1}: this tree CPU {new['cpu']:.2f} s (wall {new['wall']:.2f}) "
                f"Xp {new['Xp']!r} {new['modes']}; baseline CPU {base['cpu']:.2f} s (wall "
                f"{base['wall']:.2f}) Xp {base['Xp']!r} {base['modes']}; CPU ratio "
                f"{new['cpu'] / base['cpu']:.2f}; NLPs {new['nlps']} vs {base['nlps']}, "
                f"iterations x intervals {new['iteration_intervals']} vs "
                f"{base['iteration_intervals']} (ratio "
                f"{new['iteration_intervals'] / base['iteration_intervals']:.2f})",
                flush=True,
            )
        total = sum(r[0]["cpu"] for r in rows) / sum(r[1]["cpu"] for r in rows)
        print(f"  CPU ratio of the sums: {total:.2f} (target at most 0.60)")
    if sections_repeat:
        print("full search against the single-sequence solve (this tree)")
    for k in range(sections_repeat):
        full = run(TREE, "full")
        single = run(TREE, "single", sequence=full["modes"])
        print(
            f"  run {k + 1}: full wall {full['wall']:.2f} s CPU {full['cpu']:.2f} s Xp "
            f"{full['Xp']!r}; single {single['modes']} wall {single['wall']:.2f} s CPU "
            f"{single['cpu']:.2f} s Xp {single['Xp']!r}; wall ratio "
            f"{full['wall'] / single['wall']:.2f}, CPU ratio {full['cpu'] / single['cpu']:.2f} "
            "(target: at most 3)",
            flush=True,
        )
    if args.warm:
        w = run(TREE, "warm", step=args.step, repeat=max(args.repeat, 1))
        rel = (w["warm_Xp"] - w["cold_Xp"]) / abs(w["cold_Xp"])
        print(f"mu step {args.step:g}, {len(w['pairs'])} cold and warm solves alternately:")
        for k, (cold_cpu, cold_wall, warm_cpu, warm_wall) in enumerate(w["pairs"], start=1):
            print(
                f"  pair {k}: cold CPU {cold_cpu:.2f} s (wall {cold_wall:.2f}), warm CPU "
                f"{warm_cpu:.2f} s (wall {warm_wall:.2f}): cold / warm {cold_cpu / warm_cpu:.2f}"
            )
        cold_sum = sum(p[0] for p in w["pairs"])
        warm_sum = sum(p[2] for p in w["pairs"])
        print(
            f"  cold / warm CPU of the sums {cold_sum / warm_sum:.2f} (target at least 3); cold "
            f"{w['cold_modes']} Xp {w['cold_Xp']!r}, warm {w['warm_modes']} Xp "
            f"{w['warm_Xp']!r}: warm - cold {rel:+.2e} of Xp (target: >= 0 or within 1e-6); "
            f"NLPs {w['warm_work']['nlps']} vs {w['cold_work']['nlps']}, iterations x "
            f"intervals {w['warm_work']['iteration_intervals']} vs "
            f"{w['cold_work']['iteration_intervals']}"
        )
        below, above = (x / w["cold_Xp"] - 1.0 for x in w["nudged_Xp"])
        low = min(w["cold_Xp"], *w["nudged_Xp"])
        print(
            f"  the cold search one float of mu below and above {w['mu']!r}: Xp "
            f"{w['nudged_Xp'][0]!r} ({below:+.2e}) and {w['nudged_Xp'][1]!r} ({above:+.2e}): "
            f"warm at least the lowest of the three: {w['warm_Xp'] >= low}"
        )
        print("  warm stages: " + "; ".join(w["warm_stages"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
