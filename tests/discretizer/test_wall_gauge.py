"""The wall gauge: the map's straight walls, and how far one scan says the estimate is off across them."""

import math

import numpy as np
import pytest

from discretizer.localisation.wall_gauge import beside, map_walls, wall_fix
from robotsim.raycast import RayCaster
from robotsim.room import Room
from robotsim.shapes import Circle, Rect

ANGLES = np.radians(np.arange(360.0))
"""The lidar's beams (body frame, 1 degree apart)."""


def _scan(room, x, y, th, rng, sigma=0.02, dropout=0.05):
    """A lidar scan of ``room`` from the true pose, with the realistic preset's range noise and dropouts."""
    r = RayCaster(room).cast(x, y, th, ANGLES, 6.0)
    r = r + rng.normal(0.0, sigma, r.shape)
    r[(rng.random(r.shape) < dropout) | (r < 0.15)] = np.inf
    return r


def _walls_as_set(walls):
    return {(tuple(np.round(walls.p0[i], 2)), tuple(np.round(walls.n[i], 3)), round(float(walls.length[i]), 2))
            for i in range(len(walls))}


def test_map_walls_are_the_straight_edges_with_floor_on_one_side():
    """Two boxes side by side: their shared edge has no floor on either side (no wall), their faces along one line
    are one wall; a table leg's disc has no straight edge; the room's square is four walls."""
    room = Room(cell_size=0.4, shapes=(Rect(1.2, 2.0, 0.4, 0.4), Rect(1.6, 2.0, 0.4, 0.4), Circle(3.0, 3.0, 0.025)))
    walls = map_walls(room)
    assert len(walls) == 4 + 4
    faces = {(round(float(walls.n[i] @ walls.p0[i]), 2), tuple(np.round(walls.n[i], 3)), round(float(walls.length[i]), 1))
             for i in range(len(walls))}
    # The boxes' north and south faces: 0.8 m each, floor beyond them; west and east ends 0.4 m.
    assert (2.2, (0.0, 1.0), 0.8) in faces and (-1.8, (0.0, -1.0), 0.8) in faces
    assert (-1.0, (-1.0, 0.0), 0.4) in faces and (1.8, (1.0, 0.0), 0.4) in faces
    assert not any(abs(walls.n[i] @ walls.p0[i] - (-1.4)) < 1e-6 or abs(walls.n[i] @ walls.p0[i] - 1.4) < 1e-6
                   for i in range(len(walls)))  # the shared edge at x = 1.4
    # The room's square: floor inside, normals pointing in.
    assert (0.0, (0.0, 1.0), 4.0) in faces and (-4.0, (0.0, -1.0), 4.0) in faces


@pytest.mark.parametrize("seed", range(3))
def test_wall_fix_finds_the_estimate_off_across_a_wall_to_a_few_millimetres(seed):
    """The robot 0.175 m from the south wall of an empty room, the estimate 1-3 cm off in both directions and a
    degree or two in heading, the scan with 2 cm of range noise and 5 % dropouts: the fix moves the estimate to
    within 3 mm of the truth across the wall and leaves it as it was along the wall (one wall says nothing there)."""
    rng = np.random.default_rng(seed)
    room = Room(cell_size=0.4)
    walls = map_walls(room)
    errs = []
    for _ in range(30):
        x, y, th = 1.0 + 2.0 * rng.random(), 0.175, rng.normal(0.0, 0.05)
        ex, ey = x + rng.choice([-1, 1]) * rng.uniform(0.01, 0.03), y + rng.choice([-1, 1]) * rng.uniform(0.01, 0.03)
        eth = th + math.radians(rng.normal(0.0, 1.0))
        fix = wall_fix(walls, (ex, ey, eth), ANGLES, _scan(room, x, y, th, rng))
        assert fix is not None
        assert fix[0] == pytest.approx(0.0, abs=1e-9)  # nothing known along the wall
        errs.append(abs(ey + fix[1] - y))
    assert np.median(errs) < 0.002 and max(errs) < 0.006, (np.median(errs), max(errs))


def test_wall_fix_in_a_corner_fixes_both_directions_and_none_in_the_open():
    rng = np.random.default_rng(7)
    room = Room(cell_size=0.4)
    walls = map_walls(room)
    x, y = 0.2, 0.22  # 0.2 m from the west wall, 0.22 m from the south wall
    fix = wall_fix(walls, (x - 0.02, y + 0.015, 0.3), ANGLES, _scan(room, x, y, 0.3, rng))
    assert fix == pytest.approx((0.02, -0.015), abs=0.004)
    assert wall_fix(walls, (2.0, 2.0, 0.0), ANGLES, _scan(room, 2.0, 2.0, 0.0, rng)) is None  # no wall within reach


def test_wall_fix_leaves_out_what_stands_in_front_of_the_wall():
    """A box the map lacks 5 cm in front of the wall beside the robot: its echoes are not the wall's, and the wall's
    beyond it still give the fix (as they would a person's legs beside the robot)."""
    rng = np.random.default_rng(3)
    room = Room(cell_size=0.4)
    seen = Room(cell_size=0.4, shapes=(Rect(2.0, 0.075, 0.1, 0.05),))  # 5 cm deep, its face 10 cm from the wall
    walls = map_walls(room)
    x, y = 2.1, 0.175
    fix = wall_fix(walls, (x, y - 0.02, 0.0), ANGLES, _scan(seen, x, y, 0.0, rng, sigma=0.0, dropout=0.0))
    assert fix is not None and fix[1] == pytest.approx(0.02, abs=0.002)


def test_beside_finds_the_wall_a_straight_run_goes_along():
    room = Room(cell_size=0.4, shapes=(Rect(2.0, 2.0, 0.8, 0.8),))
    walls = map_walls(room)
    # Eastwards 0.17 m south of the box (its south face at y = 1.6): the face on the run's left.
    dist, side = beside(walls, (1.7, 1.43), (2.3, 1.43), 0.175, 0.012)
    assert dist == pytest.approx(0.17) and side == 1.0
    assert beside(walls, (2.3, 1.43), (1.7, 1.43), 0.175, 0.012)[1] == -1.0  # westwards: on its right
    assert beside(walls, (1.7, 1.40), (2.3, 1.40), 0.175, 0.012) is None  # 0.2 m off: not along it
    assert beside(walls, (1.43, 1.0), (1.43, 1.5), 0.175, 0.012) is None  # across the face's line, not along it
