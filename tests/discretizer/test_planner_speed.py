"""How fast the planner's path follower drives at its two paces (``discretizer.planner.Pace``), on an ideal robot
(the wheels do what they are told within the motors' slew and speed limits, and the pose it is told is the true one),
so only the follower's own choices count.

The physics runs (tests/discretizer/test_planner_following.py) check it on the lidar vacuum under realistic noise.
"""

import dataclasses
import math

import numpy as np
import pytest

from basekit.errors import InputError
from discretizer.planner import (CAUTIOUS, FOLLOW_SPEED_FRACTION, MOTORS, PIVOT_BACK_M, STRAIGHT_ON, FollowPath, pace_of,
                                 pivoted)
from robotsim.hardware import ROBOT_PRESETS
from robotsim.loop import Observation
from robotsim.room import Room

SPEC = ROBOT_PRESETS["lidar"]
PERIOD = 1 / 60


def _drive(points, heading: float, pace=MOTORS, max_s: float = 60.0, clear=None):
    """Follow ``points`` from the first, facing ``heading``, at ``pace`` on an ideal differential drive (``clear``:
    FollowPath's, whether nothing the map lacks is near); the wheel commands, the poses (one per control period) and
    the result."""
    x, y = points[0]
    th = heading
    wl = wr = 0.0
    slew = SPEC.max_wheel_accel * PERIOD
    t = 0.0

    def obs():
        return Observation(t, (False, False), None, None, (), (x, y, th), True, None)

    motion = FollowPath(points, Room(cell_size=0.4), SPEC, obs(), pace=pace, clear=clear)
    commands, poses = [], [(x, y, th)]
    while t < max_s:
        left, right = motion.act(obs())
        if motion.done:
            break
        commands.append((left, right))
        cl, cr = (max(-SPEC.max_wheel_speed, min(SPEC.max_wheel_speed, c)) for c in (left, right))
        wl += max(-slew, min(slew, cl - wl))
        wr += max(-slew, min(slew, cr - wr))
        v, w = 0.5 * (wl + wr), (wr - wl) / SPEC.wheel_base
        x, y, th = x + v * math.cos(th + 0.5 * w * PERIOD) * PERIOD, y + v * math.sin(th + 0.5 * w * PERIOD) * PERIOD, \
            th + w * PERIOD
        t += PERIOD
        poses.append((x, y, th))
    return np.array(commands), np.array(poses), motion.result


def test_on_a_straight_the_follower_at_the_motors_pace_drives_the_wheels_at_their_top_speed():
    """A 2 m straight at the MOTORS pace: the wheels are commanded within 5 % of the motors' top speed (not a tenth
    below it, as at the CAUTIOUS pace and in the grid's primitives), never beyond it, and the run takes the path at
    that speed plus the ramps at its ends."""
    commands, poses, result = _drive([(0.5, 1.0), (2.5, 1.0)], 0.0)
    assert result.success
    top = SPEC.max_wheel_speed
    assert commands.max() <= top + 1e-9
    v = commands.mean(axis=1)
    assert v.max() >= 0.95 * top, v.max()
    assert (v >= 0.95 * top).sum() * PERIOD > 1.5 / top  # most of the 2 m at that speed
    assert len(commands) * PERIOD < 2.0 / top + 1.5


def test_the_cautious_pace_keeps_a_tenth_of_the_wheels_speed_in_reserve():
    commands, _, result = _drive([(0.5, 1.0), (2.5, 1.0)], 0.0, CAUTIOUS)
    assert result.success
    assert abs(commands.max() - 0.9 * SPEC.max_wheel_speed) < 1e-9


def test_the_cautious_pace_drives_the_wheels_at_their_top_speed_only_while_nothing_the_map_lacks_is_near():
    """CAUTIOUS keeps its tenth in reserve while something the map lacks is near (``clear()`` False), and commands the
    wheels as fast as the follower drives a straight, FOLLOW_SPEED_FRACTION of their top speed (its clear wheel limit
    is the motors' top speed), while nothing is; a follower told nothing (no ``clear``)
    keeps the reserve; it turns on the spot the same either way (turning faster loses the localiser)."""
    assert CAUTIOUS.clear_wheel_limit == 1.0 and MOTORS.clear_wheel_limit is None
    top = SPEC.max_wheel_speed
    path = [(0.5, 1.0), (2.5, 1.0)]
    for clear, most in ((lambda: True, FOLLOW_SPEED_FRACTION * top), (lambda: False, 0.9 * top), (None, 0.9 * top)):
        commands, _, result = _drive(path, 0.0, CAUTIOUS, clear=clear)
        assert result.success
        assert abs(commands.max() - most) < 1e-9, (commands.max(), most)
    # Clear only half way along: the wheels reach the top speed only on that half.
    ticks = iter(range(10 ** 6))
    commands, poses, result = _drive(path, 0.0, CAUTIOUS, clear=lambda: next(ticks) > 250)
    assert result.success
    fast = commands.max(axis=1) > 0.9 * top + 1e-9
    assert fast.any() and not fast[:250].any()
    spins = {}
    for clear in (lambda: True, lambda: False):
        commands, _, result = _drive([(1.0, 1.0), (1.0, 2.0)], 0.0, CAUTIOUS, clear=clear)
        spin = (np.abs(commands.sum(axis=1)) < 1e-9) & (np.abs(commands[:, 1] - commands[:, 0]) > 1e-9)
        assert result.success and np.abs(commands[spin]).max() <= 0.9 * top + 1e-9
        spins[clear()] = commands[spin].tolist()
    assert spins[True] == spins[False]


def test_the_room_is_clear_once_every_scan_has_lain_on_the_map_and_nothing_was_seen_off_it_for_clear_s():
    """PlannedCoverage's ``_sense`` notes each control period something the map lacks is in sight (the scan more than
    CLEAR_UNEXPLAINED off the map, or a point in the obstacle belief, or no belief at all); ``_clear`` is whether
    CLEAR_S have passed since (counted from the start: the robot has to have looked first)."""
    from types import SimpleNamespace

    from discretizer.planner import CLEAR_S, CLEAR_UNEXPLAINED, PlannedCoverage

    belief = SimpleNamespace(unexplained=0.0, pts=np.empty((0, 2)))
    belief.points = lambda now: belief.pts
    driver = SimpleNamespace(time=0.0)
    env = SimpleNamespace(seen=belief, driver=driver, sense=lambda: SimpleNamespace(seen=None))
    robot = SimpleNamespace(env=env, _unclear_at=0.0)

    def at(t, unexplained=0.0, points=(), seen=True):
        driver.time, belief.unexplained = t, unexplained
        belief.pts = np.asarray(points, dtype=float).reshape(-1, 2)
        env.seen = belief if seen else None
        PlannedCoverage._sense(robot)
        return PlannedCoverage._clear(robot)

    assert not at(CLEAR_S - 0.1)
    assert at(CLEAR_S)
    assert not at(CLEAR_S + 1.0, unexplained=CLEAR_UNEXPLAINED + 0.01)  # a scan partly off the map
    assert not at(2 * CLEAR_S + 0.9)
    assert at(2 * CLEAR_S + 1.0, unexplained=CLEAR_UNEXPLAINED)
    assert not at(2 * CLEAR_S + 2.0, points=[(3.0, 1.0)])  # a point seen off the map, anywhere
    assert not at(3 * CLEAR_S + 1.0)
    assert at(3 * CLEAR_S + 2.0)
    assert not at(3 * CLEAR_S + 3.0, seen=False)  # a robot that keeps no belief cannot tell


def test_a_turn_on_the_spot_at_the_motors_pace_is_quicker_and_stops_on_its_heading():
    """A quarter turn then 1 m on: at the MOTORS pace the turn (wheels opposite) is at least 5 % quicker than at the
    CAUTIOUS pace, and neither overshoots its heading by more than 4 degrees."""
    times = {}
    for pace in (MOTORS, CAUTIOUS):
        commands, poses, result = _drive([(1.0, 1.0), (1.0, 2.0)], 0.0, pace)
        assert result.success
        spin = (np.abs(commands.sum(axis=1)) < 1e-9) & (np.abs(commands[:, 1] - commands[:, 0]) > 1e-9)
        times[pace] = spin.sum() * PERIOD
        assert poses[:, 2].max() < math.pi / 2 + math.radians(4)
    assert times[MOTORS] < 0.95 * times[CAUTIOUS], times


def test_a_pace_is_chosen_by_name_and_an_unknown_one_is_refused():
    assert pace_of("motors") is MOTORS and pace_of("cautious") is CAUTIOUS and pace_of(MOTORS) is MOTORS
    with pytest.raises(InputError, match="pace"):
        pace_of("reckless")


def _dead_end(gap: float):
    """East 1.5 m, ``gap`` north, back west: a corridor's dead end as the edge pass drives it."""
    return [(0.5, 1.0), (2.0, 1.0), (2.0, 1.0 + gap), (0.5, 1.0 + gap)]


def test_a_dead_end_is_turned_about_in_one_half_circle_between_its_runs():
    """Out along one side of a corridor, 5 cm across its end and back along the other side: the two corners become
    one half circle (no stop left but the end), between the two runs and PIVOT_BACK_M short of the end, joined to
    them where they run straight."""
    path = np.array(_dead_end(0.05))
    pts = pivoted(path, MOTORS.pivot_max_m)
    assert len(pts) > len(path)
    assert pts[:, 0].max() <= 2.0 - PIVOT_BACK_M + 1e-9
    assert (pts[:, 1] >= 1.0 - 1e-9).all() and (pts[:, 1] <= 1.05 + 1e-9).all()
    d = np.diff(pts, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    turns = np.abs(np.remainder(np.diff(h) + math.pi, 2 * math.pi) - math.pi)
    assert turns.max() < STRAIGHT_ON
    assert np.allclose(pts[0], path[0]) and np.allclose(pts[-1], path[-1])
    # A turn-about wider than PIVOT_MAX_M, a single corner, or two corners turning opposite ways: left as they are.
    for other in (_dead_end(MOTORS.pivot_max_m + 0.01), [(0.5, 1.0), (2.0, 1.0), (2.0, 2.0)],
                  [(0.5, 1.0), (2.0, 1.0), (2.0, 1.05), (3.0, 1.05)]):
        assert np.array_equal(pivoted(np.array(other, dtype=float), MOTORS.pivot_max_m), np.array(other, dtype=float))
    assert np.array_equal(pivoted(path, CAUTIOUS.pivot_max_m), path)  # the cautious pace turns twice on the spot


def test_the_half_circle_sweeps_what_the_two_turns_swept_but_a_sliver_at_the_end_wall():
    """What the brush sweeps along the pivoted path against along the corners (a geometric check on a 1 cm raster):
    everything, and nothing else, but the outer few centimetres of the floor beyond the corridor's end the corners'
    brush reached (the half circle stays 3 cm short of the corners at the runs): under 80 cm^2, all of it beyond the
    corners (the end wall's strip, which the rest of the plan's last phase visits)."""
    res, r = 0.01, SPEC.brush_radius
    xs, ys = np.meshgrid(np.arange(0.0, 2.5, res) + res / 2, np.arange(0.5, 1.6, res) + res / 2)

    def swept(points):
        out = np.zeros(xs.shape, dtype=bool)
        for (x0, y0), (x1, y1) in zip(points, points[1:]):
            dx, dy = x1 - x0, y1 - y0
            t = np.clip(((xs - x0) * dx + (ys - y0) * dy) / max(dx * dx + dy * dy, 1e-12), 0.0, 1.0)
            out |= np.hypot(xs - x0 - t * dx, ys - y0 - t * dy) <= r
        return out

    path = _dead_end(0.05)
    before, after = swept(path), swept([tuple(p) for p in pivoted(np.array(path), MOTORS.pivot_max_m)])
    lost = before & ~after
    assert 0 < lost.sum() * res * res < 80e-4, lost.sum()
    assert (xs[lost] > 2.0).all()
    assert not (after & ~before).any()


def test_a_dead_end_takes_less_time_pivoted_than_turned_twice_on_the_spot():
    """The same dead end driven with the half circle and with two turns on the spot (the MOTORS pace without its
    pivot): the half circle is the quicker, by half a second at least, and ends on the way back out."""
    path = _dead_end(0.05)
    _, poses, result = _drive(path, 0.0)
    assert result.success and abs(poses[-1, 1] - 1.05) < 0.01 and abs(poses[-1, 0] - 0.5) < 0.01
    with_pivot = len(poses)
    _, poses, result = _drive(path, 0.0, dataclasses.replace(MOTORS, pivot_max_m=0.0))
    assert result.success
    assert (len(poses) - with_pivot) * PERIOD > 0.5, (len(poses), with_pivot)
