"""Beyond the paper: the nearest-dirt digit of the physical robot, from its own dirt belief, equals the grid's."""

import math

import numpy as np
import pytest

from basekit.cells import CLEAN, DIRTY, OBSTRUCTED, ternary_cells
from discretizer.env_physics import PhysicsCoverageEnv
from discretizer.sensing import SensingConfig, perceive_scans
from neuromod.env_grid import GridCoverageEnv
from neuromod.maps import load_map
from neuromod.nearest_dirt import N_STATES_NEAREST, digit_of, split_state
from neuromod.nearest_dirt import state_index as nearest_index
from robotsim import load_room
from robotsim.interface import Scan
from tests.support import map_path

ROOM = map_path("room30_a")


def _room(tmp_path):
    path = tmp_path / "room.yaml"
    path.write_text("wrap: false\ncell_size: 0.4\ngrid:\n" + "  - '..........'\n" * 10 + "obstacles: []\n")
    return load_room(str(path))


@pytest.mark.parametrize("sensing", ["oracle", "lidar", "ir"])
def test_physical_nearest_dirt_index_equals_the_grids(sensing):
    grid = load_map(ROOM)
    env = PhysicsCoverageEnv(ROOM, sensing=sensing, state="nearest-dirt")
    assert env.observation_space.n == N_STATES_NEAREST
    for r, c in np.argwhere(~grid.obstacles)[::3]:
        state, info = env.reset(seed=0, options={"start": (int(r), int(c))})
        cells = np.where(grid.obstacles, OBSTRUCTED, DIRTY)
        cells[r, c] = CLEAN
        assert info["position"] == (r, c)
        assert state == nearest_index(cells, int(r), int(c), wrap=False), (sensing, r, c)


@pytest.mark.parametrize("sensing", ["oracle", "lidar"])
def test_physics_and_grid_agree_step_by_step(sensing):
    # The same moves in both worlds: whenever the robot believes the grid's cells, its state is the grid's.
    grid = load_map(ROOM)
    start = tuple(int(v) for v in np.argwhere(~grid.obstacles)[5])
    genv = GridCoverageEnv(grid, state="nearest-dirt", max_steps=25)
    penv = PhysicsCoverageEnv(ROOM, sensing=sensing, state="nearest-dirt", max_steps=25)
    gs, ginfo = genv.reset(seed=0, options={"start": start})
    genv.cells = np.where(grid.obstacles, OBSTRUCTED, DIRTY)  # both rooms all dirty at the start
    genv.cells[start] = CLEAN
    gs = genv._obs()
    ps, pinfo = penv.reset(seed=0, options={"start": start})
    rng = np.random.default_rng(1)
    agreed = 0
    for _ in range(25):
        if np.array_equal(pinfo["cells"], genv.cells) and pinfo["position"] == tuple(genv.position):
            assert ps == gs
            agreed += 1
        a = int(rng.integers(4))
        gs, _, _, _, ginfo = genv.step(a)
        ps, _, _, _, pinfo = penv.step(a)
    assert agreed >= 20  # noise-free: the worlds agree (nearly) throughout
    assert any(split_state(s)[1] for s in (ps, gs))


def test_the_digit_follows_the_belief_and_what_the_beams_saw(tmp_path):
    room = _room(tmp_path)
    obstacles = np.zeros((10, 10), dtype=bool)
    belief = np.zeros((10, 10))
    belief[5, 9] = 1.0  # the robot believes one cell dirty, five moves east; the truth plays no part
    x, y = room.cell_center(5, 4)
    pose = (x, y, math.pi / 2)
    cfg = SensingConfig(mode="lidar")
    miss = Scan("lidar", 0.0, np.array([-math.pi / 2]), np.array([np.inf]), 0.15, 6.0)
    hit = Scan("lidar", 0.0, np.array([-math.pi / 2]), np.array([0.35]), 0.15, 6.0)  # the east neighbour is taken
    free = perceive_scans(room, obstacles, belief, pose, [miss], cfg, state="nearest-dirt")
    assert split_state(free.state) == (free.state % 6561, 2)  # E
    assert free.state == nearest_index(ternary_cells(obstacles, belief, 0.5), 5, 4, False)
    blocked = perceive_scans(room, obstacles, belief, pose, [hit], cfg, state="nearest-dirt")
    assert blocked.view[2] == OBSTRUCTED and split_state(blocked.state)[1] == 1  # round it: N first
    assert perceive_scans(room, obstacles, belief, pose, [hit], cfg).state == blocked.state % 6561
    belief[5, 9] = 0.0
    none = perceive_scans(room, obstacles, belief, pose, [miss], cfg, state="nearest-dirt")
    assert split_state(none.state)[1] == 0 and digit_of(none.cells, 5, 4, False) == 0
