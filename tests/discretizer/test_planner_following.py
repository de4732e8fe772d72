"""FollowPath in physics: the planner's path follower on a simulated robot, localising on its lidar."""

import math

import numpy as np
import pytest

from discretizer.env_physics import PhysicsCoverageEnv, run_alone
from discretizer.planner import FollowPath
from robotsim.room import Room

CROSS_TRACK_M = 0.03
"""Once on the path, the body's centre (ground truth) stays this close to it (the localiser is good to 1-2 cm)."""
OFFSET_M = 0.04
"""The path begins this far to the robot's left: the follower must steer onto it."""
END_M = 0.05
"""The true centre stops this close to the path's end (the estimate, within the follower's 8 mm)."""


def _cross_track(points, x, y) -> float:
    """Distance from (x, y) to the polyline through ``points``."""
    a, b = np.asarray(points[:-1]), np.asarray(points[1:])
    d = b - a
    t = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / (d * d).sum(1), 0.0, 1.0)
    return float(np.hypot(x - (a[:, 0] + t * d[:, 0]), y - (a[:, 1] + t * d[:, 1])).min())


def _follow(points, seed: int):
    """Follow ``points`` (starting where the robot stands) in an empty 4 m room with lidar + MCL and realistic
    noise; the result, the true positions at every control period and the seconds it took."""
    env = PhysicsCoverageEnv(Room(cell_size=0.4), noise="realistic", sensing="lidar", estimator="mcl", max_steps=1)
    truth = []
    env.reset(seed=seed, options={"start": (8, 1), "on_tick": lambda e: truth.append(e.truth.pose()[:2])})
    t0 = env.driver.time
    motion = FollowPath(points, env.room, env.hardware_spec, env.est.sense(), env.primitive_config)

    def programme():
        while True:
            left, right = motion.act(env.est.sense())
            if motion.done:
                return motion.result
            env.driver.command(left, right)
            yield from env._tick(motion.resting)

    result = run_alone(programme(), env.driver)
    return result, np.array(truth), env.driver.time - t0, env


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_follow_path_drives_an_l_shaped_path_on_the_estimate(seed):
    """East 2 m (begun OFFSET_M to the robot's left), a quarter turn on the spot, north 2 m, a gentle 20-degree bend,
    0.6 m on: the robot steers onto the path and keeps within CROSS_TRACK_M of it (ground truth), goes round the
    corner, stops at the end, and takes little more than the path at top speed and one quarter turn (it neither
    crawls nor stops at the gentle bend)."""
    x0, y0 = Room(cell_size=0.4).cell_center(8, 1)
    y0 += OFFSET_M
    bend = math.radians(90 + 20)
    end = (x0 + 2.0 + 0.6 * math.cos(bend), y0 + 2.0 + 0.6 * math.sin(bend))
    path = [(x0, y0), (x0 + 2.0, y0), (x0 + 2.0, y0 + 2.0), end]
    result, truth, seconds, env = _follow(path, seed)
    assert result.success and result.reason == "moved"
    errors = np.array([_cross_track(path, x, y) for x, y in truth])
    on_path = np.flatnonzero(truth[:, 0] > x0 + 1.0)[0]  # a metre along: steered onto it by then
    assert errors[:on_path].max() < OFFSET_M + 0.01
    assert errors[on_path:].max() < CROSS_TRACK_M, errors[on_path:].max()
    first_leg = (truth[:, 0] > x0 + 1.0) & (truth[:, 0] < x0 + 1.8) & (truth[:, 1] < y0 + 0.1)
    assert errors[first_leg].mean() < 0.01  # on it, not beside it
    assert min(math.hypot(x - path[2][0], y - path[2][1]) for x, y in truth) < 0.05  # round the corner, not across
    assert result.position_error_m < 0.01 and math.hypot(truth[-1, 0] - end[0], truth[-1, 1] - end[1]) < END_M
    spec = env.hardware_spec
    ideal = 4.6 / spec.max_wheel_speed + (math.pi / 2) / (spec.max_wheel_speed / (spec.wheel_base / 2))
    assert seconds < 1.5 * ideal, (seconds, ideal)


@pytest.mark.slow
def test_follow_path_stops_at_a_wall_the_path_runs_into():
    """A path into the room's east wall: the bumper stops it, it backs off and says so (the rest of the path kept)."""
    x0, y0 = Room(cell_size=0.4).cell_center(8, 1)
    path = [(x0, y0), (4.5, y0)]  # the wall is at x = 4.0
    result, truth, _, _ = _follow(path, 0)
    assert not result.success and result.reason == "bumped"
    assert truth[:, 0].max() < 4.0 - 0.17 + 0.01  # the body touched the wall, no more
