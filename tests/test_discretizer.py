"""The bridge: rasterising rooms, the physical state index, motion primitives and the physics environment."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import neuromod  # noqa: F401  (registers the environments)
from discretizer.primitives import Primitives
from discretizer.raster import cell_states, grid_version, obstacle_cells
from discretizer.sensing import SensingConfig, perceive
from neuromod.grid import CLEAN, DIRTY, OBSTRUCTED, state_index
from neuromod.maps import load_map
from robotsim import Pose, SimConfig, Simulation, load_room

RADIUS = SimConfig().robot.radius
EMPTY = "assets/maps/empty_room.yaml"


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
    blocked = obstacle_cells(room, RADIUS)
    assert blocked[2, 3] and blocked[5, 5]
    assert not blocked[7, 7]
    assert blocked.sum() == 2 + int(blocked[7, 8])  # the post sits in cell (7, 8) at 0.15 m from its centre
    assert blocked[7, 8]


def test_cell_built_rooms_rasterise_to_their_grid():
    for name in ("room30_a", "room30_b", "room30_c", "empty_room"):
        path = f"assets/maps/{name}.yaml"
        np.testing.assert_array_equal(obstacle_cells(load_room(path), RADIUS), load_map(path).obstacles)


def test_cell_states_threshold():
    obstacles = np.zeros((10, 10), dtype=bool)
    obstacles[0, 0] = True
    dirt = np.full((10, 10), 0.3)
    dirt[1, 1] = 0.51
    states = cell_states(obstacles, dirt, 0.5)
    assert states[0, 0] == OBSTRUCTED and states[1, 1] == DIRTY and states[2, 2] == CLEAN


@pytest.mark.parametrize("sensing", [SensingConfig(obstacles_from="map"), SensingConfig(obstacles_from="map+rays")])
def test_physical_state_index_equals_the_grids(sensing):
    path = "assets/maps/room30_a.yaml"
    room, grid = load_room(path), load_map(path)
    free = np.argwhere(~grid.obstacles)
    for r, c in free[::3]:
        x, y = room.cell_center(int(r), int(c))
        sim = Simulation(room, SimConfig(), seed=0, start=Pose(x, y, 0.3))
        percept = perceive(sim, room, grid.obstacles, sensing)
        cells = np.where(grid.obstacles, OBSTRUCTED, DIRTY)
        cells[r, c] = CLEAN
        assert percept.cell == (r, c)
        assert percept.state == state_index(cells, int(r), int(c), wrap=False), (r, c)


def test_rays_add_an_obstacle_the_map_does_not_know(tmp_path):
    room = _room(tmp_path, "  - {type: circle, x: 2.2, y: 1.8, r: 0.05}\n")  # in cell (5, 5)
    x, y = room.cell_center(5, 4)
    sim = Simulation(room, SimConfig(), seed=0, start=Pose(x, y, 0.0))
    unknown = np.zeros((10, 10), dtype=bool)  # a map without the new obstacle
    assert perceive(sim, room, unknown, SensingConfig(obstacles_from="map")).view[2] == DIRTY
    assert perceive(sim, room, unknown, SensingConfig(obstacles_from="map+rays")).view[2] == OBSTRUCTED


@pytest.mark.parametrize("action, delta", [(0, (-1, 0)), (1, (0, 1)), (2, (1, 0)), (3, (0, -1))])
def test_every_primitive_lands_on_the_next_cell_centre(action, delta):
    room = load_room(EMPTY)
    x, y = room.cell_center(5, 5)
    sim = Simulation(room, SimConfig(), seed=0, start=Pose(x, y, 0.7))
    prims = Primitives(sim, room)
    for k in range(1, 3):
        result = prims.execute(action)
        assert result.success and not result.blocked and result.reason == "moved"
        assert result.end_cell == (5 + k * delta[0], 5 + k * delta[1])
        tx, ty = room.cell_center(*result.end_cell)
        p = sim.pose()
        assert math.hypot(p.x - tx, p.y - ty) < 0.02
        heading_error = (p.theta - (math.pi / 2, 0.0, -math.pi / 2, math.pi)[action] + math.pi) % (2 * math.pi)
        assert abs(heading_error - math.pi) < math.radians(3)
        assert 0.5 < result.time_s < 6.0


def test_blocked_move_bumps_backs_off_and_reports():
    room = load_room("assets/maps/room30_a.yaml")
    grid = load_map("assets/maps/room30_a.yaml")
    # Cell (1, 1) has an obstacle to its east, (1, 2).
    assert not grid.obstacles[1, 1] and grid.obstacles[1, 2]
    x, y = room.cell_center(1, 1)
    sim = Simulation(room, SimConfig(), seed=0, start=Pose(x, y, 0.0))
    prims = Primitives(sim, room)
    result = prims.execute(1)  # the robot does not look: it drives until the bumper fires
    assert result.blocked and not result.success and result.reason == "bumped"
    assert result.end_cell == (1, 1) and result.position_error_m < 0.03
    assert sim.bump_count >= 1 and sim.penetration() < 0.005
    refused = prims.execute(1, view_blocked=True)
    assert refused.reason == "refused" and refused.time_s == 0.0


def test_physics_env_passes_the_checker_and_is_deterministic():
    env = gym.make("neuromod/PhysicsCoverage-v0", room="assets/maps/room30_c.yaml", max_steps=15,
                   render_mode="rgb_array")
    check_env(env.unwrapped)

    def rollout(seed):
        e = gym.make("neuromod/PhysicsCoverage-v0", room="assets/maps/room30_c.yaml", max_steps=15)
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
    room = load_room("assets/maps/furnished.yaml")
    grid = grid_version(room, RADIUS)
    assert not grid.wrap and 10 < (~grid.obstacles).sum() < 100


def test_ray_localiser_recovers_a_known_offset_and_stays_put_without_noise():
    from dataclasses import replace

    from discretizer.localisation import RayLocaliser

    room = load_room("assets/maps/room30_a.yaml")
    x, y = room.cell_center(5, 4)
    cfg = SimConfig()
    cfg = replace(cfg, robot=replace(cfg.robot, range_max=3.0, fan_range_max=3.0))
    sim = Simulation(room, cfg, seed=0, start=Pose(x, y, 0.0))
    loc = RayLocaliser(sim, room)
    loc.correct()
    assert max(abs(v) for v in loc.correction) < 1e-3  # noiseless odometry: nothing to correct
    loc.correction = (0.06, -0.05, math.radians(4))
    loc.correct()
    est, truth = loc.pose(), sim.pose()
    assert math.hypot(est.x - truth.x, est.y - truth.y) < 0.01
    assert abs(est.theta - truth.theta) < math.radians(0.6)


def test_a_corner_that_pinches_the_way_between_two_free_centres_blocks_them(tmp_path):
    # A post near the boundary of cells (5, 4) and (5, 5): both centres are free, the way between is not.
    room = _room(tmp_path, "  - {type: circle, x: 2.0, y: 1.9, r: 0.01}\n")
    loose = obstacle_cells(room, RADIUS, check_moves=False)
    assert not loose[5, 4] and not loose[5, 5]
    x, y = room.cell_center(5, 4)
    sim = Simulation(room, SimConfig(), seed=0, start=Pose(x, y, 0.0))
    assert Primitives(sim, room).execute(1).reason == "bumped"  # the physical robot cannot make that move
    strict = obstacle_cells(room, RADIUS)
    assert strict[5, 4] and strict[5, 5]
    assert (strict & ~loose).sum() == 2
