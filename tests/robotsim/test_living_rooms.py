"""Living rooms in physics: movers where their scripts say, bumped like furniture, never pushing the robot into a
wall, seen by scans and video; displaced furniture seeded; a static room exactly as before; bad schema refused."""

import math
import os

import numpy as np
import pytest

from basekit.mapfile import parse_map
from robotsim import RobotConfig, make_controller
from robotsim.driver import make_sim_driver
from robotsim.living import MOVER_CLEARANCE, PATIENCE_S
from robotsim.loop import DriverLoop
from robotsim.render import MOVER, Renderer
from robotsim.room import Pose, load_room, room_from_map
from robotsim.sim import Simulation
from tests.support import MAPS

FREE = ["." * 10] * 10


def living(movers=(), obstacles=(), **extra):
    return room_from_map(parse_map({"grid": FREE, "movers": list(movers), "obstacles": list(obstacles), **extra},
                                   "t.yaml"))


def walker(waypoints, speed=0.5, mode="loop", r=0.2, name="person"):
    return {"name": name, "shape": "disc", "r": r, "path": {"waypoints": waypoints, "speed": speed, "mode": mode}}


def test_a_scripted_mover_is_where_its_script_says_and_the_scans_see_it_there():
    room = living([walker([[0.5, 3.0], [3.5, 3.0], [3.5, 3.5]], speed=0.7),
                   {"shape": "box", "w": 0.4, "h": 0.3, "wander": {"region": [0.5, 0.5, 1.5, 1.5], "speed": 0.3}}])
    driver, truth = make_sim_driver(room, "lidar", "none", seed=0, start=Pose(3.0, 1.8, math.pi / 2))
    sim = truth.sim_view()
    person, pet = truth.mover_paths()
    for _ in range(4):
        driver.wait(83)
        got = sim.world.movers.positions()
        assert math.dist(got[0], person.position(sim.time)) < 1e-9
        assert math.dist(got[1], pet.position(sim.time)) < 1e-9
    assert sim.world.movers.waited_ticks == [0, 0]
    # The newest scan was taken at the last 5 Hz tick: the beam towards the person ends on the disc then.
    driver.wait(12)
    scan = driver.scan("lidar")
    stamp = round(scan.stamp / sim.config.dt)
    px, py = person.position(stamp * sim.config.dt)
    x, y = 3.0, 1.8
    bearing = math.atan2(py - y, px - x) - math.pi / 2
    k = int(np.argmin(np.abs(np.angle(np.exp(1j * (scan.angles - bearing))))))
    assert abs(scan.angles[k] - bearing) % (2 * math.pi) < math.radians(0.5) + 1e-9
    assert scan.ranges[k] == pytest.approx(math.dist((x, y), (px, py)) - 0.2, abs=2e-3)
    # The simulator's own rays (the oracle's, the fan's) see it too: it is in the space's obstacle category.
    assert sim.rays.cast_rays((math.atan2(py - y, px - x),), 3.0)[0] < math.dist((x, y), (px, py))


def test_bumpers_fire_on_a_mover_as_on_furniture():
    crossing = walker([[2.0, 2.0], [2.0, 2.001]], speed=1e-4, mode="back_and_forth")  # a person standing
    for movers, bumped in (([crossing], True), ([], False)):
        sim = Simulation(living(movers), start=Pose(2.0, 1.0, math.pi / 2), seed=0)
        sim.drive.set_wheel_speeds(0.2, 0.2)
        sim.step(duration=5.0)
        assert (sim.bumpers.bump_count > 0) == bumped
        if bumped:
            assert sim.bumpers.take() == (True, True)  # straight ahead presses both switches
            assert sim.pose().y == pytest.approx(2.0 - 0.2 - 0.17, abs=5e-3)


@pytest.mark.parametrize("drive", [0.0, -0.2, 0.2])
def test_a_mover_never_pushes_the_robot_into_a_wall(drive):
    # The robot stands (or drives) against the south wall; a box walks straight down onto it, again and again.
    room = living([{"shape": "box", "w": 0.5, "h": 0.4, "path": {"waypoints": [[2.0, 3.0], [2.0, 0.2]],
                                                                  "speed": 1.0, "mode": "back_and_forth"}}])
    sim = Simulation(room, start=Pose(2.0, 0.2, math.pi / 2), seed=0)
    sim.drive.set_wheel_speeds(drive, drive)
    deepest, closest = 0.0, math.inf
    rc = sim.config.robot
    for _ in range(600):
        sim.step(1)
        deepest = max(deepest, sim.penetration())
        p = sim.pose()
        movers = sim.world.movers
        closest = min(closest, movers.movers[0].clearance(movers.positions()[0], (p.x, p.y)) - rc.radius)
    assert deepest < 0.003
    assert sim.pose().y >= rc.radius - 0.003
    assert sum(sim.world.movers.waited_ticks) > 100  # it waited for the robot rather than pushing
    if drive <= 0:
        assert closest >= MOVER_CLEARANCE - 1e-9  # a mover alone never closes the gap
    else:
        assert sim.bumpers.bump_count > 0  # the robot drove into the waiting box


def test_a_mover_kept_waiting_turns_back_along_its_script():
    # A person walks down onto a robot parked at the south wall (a dead end for both), waits, then walks back.
    room = living([walker([[2.0, 3.5], [2.0, 0.25]], speed=0.5, mode="back_and_forth")])
    sim = Simulation(room, start=Pose(2.0, 0.2, math.pi / 2), seed=0)
    ys = []
    for _ in range(12 * 60):
        sim.step(1)
        ys.append(sim.world.movers.positions()[0][1])
    stop = min(ys)
    assert stop == pytest.approx(0.2 + 0.17 + 0.2 + MOVER_CLEARANCE, abs=0.01)  # it stopped short of the robot
    assert sim.world.movers.waited_ticks == [round(PATIENCE_S * 60)]  # stood for its patience, then turned back
    assert sim.world.movers.directions == [-1.0] and ys[-1] > stop + 1.0


def test_a_mover_that_would_start_on_the_robot_starts_further_along_its_script():
    room = living([walker([[2.0, 1.0], [2.0, 3.5]], speed=0.5, mode="back_and_forth")])
    sim = Simulation(room, start=Pose(2.0, 1.0, 0.0), seed=0)
    (x, y), = sim.world.movers.positions()
    assert x == 2.0 and y - 1.0 >= 0.17 + 0.2 + MOVER_CLEARANCE
    assert sim.penetration() == 0.0


def test_displaced_furniture_is_seeded_and_moves_each_named_piece_rigidly():
    room = load_room(os.path.join(MAPS, "furnished_living.yaml"))
    static = load_room(os.path.join(MAPS, "furnished.yaml"))
    assert room.shapes == static.shapes  # the map the robot is given is the furnished room's
    worlds = [Simulation(room, seed=s).world.arranged.shapes for s in (0, 0, 1)]
    assert worlds[0] == worlds[1] and worlds[0] != worlds[2]
    sim = Simulation(room, seed=0)
    moved = {k for k, (a, b) in enumerate(zip(room.shapes, sim.world.arranged.shapes)) if a != b}
    assert moved == {k for d in room.displaced for k in d.indices} and len(moved) == 8
    for d in room.displaced:
        legs = [np.array([sim.world.arranged.shapes[k].x, sim.world.arranged.shapes[k].y]) for k in d.indices]
        before = [np.array([room.shapes[k].x, room.shapes[k].y]) for k in d.indices]
        assert np.allclose([np.linalg.norm(a - b) for a in legs for b in legs],
                           [np.linalg.norm(a - b) for a in before for b in before])
        shift = np.linalg.norm(np.mean(legs, axis=0) - np.mean(before, axis=0))
        assert 0 < shift <= d.max_shift + 0.5 * 0.45 * d.max_rotate  # centre moved: shift plus the turn's lever
    # The robot's sensors see the room as it stands, while the map stays where it was.
    assert sim.world.ray_caster.discs.tolist() != Simulation(static, seed=0).world.ray_caster.discs.tolist()
    sim.reset(1)
    assert sim.world.arranged.shapes == worlds[2] and sim.world.ray_caster.room is sim.world.arranged


def test_a_room_without_movers_or_displacement_runs_exactly_as_before():
    # A regression pin (provenance and re-pins: CHANGELOG.md): the furnished room, lidar vacuum, realistic noise,
    # bounce through the driver for 20 s; same seeds, every bit the same; coverage over the reachable floor
    # (robotsim.metrics.reachable_floor).
    room = load_room(os.path.join(MAPS, "furnished.yaml"))
    assert room.movers == () and room.displaced == ()
    driver, truth = make_sim_driver(room, "lidar", "realistic", seed=11)
    rc = RobotConfig()
    DriverLoop(driver, rc.fan_angles_deg, rc.fan_range_max, control_every=3).run(
        make_controller("bounce", rc), 20.0, np.random.default_rng(5))
    scan = driver.scan("lidar")
    assert tuple(truth.pose()) == (2.5637670678605415, 1.034026296666937, 4.002625190584727)
    odo = driver.odometry()
    assert (odo.x, odo.y, odo.theta, odo.left, odo.right) == (
        0.8575142602034022, -0.7724700537987457, 3.4066657212540052, 3.043061723622065, 3.721416531723563)
    assert truth.coverage() == 0.08477849445753351 and truth.bump_count == 4
    assert float(np.sum(scan.ranges[np.isfinite(scan.ranges)])) == 425.2360412858244
    assert truth.sim_view().world.movers is None and truth.mover_paths() == []


def test_the_video_draws_movers_where_they_stand_and_displaced_furniture_where_it_is():
    room = load_room(os.path.join(MAPS, "furnished_living.yaml"))
    sim = Simulation(room, seed=2)
    sim.step(120)
    renderer = Renderer(room)
    frame = renderer.frame(sim)
    for x, y in sim.world.movers.positions():
        col, row = renderer.to_pixel(x, y)
        assert tuple(frame[row, col]) == MOVER
    legs = [sim.world.arranged.shapes[k] for k in room.displaced[0].indices]
    col, row = renderer.to_pixel(legs[0].x, legs[0].y)
    assert tuple(frame[row, col]) != tuple(frame[row + 40, col + 40])  # a leg drawn where it now stands


BAD = [
    ({"movers": [walker([[0.5, 1.0], [4.5, 1.0]])]}, "movers[0].path.waypoints[1]"),
    ({"movers": [walker([[0.1, 1.0], [3.0, 1.0]])]}, "movers[0].path.waypoints[0]"),  # its disc reaches out
    ({"movers": [walker([[0.5, 1.0], [3.0, 1.0]], speed=-0.3)]}, "movers[0].path.speed"),
    ({"movers": [walker([[0.5, 1.0], [3.0, 1.0]], speed=0)]}, "movers[0].path.speed"),
    ({"movers": [walker([[0.5, 1.0], [3.0, 1.0]], speed=float("inf"))]}, "movers[0].path.speed"),
    ({"movers": [{"shape": "disc", "r": 0.2, "path": {"waypoints": [[1, 1], [2, 2]], "speeds": [0.5, -1]}}]},
     "movers[0].path.speeds[1]"),
    ({"movers": [{"shape": "disc", "r": 0.1, "wander": {"region": [3.0, 3.0, 4.5, 3.5], "speed": 0.3}}]},
     "movers[0].wander.region"),
    ({"movers": [{"shape": "disc", "r": 0.1, "wander": {"region": [1, 1, 2, 2], "speed": 0}}]},
     "movers[0].wander.speed"),
    ({"movers": [{"shape": "blob", "r": 0.1, "wander": {"region": [1, 1, 2, 2], "speed": 1}}]}, "movers[0].shape"),
    ({"movers": [{"shape": "disc", "r": 0.1}]}, "movers[0]"),
    ({"movers": [walker([[0.5, 1.0], [3.0, 1.0]], mode="zigzag")]}, "movers[0].path.mode"),
    ({"displaced": [{"name": "sofa", "max_shift": 0.1}]}, "displaced[0].name"),
    ({"obstacles": [{"type": "circle", "x": 1, "y": 1, "r": 0.1, "name": "pot",
                     "displace": {"max_rotate_deg": 200}}]}, "obstacles[0].displace.max_rotate_deg"),
]


@pytest.mark.parametrize("extra,field", BAD)
def test_a_bad_living_room_is_one_line_naming_file_and_field_exit_2(tmp_path, capsys, extra, field):
    import yaml

    from robotsim.cli import main

    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"grid": FREE, **extra}))
    out = tmp_path / "out"
    assert main(["run", "--map", str(path), "--controller", "bounce", "--seconds", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path}: {field}:" in err and "Traceback" not in err
    assert not out.exists()


def test_the_agent_runs_in_the_living_room_on_the_map_it_was_given_beside_its_dynamic_grid_counterpart():
    from discretizer.transfer_config import TransferConfig
    from discretizer.env_physics import PhysicsCoverageEnv
    from discretizer.app.transfer import transfer

    living_map, furnished = os.path.join(MAPS, "furnished_living.yaml"), os.path.join(MAPS, "furnished.yaml")
    env = PhysicsCoverageEnv(living_map, sensing="lidar", estimator="mcl")
    env.reset(seed=0)
    # The localiser's field is the furnished map's; the simulated room is arranged otherwise.
    assert np.array_equal(env._likelihood_field().occupied,
                          PhysicsCoverageEnv(furnished)._likelihood_field().occupied)
    assert env.truth.sim_view().world.arranged.shapes != load_room(furnished).shapes
    kw = dict(alpha=1.0, gamma=0.1, lam=1.0, episodes=2, steps=10, seed=0, noise="mild", sensing="lidar",
              controllers=())
    dyn, static = transfer(TransferConfig(map=living_map, **kw)), transfer(TransferConfig(map=furnished, **kw))
    assert dyn["grid"] == static["grid"]  # trained and run on the static grid alike
    assert static["grid_dynamic"] is None
    g = dyn["grid_dynamic"]
    assert g["step_seconds"] == pytest.approx(dyn["physics"]["time_s"] / 10) and len(g["cell_curve"]) == 11
    assert 0 <= g["cell_coverage"] <= 1 and dyn["primitives"] == 10


def test_movers_wait_for_every_robot_of_a_shared_room():
    from robotsim.world import World

    room = living([{"shape": "box", "w": 0.5, "h": 0.4, "path": {"waypoints": [[3.0, 3.0], [3.0, 0.2]],
                                                                  "speed": 1.0, "mode": "back_and_forth"}}])
    shared = World(room, starts=[Pose(1.0, 0.2, 0.0), Pose(3.0, 0.2, math.pi / 2)], seed=0)
    deepest = 0.0
    for _ in range(300):
        shared.step(1)
        deepest = max(deepest, max(r.penetration() for r in shared.robots))
    assert deepest < 0.003 and shared.movers.waited_ticks[0] > 60
    assert all(r.rays.moving_geometry()[0].shape == (4, 4) for r in shared.robots)  # each robot's scans see the box
