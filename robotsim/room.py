"""The physical room: walls, obstacle shapes, the 10x10 cell grid, and map loading.

A room is read from a map YAML (``docs/MAPS.md``) or from a ROS ``map_server``
occupancy map (see ``robotsim.ros_map``); either way it becomes a square of
``n_cells * cell_size`` metres with obstacles as shapes. Frames: x east, y
north, origin at the south-west corner; grid row 0 is the north wall.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
import pymunk

from basekit import mapfile
from basekit.cells import DIRECTIONS, GRID_SIZE
from basekit.errors import InputError
from robotsim.movers import with_living
from robotsim.ros_map import ros_room_parts
from robotsim.shapes import Circle, Rect, Shape, make_polygon

WALL_THICKNESS = 0.2
CELL_CLEARANCE = 0.005
"""Metres beyond the robot's radius that must be clear at a cell's centre for the cell to be free: keeps a
cell whose centre the robot only just fits in from counting as free (:meth:`Room.obstructed_cells`)."""
START_CLEARANCE = 0.01
"""Metres beyond the robot's radius that must be clear where a start rule puts a robot (:meth:`Room.default_start`,
``robotsim.starts.fleet_starts``) and that displaced furniture keeps clear of the starts
(``robotsim.world.World``)."""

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
    grid: tuple[str, ...] = ("." * GRID_SIZE,) * GRID_SIZE
    """The map's grid rows as written (row 0 north); ``#`` cells are also in :attr:`shapes`."""
    start: Pose | None = None
    """The robot's start pose from the map, or None to let :meth:`default_start` choose."""
    starts: tuple[Pose, ...] = ()
    """A fleet's start poses from the map (``starts[i]`` robot i), or empty for the fleet's start rule."""
    name: str = ""
    """Free-text room name."""
    source: str = ""
    """The file the room came from (used in error messages)."""
    wrap: bool = False
    """The map's ``wrap`` flag; physics always has walls, so it is kept only for reference."""
    n_cells: int = GRID_SIZE
    """Cells per side of the grid."""
    meta: dict = field(default_factory=dict, compare=False)
    """Loader-specific extras (e.g. a ROS map's resolution and origin)."""
    movers: tuple = ()
    """Moving obstacles (``robotsim.movers.Mover``); empty in a static room."""
    displaced: tuple = ()
    """Obstacle groups moved by a seeded amount each episode (``robotsim.movers.Displacement``)."""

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

    def obstructed_cells(self, robot_radius: float, clearance: float = CELL_CLEARANCE,
                         check_moves: bool = True) -> np.ndarray:
        """(n, n) bool, row 0 north: the cells a robot of ``robot_radius`` counts as OBSTRUCTED, the one meaning
        of an obstructed cell in the physical room (the grid version, the truth's cell codes, the pictures).

        A cell is obstructed when a disc of ``robot_radius + clearance`` at its centre would leave the room or
        touch an obstacle; with ``check_moves``, also when the robot cannot drive from its centre half-way
        towards a free neighbour (an obstacle corner that pinches the way between two free centres), so that
        every move between two free cells of the grid is one the robot can make. Computed once per room and
        arguments (a copy is returned).
        """
        key = (float(robot_radius), float(clearance), bool(check_moves))
        cache = self.__dict__.setdefault("_obstructed_cache", {})
        if key not in cache:
            cache[key] = self._obstructed_cells(robot_radius + clearance, check_moves)
        return cache[key].copy()

    def _obstructed_cells(self, radius: float, check_moves: bool) -> np.ndarray:
        n = self.n_cells
        blocked = np.zeros((n, n), dtype=bool)
        for r in range(n):
            for c in range(n):
                blocked[r, c] = not self.point_clear(*self.cell_center(r, c), radius)
        if not check_moves:
            return blocked
        pinched = blocked.copy()
        for d in DIRECTIONS:
            dx, dy = d.unit_xy
            for r in range(n):
                for c in range(n):
                    nr, nc = r + d.drow, c + d.dcol
                    if blocked[r, c] or not (0 <= nr < n and 0 <= nc < n) or blocked[nr, nc]:
                        continue
                    if not self._half_way_clear(*self.cell_center(r, c), dx, dy, radius):
                        pinched[r, c] = True
        return pinched

    def _half_way_clear(self, x: float, y: float, dx: float, dy: float, radius: float, step: float = 0.01) -> bool:
        half = 0.5 * self.cell_size
        n = int(np.ceil(half / step))
        return all(self.point_clear(x + dx * half * k / n, y + dy * half * k / n, radius) for k in range(1, n + 1))

    def on_floor(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Per room-frame point (arrays of x and y): whether it lies on the map's floor (inside the square, in no
        obstacle)."""
        size = self.size
        ok = (xs > 0.0) & (xs < size) & (ys > 0.0) & (ys < size)
        for shape in self.shapes:
            x0, y0, x1, y1 = shape.bounds()
            inside = np.flatnonzero(ok & (xs >= x0) & (xs <= x1) & (ys >= y0) & (ys <= y1))
            if len(inside):
                ok[inside] = ~shape.covers(xs[inside], ys[inside])
        return ok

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

        "Free" means a disc of ``radius`` plus START_CLEARANCE (1 cm) fits there.
        """
        if self.start is not None:
            return self.start
        order = sorted(
            ((r, c) for r in range(self.n_cells) for c in range(self.n_cells)),
            key=lambda rc: ((self.n_cells - 1 - rc[0]) ** 2 + rc[1] ** 2, -rc[0], rc[1]),
        )
        for r, c in order:
            x, y = self.cell_center(r, c)
            if self.point_clear(x, y, radius + START_CLEARANCE):
                return Pose(x, y, 0.0)
        raise InputError("no cell centre has room for the robot; give a start pose", self.source, "start")


# --------------------------------------------------------------------------- loading


def parse_start(raw: Any, source: str) -> Pose:
    """The map's ``start`` field as a :class:`Pose` (the schema is ``basekit.mapfile``'s)."""
    return Pose(*mapfile.parse_start(raw, source))


def _shape(spec: mapfile.ShapeSpec) -> Shape:
    if isinstance(spec, mapfile.RectSpec):
        return Rect(spec.x, spec.y, spec.w, spec.h, spec.angle)
    if isinstance(spec, mapfile.CircleSpec):
        return Circle(spec.x, spec.y, spec.r)
    return make_polygon(np.asarray(spec.points, dtype=np.float64))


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
    for fld, s in ([("start", room.start)] if room.start is not None else []) + [
            (f"starts[{i}]", p) for i, p in enumerate(room.starts)]:
        if not (0 <= s.x <= room.size and 0 <= s.y <= room.size):
            raise InputError(f"start ({s.x:g}, {s.y:g}) is outside the room", room.source, fld)


def room_from_map(spec: mapfile.MapFile) -> Room:
    """The physical room of a parsed map file: a box per ``#`` cell, then the ``obstacles`` shapes."""
    cell_size = spec.cell_size
    shapes: list[Shape] = []
    fields: list[str] = []
    for r, row in enumerate(spec.grid):
        for c, ch in enumerate(row):
            if ch == mapfile.OBSTACLE_SYMBOL:
                shapes.append(Rect((c + 0.5) * cell_size, (GRID_SIZE - 1 - r + 0.5) * cell_size, cell_size, cell_size))
                fields.append(f"grid[{r}][{c}]")
    for i, obstacle in enumerate(spec.obstacles):
        shapes.append(_shape(obstacle))
        fields.append(f"obstacles[{i}]")
    start = Pose(*spec.start) if spec.start is not None else None
    room = Room(cell_size=cell_size, shapes=tuple(shapes), grid=spec.grid, start=start, name=spec.name,
                source=spec.source, wrap=spec.wrap, starts=tuple(Pose(*p) for p in spec.starts))
    check_inside(room, fields)
    return with_living(room, spec.living) if spec.living else room


def load_room(path: str | os.PathLike) -> Room:
    """Load a room from a map YAML or a ROS ``map_server`` YAML (recognised by its ``image`` key)."""
    path = os.fspath(path)
    data = mapfile.read_yaml_mapping(path)
    if mapfile.is_ros_map(data):
        return room_from_ros_yaml(data, path)
    return room_from_map(mapfile.parse_map(data, path))


def room_from_ros_yaml(data: dict, source: str) -> Room:
    """A room from a ROS ``map_server`` YAML mapping (see ``robotsim.ros_map``) read from ``source``."""
    parts = ros_room_parts(data, source, GRID_SIZE)
    start = parse_start(data["start"], source) if data.get("start") is not None else None
    room = Room(cell_size=parts.cell_size, shapes=parts.shapes, start=start,
                name=str(data.get("name", os.path.splitext(os.path.basename(source))[0])), source=source,
                meta={"ros": parts.meta})
    check_inside(room, [f"image (pixel block {i})" for i in range(len(parts.shapes))])
    return room
