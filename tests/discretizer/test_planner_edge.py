"""The edge pass driven by the walls: the body held at the plan's distance from the wall by the lidar's own echoes,
whatever the localiser's estimate says; and the corners turned at on the spot clear of what the bumper sweeps only."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

import discretizer.planner as planner_mod
from discretizer.coverage_plan import Leg
from discretizer.env_physics import PhysicsCoverageEnv, run_alone
from discretizer.coverage_plan import MARGIN_M
from discretizer.planner import SPIN_CLEARANCE_M, PlannedCoverage
from robotsim.hardware import ROBOT_PRESETS
from robotsim.noise import noise_preset
from robotsim.room import Room

HOLD_M = ROBOT_PRESETS["lidar"].radius + MARGIN_M
"""The plan's distance of the body from the walls (0.175 m)."""
BIAS_M = 0.015
"""The estimate is this much nearer the south wall than the robot (the particle filter sits 1-1.5 cm off at times)."""


def _edge_run(edge_follow: bool, monkeypatch):
    """A loop leg along the south wall of an empty 4 m room, 2.8 m at the plan's distance from it (reached by a route
    from the start cell's centre, 0.4 m west of it), followed on an estimate BIAS_M off across the wall (dead
    reckoning, exact but for that bias; the lidar with the realistic preset's range noise and dropouts): the true
    distances from the wall along its middle 1.6 m."""
    monkeypatch.setattr(planner_mod, "EDGE_FOLLOW", edge_follow)
    noise = noise_preset("none", range_sigma=0.02, range_dropout=0.05)
    env = PhysicsCoverageEnv(Room(cell_size=0.4), noise=noise, sensing="lidar", estimator="odometry", max_steps=1)
    truth = []
    env.reset(seed=0, options={"start": (9, 0), "on_tick": lambda e: truth.append(e.truth.pose()[:2])})
    est = env.est
    pose, pose_at = est.pose, est.pose_at
    est.pose = lambda: (pose()[0], pose()[1] - BIAS_M, pose()[2])
    est.pose_at = lambda stamp: (pose_at(stamp)[0], pose_at(stamp)[1] - BIAS_M, pose_at(stamp)[2])
    follower = PlannedCoverage(env, legs=[])
    y = HOLD_M
    result = run_alone(follower._leg_ticks(Leg(((0.6, y), (3.4, y)), "loop")), env.driver)
    assert result is not None and result.success
    t = np.array(truth)
    middle = (t[:, 0] > 1.2) & (t[:, 0] < 2.8)
    return t[middle, 1]


@pytest.mark.slow
def test_the_edge_pass_holds_the_body_at_its_distance_from_the_wall_by_the_lidar(monkeypatch):
    """With the estimate 1.5 cm nearer the wall than the robot, the follower on the estimate alone keeps the true body
    1.5 cm farther out than the plan (the brush misses the wall's outermost strip, which it reaches only with the
    body within 5 mm of the plan's line); driven by the wall's echoes it keeps it within 3 mm of the plan's line."""
    alone = _edge_run(False, monkeypatch)
    assert np.median(alone) > HOLD_M + BIAS_M - 0.003
    held = _edge_run(True, monkeypatch)
    assert np.percentile(np.abs(held - HOLD_M), 90) < 0.003, np.percentile(np.abs(held - HOLD_M), 90)
    assert held.min() > ROBOT_PRESETS["lidar"].radius  # off the wall, not rubbing it


def test_a_corner_turned_away_from_the_wall_beside_it_keeps_its_distance_from_that_wall():
    """The edge pass comes west along the south wall, 5 mm off it, into the room's south-west corner and turns north
    (away from the south wall): turning, the bumper sweeps the west wall ahead, not the south wall, so the turn is
    moved SPIN_CLEARANCE_M clear of the west wall only and the run along the south wall keeps its distance to the end.
    The gradient stand-off (every other leg's) moves it off both walls."""
    from tests.discretizer.test_coverage import RC, _plan

    room = Room(cell_size=0.4)
    planner, _ = _plan(room, (0.5, 0.5))
    follower = SimpleNamespace(planner=planner, env=SimpleNamespace(hardware_spec=ROBOT_PRESETS["lidar"]),
                               _caster=None)
    corner = (RC.radius + 0.005, RC.radius + 0.005)
    x, y = PlannedCoverage._swept_clear(follower, *corner, math.pi, math.pi / 2)
    assert x == pytest.approx(RC.radius + SPIN_CLEARANCE_M, abs=0.001) and y == pytest.approx(corner[1], abs=0.001)
    gx, gy = PlannedCoverage._stand_off(follower, *corner)
    assert min(gx, gy) >= RC.radius + SPIN_CLEARANCE_M - 0.003  # off both
