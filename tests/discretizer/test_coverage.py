"""The coverage record, the reachable floor and T_min, and the coverage planner (geometry, then physics)."""

import math

import numpy as np
import pytest

from discretizer.coverage_plan import CoveragePlanner, Leg, Motion
from discretizer.planner import run_planner
from robotsim import RobotConfig, load_room, make_controller
from robotsim.dirt import DirtConfig, DirtField
from robotsim.episode import run_episode
from robotsim.hardware import ROBOT_PRESETS
from robotsim.metrics import LEVELS, ideal_curve, reachable_floor, t_min
from robotsim.room import Pose, Room
from robotsim.shapes import Rect
from tests.support import map_path

RC = RobotConfig()


@pytest.fixture(scope="module")
def small_run():
    """The boustrophedon controller for 150 s in a 2 m room (it reaches 90 %, not 95 %)."""
    room = Room(cell_size=0.2)
    return run_episode(room, make_controller("boustrophedon", RC), 150.0, seed=3).record


def test_coverage_curve_is_monotone_and_at_most_one(small_run):
    rec = small_run
    t, floor = np.array(rec["curve"]["t"]), np.array(rec["curve"]["floor"])
    assert t[0] == 0.0 and t[-1] == pytest.approx(150.0)
    assert np.allclose(np.diff(t)[:-1], rec["cadence_s"])  # a sample each simulated second
    assert (np.diff(floor) >= 0).all() and floor.max() <= 1.0 and floor.min() > 0.0
    for key in ("distance_m", "bumps"):
        assert (np.diff(rec["curve"][key]) >= 0).all()
    overlap = np.array(rec["curve"]["overlap"])
    assert ((overlap >= 0) & (overlap <= 1)).all() and overlap[-1] > 0  # a boustrophedon overlaps its lanes


def test_time_to_each_level_agrees_with_the_curve(small_run):
    rec = small_run
    t, floor = np.array(rec["curve"]["t"]), np.array(rec["curve"]["floor"])
    reached_levels = 0
    for level in LEVELS:
        reached = rec[f"time_to_{round(100 * level)}_s"]
        if reached is None:
            assert floor.max() < level
            continue
        reached_levels += 1
        assert (floor[t < reached] < level).all() and (floor[t >= reached] >= level).all()
    assert reached_levels >= 3
    assert rec["time_to_90_over_t_min"] == pytest.approx(rec["time_to_90_s"] / rec["t_min_s"])
    # The area under the curve (trapezoids) and the mean coverage over the run.
    assert rec["auc_s"] == pytest.approx(np.trapezoid(floor, t))
    assert rec["auc"] == pytest.approx(rec["auc_s"] / t[-1])


def test_t_min_of_a_hand_computed_room():
    # An empty 4 m room, a 0.17 m body, a 0.15 m brush: the centre can go anywhere 0.17 m from the walls, so the
    # brush reaches the square 0.02 m from them, less at each corner the square's corner outside the quarter disc
    # of the brush: 3.96^2 - 4 (0.15^2 - pi 0.15^2 / 4) m^2.
    room = Room(cell_size=0.4)
    res = 0.02
    reach = reachable_floor(~room.occupancy(res), res, Pose(2.0, 2.0, 0.0), RC.radius, RC.brush_radius)
    area = reach.sum() * res * res
    by_hand = 3.96**2 - 4 * (0.15**2 - math.pi * 0.15**2 / 4)
    assert area == pytest.approx(by_hand, abs=2e-3)
    assert t_min(area, RC.brush_radius, RC.max_wheel_speed) == pytest.approx(by_hand / (0.30 * 0.35), rel=2e-4)
    assert t_min(13.0, 0.15, 0.35) == pytest.approx(123.8, abs=0.05)  # DESIGN.md's 16 m^2 room, 13 reachable
    assert list(ideal_curve([0, 62, 124, 500], 124.0)) == [0.0, 0.5, 1.0, 1.0]


def _plan(room, start):
    planner = CoveragePlanner(room, RC.radius, RC.brush_radius, start, Motion.of(ROBOT_PRESETS["lidar"]))
    return planner, planner.plan(*start)


@pytest.mark.parametrize("room", [Room(cell_size=0.25),
                                  Room(cell_size=0.4, shapes=(Rect(1.6, 2.0, 0.8, 1.2), Rect(3.2, 0.8, 0.4, 0.4, 30),
                                                              Rect(0.6, 3.4, 0.4, 0.4)))],
                         ids=["empty", "obstacles"])
@pytest.mark.slow
def test_the_planned_path_covers_every_reachable_brush_pixel(room):
    start = (0.5, 0.5)
    planner, legs = _plan(room, start)
    res = planner.res
    reach = reachable_floor(planner.free, res, Pose(*start, 0.0), RC.radius, RC.brush_radius)
    assert np.array_equal(planner.target, reach)  # the plan promises the whole reachable floor
    assert np.array_equal(planner.covered_by(legs) & reach, reach)  # and its rasterised path sweeps all of it
    # The simulator's own brush along the path (waypoints keep the margin, so a hair along walls may stay).
    field = DirtField(planner.free, res, 10, DirtConfig())
    field.reach = reach.copy()
    field.reset(np.random.default_rng(0))
    for leg in legs:
        for a, b in zip(leg.points, leg.points[1:]):
            field.stamp(*a, *b, RC.brush_radius, first=True)
            # Every leg stays where the body fits, to the raster's pixel: sampled along it, the disc shrunk by a
            # pixel's half-diagonal (a slanted side runs anywhere across its boundary pixels) touches nothing.
            for f in np.linspace(0.0, 1.0, 9):
                x, y = a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
                assert room.point_clear(x, y, RC.radius - 0.75 * res), (leg.kind, x, y)
    assert (field.visited & reach).sum() >= 0.99 * reach.sum()
    assert {leg.kind for leg in legs} >= {"loop", "lane", "transit"}


def test_the_plan_leaves_a_walled_off_pocket_out():
    # A box across the room's east side: the floor behind it is not reachable, and not planned.
    room = Room(cell_size=0.3, shapes=(Rect(2.2, 1.5, 0.1, 3.0),))
    planner, legs = _plan(room, (0.5, 0.5))
    behind = np.zeros_like(planner.free)
    behind[:, int(2.4 / planner.res):] = True
    assert not (planner.target & behind).any() and not (planner.covered_by(legs) & behind & planner.free).any()


@pytest.mark.slow
def test_the_planner_in_physics_covers_a_small_room():
    room = Room(cell_size=0.25, shapes=(Rect(1.4, 1.1, 0.4, 0.5, 15),), name="small")
    r = run_planner(room, 240.0, seed=2, noise="realistic", sensing="lidar", start=(8, 1))
    assert r["floor_coverage"] >= 0.95, r["record"]
    assert r["record"]["time_to_90_s"] is not None
    assert r["localisation_error_mean_m"] < 0.05
    assert r["plan"]["legs_done"] > 10


@pytest.mark.slow
def test_the_planner_at_the_motors_pace_covers_as_much_sooner():
    """The same small room at the MOTORS pace (the wheels up to their top speed, quicker turns): as much floor, and
    90 % of it at least 5 % sooner than at the cautious pace keeping its reserve throughout (99 s against 108 s on
    seeds 0-2); the default (cautious, the reserve dropped once the room has looked as mapped for CLEAR_S) in between,
    at least 2 % sooner than the reserve kept."""
    from dataclasses import replace

    from discretizer.planner import CAUTIOUS

    room = Room(cell_size=0.25, shapes=(Rect(1.4, 1.1, 0.4, 0.5, 15),), name="small")
    fast, default, slow = (run_planner(room, 240.0, seed=2, noise="realistic", sensing="lidar", start=(8, 1),
                                       pace=pace)
                           for pace in ("motors", "cautious", replace(CAUTIOUS, clear_wheel_limit=None)))
    assert fast["floor_coverage"] >= min(0.95, slow["floor_coverage"] - 0.005)
    assert fast["record"]["time_to_90_s"] < 0.95 * slow["record"]["time_to_90_s"]
    assert fast["localisation_error_mean_m"] < 0.05
    assert default["floor_coverage"] >= min(0.95, slow["floor_coverage"] - 0.005)
    assert default["record"]["time_to_90_s"] < 0.98 * slow["record"]["time_to_90_s"]


def test_the_hud_calls_a_robot_lost_only_when_it_is():
    from discretizer.app.agent_video import LOST_ERROR_M, is_lost

    start, target = (3, 4), (3, 5)
    assert not is_lost(0.01, (3, 4), start, target)  # at the start
    assert not is_lost(0.02, (3, 5), start, target)  # between the two cells, or arrived: not lost
    assert is_lost(0.01, (4, 4), start, target)  # a cell the step never goes to
    assert is_lost(LOST_ERROR_M + 0.01, (3, 5), start, target)  # the estimate too far from the truth
    assert not is_lost(LOST_ERROR_M, (3, 4), start, start)  # a refused move: start and target are one cell


def test_the_planner_enters_transfer_through_the_bridge_registry():
    """'planner' is one registration in discretizer.controller_registry: every command line that takes a controller
    accepts it, and transfer runs it on the agent's robot of the same seed, localising as the agent does."""
    from discretizer import controller_registry
    from discretizer.app.cli import build_parser
    from discretizer.transfer_config import TransferConfig
    from discretizer.app.transfer import transfer

    assert "planner" in controller_registry.BRIDGE_CONTROLLERS and "planner" not in controller_registry.classic_names()
    base = ["transfer", "--map", map_path("empty_room"), "--alpha", "1", "--gamma", "1", "--lam", "1",
            "--out", "x"]
    for argv in ([*base, "--controllers", "planner"], [*base, "--robots", "agent,planner"],
                 ["demo", "--controllers", "planner"]):
        build_parser().parse_args(argv)
    config = TransferConfig(map=map_path("empty_room"), alpha=1.0, gamma=0.1, lam=1.0, episodes=2, steps=6,
                            controllers=("planner",))
    r = transfer(config)
    t = r["physics"]["time_s"]
    alone = run_planner(load_room(map_path("empty_room")), t, 0, sensing="lidar",
                        start=tuple(r["start_cell"]))
    got = r["controllers"]["planner"]
    assert got["plan"]["legs"] > 0 and got["record"] is not None
    assert got["floor_coverage"] == alone["floor_coverage"]


def test_a_bump_at_the_maps_wall_blocks_nothing_a_bump_in_open_floor_does():
    """The planner takes a bumped place out of its free space only when the map shows nothing there."""
    from types import SimpleNamespace

    from discretizer.planner import KNOWN_BUMP_M, PlannedCoverage

    room = Room(cell_size=0.4, shapes=(Rect(1.6, 2.0, 0.8, 1.2),))
    planner, _ = _plan(room, (0.5, 0.5))
    known = lambda x, y: PlannedCoverage._known(SimpleNamespace(planner=planner), x, y)  # noqa: E731
    assert known(0.01, 2.0) and known(4.0 - 0.02, 1.0)  # at the walls
    assert known(1.2 - 0.5 * KNOWN_BUMP_M, 2.0)  # beside the box (x 1.2 to 2.0)
    assert not known(1.2 - 2 * KNOWN_BUMP_M, 2.0)  # farther from it
    assert not known(1.0, 1.0) and not known(3.0, 3.5)  # open floor: something the map lacks


def test_a_route_is_found_from_and_to_places_a_few_cm_inside_the_margin():
    """The estimate puts the robot, and a bump's block puts a goal, a few centimetres where the body does not fit:
    the route starts and ends at the nearest free pixels instead of failing; in open floor it is the straight line."""
    room = Room(cell_size=0.4, shapes=(Rect(1.6, 2.0, 0.8, 1.2),))
    planner, _ = _plan(room, (0.5, 0.5))
    start = (1.2 - RC.radius + 0.03, 2.0)  # 3 cm into the margin beside the box (x 1.2 to 2.0)
    assert not planner.space[planner.pixel(*start)]
    way = planner.route_to(*start, 3.0, 3.5)
    assert way is not None and len(way) >= 2
    assert math.dist(way[0], start) < 0.06 and math.dist(way[-1], (3.0, 3.5)) < 0.03
    back = planner.route_to(3.0, 3.5, *start)
    assert back is not None and math.dist(back[-1], start) < 0.06
    assert planner.route_to(0.5, 0.5, 1.0, 0.5) == [(0.5, 0.5), (1.0, 0.5)]
    # A place taken out of the free space around the goal: reached as near as SNAP_M allows, else no route.
    planner.block(3.0, 3.5, 0.03)
    assert planner.route_to(0.5, 0.5, 3.0, 3.5) is not None
    planner.block(3.0, 3.5, 0.2)
    assert planner.route_to(0.5, 0.5, 3.0, 3.5) is None


def test_a_bump_on_the_bumpers_side_against_the_maps_wall_blocks_nothing():
    """Driving along a wall with the estimate a little off, the bumper's side fires: the map's wall, although the
    body's front is in open floor (so the corridor along the wall is not closed for a minute)."""
    from types import SimpleNamespace

    from discretizer.planner import PlannedCoverage

    room = Room(cell_size=0.4)
    planner, _ = _plan(room, (0.5, 0.5))
    follower = SimpleNamespace(planner=planner, env=SimpleNamespace(hardware_spec=ROBOT_PRESETS["lidar"]))
    follower._known = lambda *a: PlannedCoverage._known(follower, *a)
    follower._known_at = lambda *a: PlannedCoverage._known_at(follower, *a)
    follower._scan_fit = lambda: None  # no scan: judged at the estimate alone
    along_wall = (RC.radius + 0.01, 2.0, math.pi / 2)  # heading north beside the west wall
    assert not follower._known(along_wall[0], along_wall[1] + RC.radius)  # its front: open floor
    assert PlannedCoverage._known_bump(follower, *along_wall)
    assert not PlannedCoverage._known_bump(follower, 2.0, 2.0, math.pi / 2)  # mid-room: something the map lacks


def test_the_robot_turns_on_the_spot_clear_of_the_walls():
    """A corner of the edge pass lies 5 mm from both walls; the bumper, 5 mm proud, would rub them turning there (and
    throw odometry off): the follower turns SPIN_CLEARANCE_M clear, wherever the free space has room."""
    from types import SimpleNamespace

    from discretizer.planner import SPIN_CLEARANCE_M, PlannedCoverage

    room = Room(cell_size=0.4)
    planner, _ = _plan(room, (0.5, 0.5))
    corner = planner.centre(*planner.pixel(RC.radius + 0.005, RC.radius + 0.005))
    x, y = PlannedCoverage._stand_off(SimpleNamespace(planner=planner), *corner)
    assert min(x, y) >= RC.radius + SPIN_CLEARANCE_M - 0.003 and math.dist((x, y), corner) < 0.03
    assert PlannedCoverage._stand_off(SimpleNamespace(planner=planner), 2.0, 2.0) == (2.0, 2.0)  # open floor


def _stops(planner, legs) -> int:
    """Corners of the loop legs the follower stops and turns on the spot at."""
    from discretizer.coverage_plan import STRAIGHT_ON

    n = 0
    for leg in legs:
        if leg.kind == "loop" and len(leg.points) > 2:
            h = np.arctan2(*np.diff(np.asarray(leg.points), axis=0).T[::-1])
            n += int((np.abs(np.remainder(np.diff(h) + np.pi, 2 * np.pi) - np.pi) > STRAIGHT_ON).sum())
    return n


@pytest.mark.slow
def test_the_edge_pass_drives_round_obstacles_corners_in_arcs():
    """In 0.4 m corridors the edge pass's boundary turns round each obstacle's corner in two corners on the raster;
    rounded into arcs it has less than half the stops, keeps to the free space, and the plan still sweeps the whole
    reachable floor."""
    room = load_room(map_path("room30_b"))
    s = room.default_start(RC.radius)
    planner, legs = _plan(room, (s.x, s.y))
    plain = CoveragePlanner(room, RC.radius, RC.brush_radius, (s.x, s.y), Motion.of(ROBOT_PRESETS["lidar"]))
    plain.rounded = lambda points: tuple(points)
    assert _stops(planner, legs) < 0.5 * _stops(plain, plain.plan(s.x, s.y))
    for leg in legs:
        if leg.kind == "loop":
            assert all(planner.space[planner.pixel(x, y)] for x, y in leg.points)
    assert np.array_equal(planner.covered_by(legs) & planner.target, planner.target)


def _scripted_follower(planner, legs, blocked_until: float, leg_s: float = 3.0):
    """A PlannedCoverage on a clock of its own, ``legs`` its plan, with a place blocked until ``blocked_until`` that
    cuts off the first leg (no route leads to it while it stands); each leg driven takes ``leg_s``. Returns the
    follower and the list of (leg, time it began, whether a block stood) it tries."""
    from types import SimpleNamespace

    from discretizer.planner import PlannedCoverage
    from discretizer.primitives import PrimitiveResult

    def idle():
        yield from ()

    clock = SimpleNamespace(time=0.0)
    env = SimpleNamespace(est=SimpleNamespace(pose=lambda: (0.5, 0.5, 0.0)), driver=clock, idle_ticks=idle)
    follower = PlannedCoverage(env, planner, legs=legs, zone=np.zeros_like(planner.free))
    follower._blocked = [(2.0, 0.5, blocked_until)]
    planner.block(2.0, 0.5, 0.1)
    tried = []

    def leg_ticks(leg):
        tried.append((leg, clock.time, bool(follower._blocked)))
        yield from ()
        if leg == legs[0] and follower._blocked:
            return None
        clock.time += leg_s
        return PrimitiveResult(-1, True, False, "moved", 1.0, 0.0, (0, 0), (0, 0))

    follower._leg_ticks = leg_ticks
    return follower, tried


def test_a_sweep_a_block_cuts_off_is_driven_as_soon_as_the_block_expires():
    """A bump's block across a corridor leaves no way to the next sweep (the rest of an edge pass, most of a corridor
    room's floor): the robot drives the sweeps it can reach meanwhile and, once the block has expired, the one cut
    off before the rest of the plan (it went last in the queue once, behind every patch of the last phase: at 3 T_min
    a third of room30_c's floor)."""
    room = Room(cell_size=0.4)
    planner, _ = _plan(room, (0.5, 0.5))
    cut_off, a, b, c = (Leg(((0.5, 0.5), (2.0, 0.5)), "loop"), Leg(((2.0, 1.0), (0.5, 1.0)), "lane"),
                        Leg(((0.5, 1.5), (2.0, 1.5)), "lane"), Leg(((2.0, 2.0), (0.5, 2.0)), "lane"))
    follower, tried = _scripted_follower(planner, [cut_off, a, b, c], blocked_until=4.0)
    for _ in follower.ticks():
        pass
    assert [(leg, t) for leg, t, _ in tried] == [(cut_off, 0.0), (a, 0.0), (b, 3.0), (cut_off, 6.0), (c, 9.0)]
    assert [blocked for _, _, blocked in tried] == [True, True, True, False, False]
    assert follower.legs_done == 4 and follower.legs_failed == 0 and not planner.blocked.any()


def test_a_sweep_still_cut_off_when_nothing_else_is_left_is_driven_with_the_blocks_forgotten():
    """Blocked for longer than the rest of the plan takes: once nothing else is left, what is blocked is forgotten
    and the sweep driven (in a room the map shows, a block that cuts the plan off is the estimate's mistake)."""
    room = Room(cell_size=0.4)
    planner, _ = _plan(room, (0.5, 0.5))
    cut_off, other = Leg(((0.5, 0.5), (2.0, 0.5)), "lane"), Leg(((2.0, 1.0), (0.5, 1.0)), "lane")
    follower, tried = _scripted_follower(planner, [cut_off, other], blocked_until=1e9)
    for _ in follower.ticks():
        pass
    assert [(leg, blocked) for leg, _, blocked in tried] == [(cut_off, True), (other, True), (cut_off, False)]
    assert follower.legs_done == 2 and not planner.blocked.any()


@pytest.mark.slow
def test_a_block_across_the_only_doorway_leaves_no_floor_behind_it_once_it_expires():
    """A wall across a 2.5 m room leaves a 0.5 m doorway to its north half; the plan begins there, and the doorway is
    blocked for the run's first 30 s (a bump's block there, scripted): the robot sweeps the south half's lanes
    meanwhile and, once the block has expired, the north half's before the rest of the plan (lidar + MCL, realistic
    noise; the truth scores it)."""
    from discretizer.env_physics import PhysicsCoverageEnv
    from discretizer.planner import BLOCK_M, PlannedCoverage, plan_for

    room = Room(cell_size=0.25, shapes=(Rect(1.0, 1.5, 2.0, 0.1),), name="doorway")
    env = PhysicsCoverageEnv(room, noise="realistic", sensing="lidar", max_steps=1, live_obstacles=True)
    env.reset(seed=1, options={"start": (8, 1)})
    x, y, _ = env.est.pose()
    planner = plan_for(env.room, env.hardware_spec, (x, y))
    legs = [leg for leg in planner.plan(x, y) if leg.kind != "transit"]  # each leg routes itself to where it begins
    north = [leg for leg in legs if leg.kind == "lane" and leg.points[0][1] > 1.55]
    assert len(north) == 1
    follower = PlannedCoverage(env, planner, legs=north + [leg for leg in legs if leg not in north])
    door = (2.25, 1.5)
    follower._blocked = [(*door, 30.0)]
    planner.block(*door, planner.radius + BLOCK_M)
    assert not planner._component(planner.space)[int(1.55 / planner.res):].any()  # the north half cut off
    driven, drive = [], follower._leg_ticks

    def leg_ticks(leg):
        begun = env.driver.time
        result = yield from drive(leg)
        driven.append((leg, begun, None if result is None else result.success))
        return result

    follower._leg_ticks = leg_ticks
    program = follower.ticks()
    dt = env.hardware_spec.dt
    while env.driver.time < 240.0:
        env.driver.wait(min(next(program), int(round((240.0 - env.driver.time) / dt)) + 1))
    lane = north[0]
    assert driven[0] == (lane, 0.0, None)  # no way to it at first
    again = next(i for i in range(1, len(driven)) if driven[i][0] == lane)
    assert driven[again][2] and 30.0 <= driven[again][1] < 60.0  # driven at the first leg's end after the 30 s
    assert all(leg.points[0][1] < 1.5 for leg, _, _ in driven[1:again])  # the south half's meanwhile
    assert env.coverage_record().summary()["floor"] >= 0.95  # the north half is two fifths of the reachable floor
