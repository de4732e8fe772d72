"""basekit.cells is the one owner of cells and moves: the grid, the room and the robot agree with it."""

import math

import numpy as np
import pytest

from basekit.cells import CLEAN, DIRECTIONS, DIRTY, DIRTY_THRESHOLD, GRID_SIZE, OBSTRUCTED, ternary_cells
from discretizer.raster import grid_version
from neuromod.grid import ADJACENT_DIGIT, MOVES, VIEW_DIRECTION, VIEW_OFFSETS
from robotsim.motion import drive_straight
from robotsim.room import Pose, Room, load_room
from robotsim.sim import Simulation
from tests.support import map_path


def test_each_direction_steps_the_room_frame_the_way_its_unit_vector_and_heading_say():
    room = Room(cell_size=0.4)
    r, c = 5, 5
    x, y = room.cell_center(r, c)
    for d in DIRECTIONS:
        nx, ny = room.cell_center(r + d.drow, c + d.dcol)
        assert (nx - x, ny - y) == pytest.approx((0.4 * d.unit_xy[0], 0.4 * d.unit_xy[1]))
        assert (math.cos(d.heading), math.sin(d.heading)) == pytest.approx(d.unit_xy, abs=1e-15)
    assert [d.name for d in DIRECTIONS] == ["N", "E", "S", "W"] and [d.index for d in DIRECTIONS] == [0, 1, 2, 3]


def test_the_state_encoding_is_derived_in_the_papers_digit_order():
    # N1, N2, E1, E2, S1, S2, W1, W2 (docs/REPRODUCTION.md)
    assert VIEW_OFFSETS.tolist() == [[-1, 0], [-2, 0], [0, 1], [0, 2], [1, 0], [2, 0], [0, -1], [0, -2]]
    assert MOVES.tolist() == [[d.drow, d.dcol] for d in DIRECTIONS]
    assert VIEW_DIRECTION.tolist() == [0, 0, 1, 1, 2, 2, 3, 3] and ADJACENT_DIGIT.tolist() == [0, 2, 4, 6]


def test_dirty_means_strictly_more_than_the_threshold_and_obstacles_win():
    dirt = np.full((GRID_SIZE, GRID_SIZE), DIRTY_THRESHOLD)
    dirt[0, 1] = np.nextafter(DIRTY_THRESHOLD, 1.0)
    obstacles = np.zeros_like(dirt, dtype=bool)
    obstacles[0, 2] = True
    dirt[0, 2] = 1.0
    cells = ternary_cells(obstacles, dirt)
    assert cells[0, 0] == CLEAN and cells[0, 1] == DIRTY and cells[0, 2] == OBSTRUCTED


def test_the_simulators_cell_states_are_what_the_agent_believes_of_the_true_dirt():
    room = load_room(map_path("room30_a"))
    sim = Simulation(room, seed=0, start=Pose(*room.cell_center(9, 0), 0.0))
    drive_straight(sim, 1.2)
    truth = sim.cell_states()
    agent = ternary_cells(grid_version(room, sim.config.robot.radius).obstacles, sim.cell_dirt())
    # One meaning of obstructed and of dirty: the truth's codes are the grid version's, cell for cell.
    assert np.array_equal(truth, agent)
    assert (truth == OBSTRUCTED).any()
    assert (truth == CLEAN).sum() >= 2  # the drive cleaned cells, so the comparison is not vacuous
