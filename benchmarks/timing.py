"""The one timing helper of the benchmark scripts (run as ``python benchmarks/bench_x.py``)."""

from __future__ import annotations

import math
import time


def best_of(function, repeat: int = 3):
    """``(least wall time [s], last value)`` of ``repeat`` calls of ``function()``."""
    best, value = math.inf, None
    for _ in range(max(1, repeat)):
        start = time.perf_counter()
        value = function()
        best = min(best, time.perf_counter() - start)
    return best, value
