"""ROS occupancy maps that are hostile or unusual: sizes checked before allocation, the origin yaw applied."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tests.test_hostile_files import yaml_number

from basekit.errors import InputError
from robotsim.room import load_room
from robotsim.ros_map import MAX_MAP_PIXELS, image_dimensions, rotate_into_map_frame
from tests.support import ROOT

ROS = os.path.join(ROOT, "assets", "maps", "ros")


def _ros(tmp_path, yaml_text: str, image: bytes | None = None, name: str = "m.pgm"):
    if image is None:
        shutil.copy(os.path.join(ROS, "room.pgm"), tmp_path / name)
    else:
        (tmp_path / name).write_bytes(image)
    path = tmp_path / "m.yaml"
    path.write_text(f"image: {name}\n" + yaml_text)
    return path


def _pgm(w: int, h: int, pixels: bytes = b"") -> bytes:
    return b"P5\n# a comment\n%d %d\n255\n" % (w, h) + pixels


def test_a_pgm_header_of_100000_squared_is_refused_before_decoding(tmp_path):
    path = _ros(tmp_path, "resolution: 0.05\norigin: [0, 0, 0]\n", _pgm(100_000, 100_000, b"\0" * 1000))
    with pytest.raises(InputError) as err:
        load_room(path)
    assert err.value.field == "image" and "100000x100000" in str(err.value) and str(MAX_MAP_PIXELS) in str(err.value)


def test_a_png_header_of_huge_size_is_refused_before_decoding(tmp_path):
    import struct
    import zlib

    ihdr = struct.pack(">IIBBBBB", 70_000, 70_000, 8, 0, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + ihdr + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr))
    path = _ros(tmp_path, "resolution: 0.05\norigin: [0, 0, 0]\n", png, "m.png")
    with pytest.raises(InputError, match="70000x70000"):
        load_room(path)


@pytest.mark.parametrize("resolution, words", [(1e-7, "cells of"), (1e-300, "cells of"), (1e6, "cells of")])
def test_a_resolution_that_makes_an_absurd_room_is_refused(tmp_path, resolution, words):
    path = _ros(tmp_path, f"resolution: {resolution:.1e}\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError) as err:
        load_room(path)
    assert err.value.field == "resolution" and words in str(err.value)


def test_a_fine_resolution_with_a_given_cell_size_is_refused_by_the_raster_limit(tmp_path):
    path = _ros(tmp_path, "resolution: 0.0001\norigin: [0, 0, 0]\ncell_size: 0.4\n")
    with pytest.raises(InputError, match="pixel limit"):
        load_room(path)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=300), png=st.booleans())
def test_random_image_bytes_are_refused_in_one_line(tmp_path, data, png):
    head = b"\x89PNG\r\n\x1a\n" if png else b"P5\n"
    path = _ros(tmp_path, "resolution: 0.05\norigin: [0, 0, 0]\n", head + data)
    try:
        load_room(path)
    except InputError as err:
        assert "\n" not in str(err) and str(path) in str(err)


def test_the_image_dimensions_come_from_the_header_alone():
    assert image_dimensions(_pgm(640, 480)) == (640, 480)
    assert image_dimensions(b"P2 # ascii\n 3 4\n255\n") == (3, 4)
    assert image_dimensions(b"GIF89a") is None


def test_opencv_prints_nothing_before_the_error_line(tmp_path):
    path = _ros(tmp_path, "resolution: 0.05\norigin: [0, 0, 0]\n", _pgm(80, 80, b"\0" * 10))  # truncated pixels
    code = ("import sys; from robotsim.room import load_room; from basekit.errors import InputError\n"
            f"try:\n    load_room({str(path)!r})\nexcept InputError as e:\n    print('error:', e, file=sys.stderr)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert run.stderr.startswith("error: ") and run.stderr.count("\n") == 1, run.stderr


# ---------------------------------------------------------------- origin yaw


def _one_box_map(tmp_path, yaw: float):
    """A 40 x 20 px free image at 0.1 m/px, one occupied pixel block near its south-east corner."""
    import cv2

    img = np.full((20, 40), 254, np.uint8)
    img[14:18, 32:38] = 0  # rows from the top: y in [0.2, 0.6], x in [3.2, 3.8] of the image frame
    cv2.imwrite(str(tmp_path / "m.png"), img)
    path = tmp_path / "m.yaml"
    path.write_text(f"image: m.png\nresolution: 0.1\norigin: [5.0, -2.0, {yaw!r}]\ncell_size: 0.5\n")
    return load_room(path)


def test_a_zero_yaw_keeps_the_image_frame():
    blocked = np.zeros((3, 5), bool)
    assert rotate_into_map_frame(blocked, 0.0) is blocked


def test_an_origin_yaw_of_90_degrees_turns_the_image_into_the_map_frame(tmp_path):
    flat = _one_box_map(tmp_path, 0.0)
    turned = _one_box_map(tmp_path, math.pi / 2)
    # The 4 m x 2 m image: the box at x 3.2..3.8, y 0.2..0.6; beyond the image is obstacle.
    assert not flat.point_clear(3.5, 0.4) and flat.point_clear(3.0, 1.0) and not flat.point_clear(1.0, 3.0)
    # Turned a quarter anticlockwise, (x, y) -> (2 m - y, x): a 2 m x 4 m image, the box at x 1.4..1.8, y 3.2..3.8.
    assert not turned.point_clear(1.6, 3.5) and turned.point_clear(1.0, 3.5) and turned.point_clear(1.0, 3.0)
    assert not turned.point_clear(3.0, 1.0)
    assert turned.meta["ros"]["origin"] == [5.0, -2.0, math.pi / 2]


@pytest.mark.parametrize("yaw", [0.3, -2.0, math.pi])
def test_any_yaw_keeps_the_free_floor_area(tmp_path, yaw):
    def free_area(room):
        return (1.0 - room.occupancy(0.05).mean()) * room.size**2

    flat = free_area(_one_box_map(tmp_path, 0.0))
    assert flat == pytest.approx(8.0 - 0.24, rel=0.01)
    assert free_area(_one_box_map(tmp_path, yaw)) == pytest.approx(flat, rel=0.03)


def test_the_ros_reader_does_not_import_the_room_module():
    code = "import sys, robotsim.ros_map; print('robotsim.room' in sys.modules)"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert run.stdout.strip() == "False", run.stderr


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=st.lists(st.one_of(st.floats(), st.integers(-10**30, 10**30)), min_size=5, max_size=5))
def test_extreme_ros_fields_are_loaded_or_refused(tmp_path, values):
    res, x, y, yaw, cell = (yaml_number(v) for v in values)
    path = _ros(tmp_path, f"resolution: {res}\norigin: [{x}, {y}, {yaw}]\ncell_size: {cell}\n")
    try:
        room = load_room(path)
    except InputError as err:
        assert "\n" not in str(err) and str(path) in str(err)
    else:
        assert 0.05 <= room.cell_size <= 10.0
