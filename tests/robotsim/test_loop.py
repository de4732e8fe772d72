"""The classic controllers on the driver interface: one control loop for any robot."""

import math

import numpy as np
import pytest

from robotsim import RobotConfig, load_room
from robotsim.controllers import make_controller
from robotsim.driver import make_sim_driver
from robotsim.loop import DriverLoop, Observation
from robotsim.room import Pose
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


class _Recorder:
    """Drives forward, turning on bumps, and keeps every observation it is given."""

    def reset(self, rng):
        self.seen = []

    def act(self, obs):
        self.seen.append((obs, obs.time, obs.bumpers, obs.odometry, obs.wheel_speeds, obs.fan))
        return (-0.1, 0.2) if obs.bumped else (0.3, 0.3)


def test_a_simulation_and_a_driver_feed_the_one_loop_the_one_observation():
    from robotsim.episode import run_episode
    from robotsim.loop import ControlLoop, Observation

    room = load_room(ROOM)
    sim_side, driver_side = _Recorder(), _Recorder()
    run_episode(room, sim_side, 6.0, seed=0)
    driver, _ = make_sim_driver(room, preset="lidar", seed=0)
    loop = DriverLoop(driver, RC.fan_angles_deg, RC.fan_range_max)
    assert isinstance(loop, ControlLoop) and loop.run(driver_side, 6.0, np.random.default_rng(0)) == 120
    for seen in (sim_side.seen, driver_side.seen):
        assert len(seen) == 120 and all(type(s[0]) is Observation for s in seen)
        assert [s[1] for s in seen] == pytest.approx([k * 0.05 for k in range(120)])
        assert all(len(s[5]) == len(RC.fan_angles_deg) and max(s[5]) <= RC.fan_range_max for s in seen)
    # Both report the mean wheel speed since the previous observation: the odometry's travel over the time.
    for seen in (sim_side.seen, driver_side.seen):
        (_, t0, _, p0, _, _), (_, t1, _, p1, v1, _) = seen[40], seen[41]
        travelled = math.hypot(p1.x - p0.x, p1.y - p0.y)
        assert 0.5 * (v1[0] + v1[1]) * (t1 - t0) == pytest.approx(travelled, rel=1e-3, abs=1e-6)


class _InterfaceOnly:
    """A driver with nothing but the RobotDriver protocol's members: reaching past them fails."""

    MEMBERS = ("spec", "time", "command", "wait", "odometry", "yaw_rate", "bumpers", "scan", "dirt")

    def __init__(self, driver):
        self._driver = driver

    def __getattr__(self, name):
        if name not in self.MEMBERS:
            raise AssertionError(f"the control loop reached for {name!r}, which no robot driver provides")
        return getattr(self._driver, name)


def test_the_loop_runs_a_classic_controller_on_the_driver_interface_alone():
    room = load_room(ROOM)
    ends = []
    for wrap in (lambda d: d, _InterfaceOnly):
        driver, truth = make_sim_driver(room, preset="lidar", noise="mild", seed=2)
        DriverLoop(wrap(driver), RC.fan_angles_deg, RC.fan_range_max).run(
            make_controller("boustrophedon", RC), 20.0, np.random.default_rng(2))
        ends.append((truth.pose(), truth.coverage(), driver.odometry()))
    assert ends[0] == ends[1]


def test_an_observation_reads_its_lazy_fields_once_and_steers_by_the_odometry_without_an_estimate():
    calls = []

    def odometry():
        calls.append("odometry")
        return Pose(1.0, 2.0, 0.5)

    obs = Observation(3.0, (False, True), odometry, lambda: calls.append("speeds") or (0.1, 0.2), lambda: (0.4,))
    assert obs.bumped and obs.pose == Pose(1.0, 2.0, 0.5) and obs.settled and obs.seen is None
    assert obs.odometry == obs.pose and obs.wheel_speeds == (0.1, 0.2) == obs.wheel_speeds and obs.fan == (0.4,)
    assert calls == ["odometry", "speeds"]
    estimated = Observation(3.0, (False, False), Pose(0.0, 0.0, 0.0), (0.0, 0.0), (), pose=(5.0, 6.0, 1.0),
                            settled=False)
    assert not estimated.bumped and estimated.pose == (5.0, 6.0, 1.0) and not estimated.settled
