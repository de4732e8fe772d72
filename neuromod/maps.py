"""Grid maps: the grid model's view of a map file, and random obstacle maps.

The map file's schema and its one parser are ``basekit.mapfile`` (docs/MAPS.md);
this module turns the parsed record into a :class:`GridMap`, refusing a room
the grid cannot represent faithfully (continuous ``obstacles`` shapes): the
discretizer's transfer command rasterises such a room instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from basekit import mapfile
from basekit.cells import GRID_SIZE, MOVES
from basekit.errors import InputError
from basekit.streams import MAP_DRAW

RASTERISING_COMMAND = "python -m discretizer transfer --map"
"""The command that trains on a room's rasterised grid (named when a map with shapes is refused)."""


@dataclass(frozen=True)
class GridMap:
    """A GRID_SIZE x GRID_SIZE obstacle layout and its topology."""

    obstacles: np.ndarray  # bool (GRID_SIZE, GRID_SIZE); row 0 is north
    wrap: bool  # True: torus (the paper); False: walled room
    name: str = "map"

    @property
    def n_free(self) -> int:
        return int(GRID_SIZE * GRID_SIZE - self.obstacles.sum())


def empty_map(wrap: bool, name: str = "empty") -> GridMap:
    """The grid with no obstacle."""
    return GridMap(np.zeros((GRID_SIZE, GRID_SIZE), dtype=bool), wrap, name)


def _refusal(what: str, source: str) -> str:
    return f"{what}; to train on this room's rasterised grid run `{RASTERISING_COMMAND} {source}`"


def grid_map_of(spec: mapfile.MapFile) -> GridMap:
    """The grid model of a parsed map file; refuses a room with continuous obstacle shapes."""
    if spec.obstacles:
        raise InputError(_refusal(f"continuous shapes the {GRID_SIZE}x{GRID_SIZE} grid cannot represent", spec.source),
                         spec.source, "obstacles")
    if spec.living:
        field = next((k for k in mapfile.LIVING_KEYS if k in spec.living), "obstacles")
        raise InputError(_refusal("moving or displaced obstacles, which the static grid model does not have "
                                  "(neuromod.env_dynamic is the grid with movers)", spec.source), spec.source, field)
    mask = spec.obstacle_mask
    if mask.all():
        raise InputError("has no free cell", spec.source, "grid")
    return GridMap(obstacles=mask, wrap=spec.wrap, name=spec.name)


def load_map(path: str | Path) -> GridMap:
    """Read a map YAML file; every problem becomes an InputError naming the file and field."""
    path = str(path)
    data = mapfile.read_yaml_mapping(path)
    if mapfile.is_ros_map(data):
        raise InputError(_refusal("a ROS occupancy map, which the grid model does not read", path), path, "image")
    return grid_map_of(mapfile.parse_map(data, path))


def as_grid_map(grid_map: GridMap | str | Path | None) -> GridMap:
    """A map as the environments take it: None is the empty walled room, a path is loaded."""
    if grid_map is None:
        return empty_map(wrap=False, name="empty_room")
    return grid_map if isinstance(grid_map, GridMap) else load_map(grid_map)


PLACEMENTS = ("uniform", "connected")
"""How :func:`random_map` places obstacles (``--placement``): anywhere, or only layouts whose free cells connect."""


def random_map(n_obstacles: int, map_seed: int, wrap: bool = True, placement: str = "uniform") -> GridMap:
    """Place ``n_obstacles`` obstacle cells uniformly at random from ``map_seed``.

    placement "uniform" draws once (cells may be walled off, as the paper
    does not rule it out); "connected" redraws until all free cells are
    mutually reachable.
    """
    if not 0 <= n_obstacles < GRID_SIZE * GRID_SIZE:
        raise InputError(f"must be in [0, {GRID_SIZE * GRID_SIZE - 1}], got {n_obstacles}", None, "--obstacles")
    if placement not in PLACEMENTS:
        raise InputError(f"must be {' or '.join(PLACEMENTS)}, got {placement!r}", None, "placement")
    rng = np.random.default_rng(np.random.SeedSequence([MAP_DRAW, map_seed]))
    for _ in range(10_000):
        mask = np.zeros(GRID_SIZE * GRID_SIZE, dtype=bool)
        mask[rng.choice(GRID_SIZE * GRID_SIZE, size=n_obstacles, replace=False)] = True
        mask = mask.reshape(GRID_SIZE, GRID_SIZE)
        if placement == "uniform" or _all_free_connected(mask, wrap):
            return GridMap(obstacles=mask, wrap=wrap, name=f"random{n_obstacles}_seed{map_seed}")
    raise InputError("could not draw a connected map", None, "placement")


def reachable(obstacles: np.ndarray, wrap: bool, start: tuple[int, int]) -> np.ndarray:
    """Cells reachable from ``start`` by N/E/S/W moves (breadth-first)."""
    seen = np.zeros_like(obstacles, dtype=bool)
    stack = [start]
    seen[start] = True
    while stack:
        r, c = stack.pop()
        for dr, dc in MOVES:
            nr, nc = r + dr, c + dc
            if wrap:
                nr %= GRID_SIZE
                nc %= GRID_SIZE
            elif not (0 <= nr < GRID_SIZE and 0 <= nc < GRID_SIZE):
                continue
            if not obstacles[nr, nc] and not seen[nr, nc]:
                seen[nr, nc] = True
                stack.append((nr, nc))
    return seen


def _all_free_connected(obstacles: np.ndarray, wrap: bool) -> bool:
    free = np.argwhere(~obstacles)
    if len(free) == 0:
        return False
    return int(reachable(obstacles, wrap, tuple(free[0])).sum()) == len(free)
