"""The grid with moving obstacles: movers hold the cell their script says, block moves, and change nothing else."""

import numpy as np

from basekit.cells import OBSTRUCTED
from basekit.paths import ScriptedPath, Wander
from neuromod.env_dynamic import DynamicGridCoverageEnv
from neuromod.env_grid import GridCoverageEnv
from neuromod.grid import decode_state
from neuromod.moving_cells import MovingCells
from tests.support import map_path

E = 1


def test_a_mover_holds_the_cell_of_its_scripted_position():
    # 0.4 m cells; a person walking east along y = 1.0 m (row 7) at 0.2 m/s, one step per second.
    person = ScriptedPath(((0.2, 1.0), (3.8, 1.0)), (0.2,), "back_and_forth")
    movers = MovingCells([person], cell_size=0.4, step_seconds=1.0)
    assert movers.cells(0) == [(7, 0)]
    assert movers.cells(4) == [(7, 2)]  # x = 1.0 m
    assert movers.cells(18) == [(7, 9)]  # x = 3.8 m, the turning point
    assert movers.cells(36) == [(7, 0)]  # back home after one period
    off_grid = MovingCells([ScriptedPath(((-1, -1), (-2, -2)), (1,))], 0.4, 1.0)
    assert off_grid.cells(0) == []


def test_a_mover_blocks_the_move_into_its_cell_and_is_seen_as_obstructed():
    parked = ScriptedPath(((1.0, 2.2), (1.0001, 2.2)), (1e-6,), "loop")  # stands in cell (4, 2)
    env = DynamicGridCoverageEnv(MovingCells([parked], 0.4, 1.0), dirt_density=1.0)
    _, info = env.reset(seed=0, options={"start": (4, 1)})
    assert info["movers"] == [(4, 2)]
    obs, _, _, _, info = env.step(E)
    assert tuple(env.position) == (4, 1)
    assert info["blocked_by_movers"] == 1
    assert decode_state(obs)[2] == OBSTRUCTED  # E1
    assert env.cells[4, 2] != OBSTRUCTED  # the floor under the mover keeps its dirt
    frame = DynamicGridCoverageEnv(MovingCells([parked], 0.4, 1.0), render_mode="rgb_array")
    frame.reset(seed=0)
    assert frame.render().shape == (320, 320, 3)


def test_without_movers_the_dynamic_grid_is_the_static_grid():
    static = GridCoverageEnv(grid_map=map_path("room30_c"))
    dynamic = DynamicGridCoverageEnv(MovingCells([], 0.4, 1.0), grid_map=map_path("room30_c"))
    a, _ = static.reset(seed=5)
    b, _ = dynamic.reset(seed=5)
    assert a == b
    for action in np.random.default_rng(1).integers(4, size=200):
        sa, sb = static.step(int(action)), dynamic.step(int(action))
        assert sa[:4] == sb[:4]


def test_a_pet_wanders_and_the_robot_never_enters_its_cell():
    pet = Wander((0.0, 0.0, 4.0, 4.0), 0.3, seed=2)
    env = DynamicGridCoverageEnv(MovingCells([pet], 0.4, 2.0), max_steps=300)
    env.reset(seed=1)
    rng = np.random.default_rng(3)
    for _ in range(300):
        held = env.movers.cells(env.steps)
        before = tuple(env.position)
        env.step(int(rng.integers(4)))
        after = tuple(env.position)
        assert after == before or after not in held
    assert env.blocked_by_movers > 0
