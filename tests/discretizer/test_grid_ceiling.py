"""The grid agents' ceiling: the most of a room an agent moving N/E/S/W between cell centres can cover."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from discretizer.raster import grid_ceiling
from robotsim import load_room
from robotsim.sim import Simulation
from tests.support import map_path


def _ceiling(room):
    world = Simulation(room, seed=0).world
    rc = world.config.robot
    res = room.cell_size / world.config.dirt.pixels_per_cell
    return world, res, grid_ceiling(room, world.reachable, res, world.starts[0], rc.radius, rc.brush_radius)


def test_the_empty_room_by_hand():
    # 4 m square, 0.4 m cells, brush 0.15 m, body 0.17 m: the moves sweep 0.3 m strips along the lines through
    # the centres, both ways. Left unswept: 81 squares 0.1 m a side between the strips, a 3 cm strip along each
    # wall between the outer lines (the body keeps the brush 2 cm off it, the outer line sweeps to 5 cm), and in
    # each corner what the body reaches beyond the corner centre's brush disc.
    r, b = 0.17, 0.15
    reach_corner = 0.18**2 - (0.15**2 - math.pi * 0.15**2 / 4)
    unswept = 81 * 0.1**2 + 4 * 3.6 * 0.03 + 4 * (reach_corner - math.pi * b**2 / 4)
    reachable = 3.96**2 - 4 * (b**2 - math.pi * b**2 / 4)
    assert r - b == pytest.approx(0.02)
    _, _, c = _ceiling(load_room(map_path("empty_room")))
    assert c["cells"] == 1.0 and c["component_cells"] == 100
    assert c["floor"] == pytest.approx(1 - unswept / reachable, abs=0.002)  # the raster's 2 cm pixels


def test_the_floor_swept_equals_a_brute_force_sweep_of_sampled_moves():
    room = load_room(map_path("room30_a"))
    world, res, c = _ceiling(room)
    rc = world.config.robot
    blocked = room.obstructed_cells(rc.radius)
    points = []
    for r in range(10):
        for col in range(10):
            if blocked[r, col]:
                continue
            x0, y0 = room.cell_center(r, col)
            points.append((x0, y0))
            for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
                rr, cc = r + dr, col + dc
                if 0 <= rr < 10 and 0 <= cc < 10 and not blocked[rr, cc]:
                    x1, y1 = room.cell_center(rr, cc)
                    for f in np.linspace(0.0, 1.0, 161):  # 2.5 mm apart
                        points.append((x0 + f * (x1 - x0), y0 + f * (y1 - y0)))
    iy, ix = np.nonzero(world.reachable)
    tree = cKDTree(np.array(points))
    inside = 0
    for oy in (0.25, 0.75):  # four points a pixel, as the ceiling samples it
        for ox in (0.25, 0.75):
            d, _ = tree.query(np.column_stack([(ix + ox) * res, (iy + oy) * res]))
            inside += int((d <= rc.brush_radius).sum())
    assert c["floor"] == pytest.approx(inside / (4 * len(ix)), abs=1e-3)
    assert c["cells"] == 1.0  # room30_a's free cells are one 4-connected piece


def test_an_agent_can_only_reach_the_start_cells_part_of_the_grid(tmp_path):
    # Column 5 a wall of obstacle cells: the start's half is all a grid agent (or any robot) reaches.
    grid = ["....." + "#" + "...." for _ in range(10)]
    path = tmp_path / "split.yaml"
    path.write_text("name: split\nwrap: false\ncell_size: 0.4\ngrid:\n" + "".join(f'  - "{row}"\n' for row in grid))
    _, _, c = _ceiling(load_room(path))
    assert (c["component_cells"], c["free_cells"]) == (50, 90)
    assert c["cells"] == pytest.approx(50 / 90)
    assert 0.85 < c["floor"] < 0.95  # the floor behind the wall is not reachable, so it counts against no one


def test_furniture_off_the_grid_walls_the_agent_into_a_fifth_of_the_furnished_room():
    _, _, c = _ceiling(load_room(map_path("furnished")))
    assert c["component_cells"] < c["free_cells"] / 2
    assert c["floor"] < 0.3


def test_one_move_sweeps_a_capsule():
    from discretizer.raster import moves_sweep
    from robotsim.config import SimConfig
    from robotsim.metrics import reachable_floor

    room, cfg = load_room(map_path("empty_room")), SimConfig()
    res = room.cell_size / cfg.dirt.pixels_per_cell
    reach = reachable_floor(~room.occupancy(res), res, room.default_start(0.17), 0.17, 0.15)
    capsule = 0.4 * 0.3 + math.pi * 0.15**2  # a 0.4 m move with a 0.15 m brush, far from the walls
    reachable = 3.96**2 - 4 * (0.15**2 - math.pi * 0.15**2 / 4)
    got = moves_sweep(reach, res, [((1.8, 2.2), (2.2, 2.2))], 0.15)
    assert got == pytest.approx(capsule / reachable, rel=0.01)
    assert moves_sweep(reach, res, [((1.8, 2.2), (2.2, 2.2))] * 3, 0.15) == got  # driving it again sweeps no more
