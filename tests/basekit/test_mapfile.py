"""One map schema, one parser: the grid model and the physics room read a map file the same way."""

import glob

import numpy as np
import pytest

from basekit.errors import InputError
from basekit.mapfile import CircleSpec, PolygonSpec, RectSpec, parse_map, read_yaml_mapping
from neuromod.cli import main as neuromod_main
from neuromod.maps import load_map
from robotsim.room import load_room
from tests.support import MAPS, map_path, refused

FREE = ["." * 10] * 10
SHIPPED = [p for p in sorted(glob.glob(str(MAPS / "*.yaml"))) if not parse_map(read_yaml_mapping(p), p).obstacles]


@pytest.mark.parametrize("path", SHIPPED)
def test_grid_model_and_room_agree_on_every_grid_map(path):
    grid, room = load_map(path), load_room(path)
    assert grid.wrap == room.wrap and grid.name == room.name
    assert np.array_equal(grid.obstacles, [[ch == "#" for ch in row] for row in room.grid])
    # Each '#' cell is one box filling the cell in the physical room.
    assert len(room.shapes) == int(grid.obstacles.sum())


def test_a_map_of_shapes_only_is_a_room_and_refused_by_the_grid_model(tmp_path):
    path = tmp_path / "sofa.yaml"
    path.write_text("obstacles:\n  - {type: rect, x: 1.0, y: 1.0, w: 0.8, h: 0.4, angle: 90}\n")
    room = load_room(path)
    assert room.grid == tuple(FREE) and len(room.shapes) == 1 and not room.point_clear(1.0, 1.3)
    with pytest.raises(InputError) as err:
        load_map(path)
    assert err.value.source == str(path) and err.value.field == "obstacles"
    assert "transfer --map" in str(err.value) and "\n" not in str(err.value)


def test_neuromod_train_refuses_the_furnished_room_in_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["train", "--alpha", "0.1", "--gamma", "0.9", "--lam", "0.7", "--seed", "0",
            "--map", map_path("furnished"), "--out", str(out)]
    refused(neuromod_main, argv, capsys, "furnished.yaml: obstacles:", "transfer", out=out)


@pytest.mark.parametrize("data, field", [
    ({"grid": FREE[:9]}, "grid"),
    ({"grid": FREE, "wrap": "yes"}, "wrap"),
    ({"grid": FREE, "cell_size": -1}, "cell_size"),
    ({"grid": FREE, "obstacles": [{"type": "circle", "x": 1, "y": 1, "r": 0}]}, "obstacles[0].r"),
    ({"grid": FREE, "obstacles": [{"type": "polygon", "points": [[0, 0], [1, 1], [1, 0], [0, 1]]}]},
     "obstacles[0].points"),
    ({"grid": FREE, "start": {"x": 1}}, "start.y"),
    ({"wrap": True}, "grid"),
])
def test_both_loaders_give_the_one_parsers_error(tmp_path, data, field):
    import yaml

    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    messages = []
    for loader in (load_map, load_room):
        with pytest.raises(InputError) as err:
            loader(path)
        messages.append(str(err.value))
    assert messages[0] == messages[1] and messages[0].startswith(f"{path}: {field}")


def test_neuromod_refuses_a_ros_map_naming_the_command_that_reads_it():
    with pytest.raises(InputError) as err:
        load_map(map_path("ros/room"))
    assert err.value.field == "image" and f"transfer --map {map_path('ros/room')}" in str(err.value)


def test_the_record_holds_shapes_in_metres_and_radians():
    spec = parse_map({"grid": FREE, "start": {"x": 0.2, "y": 0.3, "theta": 180},
                      "obstacles": [{"type": "rect", "x": 1, "y": 2, "w": 0.5, "h": 0.25, "angle": 90},
                                    {"type": "circle", "x": 3, "y": 3, "r": 0.1},
                                    {"type": "polygon", "points": [[0, 0], [1, 0], [0, 1]]}]}, "m.yaml")
    rect, circle, poly = spec.obstacles
    assert rect == RectSpec(1.0, 2.0, 0.5, 0.25, np.pi / 2) and circle == CircleSpec(3.0, 3.0, 0.1)
    assert poly == PolygonSpec(((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)))
    assert spec.start.theta == pytest.approx(np.pi) and spec.name == "m" and spec.cell_size == 0.4
