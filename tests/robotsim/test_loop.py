"""The classic controllers on the driver interface: one control loop for any robot."""

import numpy as np

from robotsim import RobotConfig, load_room
from robotsim.controllers import make_controller
from robotsim.driver import make_sim_driver
from robotsim.loop import DriverLoop
from tests.support import map_path

ROOM = map_path("furnished")
RC = RobotConfig()


def _run(preset="lidar", seed=0, seconds=60.0, controller="bounce", noise="none"):
    room = load_room(ROOM)
    driver, truth = make_sim_driver(room, preset=preset, noise=noise, seed=seed)
    loop = DriverLoop(driver, RC.fan_angles_deg, RC.fan_range_max,
                      fan_sensor="ir_fan" if preset == "ir" else None)
    loop.run(make_controller(controller, RC), seconds, np.random.default_rng(seed))
    return driver, truth, loop


def test_a_classic_controller_cleans_through_the_driver_alone():
    for preset in ("lidar", "ir"):
        driver, truth, _ = _run(preset)
        assert truth.coverage() > 0.1, preset
        assert truth.bump_count >= 1 and truth.penetration() < 0.003
        assert abs(driver.time - 60.0) < 1e-9


def test_the_fan_is_the_scan_beam_nearest_each_fan_angle():
    room = load_room(ROOM)
    driver, truth = make_sim_driver(room, preset="lidar", seed=1)
    loop = DriverLoop(driver, RC.fan_angles_deg, RC.fan_range_max)
    driver.wait(1)
    scan = driver.scan("lidar")
    assert scan is not None
    # The same scan, read again through the loop (the driver hands it out once: ask a fresh driver).
    driver2, _ = make_sim_driver(room, preset="lidar", seed=1)
    loop2 = DriverLoop(driver2, RC.fan_angles_deg, RC.fan_range_max)
    driver2.wait(1)
    fan = loop2.observe().fan
    beams = [int(round(a)) % 360 for a in RC.fan_angles_deg]  # the lidar has a beam every degree
    expected = [min(float(scan.ranges[b]), RC.fan_range_max) if np.isfinite(scan.ranges[b]) else RC.fan_range_max
                for b in beams]
    assert list(fan) == expected
    assert loop.fan_sensor == "lidar"


def test_same_seed_same_controller_run():
    a, ta, _ = _run(seed=3, seconds=20.0, controller="wall", noise="mild")
    b, tb, _ = _run(seed=3, seconds=20.0, controller="wall", noise="mild")
    assert ta.pose() == tb.pose() and a.odometry() == b.odometry()
