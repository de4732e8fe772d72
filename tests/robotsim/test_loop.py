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


def test_run_episode_drives_the_controller_through_the_fan_driver_and_its_observation_alone():
    from robotsim.driver import fan_driver
    from robotsim.episode import run_episode, seed_sequences
    from robotsim.hardware import FAN
    from robotsim.sim import Simulation

    room = load_room(ROOM)
    episode_side, driver_side = _Recorder(), _Recorder()
    run_episode(room, episode_side, 6.0, seed=0)
    # The same robot, by hand: a fan driver on a simulation of the episode's seed, the one loop on it.
    sim_ss, ctrl_ss = seed_sequences(0)
    driver, truth = fan_driver(Simulation(room, seed=sim_ss))
    loop = DriverLoop(driver, RC.fan_angles_deg, RC.fan_range_max, fan_sensor=FAN)
    assert loop.run(driver_side, 6.0, np.random.default_rng(ctrl_ss)) == 120
    assert len(episode_side.seen) == 120 and all(type(s[0]) is Observation for s in episode_side.seen)
    assert [s[1:] for s in episode_side.seen] == [s[1:] for s in driver_side.seen]
    assert [s[1] for s in episode_side.seen] == pytest.approx([k * 0.05 for k in range(120)])
    assert all(len(s[5]) == len(RC.fan_angles_deg) and max(s[5]) <= RC.fan_range_max for s in episode_side.seen)
    # Told its start pose, the robot's odometry starts there (the room frame the controllers steer by).
    assert episode_side.seen[0][3] == tuple(room.start)
    # The mean wheel speed since the previous observation: the odometry's travel over the time.
    (_, t0, _, p0, _, _), (_, t1, _, p1, v1, _) = episode_side.seen[40], episode_side.seen[41]
    travelled = math.hypot(p1.x - p0.x, p1.y - p0.y)
    assert 0.5 * (v1[0] + v1[1]) * (t1 - t0) == pytest.approx(travelled, rel=1e-3, abs=1e-6)


def test_the_fan_driver_fan_is_the_robots_own_rays_and_a_stale_one_is_refused():
    from robotsim.driver import fan_driver
    from robotsim.hardware import FAN
    from robotsim.sim import Simulation

    sim = Simulation(load_room(ROOM), seed=5)
    expected = Simulation(load_room(ROOM), seed=5).rays.fan_ranges()
    driver, _ = fan_driver(sim)
    loop = DriverLoop(driver, RC.fan_angles_deg, RC.fan_range_max, fan_sensor=FAN)
    obs = loop.observe()
    assert obs.fan == expected and driver.scan(FAN) is None  # one scan a tick, taken by the read
    stale = loop.observe()
    driver.wait(1)
    with pytest.raises(RuntimeError, match="stale"):
        _ = stale.fan
    assert driver.spec.rangers[0].name == FAN and not driver.spec.has_gyro and math.isnan(driver.yaw_rate())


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


def test_robotsim_run_reaches_the_robot_through_the_driver_interface_alone(tmp_path, monkeypatch):
    import json

    import robotsim.episode
    from robotsim.cli import main
    from robotsim.driver import fan_driver

    commands = []

    class Counting(_InterfaceOnly):
        def command(self, left, right):
            commands.append((left, right))
            self._driver.command(left, right)

    results = []
    for name, wrap in (("plain", None), ("interface", Counting)):
        if wrap is not None:
            monkeypatch.setattr(robotsim.episode, "fan_driver", lambda sim: (lambda d, t: (wrap(d), t))(*fan_driver(sim)))
        out = tmp_path / name
        assert main(["run", "--map", ROOM, "--controller", "boustrophedon", "--seconds", "15", "--seed", "3",
                     "--noise", "realistic", "--out", str(out)]) == 0
        results.append(json.loads((out / "result.json").read_text())["metrics"])
    assert results[0] == results[1] and len(commands) == 300  # every wheel command went through the driver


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
