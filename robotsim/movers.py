"""The living-room part of a map: moving obstacles (``movers``) and displaced furniture (``displaced``).

A mover is a disc or an axis-aligned box whose centre follows a scripted
path or wanders in a region (``basekit.paths`` owns where it is at time t).
Displaced furniture is a named group of the map's obstacles that each
episode moves and turns by a seeded amount, so the room differs from the
map the robot was given. The schema is in docs/MAPS.md; this module parses
and validates it (every error names the file and the field) and draws the
seeded displacement. The physics of both is :mod:`robotsim.living`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from basekit.errors import InputError
from basekit.mapfile import known_keys, number
from basekit.paths import PATH_MODES, ScriptedPath, Wander
from robotsim.shapes import Circle, Polygon, Rect, Shape, make_polygon

MOVER_SHAPES = ("disc", "box")
MAX_MOVER_SPEED = 3.0
"""Fastest a mover may go (m/s): a person running indoors. Against the tick the simulation checks
``speed * dt`` too (``robotsim.config.MAX_MOVER_STEP_M``)."""
MIN_WANDER_SIDE = 0.1
"""Smallest side of a wander's region (m): a point-sized region would draw legs of no length for ever."""
DISPLACE_TRIES = 50
"""Draws of a displacement before a group is left where the map says (every draw left the room or
covered the robot's start)."""


@dataclass(frozen=True)
class Wandering:
    """A seeded wander: the centre goes in straight legs at ``speed`` to random points of ``region``."""

    region: tuple[float, float, float, float]
    speed: float


@dataclass(frozen=True)
class Mover:
    """One moving obstacle of a map.

    ``footprint`` is its shape centred on the origin (a :class:`Circle` or an
    axis-aligned :class:`Rect`); ``motion`` is a ``ScriptedPath`` or a
    :class:`Wandering` (seeded per episode, see :meth:`path`).
    """

    name: str
    footprint: Circle | Rect
    motion: ScriptedPath | Wandering
    where: str = ""
    """The map file and field it came from (``maps/x.yaml: movers[1]``), for errors met while it moves."""

    def path(self, seed) -> ScriptedPath | Wander:
        """Where the mover's centre is at time t this episode: ``.position(t)`` (``seed`` feeds a wander only)."""
        if isinstance(self.motion, Wandering):
            return Wander(self.motion.region, self.motion.speed, seed, where=f"{self.where}.wander")
        return self.motion

    @property
    def top_speed(self) -> float:
        """Its fastest speed along its script (m/s)."""
        return self.motion.speed if isinstance(self.motion, Wandering) else max(self.motion.speeds)

    @property
    def half_extent(self) -> tuple[float, float]:
        """Half its width and height (m)."""
        return _half(self.footprint)

    def clearance(self, at: tuple[float, float], point: tuple[float, float]) -> float:
        """Distance (m) from ``point`` to the mover's outline when its centre is ``at`` (negative inside)."""
        dx, dy = point[0] - at[0], point[1] - at[1]
        f = self.footprint
        if isinstance(f, Circle):
            return math.hypot(dx, dy) - f.r
        qx, qy = abs(dx) - f.w / 2, abs(dy) - f.h / 2
        return math.hypot(max(qx, 0.0), max(qy, 0.0)) + min(max(qx, qy), 0.0)

    def placed(self, at: tuple[float, float]) -> Circle | Rect:
        """Its footprint with the centre at ``at`` (room frame)."""
        f = self.footprint
        if isinstance(f, Circle):
            return Circle(float(at[0]), float(at[1]), f.r)
        return Rect(float(at[0]), float(at[1]), f.w, f.h)


@dataclass(frozen=True)
class Displacement:
    """A named group of the map's obstacles (indices into ``Room.shapes``) moved as one piece each episode.

    The group turns by up to ``max_rotate`` radians about the centre of its
    bounding box and its centre shifts by up to ``max_shift`` metres, both
    uniform (the shift uniform over the disc).
    """

    name: str
    indices: tuple[int, ...]
    max_shift: float
    max_rotate: float


# --------------------------------------------------------------------------- parsing


def _mapping(value: Any, source: str, fld: str, known: tuple[str, ...]) -> dict:
    if not isinstance(value, dict):
        raise InputError(f"must be a mapping, got {type(value).__name__}", source, fld)
    known_keys(value, known, source, fld)
    return value


def _speed(value: Any, source: str, fld: str) -> float:
    v = number(value, source, fld, positive=True)
    if v > MAX_MOVER_SPEED:
        raise InputError(f"must be at most {MAX_MOVER_SPEED:g} m/s (docs/LIMITS.md), got {value!r}", source, fld)
    return v


def _required(raw: dict, key: str, source: str, fld: str):
    if key not in raw:
        raise InputError("missing", source, f"{fld}.{key}")
    return raw[key]


def _point(value: Any, source: str, fld: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise InputError(f"must be an [x, y] pair, got {value!r}", source, fld)
    return (number(value[0], source, fld), number(value[1], source, fld))


def _inside(centre: tuple[float, float], half: tuple[float, float], size: float) -> bool:
    tol = 1e-3  # as for the map's obstacles: touching a wall is inside
    return (half[0] - tol <= centre[0] <= size - half[0] + tol) and (half[1] - tol <= centre[1] <= size - half[1] + tol)


def _half(footprint: Circle | Rect) -> tuple[float, float]:
    return (footprint.r, footprint.r) if isinstance(footprint, Circle) else (footprint.w / 2, footprint.h / 2)


def _footprint(raw: dict, source: str, fld: str) -> Circle | Rect:
    kind = _required(raw, "shape", source, fld)
    if kind == "disc":
        return Circle(0.0, 0.0, number(_required(raw, "r", source, fld), source, f"{fld}.r", positive=True))
    if kind == "box":
        return Rect(0.0, 0.0, number(_required(raw, "w", source, fld), source, f"{fld}.w", positive=True),
                    number(_required(raw, "h", source, fld), source, f"{fld}.h", positive=True))
    raise InputError(f"unknown shape {kind!r} (use {' or '.join(MOVER_SHAPES)})", source, f"{fld}.shape")


def _scripted(raw: Any, source: str, fld: str, half, size: float) -> ScriptedPath:
    raw = _mapping(raw, source, fld, ("waypoints", "speed", "speeds", "mode"))
    points = _required(raw, "waypoints", source, fld)
    if not isinstance(points, list) or len(points) < 2:
        raise InputError("must be a list of at least 2 [x, y] points", source, f"{fld}.waypoints")
    waypoints = []
    for j, p in enumerate(points):
        w = _point(p, source, f"{fld}.waypoints[{j}]")
        if not _inside(w, half, size):
            # The room is convex, so legs between waypoints inside it stay inside.
            raise InputError(f"({w[0]:g}, {w[1]:g}) takes the mover outside the {size:g} m room",
                            source, f"{fld}.waypoints[{j}]")
        waypoints.append(w)
    if ("speed" in raw) == ("speeds" in raw):
        raise InputError("give exactly one of speed (every leg) or speeds (one per leg)", source, fld)
    if "speed" in raw:
        speeds = [_speed(raw["speed"], source, f"{fld}.speed")]
    else:
        if not isinstance(raw["speeds"], list) or not raw["speeds"]:
            raise InputError("must be a non-empty list of speeds", source, f"{fld}.speeds")
        speeds = [_speed(v, source, f"{fld}.speeds[{j}]") for j, v in enumerate(raw["speeds"])]
    mode = raw.get("mode", "loop")
    if mode not in PATH_MODES:
        raise InputError(f"unknown mode {mode!r} (use {' or '.join(PATH_MODES)})", source, f"{fld}.mode")
    try:
        return ScriptedPath(tuple(waypoints), tuple(speeds), mode)
    except ValueError as exc:  # speeds that do not match the legs, a path that stands still
        raise InputError(str(exc), source, fld) from None


def _wandering(raw: Any, source: str, fld: str, half, size: float) -> Wandering:
    raw = _mapping(raw, source, fld, ("region", "speed"))
    region = _required(raw, "region", source, fld)
    if not isinstance(region, list) or len(region) != 4:
        raise InputError("must be [x_min, y_min, x_max, y_max]", source, f"{fld}.region")
    x0, y0, x1, y1 = (number(v, source, f"{fld}.region") for v in region)
    if not (x1 > x0 and y1 > y0):
        raise InputError("must be [x_min, y_min, x_max, y_max] with max > min", source, f"{fld}.region")
    if min(x1 - x0, y1 - y0) < MIN_WANDER_SIDE:
        raise InputError(f"is {x1 - x0:g} x {y1 - y0:g} m; a wander's region must be at least {MIN_WANDER_SIDE:g} m "
                         "a side (docs/LIMITS.md)", source, f"{fld}.region")
    if not (_inside((x0, y0), half, size) and _inside((x1, y1), half, size)):
        raise InputError(f"takes the mover outside the {size:g} m room (the region is where its centre goes)",
                        source, f"{fld}.region")
    speed = _speed(_required(raw, "speed", source, fld), source, f"{fld}.speed")
    return Wandering((x0, y0, x1, y1), speed)


def parse_movers(data: dict, source: str, size: float) -> tuple[Mover, ...]:
    """The map's ``movers`` list (docs/MAPS.md), validated against a room ``size`` metres square."""
    raw = data.get("movers")
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise InputError("must be a list", source, "movers")
    movers = []
    for i, entry in enumerate(raw):
        fld = f"movers[{i}]"
        entry = _mapping(entry, source, fld, ("name", "shape", "r", "w", "h", "path", "wander"))
        name = entry.get("name", f"mover {i}")
        if not isinstance(name, str):
            raise InputError("must be a string", source, f"{fld}.name")
        footprint = _footprint(entry, source, fld)
        half = _half(footprint)
        if ("path" in entry) == ("wander" in entry):
            raise InputError("give exactly one of path or wander", source, fld)
        if "path" in entry:
            motion = _scripted(entry["path"], source, f"{fld}.path", half, size)
        else:
            motion = _wandering(entry["wander"], source, f"{fld}.wander", half, size)
        movers.append(Mover(name, footprint, motion, f"{source}: {fld}"))
    return tuple(movers)


def _displace_fields(raw: Any, source: str, fld: str, known: tuple[str, ...]) -> tuple[float, float]:
    raw = _mapping(raw, source, fld, known)
    shift = number(raw.get("max_shift", 0.0), source, f"{fld}.max_shift", nonneg=True)
    rotate = number(raw.get("max_rotate_deg", 0.0), source, f"{fld}.max_rotate_deg", nonneg=True)
    if rotate > 180:
        raise InputError(f"must be <= 180, got {rotate:g}", source, f"{fld}.max_rotate_deg")
    return shift, math.radians(rotate)


def parse_displaced(data: dict, source: str, first_obstacle: int) -> tuple[Displacement, ...]:
    """Named obstacle groups to displace: per obstacle ``name`` + ``displace``, or the top-level ``displaced`` list.

    ``first_obstacle`` is the index in ``Room.shapes`` of ``obstacles[0]``
    (the grid's ``#`` boxes come first).
    """
    obstacles = data.get("obstacles") or []
    groups: dict[str, list[int]] = {}
    settings: dict[str, tuple[tuple[float, float], str]] = {}
    for i, raw in enumerate(obstacles if isinstance(obstacles, list) else []):
        if not isinstance(raw, dict) or ("name" not in raw and "displace" not in raw):
            continue
        fld = f"obstacles[{i}]"
        name = raw.get("name")
        if not isinstance(name, str) or not name:
            raise InputError("must be a non-empty string (a displaced obstacle needs a name)", source, f"{fld}.name")
        groups.setdefault(name, []).append(first_obstacle + i)
        if "displace" in raw:
            got = _displace_fields(raw["displace"], source, f"{fld}.displace", ("max_shift", "max_rotate_deg"))
            if name in settings and settings[name][0] != got:
                raise InputError(f"differs from {settings[name][1]} of the same piece {name!r}", source,
                                f"{fld}.displace")
            settings[name] = (got, f"{fld}.displace")
    listed = data.get("displaced")
    if listed is not None:
        if not isinstance(listed, list):
            raise InputError("must be a list", source, "displaced")
        for j, raw in enumerate(listed):
            fld = f"displaced[{j}]"
            got = _displace_fields(raw, source, fld, ("name", "max_shift", "max_rotate_deg"))
            name = raw.get("name")
            if not isinstance(name, str) or not name:
                raise InputError(f"must be the name (a string) of a group of obstacles, got {name!r}", source,
                                 f"{fld}.name")
            if name not in groups:
                raise InputError(f"no obstacle is named {name!r}", source, f"{fld}.name")
            if name in settings:
                raise InputError(f"{name!r} is displaced already by {settings[name][1]}", source, f"{fld}.name")
            settings[name] = (got, fld)
    return tuple(Displacement(name, tuple(groups[name]), *got) for name, (got, _) in settings.items())


def with_living(room, data: dict):
    """``room`` with the map's movers and displaced furniture (the room parser's hook; docs/MAPS.md)."""
    n_grid = sum(row.count("#") for row in room.grid)
    movers = parse_movers(data, room.source, room.size)
    displaced = parse_displaced(data, room.source, n_grid)
    if not movers and not displaced:
        return room
    return replace(room, movers=movers, displaced=displaced)


# --------------------------------------------------------------------------- displacement


def _turned(shape: Shape, c: float, s: float, pivot, shift) -> Shape:
    """``shape`` turned by the angle of (cos, sin) = (c, s) about ``pivot``, then moved by ``shift``."""
    px, py = pivot

    def move(x, y):
        dx, dy = x - px, y - py
        return px + c * dx - s * dy + shift[0], py + s * dx + c * dy + shift[1]

    if isinstance(shape, Circle):
        return Circle(*move(shape.x, shape.y), shape.r)
    if isinstance(shape, Rect):
        return Rect(*move(shape.x, shape.y), shape.w, shape.h, shape.angle + math.atan2(s, c))
    if isinstance(shape, Polygon):
        return make_polygon(np.array([move(x, y) for x, y in shape.points]))
    raise TypeError(f"unknown shape {shape!r}")  # pragma: no cover - Shape is a closed union


def displace(room, rng: np.random.Generator, keep_clear=()) -> tuple[Shape, ...]:
    """The room's shapes with every displaced group moved and turned by a draw from ``rng``.

    A draw that would take a piece outside the room, or put it within a
    disc of ``keep_clear``, each ``(x, y, radius)`` (the robots at their starts), is drawn again,
    up to :data:`DISPLACE_TRIES` times; after that the piece stays where the
    map says. Each group takes its draws in map order from ``rng``.
    """
    shapes = list(room.shapes)
    size = room.size
    for d in room.displaced:
        parts = [shapes[k] for k in d.indices]
        bounds = np.array([p.bounds() for p in parts])
        lo, hi = bounds[:, :2].min(axis=0), bounds[:, 2:].max(axis=0)
        pivot = (0.5 * float(lo[0] + hi[0]), 0.5 * float(lo[1] + hi[1]))
        for _ in range(DISPLACE_TRIES):
            u = [float(v) for v in rng.random(3)]
            a = d.max_rotate * (2 * u[0] - 1)
            r, phi = d.max_shift * math.sqrt(u[1]), 2 * math.pi * u[2]
            moved = [_turned(p, math.cos(a), math.sin(a), pivot, (r * math.cos(phi), r * math.sin(phi)))
                     for p in parts]
            if all(_fits(p, size) for p in moved) and not any(
                    _covers_disc(p, disc) for p in moved for disc in keep_clear):
                for k, p in zip(d.indices, moved):
                    shapes[k] = p
                break
    return tuple(shapes)


def _fits(shape: Shape, size: float) -> bool:
    x0, y0, x1, y1 = shape.bounds()
    tol = 1e-3
    return x0 >= -tol and y0 >= -tol and x1 <= size + tol and y1 <= size + tol


def _covers_disc(shape: Shape, disc: tuple[float, float, float]) -> bool:
    """True if ``shape`` comes within ``disc`` (x, y, r): tested on its outline and its inside."""
    x, y, r = disc
    if isinstance(shape, Circle):
        return math.hypot(shape.x - x, shape.y - y) < shape.r + r
    if shape.covers(np.array([x]), np.array([y]))[0]:
        return True
    pts = shape.outline()
    a, b = pts, np.roll(pts, -1, axis=0)
    e = b - a
    t = np.clip(((x - a[:, 0]) * e[:, 0] + (y - a[:, 1]) * e[:, 1]) / np.maximum((e ** 2).sum(axis=1), 1e-300), 0, 1)
    d = np.hypot(a[:, 0] + t * e[:, 0] - x, a[:, 1] + t * e[:, 1] - y)
    return bool(d.min() < r)
