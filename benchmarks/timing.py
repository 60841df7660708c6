"""The timer of the benchmark scripts (run as ``python benchmarks/bench_*.py``, which puts
this directory on the path)."""

from __future__ import annotations

import math
import time


def best(fn, repeat: int) -> tuple[float, float]:
    """(best wall s, best CPU s of this process) of ``repeat`` calls of ``fn()``."""
    wall, cpu = math.inf, math.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall, cpu = min(wall, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
    return wall, cpu
