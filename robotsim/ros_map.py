"""ROS ``map_server`` occupancy maps: the fields, the image, and the obstacle boxes a room is built from.

The map YAML has ``image`` (a PGM or PNG beside it), ``resolution`` (m/pixel),
``origin`` ([x, y, yaw] of the lower-left pixel), ``occupied_thresh``,
``free_thresh`` and ``negate``, interpreted as map_server's trinary mode:
``p = (255 - v) / 255`` (or ``v / 255`` when negated); occupied if
``p > occupied_thresh``, free if ``p < free_thresh``, unknown otherwise.

Unknown pixels are treated as obstacles: a vacuum must not plan through
space nobody has seen. The room's axes are the map frame's axes: an origin
yaw rotates the image into that frame (nearest pixel; what the rotation
brings in from outside the image is obstacle), and the rotated image's
lower-left corner becomes the room's origin; the room is the square of
``10 * cell_size`` from there, and area beyond the image is obstacle.
Occupied pixels are merged into rectangles (runs of a row, then equal runs
of consecutive rows) so a real map becomes tens of boxes, not thousands.
``cell_size`` and ``start`` may be added to the YAML (map_server ignores
unknown keys); ``cell_size`` defaults to a tenth of the image's longer side.
``robotsim.room.room_from_ros_yaml`` builds the room from these parts.
"""

from __future__ import annotations

import math
import os
import re
import struct
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from basekit.errors import InputError
from basekit.mapfile import CELL_SIZE_RANGE, ROS_MAP_KEYS, known_keys, number, parse_cell_size
from basekit.userfiles import read_bytes
from robotsim.shapes import Rect

MAX_IMAGE_BYTES = 64 * 1024**2
"""Largest map image file read (a 4096 x 4096 8-bit PGM is 16 MiB)."""
MAX_MAP_PIXELS = 4096 * 4096
"""Largest image, and largest room raster, in pixels: a 205 m square at 5 cm (docs/LIMITS.md)."""
MODES = ("trinary", "scale", "raw")


@dataclass(frozen=True)
class RosFields:
    """The map_server fields of a ROS map YAML, validated."""

    image: str
    resolution: float
    origin: tuple[float, float, float]
    occupied_thresh: float
    free_thresh: float
    negate: int
    mode: str


@dataclass(frozen=True)
class RosRoomParts:
    """What a room is built from: its cell size, its obstacle boxes, and the fields for its ``meta``."""

    cell_size: float
    shapes: tuple[Rect, ...]
    meta: dict


def parse_ros_fields(data: dict, source: str) -> RosFields:
    """The map_server fields of ``data``, each checked; errors name the field."""
    known_keys(data, ROS_MAP_KEYS, source)
    image = data.get("image")
    if not isinstance(image, str) or not image:
        raise InputError("must be the image file name", source, "image")
    for key in ("resolution", "origin"):
        if key not in data:
            raise InputError("missing", source, key)
    res = number(data["resolution"], source, "resolution", positive=True)
    origin = data["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise InputError("must be [x, y, yaw]", source, "origin")
    origin = tuple(number(v, source, f"origin[{i}]") for i, v in enumerate(origin))
    occ_t = number(data.get("occupied_thresh", 0.65), source, "occupied_thresh")
    free_t = number(data.get("free_thresh", 0.196), source, "free_thresh")
    if not (0 <= free_t <= occ_t <= 1):
        raise InputError(f"need 0 <= free_thresh ({free_t}) <= occupied_thresh ({occ_t}) <= 1", source,
                        "occupied_thresh")
    negate = data.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise InputError(f"must be 0 or 1, got {negate!r}", source, "negate")
    mode = data.get("mode", "trinary")
    if mode not in MODES:
        raise InputError(f"unknown mode {mode!r}", source, "mode")
    return RosFields(image, res, origin, occ_t, free_t, int(negate), mode)


_PGM_HEADER = re.compile(rb"P[25](?:\s+|#[^\n]*\n)+(\d+)(?:\s+|#[^\n]*\n)+(\d+)")


def image_dimensions(data: bytes) -> tuple[int, int] | None:
    """(width, height) declared by a PGM or PNG header, or None for another format."""
    if data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR":
        return struct.unpack(">II", data[16:24])
    m = _PGM_HEADER.match(data[:4096])
    return (int(m.group(1)), int(m.group(2))) if m else None


def read_map_image(path: str, source: str) -> np.ndarray:
    """The map image as uint8 grey values, row 0 at the top (north) as stored; its size checked before decoding."""
    import cv2

    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)  # the one error line is ours
    def error(message, image, _field):
        return InputError(f"image file {image!r}: {message}", source, "image")

    data = read_bytes(path, error=error, limit=MAX_IMAGE_BYTES)
    dims = image_dimensions(data)
    if dims is None:
        raise InputError(f"cannot decode image {path!r} (want PGM or PNG)", source, "image")
    if dims[0] * dims[1] > MAX_MAP_PIXELS:
        raise InputError(f"image {path!r} declares {dims[0]}x{dims[1]} pixels, more than the {MAX_MAP_PIXELS} "
                        "pixel limit", source, "image")
    try:
        img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    except cv2.error:
        img = None
    if img is None or img.size == 0:
        raise InputError(f"cannot decode image {path!r} (want PGM or PNG)", source, "image")
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    if img.dtype != np.uint8:
        raise InputError(f"unsupported pixel type {img.dtype} in {path!r}", source, "image")
    if img.ndim == 3:
        # map_server averages the colour channels and ignores alpha.
        img = img[:, :, :3].mean(axis=2).round().astype(np.uint8)
    return img


def blocked_pixels(img: np.ndarray, fields: RosFields) -> np.ndarray:
    """True where a pixel is not known free (occupied or unknown), rows flipped so row 0 is the south edge."""
    if fields.mode == "raw":
        # raw maps store occupancy 0..100 directly, 255 (or > 100) unknown.
        p = img.astype(float) / 100.0
        p[img > 100] = np.nan
    else:
        p = img.astype(float) / 255.0 if fields.negate else (255.0 - img.astype(float)) / 255.0
    with np.errstate(invalid="ignore"):
        free = p < fields.free_thresh
    return ~free[::-1]


def rotate_into_map_frame(blocked: np.ndarray, yaw: float) -> np.ndarray:
    """The south-up raster turned by ``yaw`` (counter-clockwise) into the map frame's axes, on its bounding box."""
    if yaw == 0.0:
        return blocked
    import cv2

    h, w = blocked.shape
    c, s = math.cos(yaw), math.sin(yaw)
    # Pixel (col, row) of the south-up raster is the point (col, row) in the image frame; rotated by yaw.
    corners = np.array([[0, 0], [w, 0], [0, h], [w, h]], dtype=float) @ np.array([[c, s], [-s, c]])
    lo = corners.min(axis=0)
    out_w, out_h = (int(math.ceil(v - 1e-9)) for v in corners.max(axis=0) - lo)
    if out_w * out_h > MAX_MAP_PIXELS:
        raise InputError(f"turning the image by the origin yaw makes {out_w}x{out_h} pixels, more than the "
                        f"{MAX_MAP_PIXELS} pixel limit", None, "origin[2]")
    rot = np.array([[c, -s], [s, c]])
    # Index i holds the pixel whose centre is at i + 0.5: rotate centres, not corners.
    shift = rot @ np.array([0.5, 0.5]) - 0.5 - lo
    forward = np.hstack([rot, shift[:, None]])
    turned = cv2.warpAffine(blocked.astype(np.uint8), forward, (out_w, out_h), flags=cv2.INTER_NEAREST,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=1)
    return turned.astype(bool)


def room_raster(blocked: np.ndarray, resolution: float, size: float, source: str) -> np.ndarray:
    """The south-up raster padded (with obstacle) or cut to the room square of ``size`` metres."""
    n_side = int(math.ceil(size / resolution - 1e-9))
    if n_side * n_side > MAX_MAP_PIXELS:
        raise InputError(f"a {size:g} m room at {resolution:g} m/pixel is {n_side}x{n_side} pixels, more than the "
                        f"{MAX_MAP_PIXELS} pixel limit (use a coarser resolution or a smaller cell_size)",
                        source, "resolution")
    full = np.ones((n_side, n_side), dtype=bool)
    hh, ww = min(blocked.shape[0], n_side), min(blocked.shape[1], n_side)
    full[:hh, :ww] = blocked[:hh, :ww]
    return full


def merge_rectangles(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover a boolean mask exactly with axis-aligned rectangles (row0, col0, rows, cols)."""
    rects: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}  # (c0, c1) -> starting row
    n_rows = mask.shape[0]
    for r in range(n_rows + 1):
        runs = set()
        if r < n_rows:
            row = np.concatenate([[False], mask[r], [False]])
            edges = np.flatnonzero(row[1:] != row[:-1])
            runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])}
        for run in list(open_runs):
            if run not in runs:
                r0 = open_runs.pop(run)
                rects.append((r0, run[0], r - r0, run[1] - run[0]))
        for run in runs:
            open_runs.setdefault(run, r)
    return rects


def obstacle_boxes(raster: np.ndarray, resolution: float, size: float) -> tuple[Rect, ...]:
    """The blocked pixels of a south-up room raster as rectangles in metres, clipped to the room."""
    shapes = []
    for r0, c0, nr, nc in merge_rectangles(raster):
        x0, y0 = c0 * resolution, r0 * resolution
        x1, y1 = min((c0 + nc) * resolution, size), min((r0 + nr) * resolution, size)
        if x1 - x0 > 0 and y1 - y0 > 0:
            shapes.append(Rect((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0))
    return tuple(shapes)


def ros_room_parts(data: dict[str, Any], source: str, n_cells: int) -> RosRoomParts:
    """Read the fields and the image of a ROS map YAML ``data`` (from ``source``) into a room's parts."""
    fields = parse_ros_fields(data, source)
    img_path = fields.image if os.path.isabs(fields.image) else os.path.join(os.path.dirname(source), fields.image)
    try:
        blocked = rotate_into_map_frame(blocked_pixels(read_map_image(img_path, source), fields), fields.origin[2])
    except InputError as err:
        if err.source is None:
            raise InputError(err.message, source, err.field) from None
        raise
    extent = max(blocked.shape) * fields.resolution
    if "cell_size" in data:
        cell_size = parse_cell_size(data["cell_size"], source)
    else:
        cell_size = extent / n_cells
        lo, hi = CELL_SIZE_RANGE
        if not lo <= cell_size <= hi:
            raise InputError(f"makes the image {extent:g} m wide, so cells of {cell_size:g} m, outside [{lo:g}, "
                            f"{hi:g}] m: give cell_size", source, "resolution")
    size = n_cells * cell_size
    shapes = obstacle_boxes(room_raster(blocked, fields.resolution, size, source), fields.resolution, size)
    meta = {**asdict(fields), "origin": list(fields.origin)}
    return RosRoomParts(cell_size, shapes, meta)
