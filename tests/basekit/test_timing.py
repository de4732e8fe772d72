"""The benches' one timing harness: cases in turn, set-up untimed, the best kept."""

from basekit.timing import best_rate, best_time, round_robin


class FakeClock:
    """A clock that moves only when told: what a timed run costs is what it says it costs."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_round_robin_takes_the_cases_in_turn_and_times_only_the_runs():
    clock, order = FakeClock(), []

    def case(name, cost):
        def prepare(i):
            clock.now += 100.0  # set-up: must not be counted
            order.append(f"prepare {name}{i}")

            def run():
                order.append(f"run {name}{i}")
                clock.now += cost * (i + 1)
            return run
        return prepare

    times = round_robin({"a": case("a", 1.0), "b": case("b", 2.0)}, 2, clock)
    assert order == ["prepare a0", "run a0", "prepare b0", "run b0", "prepare a1", "run a1", "prepare b1", "run b1"]
    assert times == {"a": [1.0, 2.0], "b": [2.0, 4.0]}
    assert best_time(case("c", 3.0), 3, clock) == (3.0, [3.0, 6.0, 9.0])


def test_best_rate_keeps_the_fastest_call_and_stops_after_min_time():
    clock, calls = FakeClock(), []
    costs = iter([2.0, 0.5, 1.0, 4.0, 4.0, 4.0])

    def fn():
        calls.append(1)
        clock.now += next(costs)

    # 10 units per call; the fastest call took 0.5 s; calls go on until 5 s have passed (2 + 0.5 + 1 + 4 > 5).
    assert best_rate(fn, 10, 5.0, clock) == 20.0
    assert len(calls) == 4
