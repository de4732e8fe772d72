"""The planner's robot stops for what its lidar sees that the map lacks, and drives on once it has gone.

Only sensed data: the path follower is told the points the robot's own obstacle belief holds
(:class:`discretizer.belief.ObstacleBelief`, beam endpoints off the map placed through the pose estimate);
the simulator's truth only checks what happened.
"""

import math

import numpy as np
import pytest
import yaml

from discretizer.env_physics import PhysicsCoverageEnv, run_alone, sim_robot
from discretizer.planner import SEEN_AHEAD_M, SEEN_MIN_PX, SEEN_SIDE_M, FollowPath
from robotsim import load_room
from robotsim.hardware import ROBOT_PRESETS
from robotsim.loop import Observation
from robotsim.room import Room
from tests.support import map_path

SPEC = ROBOT_PRESETS["lidar"]
START_CELL = (8, 1)
LANE_Y = Room(cell_size=0.4).cell_center(*START_CELL)[1]
CROSSING_X = 1.8
"""Where the person steps into the robot's lane, 1.2 m east of where it starts."""


def _follower(seen):
    """A follower on a path east along y = 1 from (1, 1), told ``seen`` (room-frame points) at the pose (1, 1, 0)."""
    sense = Observation(0.0, (False, False), None, None, (), (1.0, 1.0, 0.0), True,
                        None if seen is None else np.asarray(seen, dtype=float))
    return FollowPath([(1.0, 1.0), (3.0, 1.0)], Room(cell_size=0.4), SPEC, sense), sense


def test_what_is_in_the_way_is_ahead_within_the_stopping_distance_and_no_wider_than_the_body():
    r = SPEC.radius
    stop_at_top_speed = 0.34 ** 2 / (2 * SPEC.max_wheel_accel)
    x_far = 1.0 + r + SEEN_AHEAD_M + 0.5 * stop_at_top_speed  # beyond the margin, within the stopping distance
    pair = [(x_far, 1.0), (x_far, 1.04)]
    motion, sense = _follower(pair)
    assert motion._in_way(sense, 0.0, 2.0, 0.0) is None  # standing: too far to matter
    assert len(motion._in_way(sense, 0.0, 2.0, 0.34)) == 2  # at top speed: it must stop now
    assert motion._in_way(sense, 0.0, 0.05, 0.34) is None  # beyond the path's end
    assert motion._in_way(sense, math.pi, 2.0, 0.34) is None  # behind
    side = r + SEEN_SIDE_M + 0.01
    motion, sense = _follower([(1.2, 1.0 + side), (1.25, 1.0 + side)])
    assert motion._in_way(sense, 0.0, 2.0, 0.34) is None  # beside the body's way
    motion, sense = _follower([(1.2, 1.0 + side - 0.02), (1.25, 1.0 + side - 0.02)])
    assert motion._in_way(sense, 0.0, 2.0, 0.34) is not None
    assert SEEN_MIN_PX >= 2
    motion, sense = _follower([(1.2, 1.0)])
    assert motion._in_way(sense, 0.0, 2.0, 0.34) is None  # a lone pixel: a misread, not a person
    motion, sense = _follower(None)
    assert motion._in_way(sense, 0.0, 2.0, 0.34) is None  # a robot that keeps no such belief


def _room_with_a_person(tmp_path):
    """The empty room with a person who walks south into the robot's lane at CROSSING_X (there after 1.6 s), stands
    there two seconds (a 2 cm leg at 1 cm/s), walks on south out of it and goes round by the east wall (so they
    come back only after the robot has gone by)."""
    spec = yaml.safe_load(open(map_path("empty_room")))
    north, south, east = LANE_Y + 0.8, 0.2, 3.8
    spec["movers"] = [{"name": "person", "shape": "disc", "r": 0.15,
                       "path": {"waypoints": [[CROSSING_X, north], [CROSSING_X, LANE_Y + 0.02], [CROSSING_X, LANE_Y],
                                              [CROSSING_X, south], [east, south], [east, north]],
                                "speeds": [0.5, 0.01, 0.5, 0.5, 0.5, 0.5], "mode": "loop"}}]
    path = tmp_path / "empty_with_person.yaml"
    path.write_text(yaml.safe_dump(spec))
    return load_room(path)


def _drive_east(tmp_path, live: bool):
    """The planner's follower on a lane east from the start cell to 3.4 m, through the person's crossing, on a
    robot whose map is the empty room (lidar + MCL, realistic noise); the result, the motion, the robot's true
    bumps and the closest the body came to the person's disc."""
    person_room = _room_with_a_person(tmp_path)
    env = PhysicsCoverageEnv(map_path("empty_room"), noise="realistic", sensing="lidar", max_steps=1,
                             live_obstacles=live, robot_factory=lambda room, *a: sim_robot(person_room, *a))
    gaps = []

    def watch(e):  # scoring only: how close the body came to the person
        p = e.truth.pose()
        gaps.extend(math.hypot(x - p[0], y - p[1]) - r - SPEC.radius for x, y, r in e.truth.moving_obstacles())

    env.reset(seed=0, options={"start": START_CELL, "on_tick": watch})
    x0, y0, _ = env.est.pose()
    motion = FollowPath([(x0, y0), (3.4, y0)], env.room, env.hardware_spec, env.sense(), env.primitive_config)

    def programme():
        while True:
            left, right = motion.act(env.sense())
            if motion.done:
                return motion.result
            env.driver.command(left, right)
            yield from env._tick(motion.resting, motion.watching)

    result = run_alone(programme(), env.driver)
    return result, motion, env.truth.bump_count, min(gaps), env.truth.pose()


@pytest.mark.slow
def test_the_follower_waits_for_a_person_in_its_lane_and_drives_on_without_a_bump(tmp_path):
    """The robot sees the person standing in its lane, stops short of them, waits while they stand and drives
    the lane to its end once they have gone: no bump."""
    result, motion, bumps, closest, pose = _drive_east(tmp_path, live=True)
    assert motion.seen_waits >= 1
    assert bumps == 0 and closest > 0.02, (bumps, closest)
    assert result.success and result.reason == "moved" and pose[0] > 3.3


@pytest.mark.slow
def test_without_the_obstacle_belief_the_follower_finds_the_person_with_its_bumper(tmp_path):
    """The same lane on a robot that keeps no belief of what it sees: it drives into the person (so the person is
    truly in its way when the robot gets there)."""
    result, motion, bumps, closest, _ = _drive_east(tmp_path, live=False)
    assert motion.seen_waits == 0
    assert bumps >= 1 and result.reason == "bumped"


def test_the_planner_does_not_stop_for_what_it_sees_when_most_of_the_scan_is_off_the_map():
    """A scan mostly off the map's surfaces says the estimate is wrong: the follower is then told of no seen points
    (it would stop for the map's own walls, put where the wrong estimate puts them)."""
    from discretizer.planner import LOST_UNEXPLAINED, PlannedCoverage

    env = PhysicsCoverageEnv(map_path("empty_room"), sensing="lidar", max_steps=1, live_obstacles=True)
    env.reset(seed=0)
    follower = PlannedCoverage(env)
    env.seen.expiry[10, 10] = math.inf  # something seen, held
    env.seen._points_at = -math.inf  # the held points are read again
    env.seen.unexplained = LOST_UNEXPLAINED / 2
    assert len(follower._sense().seen) == 1
    env.seen.unexplained = min(1.0, 2 * LOST_UNEXPLAINED)
    assert follower._sense().seen is None
