"""The edge pass in pieces (``CoveragePlanner.loop_pieces``) and the orders that visit it so ("pieces", "pieces_on";
chosen by the plan itself only with ``coverage_plan.PIECES``; geometry only, no physics)."""

import math

import numpy as np
import pytest

import discretizer.coverage_plan as cp
from discretizer.coverage_plan import PIECE_ORDERS, CoveragePlanner, Motion
from robotsim import RobotConfig
from robotsim.hardware import ROBOT_PRESETS
from robotsim.room import Room, load_room
from robotsim.shapes import Rect
from tests.support import map_path

RC = RobotConfig()


def _planner(room, start):
    return CoveragePlanner(room, RC.radius, RC.brush_radius, start, Motion.of(ROBOT_PRESETS["lidar"]))


def _room():
    return Room(cell_size=0.4, shapes=(Rect(1.2, 1.2, 0.8, 0.8), Rect(2.4, 2.8, 0.4, 0.8, 30)))


def test_the_pieces_are_the_loops_cut_where_the_robot_turns_on_the_spot():
    p = _planner(_room(), (0.5, 0.5))
    loops = p.edge_loops(p.target)
    pieces = p.loop_pieces(loops)
    assert len(pieces) > len(loops)
    # Together the pieces are the loops, pixel for pixel, and each is a run of neighbouring pixels.
    as_set = lambda runs: {tuple(q) for run in runs for q in run}  # noqa: E731
    assert as_set(pieces) == as_set(loops)
    assert sum(len(q) for q in pieces) <= sum(len(lp) for lp in loops) + len(pieces)
    for q in pieces:
        assert (np.abs(np.diff(q, axis=0)).max(axis=1) == 1).all()
    # Round each loop the pieces follow on from one another, and each cut is one of the loop's corners (where the
    # simplified run turns), not a point along a straight run.
    for lp in loops:
        ring = [tuple(q) for q in lp[:-1]]
        mine = [q for q in pieces if tuple(q[0]) in set(ring)]
        corners = {tuple(lp[i]) for i in p._simplify(lp)}
        if len(mine) > 1:
            assert {tuple(q[-1]) for q in mine} == {tuple(q[0]) for q in mine}
            assert {tuple(q[0]) for q in mine} <= corners


@pytest.mark.parametrize("order", PIECE_ORDERS)
def test_a_plan_visiting_the_pieces_sweeps_every_reachable_pixel_and_drives_on_through_neighbouring_pieces(order):
    p = _planner(_room(), (0.5, 0.5))
    legs = p.plan(0.5, 0.5, order=order)
    assert np.array_equal(p.covered_by(legs) & p.target, p.target)
    assert all(p.space[p.pixel(x, y)] for leg in legs for x, y in leg.points)
    # A piece begun where the last one ended is the same leg: no loop leg starts where a loop leg just ended.
    for a, b in zip(legs, legs[1:]):
        if a.kind == b.kind == "loop":
            assert math.dist(a.points[-1], b.points[0]) >= 0.03


def test_in_the_furnished_room_the_pieces_reach_90_percent_sooner_by_the_plans_own_estimate(monkeypatch):
    """furnished (the living room's furniture): the edge pass loop by loop reaches 90 % of the floor at 2.02 T_min at
    best (most fresh floor per second first), in pieces at 1.67 (the open floor's lanes and the furniture's near
    sides first, the walls' runs the lanes have swept most of later); with PIECES the plan kept is that one, and it
    sweeps every reachable pixel. Without (the default), the plan is the best loop by loop."""
    room = load_room(map_path("furnished"))
    s = room.default_start(RC.radius)
    p = _planner(room, (s.x, s.y))
    loop_plans = [p.plan(s.x, s.y, order=o, axis=a) for o in ("nearest", "rate") for a in ("x", "y")]
    by_loops = min(p.estimated_time_to(legs, 0.9) for legs in loop_plans)
    assert not cp.PIECES and p.plan(s.x, s.y) in loop_plans
    monkeypatch.setattr(cp, "PIECES", True)
    kept = p.plan(s.x, s.y)
    assert p.estimated_time_to(kept, 0.9) <= 0.85 * by_loops
    assert np.array_equal(p.covered_by(kept) & p.target, p.target)


def test_only_a_rooms_whole_plan_is_visited_in_pieces(monkeypatch):
    """With PIECES, a later plan over what is left (here the furnished room's west half, where the pieces' own curve
    reaches 90 % of it 9 % sooner) is the plan loop by loop, as without; the room's whole plan is not."""
    room = load_room(map_path("furnished"))
    s = room.default_start(RC.radius)
    p = _planner(room, (s.x, s.y))
    covered = np.zeros_like(p.free)
    covered[:, covered.shape[1] // 2:] = True
    covered &= p.target
    floor = p.target & ~covered
    soonest = {o: min(p.estimated_time_to(p.plan(s.x, s.y, covered=covered, order=o, axis=a), 0.9, floor)
                      for a in ("x", "y")) for o in cp.ORDERS}
    assert min(soonest[o] for o in cp.PIECE_ORDERS) < (1 - cp.PIECES_MARGIN) * min(soonest["nearest"], soonest["rate"])
    loop_by_loop = p.plan(s.x, s.y), p.plan(s.x, s.y, covered=covered)
    monkeypatch.setattr(cp, "PIECES", True)
    assert p.plan(s.x, s.y, covered=covered) == loop_by_loop[1]
    assert p.plan(s.x, s.y) != loop_by_loop[0]
