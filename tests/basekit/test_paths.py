"""Scripted and wandering obstacles: where they are at time t."""

import math

import numpy as np
import pytest

from basekit.paths import ScriptedPath, Wander


def test_a_loop_visits_its_waypoints_at_the_times_its_speeds_say():
    path = ScriptedPath(((0, 0), (3, 0), (3, 4)), (1.0,), "loop")
    assert path.period == pytest.approx(3 + 4 + 5)
    assert path.position(0) == (0, 0)
    assert path.position(3) == pytest.approx((3, 0))
    assert path.position(7) == pytest.approx((3, 4))
    assert path.position(1.5) == pytest.approx((1.5, 0))
    assert path.position(12 + 1.5) == pytest.approx((1.5, 0))  # periodic


def test_back_and_forth_retraces_with_mirrored_speeds():
    path = ScriptedPath(((0, 0), (2, 0), (2, 2)), (1.0, 2.0), "back_and_forth")
    assert path.speeds == (1.0, 2.0, 2.0, 1.0)
    assert path.period == pytest.approx(2 + 1 + 1 + 2)
    assert path.position(3) == pytest.approx((2, 2))
    assert path.position(4) == pytest.approx((2, 0))
    assert path.position(5) == pytest.approx((1, 0))


def test_speed_is_constant_along_a_leg():
    path = ScriptedPath(((0, 0), (5, 5)), (0.7,), "back_and_forth")
    for t in np.linspace(0.1, path.period / 2 - 0.2, 9):
        assert math.dist(path.position(t), path.position(t + 0.1)) == pytest.approx(0.07)


@pytest.mark.parametrize("kwargs, match", [
    ({"waypoints": ((0, 0),), "speeds": (1,)}, "two waypoints"),
    ({"waypoints": ((0, 0), (1, 1)), "speeds": (0,)}, "> 0"),
    ({"waypoints": ((0, 0), (1, 1)), "speeds": (math.inf,)}, "finite"),
    ({"waypoints": ((0, 0), (1, 1)), "speeds": (1, 2, 3)}, "speeds"),
    ({"waypoints": ((0, 0), (1, 1)), "speeds": (1,), "mode": "teleport"}, "mode"),
    ({"waypoints": ((1, 1), (1, 1)), "speeds": (1,)}, "stand still"),
])
def test_bad_scripts_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ScriptedPath(**kwargs)


def test_a_wanderer_stays_in_its_region_and_the_seed_fixes_it_whatever_is_asked_first():
    region = (1.0, 2.0, 3.0, 2.5)
    a, b = Wander(region, 0.4, seed=7), Wander(region, 0.4, seed=7)
    times = np.linspace(0, 60, 301)
    forward = [a.position(t) for t in times]
    backward = [b.position(t) for t in times[::-1]][::-1]
    assert forward == backward
    xs, ys = np.array(forward).T
    assert xs.min() >= 1.0 and xs.max() <= 3.0 and ys.min() >= 2.0 and ys.max() <= 2.5
    steps = [math.dist(p, q) for p, q in zip(forward[:-1], forward[1:])]
    assert max(steps) <= 0.4 * 0.2 + 1e-9  # never faster than its speed
    assert Wander(region, 0.4, seed=8).position(30) != a.position(30)
    with pytest.raises(ValueError, match="region"):
        Wander((0, 0, 0, 1), 1.0, seed=0)
