"""The scan's fit to the map (how far one scan says the estimate is off), and the planner's use of it: what it bumps or
sees is the map's wall when the fitted pose puts it there, unless something the map lacks is in sight."""

import dataclasses
import math

import numpy as np
import pytest

from discretizer.env_physics import PhysicsCoverageEnv
from discretizer.localisation.scan_fit import COARSE_M, FINE_M, REACH_M, TURN_RAD, endpoints, fit_scan
from tests.support import map_path

TOL = 0.10  # the obstacle belief's MAPPED_TOLERANCE_M
RADIUS = 0.17  # the lidar vacuum's body
WEST_CELL = (5, 0)
"""A start cell against empty_room's west wall: the body's side 3 cm from it."""


@pytest.fixture(scope="module")
def beside_the_wall():
    """empty_room's robot at rest in WEST_CELL (lidar, realistic noise): the env, its true pose and its newest scan."""
    env = PhysicsCoverageEnv(map_path("empty_room"), noise="realistic", sensing="lidar", max_steps=1,
                             live_obstacles=True)
    env.reset(seed=0, options={"start": WEST_CELL})
    scan = env.est.last_scans["lidar"]
    truth = tuple(env.truth.pose())
    return env, truth, scan


def _off(pose, dx, dy, dth):
    return (pose[0] + dx, pose[1] + dy, pose[2] + dth)


def _reference_fit(field, pose, scan, reach, step, turn_step):
    """Every shift on a ``step`` grid within ``reach`` and every turn in ``turn_step`` steps within the fit's: the
    (dx, dy, dth) of least truncated quadratic cost, searched exhaustively."""
    pts = endpoints(pose, scan.angles, scan.ranges)
    best = (math.inf, 0.0, 0.0, 0.0)
    k = int(round(reach / step))
    for t in np.arange(-TURN_RAD - 0.5 * turn_step, TURN_RAD + 0.51 * turn_step, turn_step):
        c, s = math.cos(t), math.sin(t)
        rx, ry = pts[:, 0] - pose[0], pts[:, 1] - pose[1]
        qx, qy = pose[0] + c * rx - s * ry, pose[1] + s * rx + c * ry
        for i in range(-k, k + 1):
            for j in range(-k, k + 1):
                d = field.at(qx + i * step, qy + j * step)
                cost = float((np.minimum(d, TOL) ** 2).sum())
                if cost < best[0]:
                    best = (cost, i * step, j * step, t)
    return best


@pytest.mark.parametrize("err", [(0.0, 0.0, 0.0), (0.06, 0.0, 0.0), (-0.12, 0.09, 0.0), (0.2, -0.15, math.radians(2)),
                                 (0.04, 0.25, math.radians(-2.5))])
def test_the_fit_finds_how_far_the_estimate_is_off(beside_the_wall, err):
    """A real lidar scan (range noise 2 cm) placed through an estimate off by ``err``: the fit's shift takes it back to
    the true pose, within a fine step and half a degree, and then explains the whole scan."""
    env, truth, scan = beside_the_wall
    fit = fit_scan(env.seen.field, _off(truth, *err), scan.angles, scan.ranges, TOL)
    x, y, th = fit.pose(*_off(truth, *err))
    assert math.hypot(x - truth[0], y - truth[1]) <= FINE_M + 0.005, (fit, err)
    assert abs(th - truth[2]) <= math.radians(0.75)
    assert fit.explained >= 0.99
    if math.hypot(err[0], err[1]) > TOL:
        assert fit.explained_before < 0.95


def test_the_coarse_then_fine_search_finds_what_an_exhaustive_one_finds(beside_the_wall):
    env, truth, scan = beside_the_wall
    est = _off(truth, -0.11, 0.07, math.radians(1.5))
    fit = fit_scan(env.seen.field, est, scan.angles, scan.ranges, TOL, reach=0.16)
    cost, dx, dy, dth = _reference_fit(env.seen.field, est, scan, 0.16, FINE_M, math.radians(0.5))
    moved = fit.apply(endpoints(est, scan.angles, scan.ranges))
    got = float((np.minimum(env.seen.field.at(moved[:, 0], moved[:, 1]), TOL) ** 2).sum())
    assert got <= cost * 1.02 + 1e-9
    assert math.hypot(fit.dx - dx, fit.dy - dy) <= FINE_M + 1e-9 and abs(fit.dth - dth) <= math.radians(0.5) + 1e-9


def test_a_fitted_pose_places_the_scan_where_the_fit_moves_it(beside_the_wall):
    env, truth, scan = beside_the_wall
    est = _off(truth, 0.1, -0.05, math.radians(2))
    fit = fit_scan(env.seen.field, est, scan.angles, scan.ranges, TOL)
    assert np.allclose(endpoints(fit.pose(*est), scan.angles, scan.ranges),
                       fit.apply(endpoints(est, scan.angles, scan.ranges)), atol=1e-9)
    assert REACH_M > COARSE_M > FINE_M
    assert fit_scan(env.seen.field, est, scan.angles, np.full(len(scan.ranges), np.inf), TOL) is None  # no echo


def _planner_off(env, est, scan):
    """A PlannedCoverage on ``env`` whose estimate, when ``scan`` was taken, was ``est`` (the filter a few centimetres
    off), ``scan`` its newest."""
    from discretizer.planner import PlannedCoverage

    env.est.last_scans = {"lidar": scan}
    env.est.pose_at = lambda stamp: est
    return PlannedCoverage(env)


def _with_a_person(scan):
    """``scan`` with a person 0.5 m off on the robot's right (the beams within 10 degrees of it end there)."""
    ranges = np.array(scan.ranges, dtype=float)
    ranges[np.abs(np.asarray(scan.angles) - 1.5 * math.pi) < math.radians(10)] = 0.5
    return dataclasses.replace(scan, ranges=ranges)


def test_a_bump_the_fit_puts_at_the_maps_wall_blocks_nothing_unless_something_unmapped_is_in_sight(beside_the_wall):
    """The estimate 6 cm east of the truth: the robot, facing the west wall it is touching, has its front 9 cm from the
    wall by the estimate (something the map lacks, by the estimate alone) and 3 cm by the scan's fit (the map's
    wall). With a person in sight, the fit is not trusted and the bump is judged at the estimate."""
    env, truth, scan = beside_the_wall
    est = _off(truth, 0.06, 0.0, 0.0)
    facing_wall = (est[0], est[1], math.pi)
    follower = _planner_off(env, est, scan)
    assert not follower._known_at(*facing_wall)
    assert follower._known_bump(*facing_wall)
    follower = _planner_off(env, est, _with_a_person(scan))
    assert follower._scan_fit() is None
    assert not follower._known_bump(*facing_wall)
    # The fit trusted, but the obstacle belief holds a point the fit leaves off the map within SEEN_NEAR_M of where
    # the bumper fired (a chair's leg moved: a few echoes, too few to spoil the fit): judged at the estimate.
    from discretizer.planner import SEEN_NEAR_M

    follower = _planner_off(env, est, scan)
    belief = env.seen
    front = (facing_wall[0] - RADIUS, facing_wall[1])
    iy, ix = int((front[1] + 0.08) / belief.res), int((front[0] + 0.08) / belief.res)
    held = ((ix + 0.5) * belief.res, (iy + 0.5) * belief.res)  # the pixel's centre is the point held
    assert math.dist(held, front) < SEEN_NEAR_M and not follower._mapped(np.array([held])).any()
    belief.expiry[:] = -math.inf
    belief.expiry[iy, ix] = math.inf
    belief._points_at = -math.inf
    assert not follower._known_bump(*facing_wall)
    belief.expiry[:] = -math.inf
    belief._points_at = -math.inf
    assert follower._known_bump(*facing_wall)


def test_what_is_seen_off_the_map_through_a_wrong_estimate_is_the_maps_wall(beside_the_wall):
    """The map's walls, placed through an estimate 12 cm off, lie off the map (the obstacle belief holds them and the
    follower would stop for them): the fit puts them back on it. A point in open floor stays something the map lacks;
    with a person in sight nothing is taken for the map."""
    from discretizer.planner import FollowPath

    env, truth, scan = beside_the_wall
    est = _off(truth, 0.12, -0.05, 0.0)
    pts = endpoints(est, scan.angles, scan.ranges)
    off_map = pts[env.seen.field.at(pts[:, 0], pts[:, 1]) > TOL]
    assert len(off_map) > 20
    follower = _planner_off(env, est, scan)
    assert follower._mapped(off_map).mean() >= 0.95
    assert not follower._mapped(np.array([[2.0, 2.0], [2.05, 2.0]])).any()
    follower = _planner_off(env, est, _with_a_person(scan))
    assert not follower._mapped(off_map).any()
    # The follower leaves out what ``mapped`` says is the map's: a wall seen 12 cm off stops nothing.
    from robotsim.loop import Observation

    ahead = np.array([[est[0] - 0.25, est[1]], [est[0] - 0.25, est[1] + 0.04]])  # in the way of a robot facing west
    sense = Observation(0.0, (False, False), None, None, (), (est[0], est[1], math.pi), True, ahead)
    args = ([(est[0], est[1]), (est[0] - 1.0, est[1])], env.room, env.hardware_spec, sense)
    assert FollowPath(*args)._in_way(sense, math.pi, 1.0, 0.3) is not None
    mapped = FollowPath(*args, mapped=lambda p: np.ones(len(p), dtype=bool))
    assert mapped._in_way(sense, math.pi, 1.0, 0.3) is None
