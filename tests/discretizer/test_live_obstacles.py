"""Acting on what the robot sees: obstacles the map lacks are believed obstructed and the way back goes round them."""

import math

import numpy as np
import pytest
import yaml

from basekit.cells import OBSTRUCTED
from discretizer.belief import HOLD_S
from discretizer.env_physics import PhysicsCoverageEnv, run_alone, sim_robot
from discretizer.primitives import PrimitiveResult
from discretizer.app.transfer import primitive_stats
from robotsim import load_room
from tests.support import map_path

FURNISHED = map_path("furnished")
# In the 0.45 m passage between the sideboard and the sofa's back, whose cells the grid never enters.
IN_PASSAGE = (0.725, 2.31, math.pi / 2)
# A chair pushed into the passage north of it, on the map's way back (which runs north to cell (1, 1)):
# legs 0.30 m apart, too close for the robot to pass between or beside.
CHAIR_LEGS = [(0.55, 2.80), (0.85, 2.80), (0.55, 3.10), (0.85, 3.10)]
# A chair moved into the open, west of the start cell (8, 5): its legs come within the robot's radius of the
# centres of cells (8, 2) and (8, 3) (15.8 cm), which the map has free.
OPEN_CHAIR_LEGS = [(1.05, 0.45), (1.35, 0.45), (1.05, 0.75), (1.35, 0.75)]
LEG_R = 0.02


def _with_chair(tmp_path, legs, live):
    """A lidar robot that has the furnished map, in a room that also holds a chair on ``legs``."""
    spec = yaml.safe_load(open(FURNISHED))
    spec["obstacles"] += [{"type": "circle", "x": x, "y": y, "r": LEG_R} for x, y in legs]
    path = tmp_path / "furnished_chair.yaml"
    path.write_text(yaml.safe_dump(spec))
    chair_room = load_room(path)
    return PhysicsCoverageEnv(FURNISHED, sensing="lidar", max_steps=5, live_obstacles=live,
                              robot_factory=lambda room, *a: sim_robot(chair_room, *a))


def _pushed_into_the_passage(tmp_path, live):
    """Set down in the passage by the chair and told where it is (as a robot a person pushed there would still
    know); it stands and takes a look."""
    env = _with_chair(tmp_path, CHAIR_LEGS, live)
    env.reset(seed=0)
    env.truth.teleport(*IN_PASSAGE)
    env.est.loc.reset(IN_PASSAGE, (0.005, 0.005, math.radians(0.5)))
    run_alone(env._tick(resting=False), env.driver)  # it was carried: the next rest is a new one
    run_alone(env._look(), env.driver)
    return env


def _near_a_leg(points, legs, tol):
    legs = np.asarray(legs)
    d = np.hypot(points[:, None, 0] - legs[None, :, 0], points[:, None, 1] - legs[None, :, 1])
    return d.min(axis=1) <= LEG_R + tol


def test_a_chair_seen_on_open_floor_is_believed_obstructed_where_the_map_is_free(tmp_path):
    cell = (8, 3)  # in the robot's view (two cells west), where the beams' own rule (12 cm) leaves it free
    for live in (False, True):
        env = _with_chair(tmp_path, OPEN_CHAIR_LEGS, live)
        env.reset(seed=0)
        assert not env.obstacles[cell]
        assert (env.percept.cells[cell] == OBSTRUCTED) == live
    points = env.seen.points(env.driver.time)
    assert len(points) and _near_a_leg(points, OPEN_CHAIR_LEGS, 0.04).all()  # the pixels hold the legs, no more
    assert {tuple(c) for c in np.argwhere(env.seen.cells(env.driver.time))} == {(8, 2), (8, 3)}
    # Seen obstacles fade: a few seconds on, what no beam has seen again is no longer believed.
    assert not env.seen.cells(env.driver.time + HOLD_S + 0.1).any()


def test_the_belief_marks_a_seen_unmapped_chair_and_the_way_back_goes_round_it_without_a_bump(tmp_path):
    env = _pushed_into_the_passage(tmp_path, live=True)
    points = env.seen.points(env.driver.time)
    assert len(points) and _near_a_leg(points, CHAIR_LEGS, 0.04).all()
    assert env.seen.cells(env.driver.time)[env.room.cell_of(0.70, 3.0)]
    bumps = env.truth.bump_count
    assert run_alone(env.return_ticks(), env.driver)
    p = env.truth.pose()
    assert env.truth.bump_count == bumps and env.returns_failed == 0
    assert env.movable[env.room.cell_of(p[0], p[1])]
    assert p[1] < 1.5  # out of the passage's south end: round the chair, not through it
    # Every true position on the way kept the body off the legs.
    trail = np.array(env.truth.trail[-2000:])
    legs = np.array(CHAIR_LEGS)
    gaps = np.hypot(trail[:, None, 0] - legs[None, :, 0], trail[:, None, 1] - legs[None, :, 1])
    assert gaps.min() > env.radius + LEG_R


def test_without_the_obstacle_belief_the_way_back_finds_the_chair_by_bumping_it(tmp_path):
    env = _pushed_into_the_passage(tmp_path, live=False)
    bumps = env.truth.bump_count
    run_alone(env.return_ticks(), env.driver)
    assert env.truth.bump_count > bumps


def _step(action, success, reason, start, end, held=(), offset=0.01):
    result = PrimitiveResult(action, success, not success, reason, 1.0, offset, start, end)
    before = {"true_position": start, "position": start}
    after = {"true_position": end, "position": end, "cell_offset_m": offset, "localisation_error_m": 0.01,
             "belief_accuracy": 1.0, "held_cells": [list(h) for h in held]}
    return result, before, after


def test_a_move_refused_into_a_cell_a_mover_held_agrees_only_with_the_dynamic_grid():
    free = np.zeros((10, 10), dtype=bool)
    steps = [_step(1, True, "moved", (5, 5), (5, 6)),  # agrees with both
             _step(1, False, "bumped", (5, 6), (5, 6), held=[(5, 7)]),  # a person stood there: the dynamic grid's
             _step(1, False, "bumped", (5, 6), (5, 6)),  # nothing held it: a failure on both
             _step(1, True, "moved", (5, 6), (5, 7), held=[(5, 7)]),  # made once the person had gone
             _step(1, False, "bumped", (5, 7), (5, 7), held=[(5, 8)], offset=0.08)]  # stayed, but off its centre
    s = primitive_stats(steps, free)
    assert s["moves_into_held_cells"] == 3
    assert s["primitive_success_rate"] == pytest.approx(2 / 5)
    assert s["primitive_success_dynamic"] == pytest.approx(3 / 5)


def test_the_living_room_truth_names_the_cells_its_movers_hold():
    env = PhysicsCoverageEnv(map_path("furnished_living"), sensing="oracle", max_steps=2)
    _, info = env.reset(seed=0)
    things = env.truth.moving_obstacles()
    assert len(things) == 2  # the person and the cat
    for x, y, r in things:
        assert env.room.cell_of(x, y) in {tuple(c) for c in info["held_cells"]}
        assert r in (0.15, 0.12)


def _see_reference(expiry, res, x, y, th, angles, ranges, field, tolerance, until):
    """Plain Python: what ObstacleBelief's kernel does to ``expiry`` for one scan; how many endpoints it marked."""
    n, marked = expiry.shape[0], 0
    for a, r in zip(angles, ranges):
        if not math.isfinite(r):
            continue
        bx, by = math.cos(th + a), math.sin(th + a)
        t = 0.0
        while t < r - 1.5 * res:
            ix, iy = int(math.floor((x + t * bx) / res)), int(math.floor((y + t * by) / res))
            if 0 <= ix < n and 0 <= iy < n:
                expiry[iy, ix] = -math.inf
            t += res
        ex, ey = x + r * bx, y + r * by
        ix, iy = int(math.floor(ex / res)), int(math.floor(ey / res))
        if not (0 <= ix < n and 0 <= iy < n):
            continue
        if float(field.at(np.array([ex]), np.array([ey]))[0]) > tolerance:
            expiry[iy, ix] = until
            marked += 1
    return marked


def test_the_seen_kernel_matches_its_plain_reference():
    from discretizer.belief import ObstacleBelief

    env = PhysicsCoverageEnv(FURNISHED, sensing="lidar", max_steps=1)
    field = env._likelihood_field()
    rng = np.random.default_rng(5)
    belief = ObstacleBelief(env.room, field, env.radius)
    ref = belief.expiry.copy()
    for k in range(20):
        x, y, th = rng.uniform(0.3, 3.7), rng.uniform(0.3, 3.7), rng.uniform(-math.pi, math.pi)
        angles = np.sort(rng.uniform(-math.pi, math.pi, 60))
        ranges = rng.uniform(0.05, 3.0, 60)
        ranges[rng.random(60) < 0.1] = np.inf
        scan = type("Scan", (), {"angles": angles, "ranges": ranges})()
        before = belief.marked
        belief.see((x, y, th), [scan], float(k))
        got = belief.marked - before
        want = _see_reference(ref, belief.res, x, y, th, angles, ranges, field, belief.tolerance, k + belief.hold_s)
        assert got == want
        assert belief.unexplained == pytest.approx(want / np.isfinite(ranges).sum())
        assert np.array_equal(belief.expiry, ref)
    assert belief.marked > 0 and np.isfinite(belief.expiry).any()


def test_a_scan_placed_through_a_wrong_estimate_is_mostly_off_the_map():
    """Through the pose it was taken from, a scan of the furnished room lies on the map; through an estimate half a
    metre and 17 degrees off, most of it does not: the planner then takes what it sees for the map put elsewhere."""
    from discretizer.belief import ObstacleBelief
    from discretizer.planner import LOST_UNEXPLAINED
    from tests.discretizer.test_localisation import synthetic_scan

    room = load_room(FURNISHED)
    belief = ObstacleBelief(room, PhysicsCoverageEnv(FURNISHED, max_steps=1)._likelihood_field(), 0.17)
    pose = (2.0, 0.6, math.pi / 2)
    scan = synthetic_scan(room, pose, (0.0, 0.0, 0.0))
    belief.see(pose, [scan], 0.0)
    assert belief.unexplained < 0.05
    belief.see((2.4, 0.9, pose[2] + 0.3), [scan], 1.0)
    assert belief.unexplained > LOST_UNEXPLAINED
