"""Timing on a shared machine: the least disturbed of several measurements, the cases taken in turn.

Every bench of the three packages times through here. A machine shared with other jobs varies by 2x or
more; the best of several runs is the measurement least disturbed by them, and timing the cases of one
comparison in turn, round after round, lets a burst of load elsewhere land on all of them alike, so the
ratios printed beside the figures mean something.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping


def best_rate(fn: Callable[[], object], per_call: float, min_time: float, clock=time.perf_counter) -> float:
    """``per_call`` units per second of ``fn``: the best single call's, over at least ``min_time`` seconds of calls."""
    best = 0.0
    deadline = clock() + min_time
    while True:
        t0 = clock()
        fn()
        best = max(best, per_call / (clock() - t0))
        if clock() > deadline:
            return best


def round_robin(cases: Mapping[str, Callable[[int], Callable[[], object]]], repeats: int,
                clock=time.process_time) -> dict[str, list[float]]:
    """Seconds of ``clock`` for each case in each of ``repeats`` rounds, the cases in turn within a round.

    A case is ``prepare(i)``: it sets round ``i`` up, untimed, and returns the ``run()`` that is timed.
    """
    times: dict[str, list[float]] = {name: [] for name in cases}
    for i in range(repeats):
        for name, prepare in cases.items():
            run = prepare(i)
            t0 = clock()
            run()
            times[name].append(clock() - t0)
    return times


def best_time(prepare: Callable[[int], Callable[[], object]], repeats: int,
              clock=time.process_time) -> tuple[float, list[float]]:
    """(best, all) seconds of ``clock`` of one case over ``repeats`` rounds (see :func:`round_robin`)."""
    times = round_robin({"case": prepare}, repeats, clock)["case"]
    return min(times), times
