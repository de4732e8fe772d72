"""The physical room: walls, obstacle shapes, the 10x10 cell grid, and map loading.

A room is read from a map YAML (``docs/MAPS.md``) or from a ROS ``map_server``
occupancy map (see ``robotsim.ros_map``); either way it becomes a square of
``n_cells * cell_size`` metres with obstacles as shapes. Frames: x east, y
north, origin at the south-west corner; grid row 0 is the north wall.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
import pymunk

from basekit.errors import InputError
from basekit.userfiles import read_yaml
from robotsim.mapfields import number, parse_cell_size
from robotsim.ros_map import ros_room_parts
from robotsim.shapes import Circle, Rect, Shape, make_polygon, segments_intersect_properly

N_CELLS = 10
DEFAULT_CELL_SIZE = 0.4
WALL_THICKNESS = 0.2

# Collision types and filter categories shared by room and robot.
COLLISION_OBSTACLE = 1
COLLISION_ROBOT = 2
COLLISION_BUMPER = 3
CATEGORY_OBSTACLE = 0b001
CATEGORY_ROBOT = 0b010
CATEGORY_BUMPER = 0b100
OBSTACLE_FILTER = pymunk.ShapeFilter(categories=CATEGORY_ROBOT, mask=CATEGORY_OBSTACLE)
"""A query filter that sees walls and obstacles only (never the robot's own shapes)."""


class Pose(NamedTuple):
    """A planar pose in the room frame: metres and radians (theta from east, counter-clockwise)."""

    x: float
    y: float
    theta: float


@dataclass(frozen=True)
class Room:
    """A walled square room with obstacles.

    Build one with :func:`load_room` (or directly, for tests). The pymunk
    space exposed as :attr:`space` holds only the static geometry and is meant
    for queries; every :class:`robotsim.sim.Simulation` builds its own space
    with :meth:`build_space` so simulations never share state.
    """

    cell_size: float
    """Metres per grid cell; the room is ``n_cells * cell_size`` square."""
    shapes: tuple[Shape, ...] = ()
    """Every obstacle, including the boxes made from ``#`` cells (walls are implicit)."""
    grid: tuple[str, ...] = ("." * N_CELLS,) * N_CELLS
    """The map's grid rows as written (row 0 north); ``#`` cells are also in :attr:`shapes`."""
    start: Pose | None = None
    """The robot's start pose from the map, or None to let :meth:`default_start` choose."""
    name: str = ""
    """Free-text room name."""
    source: str = ""
    """The file the room came from (used in error messages)."""
    wrap: bool = False
    """The map's ``wrap`` flag; physics always has walls, so it is kept only for reference."""
    n_cells: int = N_CELLS
    """Cells per side of the grid."""
    meta: dict = field(default_factory=dict, compare=False)
    """Loader-specific extras (e.g. a ROS map's resolution and origin)."""

    @property
    def size(self) -> float:
        """Side length of the room in metres."""
        return self.n_cells * self.cell_size

    def build_space(self) -> pymunk.Space:
        """A fresh pymunk space with the walls and obstacles as static shapes."""
        space = pymunk.Space()
        # The default slop (0.1) would let the robot sink 10 cm into a wall.
        space.collision_slop = 0.002
        space.iterations = 10
        body = space.static_body
        shapes: list[pymunk.Shape] = []
        size, t = self.size, WALL_THICKNESS
        # Thick boxes outside the room rather than thin segments: a fast body
        # cannot tunnel through them, and rays stop at the inner face.
        for cx, cy, w, h in (
            (size / 2, -t / 2, size + 2 * t, t),
            (size / 2, size + t / 2, size + 2 * t, t),
            (-t / 2, size / 2, t, size + 2 * t),
            (size + t / 2, size / 2, t, size + 2 * t),
        ):
            shapes.extend(Rect(cx, cy, w, h).pymunk_shapes(body))
        for shape in self.shapes:
            shapes.extend(shape.pymunk_shapes(body))
        for s in shapes:
            s.friction = 0.5
            s.elasticity = 0.0
            s.collision_type = COLLISION_OBSTACLE
            s.filter = pymunk.ShapeFilter(categories=CATEGORY_OBSTACLE)
        space.add(*shapes)
        return space

    @cached_property
    def space(self) -> pymunk.Space:
        """The static geometry as a pymunk space, for occupancy and ray queries."""
        return self.build_space()

    def point_clear(self, x: float, y: float, radius: float = 0.0) -> bool:
        """True if a disc of ``radius`` at (x, y) lies inside the room and touches no obstacle."""
        if not (radius <= x <= self.size - radius and radius <= y <= self.size - radius):
            return False
        # A hair of extra reach: chipmunk's bounding-box prefilter misses points
        # lying exactly on a shape's corner, and touching counts as not clear.
        hit = self.space.point_query_nearest((x, y), radius + 1e-6, OBSTACLE_FILTER)
        return hit is None or hit.distance > radius

    def cell_center(self, row: int, col: int) -> tuple[float, float]:
        """Centre of grid cell (row, col) in metres (row 0 is north)."""
        return ((col + 0.5) * self.cell_size, (self.n_cells - 1 - row + 0.5) * self.cell_size)

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """The (row, col) of the cell containing (x, y), clamped to the grid."""
        col = min(self.n_cells - 1, max(0, int(x // self.cell_size)))
        row = min(self.n_cells - 1, max(0, self.n_cells - 1 - int(y // self.cell_size)))
        return row, col

    def occupancy(self, resolution: float) -> np.ndarray:
        """Boolean raster, True where a pixel centre lies in an obstacle.

        Row 0 of the array is the SOUTH edge (array[iy, ix] at
        ``((ix + 0.5) * res, (iy + 0.5) * res)``); :mod:`robotsim.render`
        flips it for display.
        """
        n = int(round(self.size / resolution))
        centres = (np.arange(n) + 0.5) * resolution
        xs, ys = np.meshgrid(centres, centres)
        occ = np.zeros((n, n), dtype=bool)
        for shape in self.shapes:
            x0, y0, x1, y1 = shape.bounds()
            ix0, ix1 = max(0, int(x0 / resolution) - 1), min(n, int(x1 / resolution) + 2)
            iy0, iy1 = max(0, int(y0 / resolution) - 1), min(n, int(y1 / resolution) + 2)
            if ix0 >= ix1 or iy0 >= iy1:
                continue
            occ[iy0:iy1, ix0:ix1] |= shape.covers(xs[iy0:iy1, ix0:ix1], ys[iy0:iy1, ix0:ix1])
        return occ

    def free_mask(self, pixels_per_cell: int = 20) -> np.ndarray:
        """Boolean floor raster (True = floor), the same grid the dirt field uses (row 0 south)."""
        return ~self.occupancy(self.cell_size / pixels_per_cell)

    def default_start(self, radius: float) -> Pose:
        """The map's start pose, or else the centre of the free cell nearest the south-west corner.

        "Free" means a disc of ``radius`` plus 1 cm fits there.
        """
        if self.start is not None:
            return self.start
        order = sorted(
            ((r, c) for r in range(self.n_cells) for c in range(self.n_cells)),
            key=lambda rc: ((self.n_cells - 1 - rc[0]) ** 2 + rc[1] ** 2, -rc[0], rc[1]),
        )
        for r, c in order:
            x, y = self.cell_center(r, c)
            if self.point_clear(x, y, radius + 0.01):
                return Pose(x, y, 0.0)
        raise InputError("no cell centre has room for the robot; give a start pose", self.source, "start")


# --------------------------------------------------------------------------- loading


def read_yaml_mapping(path: str) -> dict:
    """A size-limited UTF-8 YAML mapping (no aliases, bounded nesting); every failure is a InputError."""
    data = read_yaml(path, error=InputError)
    if not isinstance(data, dict):
        raise InputError(f"top level must be a mapping, got {type(data).__name__}", path)
    return data


def _mapping(value: Any, source: str, fld: str) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"must be a mapping, got {type(value).__name__}", source, fld)
    return value


def _parse_grid(raw: Any, source: str) -> tuple[str, ...]:
    if not isinstance(raw, list) or len(raw) != N_CELLS:
        raise InputError(f"must be a list of exactly {N_CELLS} rows", source, "grid")
    rows = []
    for i, row in enumerate(raw):
        if not isinstance(row, str) or len(row) != N_CELLS:
            raise InputError(f"must be a string of exactly {N_CELLS} symbols", source, f"grid[{i}]")
        bad = set(row) - {".", "#"}
        if bad:
            raise InputError(f"unknown symbol(s) {''.join(sorted(bad))!r} (use '.' or '#')", source, f"grid[{i}]")
        rows.append(row)
    return tuple(rows)


def parse_shape(raw: Any, source: str, fld: str) -> Shape:
    """One ``obstacles`` entry: rect, circle or polygon (angles in degrees in the file)."""
    raw = _mapping(raw, source, fld)
    kind = raw.get("type")
    if kind == "rect":
        for key in ("x", "y", "w", "h"):
            if key not in raw:
                raise InputError("missing", source, f"{fld}.{key}")
        return Rect(
            number(raw["x"], source, f"{fld}.x"),
            number(raw["y"], source, f"{fld}.y"),
            number(raw["w"], source, f"{fld}.w", positive=True),
            number(raw["h"], source, f"{fld}.h", positive=True),
            math.radians(number(raw.get("angle", 0.0), source, f"{fld}.angle")),
        )
    if kind == "circle":
        for key in ("x", "y", "r"):
            if key not in raw:
                raise InputError("missing", source, f"{fld}.{key}")
        return Circle(
            number(raw["x"], source, f"{fld}.x"),
            number(raw["y"], source, f"{fld}.y"),
            number(raw["r"], source, f"{fld}.r", positive=True),
        )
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
        area = 0.5 * abs(float(np.dot(arr[:, 0], np.roll(arr[:, 1], -1)) - np.dot(np.roll(arr[:, 0], -1), arr[:, 1])))
        if area < 1e-6:
            raise InputError("polygon has no area", source, f"{fld}.points")
        if segments_intersect_properly(arr):
            raise InputError("polygon edges cross each other", source, f"{fld}.points")
        return make_polygon(arr)
    raise InputError(f"unknown type {kind!r} (use rect, circle or polygon)", source, f"{fld}.type")


def parse_start(raw: Any, source: str) -> Pose:
    raw = _mapping(raw, source, "start")
    for key in ("x", "y"):
        if key not in raw:
            raise InputError("missing", source, f"start.{key}")
    return Pose(
        number(raw["x"], source, "start.x"),
        number(raw["y"], source, "start.y"),
        math.radians(number(raw.get("theta", 0.0), source, "start.theta")),
    )


def check_inside(room: Room, fields: list[str]) -> None:
    """Every shape must lie inside the room (1 mm tolerance for shapes touching a wall)."""
    tol = 1e-3
    for shape, fld in zip(room.shapes, fields):
        x0, y0, x1, y1 = shape.bounds()
        if x0 < -tol or y0 < -tol or x1 > room.size + tol or y1 > room.size + tol:
            raise InputError(
                f"shape reaches outside the {room.size:g} m room (bounds {x0:.3f},{y0:.3f} .. {x1:.3f},{y1:.3f})",
                room.source,
                fld,
            )
    if room.start is not None:
        s = room.start
        if not (0 <= s.x <= room.size and 0 <= s.y <= room.size):
            raise InputError(f"start ({s.x:g}, {s.y:g}) is outside the room", room.source, "start")


def room_from_mapping(data: dict, source: str) -> Room:
    """Build a room from an already-parsed map mapping (the YAML schema of docs/MAPS.md)."""
    name = data.get("name", os.path.splitext(os.path.basename(source))[0])
    if not isinstance(name, str):
        raise InputError("must be a string", source, "name")
    wrap = data.get("wrap", False)
    if not isinstance(wrap, bool):
        raise InputError(f"must be true or false, got {wrap!r}", source, "wrap")
    cell_size = parse_cell_size(data.get("cell_size", DEFAULT_CELL_SIZE), source)
    if "grid" not in data:
        raise InputError("missing", source, "grid")
    grid = _parse_grid(data["grid"], source)
    shapes: list[Shape] = []
    fields: list[str] = []
    for r, row in enumerate(grid):
        for c, ch in enumerate(row):
            if ch == "#":
                cx = (c + 0.5) * cell_size
                cy = (N_CELLS - 1 - r + 0.5) * cell_size
                shapes.append(Rect(cx, cy, cell_size, cell_size))
                fields.append(f"grid[{r}][{c}]")
    obstacles = data.get("obstacles", [])
    if obstacles is None:
        obstacles = []
    if not isinstance(obstacles, list):
        raise InputError("must be a list", source, "obstacles")
    for i, raw in enumerate(obstacles):
        shapes.append(parse_shape(raw, source, f"obstacles[{i}]"))
        fields.append(f"obstacles[{i}]")
    start = parse_start(data["start"], source) if data.get("start") is not None else None
    room = Room(cell_size=cell_size, shapes=tuple(shapes), grid=grid, start=start, name=name,
                source=source, wrap=wrap)
    check_inside(room, fields)
    return room


def load_room(path: str | os.PathLike) -> Room:
    """Load a room from a map YAML or a ROS ``map_server`` YAML (recognised by its ``image`` key)."""
    path = os.fspath(path)
    data = read_yaml_mapping(path)
    if "image" in data:
        return room_from_ros_yaml(data, path)
    return room_from_mapping(data, path)


def room_from_ros_yaml(data: dict, source: str) -> Room:
    """A room from a ROS ``map_server`` YAML mapping (see ``robotsim.ros_map``) read from ``source``."""
    parts = ros_room_parts(data, source, N_CELLS)
    start = parse_start(data["start"], source) if data.get("start") is not None else None
    room = Room(cell_size=parts.cell_size, shapes=parts.shapes, start=start,
                name=str(data.get("name", os.path.splitext(os.path.basename(source))[0])), source=source,
                meta={"ros": parts.meta})
    check_inside(room, [f"image (pixel block {i})" for i in range(len(parts.shapes))])
    return room
