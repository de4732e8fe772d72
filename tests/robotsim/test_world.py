"""The world apart from its robots: a World of one is the Simulation, and the two talk through public names."""

import ast
import math
from pathlib import Path

import pytest

from robotsim.body import Robot
from robotsim.config import SimConfig
from robotsim.noise import noise_preset
from robotsim.room import Pose, load_room
from robotsim.sim import Simulation
from robotsim.world import World
from tests.support import ROOT, map_path

LIVING = map_path("furnished_living")
ROBOT_PARTS = ("drive.py", "gyro.py", "bumpers.py", "rays.py", "brush.py")
"""The modules of a robot's parts (``Robot.drive``, ``gyro``, ``bumpers``, ``rays``, ``brush``, ``dirt_sensor``)."""


def _drive(robot, steps=240):
    """A noisy robot bumping around: everything it reports and its truth, control period by control period."""
    out = []
    for k in range(steps):
        robot.drive.set_wheel_speeds(*((0.33, 0.33), (0.3, -0.3), (0.33, 0.2), (-0.2, -0.2))[(k // 30) % 4])
        robot.step(robot.control_every)
        out.append((*robot.pose(), *robot.drive.odometry(), *robot.rays.ranges().world, *robot.rays.ranges().fan,
                    *robot.bumpers.take(), robot.gyro.yaw_rate(robot.tick), robot.dirt_sensor.take(),
                    *robot.drive.encoder_distances()))
    out.append((robot.coverage(), robot.bumpers.bump_count, robot.brush.path_length, float(robot.cell_dirt().sum())))
    return out


def test_a_world_of_one_robot_is_the_simulation_bit_for_bit():
    room = load_room(LIVING)  # moving furniture and movers: the world's own streams are drawn too
    cfg = SimConfig(noise=noise_preset("realistic"))
    sim = Simulation(room, cfg, seed=5)
    world = World(room, cfg, seed=5)
    assert isinstance(sim, Robot) and sim.world.robots == [sim] and type(world.robots[0]) is Robot
    assert _drive(sim) == _drive(world.robots[0])
    assert sim.world.arranged.shapes == world.arranged.shapes and sim.tick == world.tick
    sim.reset(6)
    world.reset(6)
    assert _drive(sim, 60) == _drive(world.robots[0], 60)


def test_a_world_takes_one_robot_per_start():
    room = load_room(map_path("empty"))
    with pytest.raises(ValueError, match="2 robots for 1 starts"):
        World(room, starts=[None], robots=[Robot(), Robot()])
    world = World(room, starts=[Pose(1.0, 1.0, 0.0), Pose(3.0, 3.0, math.pi)], seed=0)
    assert [r.index for r in world.robots] == [0, 1] and all(r.world is world for r in world.robots)
    assert world.robots[1].pose() == Pose(3.0, 3.0, math.pi)


def _private_reaches(path: Path) -> list[str]:
    """``x._name`` where ``x`` is not ``self``: one object reaching into another's private members. pymunk's
    ``_body`` handle is the one exception: robotsim.pmfast's calls take it."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                and node.attr != "_body" and not (isinstance(node.value, ast.Name) and node.value.id == "self")):
            out.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    return out


def test_the_world_and_its_robots_use_each_others_public_names_only():
    found = [hit for name in ("world.py", "body.py", "sim.py", "truth.py", "driver.py", "fleet.py", "metrics.py",
                              "loop.py", "sensors.py", "radio.py", *ROBOT_PARTS)
             for hit in _private_reaches(ROOT / "robotsim" / name)]
    assert found == []


def test_the_private_reach_check_sees_a_reach(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("def f(self, robot):\n    return self._ok, robot._wheel, robot.chassis.body._body\n")
    assert _private_reaches(probe) == ["probe.py:2: robot._wheel"]


def test_a_robot_hands_out_its_parts_and_copies_none_of_their_calls():
    from robotsim.brush import Brush, DirtSensor
    from robotsim.bumpers import BumperSwitches
    from robotsim.drive import DifferentialDrive
    from robotsim.gyro import Gyro
    from robotsim.rays import RangeRays

    parts = {"drive": DifferentialDrive, "gyro": Gyro, "bumpers": BumperSwitches, "rays": RangeRays,
             "brush": Brush, "dirt_sensor": DirtSensor}
    sim = Simulation(load_room(LIVING), seed=0)
    assert all(type(getattr(sim, name)) is cls for name, cls in parts.items())
    own = {n for n in vars(Robot) if not n.startswith("_")}
    of_parts = {n for cls in parts.values() for n in vars(cls) if not n.startswith("_")}
    # What the Robot runs in its parts in their order (a new episode, its streams, a tick's sensing) shares a
    # name; nothing else does.
    assert own & of_parts == {"reset", "reset_streams", "sense"}
