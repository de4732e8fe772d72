"""One start rule: the cell of the room's start pose, or the grid version's first free cell when that one is
obstructed, for the environment's default, transfer's prepared setting and the study's runs alike."""

import numpy as np

from discretizer.env_physics import PhysicsCoverageEnv, start_cell, start_pose
from discretizer.prepare import room_setting
from robotsim import RobotConfig, load_room
from tests.support import map_path

RADIUS = RobotConfig().radius


def test_the_start_is_the_start_poses_cell_in_every_shipped_room():
    for name in ("empty_room", "room30_a", "room30_b", "room30_c", "furnished", "ros/room"):
        setting = room_setting(map_path(name))
        p = setting.room.default_start(RADIUS)
        assert setting.start == start_cell(setting.room, setting.obstacles, RADIUS) == setting.room.cell_of(p.x, p.y)


def test_an_obstructed_start_cell_falls_back_to_the_first_free_cell_for_every_run():
    room = load_room(map_path("empty_room"))
    obstacles = room.obstructed_cells(RADIUS).copy()
    p = room.default_start(RADIUS)
    own = room.cell_of(p.x, p.y)
    obstacles[own] = True  # a grid version that has the start pose's cell obstructed
    first_free = tuple(int(v) for v in np.argwhere(~obstacles)[0])
    assert first_free != own and start_cell(room, obstacles, RADIUS) == first_free
    pose = start_pose(room, obstacles, RADIUS)
    assert (pose.x, pose.y, pose.theta) == (*room.cell_center(*first_free), 0.0)
    env = PhysicsCoverageEnv(room, sensing="oracle", obstacles=obstacles, max_steps=1)
    env.reset(seed=0)  # no start given: the rule's cell
    x, y, _ = env.truth.pose()
    assert np.hypot(x - pose.x, y - pose.y) < 1e-6
