"""The plan's own coverage curve (``CoveragePlanner.estimated_curve``) and the order its loops and cells are visited in
(geometry only, no physics)."""

import math

import numpy as np
import pytest

from discretizer.coverage_plan import CoveragePlanner, Leg, Motion
from robotsim import RobotConfig
from robotsim.hardware import ROBOT_PRESETS
from robotsim.room import Room, load_room
from robotsim.shapes import Rect
from tests.support import map_path

RC = RobotConfig()


def _planner(room, start):
    return CoveragePlanner(room, RC.radius, RC.brush_radius, start, Motion.of(ROBOT_PRESETS["lidar"]))


def _reference_curve(p, legs, step_m):
    """The slow, obvious way: the whole raster swept again after every piece of the path, timed as leg_time times
    each segment (a stop and a turn before it where the heading turns more than STRAIGHT_ON)."""
    covered = np.zeros(p.free.shape, dtype=bool)
    times, fractions, t, h = [0.0], [0.0], 0.0, None
    for leg in legs:
        for a, b in zip(leg.points, leg.points[1:]):
            d = math.hypot(b[0] - a[0], b[1] - a[1])
            if d < 1e-9:
                continue
            t += p.leg_time(Leg((a, b), leg.kind), h) - d / p.motion.speed
            k = max(1, int(math.ceil(d / step_m)))
            for i in range(k):
                q0 = (a[0] + (b[0] - a[0]) * i / k, a[1] + (b[1] - a[1]) * i / k)
                q1 = (a[0] + (b[0] - a[0]) * (i + 1) / k, a[1] + (b[1] - a[1]) * (i + 1) / k)
                covered |= p.sweep(p.swept_by([q0, q1]))
                t += d / k / p.motion.speed
                times.append(t)
                fractions.append((covered & p.target).sum() / p.target.sum())
            h = math.atan2(b[1] - a[1], b[0] - a[0])
    return np.asarray(times), np.asarray(fractions)


def test_the_plans_own_curve_is_the_reference_one_and_ends_where_its_time_estimate_does():
    room = Room(cell_size=0.4, shapes=(Rect(1.6, 2.0, 0.8, 1.2), Rect(3.2, 0.8, 0.4, 0.4, 30)))
    p = _planner(room, (0.5, 0.5))
    legs = p.plan(0.5, 0.5)
    times, fractions = p.estimated_curve(legs)
    ref_t, ref_f = _reference_curve(p, legs, 0.1)
    assert np.allclose(times, ref_t) and np.array_equal(fractions, ref_f)
    assert (np.diff(times) >= 0).all() and (np.diff(fractions) >= 0).all() and fractions[-1] <= 1.0
    assert times[-1] == pytest.approx(p.duration(legs))
    # The pieces' rasters and the whole path's differ by a pixel here and there, not by more.
    assert fractions[-1] >= (p.covered_by(legs) & p.target).sum() / p.target.sum() - 1e-3
    assert p.estimated_time_to(legs, 0.5) == times[np.argmax(fractions >= 0.5)]
    assert p.estimated_time_to(legs, 1.01) == math.inf


@pytest.mark.parametrize("name", ["room30_b", "ros/room"])
def test_visiting_by_fresh_floor_per_second_reaches_90_percent_sooner(name):
    """room30_b (0.4 m corridors and open corners) and ros/room (lanes round a pillar): visited nearest first, the
    plan's own estimate reaches 90 % of the floor at 2.12 and 1.91 T_min; with the most fresh floor per second
    first after the nearest (what the plan keeps there) at least 8 % sooner, and it still sweeps every reachable
    pixel. In room30_b it is shorter as well."""
    room = load_room(map_path(name))
    s = room.default_start(RC.radius)
    p = _planner(room, (s.x, s.y))
    nearest = p.plan(s.x, s.y, order="nearest")
    kept = p.plan(s.x, s.y)
    assert p.estimated_time_to(kept, 0.9) <= 0.92 * p.estimated_time_to(nearest, 0.9)
    assert np.array_equal(p.covered_by(kept) & p.target, p.target)
    if name == "room30_b":
        assert p.duration(kept) <= p.duration(nearest)


def test_the_kept_plan_is_never_later_to_90_percent_than_nearest_first():
    """Of the orders and axes tried, the plan kept reaches ORDER_LEVEL no later (within ORDER_SLACK) than any; on a
    replan over what is left (a covered half) as well."""
    from discretizer.coverage_plan import ORDER_LEVEL, ORDER_SLACK

    room = Room(cell_size=0.4, shapes=(Rect(1.2, 1.2, 0.4, 2.0), Rect(2.8, 2.6, 1.2, 0.4)))
    p = _planner(room, (0.5, 0.5))
    half = np.zeros_like(p.free)
    half[:, : half.shape[1] // 2] = True
    for covered in (None, half & p.target):
        floor = p.target if covered is None else p.target & ~covered
        kept = p.plan(0.5, 0.5, covered=covered)
        t_kept = p.estimated_time_to(kept, ORDER_LEVEL, floor)
        for order in ("nearest", "rate"):
            for axis in ("x", "y"):
                other = p.plan(0.5, 0.5, covered=covered, order=order, axis=axis)
                assert t_kept <= (1 + ORDER_SLACK) * p.estimated_time_to(other, ORDER_LEVEL, floor) + 1e-9
        assert np.array_equal(p.covered_by(kept) & floor, floor)
