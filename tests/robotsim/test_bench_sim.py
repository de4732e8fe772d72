"""robotsim's bench: the room it times is the room the world's scheduler runs (no timed tests here)."""

import numpy as np
import pytest

import robotsim.fleet
from robotsim.bench_sim import bench_fleet
from robotsim.controllers import make_controller
from robotsim.driver import fan_driver
from robotsim.fleet import fleet_metrics
from robotsim.hardware import FAN
from robotsim.loop import DriverLoop
from robotsim.robot import RobotConfig
from robotsim.room import load_room
from robotsim.starts import fleet_starts
from robotsim.truth import GroundTruth
from robotsim.world import World
from tests.support import map_path


def _end(world):
    return world.time, [GroundTruth(r).pose() for r in world.robots], fleet_metrics(world)


def test_the_fleet_bench_steps_its_room_through_lockstep_to_the_hand_loops_end(monkeypatch):
    stepped = []
    real = robotsim.fleet.lockstep

    def spy(world, *args, **kwargs):
        stepped.append(world)
        return real(world, *args, **kwargs)

    monkeypatch.setattr(robotsim.fleet, "lockstep", spy)
    room = load_room(map_path("room30_a"))
    seconds, seed, n = 6.02, 2, 3  # 6.02 s: whole control periods, rounded as the bench always counted them
    world, run = bench_fleet(room, seconds, n_robots=n, controller="bounce", seed=seed)
    run()
    assert stepped == [world]

    # The same room stepped by hand, every robot's controller then one control period for all: what the
    # fleet bench's figures have always timed.
    rc = RobotConfig()
    ref = World(room, starts=fleet_starts(room, rc.radius, n), seed=seed)
    loops = [DriverLoop(fan_driver(r)[0], rc.fan_angles_deg, rc.fan_range_max, fan_sensor=FAN) for r in ref.robots]
    controllers = [make_controller("bounce") for _ in ref.robots]
    for k, c in enumerate(controllers):
        c.reset(np.random.default_rng(np.random.SeedSequence([seed, k])))
    ce = ref.config.control_every
    for _ in range(int(round(seconds / (ref.config.dt * ce)))):
        for loop, c in zip(loops, controllers):
            loop.command(*c.act(loop.observe()))
        ref.step(ce)

    got, want = _end(world), _end(ref)
    assert got == want
    assert got[0] == pytest.approx(6.0)
    assert got[2]["swept_area_m2"] > 0 and len({p for p in got[1]}) == n  # the robots moved, each its own way
