"""One observation type for every controller: the agent's motions and a classic controller read the same
``robotsim.loop.Observation``, made on the driver by the bridge's estimator."""

import math

import numpy as np

from discretizer.env_physics import PhysicsCoverageEnv
from robotsim.controllers import make_controller
from robotsim.loop import Observation
from robotsim.room import Pose
from tests.support import map_path


def test_the_estimators_observation_is_the_loops_with_the_estimate_as_its_pose():
    env = PhysicsCoverageEnv(map_path("furnished"), noise="none", sensing="lidar", max_steps=5)
    env.reset(seed=0)
    driver = env.driver
    driver.command(0.2, 0.2)
    for _ in range(20):
        driver.wait(3)
        env.est.observe(resting=False)
    obs = env.sense()
    assert type(obs) is Observation and obs.pose == env.est.pose() and obs.settled and obs.fan == ()
    o = driver.odometry()
    assert obs.odometry == Pose(o.x, o.y, o.theta) and not obs.bumped
    obs.wheel_speeds  # noqa: B018 (the read sets where the next one's span starts)
    driver.wait(3)
    env.est.observe(resting=False)
    after = env.est.sense()
    assert after.time > obs.time and all(math.isclose(v, 0.2, abs_tol=1e-9) for v in after.wheel_speeds)
    bounce = make_controller("bounce")  # a classic controller drives from it as from its own loop's
    bounce.reset(np.random.default_rng(0))
    left, right = bounce.act(after)
    assert left == right > 0.0
