"""What the planner's robot does when what it stands for stays in its way: a person who keeps moving there (the living
room's person, at the end of their walk, coming back each time the robot is in their way) is a place taken out of
the free space, the rest of the sweep driven round it; something that stands still (a chair moved, or the map's
own wall seen through the estimate's error) is driven on past, the bumper the judge.

A scripted scenario, no physics: the follower stands at one pose and is told, tick by tick, the points its
obstacle belief holds (room-frame, as the belief places them through the estimate).
"""

import math

import numpy as np

from discretizer.planner import SEEN_MOVED_M, SEEN_WAIT_S, FollowPath
from robotsim.hardware import ROBOT_PRESETS
from robotsim.loop import Observation
from robotsim.room import Room

SPEC = ROBOT_PRESETS["lidar"]
POSE = (1.0, 1.0, 0.0)
AHEAD = SPEC.radius + 0.05
"""The points' distance ahead of the centre: within the margin the robot keeps from what is in its way."""


def _sense(t: float, seen) -> Observation:
    return Observation(t, (False, False), None, None, (), POSE, True, np.asarray(seen, dtype=float))


def _stand(points_at, seconds: float):
    """A follower on a path east from POSE, standing there (its pose never changes) for ``seconds`` while told
    ``points_at(t)``; the motion and the wheel commands it gave."""
    dt = SPEC.dt
    motion = FollowPath([POSE[:2], (3.0, 1.0)], Room(cell_size=0.4), SPEC, _sense(0.0, points_at(0.0)))
    commands = []
    for k in range(int(round(seconds / dt))):
        t = k * dt
        wheels = motion.act(_sense(t, points_at(t)))
        if motion.done:
            break
        commands.append((t, wheels))
    return motion, commands


def _person(t: float):
    """Two echoes of someone in the lane who steps sideways (more than SEEN_MOVED_M) after a second, and stays."""
    dy = 0.0 if t < 1.0 else 1.5 * SEEN_MOVED_M
    return [(POSE[0] + AHEAD, 1.0 + dy), (POSE[0] + AHEAD, 1.04 + dy)]


def _chair(t: float):
    """Two echoes of something that stands still in the lane."""
    return [(POSE[0] + AHEAD, 1.0), (POSE[0] + AHEAD, 1.04)]


def test_what_moved_and_stayed_in_the_way_ends_the_sweep_there():
    motion, commands = _stand(_person, SEEN_WAIT_S + 2.0)
    assert motion.done and not motion.result.success and motion.result.reason == "seen"
    assert motion.result.time_s >= SEEN_WAIT_S - 0.1  # it stood its full wait first
    assert all(w == (0.0, 0.0) for _, w in commands)  # never drove into it
    x, y = motion.seen_at  # the place taken out: the point nearest the robot
    assert math.isclose(x, POSE[0] + AHEAD) and 1.0 < y < 1.05 + 1.5 * SEEN_MOVED_M
    assert len(motion.rest) >= 1 and tuple(motion.rest[-1]) == (3.0, 1.0)  # the sweep's rest, driven round it
    assert motion.bumped_at is None


def test_what_stood_still_in_the_way_is_driven_on_past():
    motion, commands = _stand(_chair, SEEN_WAIT_S + 2.0)
    assert not motion.done and motion.seen_at is None
    waited = [t for t, w in commands if w == (0.0, 0.0)]
    assert max(waited) >= SEEN_WAIT_S - 0.1
    assert any(t > SEEN_WAIT_S and w[0] > 0.0 and w[1] > 0.0 for t, w in commands)  # then drives on


def test_a_sweep_ended_by_what_it_saw_takes_that_place_out_of_the_free_space_for_a_while():
    """The place a follower ended at for what moved and stayed in its way (``seen_at``) is out of the free space as
    the place of a bump where the lidar saw the thing bumped is: the centres within the body's radius and BLOCK_M of
    it, for SEEN_BLOCK_S; no bump is counted (it never touched it)."""
    from discretizer.env_physics import PhysicsCoverageEnv
    from discretizer.planner import BLOCK_M, SEEN_BLOCK_S, PlannedCoverage
    from tests.support import map_path

    env = PhysicsCoverageEnv(map_path("empty_room"), sensing="lidar", max_steps=1, live_obstacles=True)
    env.reset(seed=0)
    follower = PlannedCoverage(env)
    p = follower.planner
    x0, y0, _ = env.est.pose()
    place = (x0 + 0.8, y0 + 0.8)
    motion, _ = _stand(_person, SEEN_WAIT_S + 2.0)
    motion.seen_at = place
    assert p.space[p.pixel(*place)]
    follower._take_out(motion)
    assert follower._blocked == [(place[0], place[1], env.driver.time + SEEN_BLOCK_S)]
    assert not p.space[p.pixel(place[0] + p.radius + 0.5 * BLOCK_M, place[1])]
    assert p.space[p.pixel(place[0] + p.radius + BLOCK_M + 0.05, place[1])]
    assert follower.bumps == 0
