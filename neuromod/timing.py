"""Timing on a shared machine: the best of several batches is the least disturbed measurement."""

from __future__ import annotations

import time


def best_rate(fn, steps_per_call: int, min_time: float) -> float:
    """Best of several timed batches: the least disturbed measurement on a shared machine."""
    best = 0.0
    deadline = time.perf_counter() + min_time
    while True:
        t0 = time.perf_counter()
        fn()
        rate = steps_per_call / (time.perf_counter() - t0)
        best = max(best, rate)
        if time.perf_counter() > deadline:
            return best
