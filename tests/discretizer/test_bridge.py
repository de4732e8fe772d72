"""The bridge: rasterising rooms, the physical state index, motion primitives and the physics environment."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import neuromod  # noqa: F401  (registers the environments)
from basekit.cells import CLEAN, DIRTY, OBSTRUCTED, ternary_cells
from discretizer.env_physics import PhysicsCoverageEnv
from discretizer.raster import grid_version
from discretizer.sensing import SensingConfig, perceive_scans
from neuromod.grid import state_index
from neuromod.maps import load_map
from robotsim import SimConfig, load_room
from robotsim.interface import Scan
from tests.support import map_path

RADIUS = SimConfig().robot.radius
EMPTY = map_path("empty_room")


def _room(tmp_path, obstacles_yaml: str):
    path = tmp_path / "room.yaml"
    grid = "grid:\n" + "  - '..........'\n" * 10
    path.write_text("wrap: false\ncell_size: 0.4\n" + grid + "obstacles:\n" + obstacles_yaml)
    return load_room(str(path))


def test_rasteriser_marks_cells_the_robot_cannot_sit_in(tmp_path):
    # A 4 cm post on the centre of cell (2, 3); a box over the west half of cell (5, 5);
    # a post 0.25 m from the centre of cell (7, 7), where the 0.17 m robot still fits.
    x23 = (3 + 0.5) * 0.4
    y23 = (9 - 2 + 0.5) * 0.4
    x77, y77 = (7 + 0.5) * 0.4 + 0.25, (9 - 7 + 0.5) * 0.4
    room = _room(tmp_path, f"  - {{type: circle, x: {x23}, y: {y23}, r: 0.02}}\n"
                           f"  - {{type: rect, x: 2.1, y: 1.8, w: 0.2, h: 0.4, angle: 0}}\n"
                           f"  - {{type: circle, x: {x77}, y: {y77}, r: 0.02}}\n")
    blocked = room.obstructed_cells(RADIUS)
    assert blocked[2, 3] and blocked[5, 5]
    assert not blocked[7, 7]
    assert blocked.sum() == 2 + int(blocked[7, 8])  # the post sits in cell (7, 8) at 0.15 m from its centre
    assert blocked[7, 8]


def test_cell_built_rooms_rasterise_to_their_grid():
    for name in ("room30_a", "room30_b", "room30_c", "empty_room"):
        path = map_path(name)
        np.testing.assert_array_equal(load_room(path).obstructed_cells(RADIUS), load_map(path).obstacles)


def test_cell_states_threshold():
    obstacles = np.zeros((10, 10), dtype=bool)
    obstacles[0, 0] = True
    dirt = np.full((10, 10), 0.3)
    dirt[1, 1] = 0.51
    states = ternary_cells(obstacles, dirt, 0.5)
    assert states[0, 0] == OBSTRUCTED and states[1, 1] == DIRTY and states[2, 2] == CLEAN


@pytest.mark.parametrize("sensing", ["oracle", "lidar", "ir"])
def test_physical_state_index_equals_the_grids(sensing):
    path = map_path("room30_a")
    grid = load_map(path)
    env = PhysicsCoverageEnv(path, sensing=sensing)
    free = np.argwhere(~grid.obstacles)
    for r, c in free[::3]:
        state, info = env.reset(seed=0, options={"start": (int(r), int(c))})
        cells = np.where(grid.obstacles, OBSTRUCTED, DIRTY)
        cells[r, c] = CLEAN
        assert info["position"] == (r, c)
        assert state == state_index(cells, int(r), int(c), wrap=False), (sensing, r, c)


def test_beams_add_an_obstacle_the_map_does_not_know(tmp_path):
    room = _room(tmp_path, "")
    unknown = np.zeros((10, 10), dtype=bool)  # the map: no obstacle
    dirt = np.ones((10, 10))
    x, y = room.cell_center(5, 4)
    cfg = SensingConfig(mode="lidar")
    # A beam (robot heading north) that ends 0.05 m from the centre of the east neighbour, (5, 5).
    hit = Scan("lidar", 0.0, np.array([-math.pi / 2]), np.array([0.35]), 0.15, 6.0)
    miss = Scan("lidar", 0.0, np.array([-math.pi / 2]), np.array([np.inf]), 0.15, 6.0)
    pose = (x, y, math.pi / 2)
    assert perceive_scans(room, unknown, dirt, pose, [miss], cfg).view[2] == DIRTY
    assert perceive_scans(room, unknown, dirt, pose, [hit], cfg).view[2] == OBSTRUCTED


def _env_at(room, cell, **kw):
    env = PhysicsCoverageEnv(room, sensing="oracle", **kw)
    env.reset(seed=0, options={"start": cell})
    return env


@pytest.mark.parametrize("sensing", ["oracle", "lidar"])
@pytest.mark.parametrize("action, delta", [(0, (-1, 0)), (1, (0, 1)), (2, (1, 0)), (3, (0, -1))])
def test_every_primitive_lands_on_the_next_cell_centre(action, delta, sensing):
    room = load_room(EMPTY)
    env = PhysicsCoverageEnv(room, sensing=sensing)
    env.reset(seed=0, options={"start": (5, 5)})
    for k in range(1, 3):
        result = env.run_primitive(action)
        assert result.success and not result.blocked and result.reason == "moved"
        assert result.end_cell == (5 + k * delta[0], 5 + k * delta[1])
        tx, ty = room.cell_center(*result.end_cell)
        p = env.truth.pose()
        assert math.hypot(p[0] - tx, p[1] - ty) < 0.02
        heading_error = (p[2] - (math.pi / 2, 0.0, -math.pi / 2, math.pi)[action] + math.pi) % (2 * math.pi)
        assert abs(heading_error - math.pi) < math.radians(3)
        assert 0.5 < result.time_s < 6.0


def test_blocked_move_bumps_backs_off_and_reports():
    room = load_room(map_path("room30_a"))
    grid = load_map(map_path("room30_a"))
    # Cell (1, 1) has an obstacle to its east, (1, 2).
    assert not grid.obstacles[1, 1] and grid.obstacles[1, 2]
    env = _env_at(room, (1, 1))
    result = env.run_primitive(1)  # the robot does not look: it drives until the bumper fires
    assert result.blocked and not result.success and result.reason == "bumped"
    assert result.end_cell == (1, 1) and result.position_error_m < 0.03
    assert env.truth.bump_count >= 1 and env.truth.penetration() < 0.005
    refused = env.run_primitive(1, view_blocked=True)
    assert refused.reason == "refused" and refused.time_s == 0.0


def test_physics_env_passes_the_checker_and_is_deterministic():
    env = gym.make("neuromod/PhysicsCoverage-v0", room=map_path("room30_c"), max_steps=15,
                   render_mode="rgb_array")
    check_env(env.unwrapped)

    def rollout(seed):
        e = gym.make("neuromod/PhysicsCoverage-v0", room=map_path("room30_c"), max_steps=15)
        obs, info = e.reset(seed=seed)
        trace = [obs]
        for t in range(15):
            obs, reward, terminated, truncated, info = e.step(t % 4)
            trace.append((obs, reward, info["primitive"].reason, round(info["time_s"], 6)))
        assert truncated and not terminated
        return trace
    assert rollout(4) == rollout(4)
    frame = env.unwrapped.render()
    assert frame.dtype == np.uint8 and frame.shape == (640, 640, 3)


def test_grid_version_of_the_furnished_room_has_free_cells():
    room = load_room(map_path("furnished"))
    grid = grid_version(room, RADIUS)
    assert not grid.wrap and 10 < (~grid.obstacles).sum() < 100


def test_a_corner_that_pinches_the_way_between_two_free_centres_blocks_them(tmp_path):
    # A post near the boundary of cells (5, 4) and (5, 5): both centres are free, the way between is not.
    room = _room(tmp_path, "  - {type: circle, x: 2.0, y: 1.9, r: 0.01}\n")
    loose = room.obstructed_cells(RADIUS, check_moves=False)
    assert not loose[5, 4] and not loose[5, 5]
    env = PhysicsCoverageEnv(room, sensing="oracle")
    env.obstacles = loose  # drive it as if the grid allowed the move
    env.reset(seed=0, options={"start": (5, 4)})
    assert env.run_primitive(1).reason == "bumped"  # the physical robot cannot make that move
    strict = room.obstructed_cells(RADIUS)
    assert strict[5, 4] and strict[5, 5]
    assert (strict & ~loose).sum() == 2
