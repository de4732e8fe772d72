"""The map file (docs/MAPS.md): one schema, one parser, for the grid model and the physics room alike.

``parse_map`` turns the YAML mapping into a plain, validated :class:`MapFile`
record; ``robotsim.room`` builds its :class:`~robotsim.room.Room` from it and
``neuromod.maps`` its ``GridMap``, so both read every field the same way and
every problem is one :class:`basekit.errors.InputError` naming the file and
field. Lengths are metres and angles radians in the record (degrees in the
file). A ROS ``map_server`` file (an ``image`` key) is another format, read by
``robotsim.ros_map``; :func:`is_ros_map` tells the two apart.
"""

from __future__ import annotations

import math
import os
from typing import Any, NamedTuple

import numpy as np

from basekit.cells import GRID_SIZE
from basekit.errors import InputError
from basekit.geometry import polygon_signed_area, segments_intersect_properly
from basekit.userfiles import check_known_keys, read_yaml

FREE_SYMBOL = "."
OBSTACLE_SYMBOL = "#"
DEFAULT_CELL_SIZE = 0.4
"""Metres per grid cell when the file gives none (10 cells = a 4 m room)."""
CELL_SIZE_RANGE = (0.05, 10.0)
"""Metres per cell a map may ask for: from a toy robot's room to a 100 m hall (docs/LIMITS.md)."""


class RectSpec(NamedTuple):
    """A rectangle: centre, width and height, angle (radians, counter-clockwise)."""

    x: float
    y: float
    w: float
    h: float
    angle: float


class CircleSpec(NamedTuple):
    """A disc: centre and radius."""

    x: float
    y: float
    r: float


class PolygonSpec(NamedTuple):
    """A simple polygon (convex or not, either winding) as its corner points."""

    points: tuple[tuple[float, float], ...]


class StartSpec(NamedTuple):
    """The robot's start pose: metres and radians (theta from east, counter-clockwise)."""

    x: float
    y: float
    theta: float


ShapeSpec = RectSpec | CircleSpec | PolygonSpec


LIVING_KEYS = ("movers", "displaced")
"""Top-level sections of a room that changes (docs/MAPS.md "Living rooms"), parsed by robotsim.movers."""
MAP_KEYS = ("name", "description", "wrap", "cell_size", "grid", "obstacles", "start", "starts", *LIVING_KEYS)
"""Every top-level key of a map file (docs/MAPS.md); any other is refused, naming the nearest of these."""
ROS_MAP_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode",
                "name", "description", "cell_size", "start")
"""A ROS ``map_server`` YAML's keys (its own, then robotsim's extras), read by ``robotsim.ros_map``."""
START_KEYS = ("x", "y", "theta")
SHAPE_KEYS = {"rect": ("type", "x", "y", "w", "h", "angle"), "circle": ("type", "x", "y", "r"),
              "polygon": ("type", "points")}
"""Each obstacle type's keys; any obstacle may also carry ``name`` and ``displace`` (robotsim.movers)."""
DISPLACE_KEYS = ("name", "displace")


class MapFile(NamedTuple):
    """A map file's fields, parsed and validated (``docs/MAPS.md``)."""

    source: str
    """The file it came from (named in every error)."""
    name: str
    wrap: bool
    """True: the paper's torus (grid model only); a physical room always has walls."""
    cell_size: float
    grid: tuple[str, ...]
    """GRID_SIZE rows of GRID_SIZE symbols, row 0 north (all free when the file gives none)."""
    obstacles: tuple[ShapeSpec, ...]
    """The continuous shapes, in file order; ``obstacles[i]`` is the file's field of that name."""
    start: StartSpec | None
    living: dict = {}
    """The raw ``movers``, ``displaced`` and ``obstacles`` sections when the file has movers or displaced
    furniture (robotsim parses them: ``robotsim.movers``); empty for a room that stands still."""
    starts: tuple[StartSpec, ...] = ()
    """Where each robot of a fleet starts (``starts[i]`` robot i), or empty for the fleet's start rule."""

    @property
    def obstacle_mask(self) -> np.ndarray:
        """(GRID_SIZE, GRID_SIZE) bool, True at the grid's ``#`` cells."""
        return np.array([[ch == OBSTACLE_SYMBOL for ch in row] for row in self.grid], dtype=bool)


def read_yaml_mapping(path: str | os.PathLike) -> dict:
    """The one reader of map and config YAML: ``basekit.userfiles.read_yaml`` (size-limited UTF-8, no
    aliases, bounded nesting, no duplicate keys), which must give a mapping."""
    path = os.fspath(path)
    data = read_yaml(path, error=InputError)
    if not isinstance(data, dict):
        raise InputError(f"top level must be a mapping, got {type(data).__name__}", path)
    return data


def is_ros_map(data: dict) -> bool:
    """True for a ROS ``map_server`` YAML (it names an ``image``) rather than this schema."""
    return "image" in data


def number(value: Any, source: str, fld: str, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite real number from YAML (bools are refused: ``yes`` is not a size)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"must be a number, got {value!r}", source, fld)
    try:
        v = float(value)
    except OverflowError:  # an integer beyond any float
        v = math.inf
    if not math.isfinite(v):
        raise InputError(f"must be finite, got {value!r}", source, fld)
    if positive and v <= 0:
        raise InputError(f"must be > 0, got {value!r}", source, fld)
    if nonneg and v < 0:
        raise InputError(f"must be >= 0, got {value!r}", source, fld)
    return v


def parse_cell_size(value: Any, source: str) -> float:
    """``cell_size`` from a map, within :data:`CELL_SIZE_RANGE`."""
    v = number(value, source, "cell_size", positive=True)
    lo, hi = CELL_SIZE_RANGE
    if not lo <= v <= hi:
        raise InputError(f"must be in [{lo:g}, {hi:g}] metres, got {value!r}", source, "cell_size")
    return v


def _mapping(value: Any, source: str, fld: str) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"must be a mapping, got {type(value).__name__}", source, fld)
    return value


def _required(raw: dict, keys, source: str, fld: str) -> None:
    for key in keys:
        if key not in raw:
            raise InputError("missing", source, f"{fld}.{key}")


def parse_grid(raw: Any, source: str) -> tuple[str, ...]:
    """The ``grid`` field: a list of GRID_SIZE strings (or one block string of as many lines)."""
    if isinstance(raw, str):
        raw = [r.strip() for r in raw.strip().splitlines()]
    if not isinstance(raw, list) or len(raw) != GRID_SIZE:
        raise InputError(f"must be a list of exactly {GRID_SIZE} rows", source, "grid")
    rows = []
    for i, row in enumerate(raw):
        if not isinstance(row, str) or len(row) != GRID_SIZE:
            raise InputError(f"must be a string of exactly {GRID_SIZE} symbols", source, f"grid[{i}]")
        bad = set(row) - {FREE_SYMBOL, OBSTACLE_SYMBOL}
        if bad:
            raise InputError(f"unknown symbol(s) {''.join(sorted(bad))!r} "
                             f"(use '{FREE_SYMBOL}' free, '{OBSTACLE_SYMBOL}' obstacle)", source, f"grid[{i}]")
        rows.append(row)
    return tuple(rows)


def known_keys(data: dict, known, source: str, fld: str | None = None) -> None:
    """Refuse a key of ``data`` not in ``known``, naming it and the nearest known one (a typo is not ignored)."""
    check_known_keys(data, known, source, fld, error=InputError)


def parse_shape(raw: Any, source: str, fld: str) -> ShapeSpec:
    """One ``obstacles`` entry: rect, circle or polygon (angles in degrees in the file)."""
    raw = _mapping(raw, source, fld)
    kind = raw.get("type")
    if kind in SHAPE_KEYS:
        known_keys(raw, SHAPE_KEYS[kind] + DISPLACE_KEYS, source, fld)
    if kind == "rect":
        _required(raw, ("x", "y", "w", "h"), source, fld)
        return RectSpec(number(raw["x"], source, f"{fld}.x"), number(raw["y"], source, f"{fld}.y"),
                        number(raw["w"], source, f"{fld}.w", positive=True),
                        number(raw["h"], source, f"{fld}.h", positive=True),
                        math.radians(number(raw.get("angle", 0.0), source, f"{fld}.angle")))
    if kind == "circle":
        _required(raw, ("x", "y", "r"), source, fld)
        return CircleSpec(number(raw["x"], source, f"{fld}.x"), number(raw["y"], source, f"{fld}.y"),
                          number(raw["r"], source, f"{fld}.r", positive=True))
    if kind == "polygon":
        pts = raw.get("points")
        if not isinstance(pts, list) or len(pts) < 3:
            raise InputError("must be a list of at least 3 [x, y] points", source, f"{fld}.points")
        out = []
        for j, p in enumerate(pts):
            if not isinstance(p, list) or len(p) != 2:
                raise InputError("must be an [x, y] pair", source, f"{fld}.points[{j}]")
            out.append((number(p[0], source, f"{fld}.points[{j}]"), number(p[1], source, f"{fld}.points[{j}]")))
        arr = np.asarray(out)
        if abs(polygon_signed_area(arr)) < 1e-6:
            raise InputError("polygon has no area", source, f"{fld}.points")
        if segments_intersect_properly(arr):
            raise InputError("polygon edges cross each other", source, f"{fld}.points")
        return PolygonSpec(tuple(out))
    raise InputError(f"unknown type {kind!r} (use rect, circle or polygon)", source, f"{fld}.type")


def parse_start(raw: Any, source: str, fld: str = "start") -> StartSpec:
    """The ``start`` field: x, y in metres, theta in degrees in the file (radians in the record)."""
    raw = _mapping(raw, source, fld)
    known_keys(raw, START_KEYS, source, fld)
    _required(raw, ("x", "y"), source, fld)
    return StartSpec(number(raw["x"], source, f"{fld}.x"), number(raw["y"], source, f"{fld}.y"),
                     math.radians(number(raw.get("theta", 0.0), source, f"{fld}.theta")))


def parse_starts(raw: Any, source: str) -> tuple[StartSpec, ...]:
    """The ``starts`` field: one ``start`` mapping per robot of a fleet, 1 to MAX_ROBOTS of them."""
    from basekit.team import MAX_ROBOTS

    if not isinstance(raw, list) or not 1 <= len(raw) <= MAX_ROBOTS:
        raise InputError(f"must be a list of 1 to {MAX_ROBOTS} start poses ({{x, y, theta}})", source, "starts")
    return tuple(parse_start(r, source, f"starts[{i}]") for i, r in enumerate(raw))


def parse_map(data: Any, source: str) -> MapFile:
    """Validate an already-read map mapping; every problem is an InputError naming ``source`` and the field."""
    if not isinstance(data, dict):
        raise InputError(f"top level must be a mapping, got {type(data).__name__}", source)
    known_keys(data, MAP_KEYS, source)
    name = data.get("name", os.path.splitext(os.path.basename(source))[0])
    if not isinstance(name, str):
        raise InputError("must be a string", source, "name")
    if not isinstance(data.get("description", ""), str):
        raise InputError("must be a string (free text)", source, "description")
    wrap = data.get("wrap", False)
    if not isinstance(wrap, bool):
        raise InputError(f"must be true or false, got {wrap!r}", source, "wrap")
    cell_size = parse_cell_size(data.get("cell_size", DEFAULT_CELL_SIZE), source)
    raw_obstacles = data.get("obstacles")
    if raw_obstacles is None:
        raw_obstacles = []
    if not isinstance(raw_obstacles, list):
        raise InputError("must be a list", source, "obstacles")
    if "grid" in data:
        grid = parse_grid(data["grid"], source)
    elif raw_obstacles:
        grid = (FREE_SYMBOL * GRID_SIZE,) * GRID_SIZE
    else:
        raise InputError(f"missing (a {GRID_SIZE}x{GRID_SIZE} character grid, or obstacle shapes)", source, "grid")
    obstacles = tuple(parse_shape(raw, source, f"obstacles[{i}]") for i, raw in enumerate(raw_obstacles))
    start = parse_start(data["start"], source) if data.get("start") is not None else None
    starts = parse_starts(data["starts"], source) if data.get("starts") is not None else ()
    moves = any(k in data for k in LIVING_KEYS) or any(
        isinstance(o, dict) and ("name" in o or "displace" in o) for o in raw_obstacles)
    living = {k: data[k] for k in ("obstacles", *LIVING_KEYS) if k in data} if moves else {}
    return MapFile(source=source, name=name, wrap=wrap, cell_size=cell_size, grid=grid, obstacles=obstacles,
                   start=start, living=living, starts=starts)

