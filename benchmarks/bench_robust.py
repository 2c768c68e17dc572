"""Benchmark of the default robust problem (``ocp.robust.solve_robust``).

Prints, in one process (CPU seconds of this process, so another job on the machine
does not count):

1. the baseline: the nominal optimum at the range's midpoint, ``solve_sequence`` of
   the sequence ``+0-`` on the robust default's mesh (24 intervals), and its exact
   verification;
2. the default robust problem ``mu in [0.3, 0.5]``, worst case, without the
   comparisons (the nominal optimum, the scenario NLPs, the 21-point verified curve):
   CPU time, ratio to the baseline, scenarios and the worst case reached;
3. the comparisons alone (the nominal and constant-speed curves and the 21 per-point
   optima of the regret), as the command line computes them: CPU time and ratio.

Run: ``nice python benchmarks/bench_robust.py``.
"""

from __future__ import annotations

import time

from ocp.problem import RotorProblem
from ocp.robust import RobustSettings, solve_robust
from ocp.sequence import solve_sequence


def cpu(function):
    started = time.process_time()
    value = function()
    return value, time.process_time() - started


def main() -> None:
    settings = RobustSettings()
    problem = RotorProblem(mu=(0.3, 0.5))
    # Warm-up: the compiled kernels and CasADi's first NLP are loaded once per process.
    solve_sequence(problem.replace(uncertain=()), settings.modes, mesh=settings.mesh)
    nominal, baseline = cpu(
        lambda: solve_sequence(problem.replace(uncertain=()), settings.modes, mesh=settings.mesh)
    )
    print(f"baseline: nominal optimum (mu 0.4, {settings.mesh} intervals): {baseline:.1f} s CPU,")
    print(f"  Xp {nominal.objective:.5f}, verified {nominal.verified}")
    bare = RobustSettings(compare=False)
    robust, seconds = cpu(lambda: solve_robust(problem, "worst", settings=bare))
    print(f"robust worst case over mu in [0.3, 0.5]: {seconds:.1f} s CPU")
    print(f"  = {seconds / baseline:.1f} x the baseline; status {robust.status}")
    print(f"  scenarios mu = {[round(v['mu'], 4) for v in robust.scenarios]}")
    print(f"  worst case Xp {robust.worst_case_Xp:.5f} at mu {robust.worst_case_values['mu']:.3f}")
    full, total = cpu(lambda: solve_robust(problem, "worst", settings=settings))
    comparisons = total - seconds
    print(f"comparisons (curves, 21 own optima): {comparisons:.1f} s CPU")
    print(f"  = {comparisons / baseline:.1f} x the baseline; max regret {max(full.regret):.4f}")


if __name__ == "__main__":
    main()
