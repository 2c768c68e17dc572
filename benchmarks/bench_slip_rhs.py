"""Benchmark: integrated slip arcs with the compiled slip acceleration against Python.

Simulates, with the exact solver, a Stribeck box at constant speed (the paper's Fig. 12
case) and under a rotor program (the re-simulation an optimum's energy figures come
from), each with ``ExactOptions(compiled_rhs=False)`` and ``True`` in this process, and
prints the CPU seconds of each, their ratio, and the largest relative change of ``Xp``
and of the energy figures (the compiled evaluation is meant to give the same numbers).

    python benchmarks/bench_slip_rhs.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

from capsule.parameters import Parameters
from capsule.rotor import PiecewiseAcceleration
from capsule.simulation import simulate
from capsule.solvers.exact import ExactOptions

PROGRAM = PiecewiseAcceleration(
    (0.0, 0.9, 1.7, 2.9, 3.7), (0.4, -0.25, 0.15, -0.425), alpha0=0.4, w0=1.6, speed_tolerance=1e-9
)
CASES = {
    "Stribeck, constant speed 1.9, 5 periods": (
        Parameters(friction="stribeck", delta=2.0, omega=1.9),
        {"k": 4},
        ExactOptions(),
    ),
    "Stribeck, rotor program, 3 periods": (
        Parameters(friction="stribeck", delta=2.0),
        {"k": 2, "rotor": PROGRAM},
        ExactOptions(rtol=1e-9, atol=1e-11, max_step_fraction=0.5),
    ),
}


def _figures(run) -> dict[str, float]:
    energy = run.energy.as_dict() if run.energy is not None else {}
    numbers = {k: v for k, v in energy.items() if isinstance(v, float)}
    return {"Xp": run.Xp, **numbers}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    for name, (params, kwargs, options) in CASES.items():
        cpu, figures = {}, {}
        for compiled in (False, True):
            opts = dataclasses.replace(options, compiled_rhs=compiled)
            simulate(params, record=False, exact_options=opts, **kwargs)  # load, warm up
            times = []
            for _ in range(args.repeat):
                start = time.process_time()
                run = simulate(params, record=False, exact_options=opts, **kwargs)
                figures[compiled] = _figures(run)
                times.append(time.process_time() - start)
            cpu[compiled] = sorted(times)[len(times) // 2]
        change = max(
            abs(figures[True][k] - v) / max(abs(v), 1e-300)
            for k, v in figures[False].items()
            if math.isfinite(v)
        )
        print(
            f"{name}: Python {cpu[False]:.3f} s, compiled {cpu[True]:.3f} s CPU "
            f"(ratio {cpu[True] / cpu[False]:.2f}); largest relative change {change:.1e}"
        )


if __name__ == "__main__":
    main()
