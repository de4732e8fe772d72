"""Back to the grid: a robot whose estimate has left the cells a grid agent can stand in drives back to them."""

import numpy as np
import pytest

from discretizer.env_physics import PhysicsCoverageEnv, movable_cells, run_alone
from discretizer.primitives import ReturnToGrid
from discretizer.return_path import ReturnPlanner
from tests.support import map_path

FURNISHED = map_path("furnished")


def _movable_reference(obstacles):
    n = len(obstacles)
    out = [[False] * n for _ in range(n)]
    for r in range(n):
        for c in range(n):
            if obstacles[r][c]:
                continue
            neighbours = [(r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)]
            out[r][c] = any(0 <= i < n and 0 <= j < n and not obstacles[i][j] for i, j in neighbours)
    return out


@pytest.mark.parametrize("seed", range(5))
def test_movable_cells_are_the_free_cells_with_a_free_neighbour(seed):
    obstacles = np.random.default_rng(seed).random((10, 10)) < 0.55
    assert movable_cells(obstacles).tolist() == _movable_reference(obstacles.tolist())


def test_a_pushed_robot_comes_back_to_the_grid_and_an_ordinary_step_does_not_move_it_twice():
    env = PhysicsCoverageEnv(FURNISHED, sensing="oracle", max_steps=5)
    env.reset(seed=0)
    assert not env.movable[env.room.cell_of(0.73, 2.31)]  # inside the bookshelf's row of cells
    env.truth.teleport(0.73, 2.31, 0.0)
    _, _, _, _, info = env.step(0)
    assert info["returns"] == 1 and info["returns_failed"] == 0
    assert env.movable[info["true_position"]] and info["cell_offset_m"] < 0.05
    _, _, _, _, info = env.step(1)
    assert info["returns"] == 1  # back on the grid: no second return


def test_the_way_back_keeps_clear_of_the_map_and_ends_at_a_movable_cell_centre():
    env = PhysicsCoverageEnv(FURNISHED, sensing="oracle", max_steps=5)
    env.reset(seed=0)
    planner = ReturnPlanner(env.room, env._likelihood_field(), np.argwhere(env.movable), clearance=env.radius)
    goal, points = planner.path(0.73, 2.31)
    assert env.movable[goal] and points[-1] == pytest.approx(env.room.cell_center(*goal))
    assert np.hypot(points[0][0] - 0.73, points[0][1] - 2.31) <= 0.3
    field = env._likelihood_field()
    # Every leg, sampled every centimetre, keeps the robot's disc off the map's obstacles.
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        t = np.linspace(0.0, 1.0, max(2, int(np.hypot(x1 - x0, y1 - y0) / 0.01)))
        assert field.at(x0 + t * (x1 - x0), y0 + t * (y1 - y0)).min() >= env.radius - 0.03
    legs = np.hypot(*np.diff(np.array(points), axis=0).T)
    assert legs.max() <= 0.25
    # A robot already on a goal cell's centre is there; a place walled off from every goal has no way.
    gx, gy = env.room.cell_center(*goal)
    assert planner.path(gx, gy)[1][-1] == pytest.approx((gx, gy))
    sealed = ReturnPlanner(env.room, field, [], clearance=env.radius)
    assert sealed.path(0.73, 2.31) is None


def test_return_to_grid_follows_its_waypoints_to_the_goal_centre():
    env = PhysicsCoverageEnv(FURNISHED, sensing="oracle", max_steps=5)
    env.reset(seed=0)
    x, y, th = env.truth.pose()
    goal = env.room.cell_of(x, y)
    env.truth.teleport(x + 0.1, y - 0.05, th)  # off the start cell's centre, in the open
    env.est.observe(resting=True)
    motion = ReturnToGrid(goal, [(x + 0.1, y), (x, y)], env.room, env.hardware_spec, env.est.sense(),
                          env.primitive_config)
    result = run_alone(env._motion_ticks(motion), env.driver)
    assert result.success and result.reason == "moved" and result.end_cell == goal and result.action == -1
    p = env.truth.pose()
    assert np.hypot(p[0] - x, p[1] - y) < 0.03
