"""ROS ``map_server`` occupancy maps as rooms.

The map YAML has ``image`` (a PGM or PNG beside it), ``resolution`` (m/pixel),
``origin`` ([x, y, yaw] of the lower-left pixel), ``occupied_thresh``,
``free_thresh`` and ``negate``, interpreted as map_server's trinary mode:
``p = (255 - v) / 255`` (or ``v / 255`` when negated); occupied if
``p > occupied_thresh``, free if ``p < free_thresh``, unknown otherwise.

Unknown pixels are treated as obstacles: a vacuum must not plan through
space nobody has seen. Occupied pixels are merged into rectangles (runs of a
row, then equal runs of consecutive rows) so a real map becomes tens of
boxes, not thousands. The image's lower-left corner becomes the room's
origin and the room is the square of ``10 * cell_size`` around it; area
beyond the image is obstacle. ``cell_size`` and ``start`` may be added to
the YAML (map_server ignores unknown keys); ``cell_size`` defaults to a
tenth of the image's longer side.
"""

from __future__ import annotations

import math
import os

import numpy as np

from basekit.errors import InputError
from robotsim.room import N_CELLS, Room, check_inside, number, parse_start
from robotsim.shapes import Rect


def read_map_image(path: str, source: str) -> np.ndarray:
    """The map image as uint8 grey values, row 0 at the top (north) as stored."""
    import cv2

    if not os.path.isfile(path):
        raise InputError(f"image file {path!r} not found", source, "image")
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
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


def room_from_ros_yaml(data: dict, source: str) -> Room:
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
    origin = [number(v, source, f"origin[{i}]") for i, v in enumerate(origin)]
    occ_t = number(data.get("occupied_thresh", 0.65), source, "occupied_thresh")
    free_t = number(data.get("free_thresh", 0.196), source, "free_thresh")
    if not (0 <= free_t <= occ_t <= 1):
        raise InputError(f"need 0 <= free_thresh ({free_t}) <= occupied_thresh ({occ_t}) <= 1", source,
                        "occupied_thresh")
    negate = data.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise InputError(f"must be 0 or 1, got {negate!r}", source, "negate")
    mode = data.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise InputError(f"unknown mode {mode!r}", source, "mode")

    img_path = image if os.path.isabs(image) else os.path.join(os.path.dirname(source), image)
    img = read_map_image(img_path, source)
    if mode == "raw":
        # raw maps store occupancy 0..100 directly, 255 (or > 100) unknown.
        p = img.astype(float) / 100.0
        p[img > 100] = np.nan
    else:
        p = img.astype(float) / 255.0 if negate else (255.0 - img.astype(float)) / 255.0
    with np.errstate(invalid="ignore"):
        free = p < free_t
    blocked = ~free  # occupied and unknown alike

    h, w = img.shape
    extent = max(h, w) * res
    cell_size = number(data.get("cell_size", extent / N_CELLS), source, "cell_size", positive=True)
    size = N_CELLS * cell_size
    n_side = int(math.ceil(size / res - 1e-9))
    # Pad the image (top-down rows) to the room square; outside the image is not floor.
    full = np.ones((n_side, n_side), dtype=bool)
    hh, ww = min(h, n_side), min(w, n_side)
    # Flip so array row 0 is the south edge, like the room frame.
    full[:hh, :ww] = blocked[::-1][:hh, :ww]
    shapes = []
    for r0, c0, nr, nc in merge_rectangles(full):
        x0, y0 = c0 * res, r0 * res
        x1, y1 = min((c0 + nc) * res, size), min((r0 + nr) * res, size)
        if x1 - x0 <= 0 or y1 - y0 <= 0:
            continue
        shapes.append(Rect((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0))
    start = parse_start(data["start"], source) if data.get("start") is not None else None
    name = data.get("name", os.path.splitext(os.path.basename(source))[0])
    room = Room(
        cell_size=cell_size,
        shapes=tuple(shapes),
        start=start,
        name=str(name),
        source=source,
        meta={"ros": {"image": image, "resolution": res, "origin": origin, "occupied_thresh": occ_t,
                      "free_thresh": free_t, "negate": int(negate), "mode": mode}},
    )
    check_inside(room, [f"image (pixel block {i})" for i in range(len(shapes))])
    return room
