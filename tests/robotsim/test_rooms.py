"""Room loading: the map YAML schema, ROS map_server maps, and every kind of bad input."""

import glob
import math
import os

import numpy as np
import pytest

from basekit.errors import InputError
from robotsim.robot import RobotConfig
from robotsim.room import Pose, Room, load_room
from robotsim.shapes import Circle, Polygon, Rect
from robotsim.sim import Simulation
from tests.support import MAPS

SHIPPED = sorted(glob.glob(os.path.join(MAPS, "*.yaml")) + glob.glob(os.path.join(MAPS, "ros", "*.yaml")))
FREE_GRID = ['".........."'] * 10


def write_map(tmp_path, body: str, name="m.yaml") -> str:
    p = tmp_path / name
    p.write_text(body)
    return str(p)


def grid_yaml(rows=None, extra=""):
    rows = rows or ["." * 10] * 10
    return "cell_size: 0.4\ngrid:\n" + "".join(f'  - "{r}"\n' for r in rows) + extra


def test_shipped_maps_load():
    names = {os.path.basename(p) for p in SHIPPED}
    assert {"furnished.yaml", "room.yaml"} <= names
    for path in SHIPPED:
        room = load_room(path)
        assert room.size == pytest.approx(10 * room.cell_size)
        start = room.default_start(RobotConfig().radius)
        assert room.point_clear(start.x, start.y, RobotConfig().radius)


def test_hash_cells_become_boxes_in_the_documented_frame(tmp_path):
    rows = ["." * 10] * 10
    rows[0] = "#........."  # north-west cell
    rows[9] = ".........#"  # south-east cell
    room = load_room(write_map(tmp_path, grid_yaml(rows)))
    assert len(room.shapes) == 2
    nw, se = room.shapes
    assert (nw.x, nw.y, nw.w) == pytest.approx((0.2, 3.8, 0.4))
    assert (se.x, se.y) == pytest.approx((3.8, 0.2))
    assert not room.point_clear(0.2, 3.8)
    assert room.point_clear(0.6, 3.8, 0.15)
    assert room.cell_center(0, 0) == pytest.approx((0.2, 3.8))
    assert room.cell_of(3.9, 0.1) == (9, 9)


def test_furnished_room_shapes_do_not_follow_the_cells():
    room = load_room(os.path.join(MAPS, "furnished.yaml"))
    assert all(set(r) == {"."} for r in room.grid)
    kinds = {type(s) for s in room.shapes}
    assert kinds == {Rect, Circle, Polygon}
    # The L-shaped sofa's notch is floor, not the polygon's convex hull.
    assert room.point_clear(2.2, 2.6, 0.05)
    assert not room.point_clear(1.2, 2.5)
    # The passage between sideboard and sofa back admits the robot.
    assert room.point_clear(0.675, 2.3, RobotConfig().radius)
    # The furnished room is not made of whole cells: some cells are partly blocked.
    occ = room.occupancy(0.02)
    per_cell = occ.reshape(10, 20, 10, 20).mean(axis=(1, 3))
    assert np.any((per_cell > 0.05) & (per_cell < 0.95))


def test_ros_map_loads_as_room():
    room = load_room(os.path.join(MAPS, "ros", "room.yaml"))
    assert room.cell_size == pytest.approx(0.4)
    assert room.start == Pose(1.0, 1.0, 0.0)
    # Walls in the image, the couch, the unknown corner (treated as obstacle), open floor.
    assert not room.point_clear(0.02, 2.0)
    assert not room.point_clear(0.3, 0.3)  # unknown pixels
    assert room.point_clear(1.0, 1.0, 0.17)
    assert not room.point_clear(1.52, 1.47)  # the round table at pixel (50, 30)
    assert not room.point_clear(1.5, 1.5)  # a corner shared by two merged rectangles
    assert len(room.shapes) < 40  # pixels merged into rectangles


def test_ros_map_negate_and_png(tmp_path):
    import cv2

    img = np.full((40, 60), 0, np.uint8)  # negated: 0 = free
    img[10:20, 30:40] = 255  # occupied
    cv2.imwrite(str(tmp_path / "m.png"), img)
    path = write_map(tmp_path, "image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n"
                     "occupied_thresh: 0.65\nfree_thresh: 0.2\n")
    room = load_room(path)
    assert room.size == pytest.approx(6.0)  # longer side 60 px * 0.1 m
    # Image row 15 from the top is y = (40 - 15 - 0.5) * 0.1 = 2.45.
    assert not room.point_clear(3.55, 2.45)
    assert room.point_clear(1.0, 1.0, 0.17)
    assert not room.point_clear(1.0, 5.0)  # beyond the 40-px-high image: not floor


@pytest.mark.parametrize(
    "body, field",
    [
        ("- just\n- a list\n", "top level"),
        ("grid: [unclosed\n", "malformed YAML"),
        ("!!python/object/apply:os.system ['echo hi']\n", "malformed YAML"),
        (grid_yaml()[: -len('  - "..........\"\n')], "grid"),
        (grid_yaml(["." * 9] + ["." * 10] * 9), "grid[0]"),
        (grid_yaml(["x" * 10] + ["." * 10] * 9), "grid[0]"),
        (grid_yaml().replace("cell_size: 0.4", "cell_size: -0.4"), "cell_size"),
        (grid_yaml(extra="obstacles:\n  - {type: rect, x: 1, y: 1, w: -0.5, h: 0.5}\n"), "obstacles[0].w"),
        (grid_yaml(extra="obstacles:\n  - {type: circle, x: 1, y: 1, r: 0}\n"), "obstacles[0].r"),
        (grid_yaml(extra="obstacles:\n  - {type: circle, x: 3.9, y: 1, r: 0.2}\n"), "obstacles[0]"),
        (grid_yaml(extra="obstacles:\n  - {type: blob, x: 1, y: 1}\n"), "obstacles[0].type"),
        (grid_yaml(extra="obstacles:\n  - {type: polygon, points: [[0, 0], [1, 1], [1, 0], [0, 1]]}\n"),
         "obstacles[0].points"),
        (grid_yaml(extra="obstacles:\n  - {type: rect, x: one, y: 1, w: 1, h: 1}\n"), "obstacles[0].x"),
        (grid_yaml(extra="start: {x: 5.0, y: 1.0}\n"), "start"),
        (grid_yaml(extra="wrap: maybe\n"), "wrap"),
        ("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "image"),
        ("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n", "resolution"),
    ],
)
def test_bad_maps_raise_one_error_naming_file_and_field(tmp_path, body, field):
    path = write_map(tmp_path, body)
    with pytest.raises(InputError) as info:
        load_room(path)
    msg = str(info.value)
    assert path in msg and field in msg and "\n" not in msg


def test_corrupt_map_image(tmp_path):
    (tmp_path / "m.pgm").write_bytes(b"P5\n80 80\n255\n\x00\x01")  # truncated
    path = write_map(tmp_path, "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match="image"):
        load_room(path)


def test_start_pose_inside_obstacle(tmp_path):
    rows = ["." * 10] * 10
    rows[9] = "#" + "." * 9
    path = write_map(tmp_path, grid_yaml(rows, extra="start: {x: 0.2, y: 0.2, theta: 0}\n"))
    room = load_room(path)
    with pytest.raises(InputError, match=r"start.*inside"):
        Simulation(room)
    # Close to a wall is not inside, but a robot overlapping the wall is.
    with pytest.raises(InputError, match="start"):
        Simulation(Room(cell_size=0.4), start=Pose(0.1, 2.0, 0.0))


def test_occupancy_and_point_clear_agree():
    room = load_room(os.path.join(MAPS, "furnished.yaml"))
    res = 0.02
    occ = room.occupancy(res)
    rng = np.random.default_rng(0)
    for _ in range(300):
        iy, ix = rng.integers(0, occ.shape[0], 2)
        x, y = (ix + 0.5) * res, (iy + 0.5) * res
        if 0 < x < room.size and 0 < y < room.size:
            assert occ[iy, ix] == (not room.point_clear(x, y)), (x, y)
    assert math.isclose(room.size, 4.0)
