"""Several robots in one room: the lone robot unchanged, contacts to the right robot, no tunnelling, seen ranges."""

import hashlib
import math

import numpy as np
import pytest

from basekit.errors import InputError
from robotsim.driver import make_sim_driver
from robotsim.fleet import fleet_metrics, lockstep, make_fleet
from robotsim.room import Pose, Room, load_room
from robotsim.sim import Simulation
from robotsim.starts import fleet_starts
from robotsim.world import World
from tests.support import map_path

EMPTY = Room(cell_size=0.4, name="empty-test")
FURNISHED = map_path("furnished")
# A regression pin of a lone robot (provenance and re-pins: CHANGELOG.md): the digest hashes odometry, poses,
# gyro, dirt, bumpers, scans, the dirt raster, bumps, path length and truth.coverage() over the reachable floor.
LONE_ROBOT_DIGEST = "4ea95625cc51cd13c2336fdbce583f6d9b26c758bb4d63163f7588373a48cad7"


def lone_robot_digest(driver, truth) -> str:
    """A hash of everything a noisy lidar robot reports and its truth, over 15 s of bumping around a room."""
    h = hashlib.sha256()
    for k in range(900):
        driver.command(*((0.33, 0.33), (0.3, -0.3), (0.33, 0.2), (-0.2, -0.2))[(k // 90) % 4])
        driver.wait(1)
        h.update(np.array([*driver.odometry(), *truth.pose(), driver.yaw_rate(), driver.dirt(), *driver.bumpers()],
                          dtype=np.float64).tobytes())
        s = driver.scan("lidar")
        if s is not None:
            h.update(np.asarray(s.ranges, dtype=np.float64).tobytes())
            h.update(np.array([s.stamp, *s.odometry], dtype=np.float64).tobytes())
    h.update(np.array([truth.coverage(), truth.bump_count, truth.path_length]).tobytes())
    h.update(truth.dirt_raster().tobytes())
    return h.hexdigest()


def test_a_lone_robot_is_bit_identical_to_the_simulation_before_fleets():
    room = load_room(FURNISHED)
    assert lone_robot_digest(*make_sim_driver(room, preset="lidar", noise="realistic", seed=7)) == LONE_ROBOT_DIGEST
    world, robots = make_fleet(room, 1, preset="lidar", noise="realistic", seed=7)
    assert world.n_robots == 1
    assert lone_robot_digest(*robots[0]) == LONE_ROBOT_DIGEST


def _drive_both(world, left_right, ticks):
    """Drive every robot with its (left, right) for ``ticks``; latch each robot's bumpers; the worst overlap."""
    pressed = [[False, False] for _ in world.robots]
    worst = 0.0
    for _ in range(ticks):
        for robot, (left, right) in zip(world.robots, left_right):
            robot.drive.set_wheel_speeds(left, right)
        world.step(1)
        worst = max(worst, world.robot_overlap(), *(r.penetration() for r in world.robots))
        for i, robot in enumerate(world.robots):
            left, right = robot.bumpers.take()
            pressed[i][0] |= left
            pressed[i][1] |= right
    return pressed, worst


def test_two_robots_driving_head_on_both_bump_and_neither_tunnels():
    world = World(EMPTY, starts=[Pose(1.0, 2.0, 0.0), Pose(3.0, 2.0, math.pi)], seed=1)
    vmax = world.config.robot.max_wheel_speed
    pressed, worst = _drive_both(world, [(vmax, vmax)] * 2, 600)
    assert pressed == [[True, True], [True, True]]  # head on: both switches of both bumpers
    assert worst < 0.003
    a, b = world.robots
    assert b.pose().x - a.pose().x > 2 * world.config.robot.radius - 0.003  # still in front of each other
    assert world.collisions == 1 and a.robot_collisions == b.robot_collisions == 1
    assert a.bumpers.bump_count == b.bumpers.bump_count == 1


def test_bumpers_are_reported_to_the_robot_whose_bumper_touched():
    # Robot 0 drives into robot 1's left flank; robot 1 stands still, its bumper (the front arc) untouched.
    # Robot 2 drives into the wall: its own bump, nobody else's.
    starts = [Pose(1.0, 2.0, 0.0), Pose(2.0, 2.0, -math.pi / 2), Pose(0.6, 0.6, -math.pi / 2)]
    world = World(EMPTY, starts=starts, seed=3)
    pressed, worst = _drive_both(world, [(0.25, 0.25), (0.0, 0.0), (0.25, 0.25)], 480)
    assert pressed[0] == [True, True]
    assert pressed[1] == [False, False]
    assert pressed[2] == [True, True]
    assert worst < 0.003
    assert [r.robot_collisions for r in world.robots] == [1, 1, 0]
    # Robot 2 touched nothing but the wall; robot 1 was pushed, and only robot 0's bumper pressed it.
    assert world.robots[1].bumpers.bump_count == 0 and world.robots[2].bumpers.bump_count == 1


def test_each_robots_scan_sees_the_other_robot():
    world, robots = make_fleet(EMPTY, starts=[Pose(1.0, 2.0, 0.0), Pose(2.0, 2.0, math.pi / 2)], preset="lidar")
    (d0, _), (d1, _) = robots
    d0.wait(30)
    r = world.config.robot.radius
    for driver, other_bearing in ((d0, 0.0), (d1, math.pi / 2)):  # body frame, left positive
        scan = driver.scan("lidar")
        beam = int(np.argmin(np.abs((scan.angles - other_bearing + math.pi) % (2 * math.pi) - math.pi)))
        assert scan.ranges[beam] == pytest.approx(1.0 - r, abs=0.01)  # the other's body, 1 m away
    # The robots' own range rays (a controller's fan) see each other too, and a lone robot sees the wall.
    assert world.robots[0].rays.cast_rays((0.0,), 2.0)[0] == pytest.approx(1.0 - r, abs=1e-9)
    lone = Simulation(EMPTY, seed=0, start=Pose(1.0, 2.0, 0.0))
    assert lone.rays.cast_rays((0.0,), 4.0)[0] == pytest.approx(3.0, abs=1e-9)


def test_fleet_metrics_count_the_floor_two_brushes_share():
    apart = World(EMPTY, starts=[Pose(1.0, 1.0, 0.0), Pose(1.0, 3.0, 0.0)], seed=0)
    _drive_both(apart, [(0.3, 0.3)] * 2, 300)
    m = fleet_metrics(apart)
    assert m["redundancy"] == 0.0 and m["collisions"] == 0
    assert m["floor_coverage"] == pytest.approx(m["robots"][0]["floor_coverage"] + m["robots"][1]["floor_coverage"])
    # Second robot follows the first along the same line: it sweeps what the first swept.
    same = World(EMPTY, starts=[Pose(1.0, 2.0, 0.0), Pose(0.5, 2.0, 0.0)], seed=0)
    _drive_both(same, [(0.3, 0.3)] * 2, 300)
    m = fleet_metrics(same)
    assert m["redundancy"] > 0.5
    assert m["floor_coverage"] < m["robots"][0]["floor_coverage"] + m["robots"][1]["floor_coverage"]


def test_same_seed_same_fleet_and_robot_streams_are_their_own():
    room = load_room(FURNISHED)

    def run(seed):
        world, robots = make_fleet(room, 3, noise="realistic", seed=seed)
        for k in range(240):
            for i, (driver, _) in enumerate(robots):
                driver.command(0.3, 0.3 - 0.1 * i * ((k // 60) % 2))
            world.step(1)
        return [tuple(d.odometry()) + tuple(t.pose()) for d, t in robots]

    assert run(5) == run(5)
    a = run(5)
    assert a[0] != a[1] and a != run(6)


def test_the_start_rule_places_robots_on_distinct_clear_cells():
    room = load_room(FURNISHED)
    r = 0.17
    starts = fleet_starts(room, r, 4)
    assert starts[0] == room.default_start(r)
    for i, s in enumerate(starts):
        assert room.point_clear(s.x, s.y, r)
        for t in starts[:i]:
            assert math.hypot(s.x - t.x, s.y - t.y) >= 2 * r


@pytest.mark.parametrize("starts, field", [
    ([Pose(1.0, 1.0, 0.0)] * 5, "robots"),
    ([Pose(1.0, 1.0, 0.0), Pose(1.2, 1.0, 0.0)], "starts[1]"),
    ([Pose(1.0, 1.0, 0.0), Pose(0.05, 1.0, 0.0)], "starts[1]"),
])
def test_bad_fleets_are_one_line_errors_naming_the_field(starts, field):
    with pytest.raises(InputError) as err:
        World(EMPTY, starts=starts)
    assert err.value.field == field and "\n" not in str(err.value)
    with pytest.raises(InputError):
        fleet_starts(EMPTY, 0.17, 5)


def test_frames_show_every_robot_in_its_own_colour():
    from basekit.team import ROBOT_COLOURS
    from robotsim.render import ROBOT, RenderConfig, Renderer

    renderer = Renderer(EMPTY, RenderConfig(size=320, show_hud=False, show_grid=False))
    world = World(EMPTY, starts=[Pose(1.0, 2.0, 0.0), Pose(3.0, 2.0, math.pi), Pose(2.0, 1.0, 0.0)], seed=0)
    _drive_both(world, [(0.3, 0.3)] * 3, 60)
    img = renderer.frame(world.robots[1])  # any robot of the room draws them all
    for robot in world.robots:
        p = robot.pose()
        col, row = renderer.to_pixel(p.x - 0.08 * math.cos(p.theta), p.y - 0.08 * math.sin(p.theta))
        assert tuple(img[row, col]) == ROBOT_COLOURS[robot.index]
    lone = Simulation(EMPTY, seed=0, start=Pose(1.0, 2.0, 0.0))
    col, row = renderer.to_pixel(0.92, 2.0)
    assert tuple(renderer.frame(lone)[row, col]) == ROBOT


def test_unplaced_robots_follow_the_start_rule():
    room = load_room(FURNISHED)
    world = World(room, starts=[None, None, None])
    assert world.starts == fleet_starts(room, world.config.robot.radius, 3)


def test_lockstep_lets_a_short_programme_go_on_while_a_long_one_runs():
    class Clock:
        time = 0.0

        def step(self, k):
            self.time += k

    log = []

    def programme(i, n):
        for _ in range(n):
            log.append((i, clock.time))
            yield 1
        return i

    clock = Clock()
    follow = {0: [programme(0, 2), programme(0, 2)], 1: []}
    lockstep(clock, [programme(0, 2), programme(1, 5)], lambda i, _: follow[i].pop() if follow[i] else None,
             lambda i: iter(lambda: 1, None), [True, True])
    assert [t for i, t in log if i == 0] == [0, 1, 2, 3, 4, 5]  # three short ones back to back, no waiting
    assert [t for i, t in log if i == 1] == [0, 1, 2, 3, 4]
    assert clock.time == 6


def test_lockstep_steps_a_room_of_controllers_as_a_hand_loop_does():
    from robotsim.controllers import make_controller
    from robotsim.loop import DriverLoop
    from robotsim.robot import RobotConfig

    rc = RobotConfig()
    ends = []
    for scheduled in (True, False):
        world, robots = make_fleet(load_room(map_path("furnished")), n_robots=2, noise="mild", seed=4)
        loops = [DriverLoop(d, rc.fan_angles_deg, rc.fan_range_max) for d, _ in robots]
        controllers = [make_controller(name, rc) for name in ("bounce", "wall")]
        for i, c in enumerate(controllers):
            c.reset(np.random.default_rng(i))
        if scheduled:
            programs = [loop.ticks(c) for loop, c in zip(loops, controllers)]
            lockstep(world, programs, lambda i, r: None, lambda i: programs[i], [True, True], seconds=8.0)
        else:
            while world.time < 8.0 - 1e-9:
                for loop, c in zip(loops, controllers):
                    loop.command(*c.act(loop.observe()))
                world.step(world.config.control_every)
        ends.append((world.time, [t.pose() for _, t in robots], fleet_metrics(world)))
    assert ends[0] == ends[1] and ends[0][0] == pytest.approx(8.0)

