"""Shared timing helper of the benchmarks."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def best_of(fn: Callable[[], None], repeat: int) -> float:
    """The shortest wall time [s] of ``repeat`` calls of ``fn``."""
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return float(best)


def interleaved_cpu(fns: dict[str, Callable[[], None]], rounds: int
                    ) -> dict[str, dict[str, float]]:
    """Best CPU time (``time.process_time``) and best wall time [s] of each function over
    ``rounds`` rounds that call every function once in turn, so that a change of the machine's
    load falls on all of them alike."""
    best = {name: {"cpu_s": np.inf, "wall_s": np.inf} for name in fns}
    for _ in range(rounds):
        for name, fn in fns.items():
            wall, cpu = time.perf_counter(), time.process_time()
            fn()
            cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            best[name]["cpu_s"] = min(best[name]["cpu_s"], cpu)
            best[name]["wall_s"] = min(best[name]["wall_s"], wall)
    return {name: {k: float(v) for k, v in row.items()} for name, row in best.items()}
