"""The planner's robot in a gap the map shows open and a displaced chair has closed (the living room, seed 0): it
remembers where it stuck pressed against what the map has there, and takes that place out the second time
(``PRESSED_AGAIN_M``), where every stall was the map's and each rest drove it into the gap again; and a sweep whose
path runs through a place taken out is driven up to it and its part beyond reached round it
(``PlannedCoverage._cut_at_block``), where the resumed edge pass drove back into the block.

Scripted scenarios, no physics: the follower standing with its bumper pressed; places taken out by hand in the empty
room's free space.
"""

import math

import pytest

from discretizer.env_physics import PhysicsCoverageEnv
from discretizer.planner import BLOCK_M, PRESSED_AGAIN_M, STALL_S, FollowPath, PlannedCoverage
from robotsim.hardware import ROBOT_PRESETS
from robotsim.loop import Observation
from robotsim.room import Room
from tests.support import map_path

SPEC = ROBOT_PRESETS["lidar"]


@pytest.fixture()
def follower():
    env = PhysicsCoverageEnv(map_path("empty_room"), sensing="lidar", max_steps=1, live_obstacles=True)
    env.reset(seed=0)
    return PlannedCoverage(env)


def _pressed_at(pose, pressed_again):
    """A follower on a path east from ``pose``, its bumper pressed all along against what the map has there (``known``
    always), its pose never changing, until it ends."""

    def sense(t):
        return Observation(t, (True, True), None, None, (), pose, True, None)

    motion = FollowPath([pose[:2], (pose[0] + 1.0, pose[1])], Room(cell_size=0.4), SPEC, sense(0.0),
                        known=lambda x, y, th: True, known_side=lambda x, y, th: 1.0, pressed_again=pressed_again)
    for k in range(int(round((STALL_S + 10.0) / SPEC.dt))):
        motion.act(sense(k * SPEC.dt))
        if motion.done:
            break
    return motion


def test_stalled_pressed_where_it_stalled_before_it_counts_a_bump_though_the_map_has_something_there(follower):
    first = _pressed_at((1.0, 1.0, 0.0), follower._pressed_again)
    assert first.done and first.result.reason == "timeout" and first.bumped_at is None  # the map's, the first time
    elsewhere = _pressed_at((1.0 + 1.5 * PRESSED_AGAIN_M, 1.0, 0.0), follower._pressed_again)
    assert elsewhere.result.reason == "timeout" and elsewhere.bumped_at is None
    again = _pressed_at((1.0 + 0.5 * PRESSED_AGAIN_M, 1.0, 0.0), follower._pressed_again)
    assert again.result.reason == "bumped" and again.bumped_at == (1.0 + 0.5 * PRESSED_AGAIN_M, 1.0, 0.0)
    follower._take_out(again)  # taken out of the free space like any bump the map does not explain
    p = follower.planner
    bx, by = again.bumped_at[0] + p.radius, 1.0
    assert follower.bumps == 1 and not p.space[p.pixel(bx, by)]


def test_a_sweep_through_a_place_taken_out_is_driven_up_to_it_and_resumed_beyond(follower):
    p = follower.planner
    y = 1.0
    lane = [(0.6, y), (3.4, y)]
    assert all(p.space[p.pixel(x, y)] for x in (0.6, 2.0, 3.4))
    follower._blocked.append((2.0, y, math.inf))
    p.block(2.0, y, p.radius + BLOCK_M)
    before, beyond = follower._cut_at_block(lane)
    reach = p.radius + BLOCK_M
    assert before[0] == lane[0] and 2.0 - reach - 0.05 < before[-1][0] < 2.0 - reach + p.res  # a pixel's centre
    assert beyond[-1] == lane[-1] and 2.0 + reach - p.res < beyond[0][0] < 2.0 + reach + 0.05
    assert p.route_to(*before[-1], *beyond[0]) is not None  # round it
    # A path that enters none is driven whole; one that enters one at once and never leaves, not at all.
    assert follower._cut_at_block([(0.6, 2.5), (3.4, 2.5)]) == ([(0.6, 2.5), (3.4, 2.5)], ())
    assert follower._cut_at_block([(2.0 - reach + 0.01, y), (2.0, y)]) == (None, ())  # starts at its edge
