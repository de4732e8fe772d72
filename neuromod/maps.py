"""Grid maps: loading the map YAML (the grid side of it) and generating random obstacle maps.

The YAML schema is shared with the physics room (docs/MAPS.md); this module
reads only ``grid`` and ``wrap`` and leaves the physical fields to robotsim.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from basekit.errors import InputError
from basekit.userfiles import read_yaml

SIZE = 10
FREE_SYMBOL = "."
OBSTACLE_SYMBOL = "#"


@dataclass(frozen=True)
class GridMap:
    """A 10x10 obstacle layout and its topology."""

    obstacles: np.ndarray  # bool (10, 10); row 0 is north
    wrap: bool  # True: torus (the paper); False: walled room
    name: str = "map"

    @property
    def n_free(self) -> int:
        return int(SIZE * SIZE - self.obstacles.sum())

    def to_yaml(self) -> str:
        rows = ["".join(OBSTACLE_SYMBOL if o else FREE_SYMBOL for o in row) for row in self.obstacles]
        lines = [f"name: {self.name}", f"wrap: {'true' if self.wrap else 'false'}", "cell_size: 0.4", "grid:"]
        return "\n".join(lines + [f'  - "{row}"' for row in rows]) + "\n"


def parse_grid(rows, source: str = "<map>") -> np.ndarray:
    """Turn the ``grid`` field (a list of strings or one block string) into an obstacle mask."""
    if isinstance(rows, str):
        rows = [r.strip() for r in rows.strip().splitlines()]
    if not isinstance(rows, list) or not all(isinstance(r, str) for r in rows):
        raise InputError("must be a list of 10 strings", source, "grid")
    if len(rows) != SIZE:
        raise InputError(f"has {len(rows)} rows, expected {SIZE}", source, "grid")
    mask = np.zeros((SIZE, SIZE), dtype=bool)
    for r, row in enumerate(rows):
        if len(row) != SIZE:
            raise InputError(f"row {r} has {len(row)} symbols, expected {SIZE}", source, "grid")
        for c, ch in enumerate(row):
            if ch == OBSTACLE_SYMBOL:
                mask[r, c] = True
            elif ch != FREE_SYMBOL:
                raise InputError(f"unknown symbol {ch!r} at row {r}, column {c} "
                                 f"(use '{FREE_SYMBOL}' free, '{OBSTACLE_SYMBOL}' obstacle)", source, "grid")
    return mask


def map_from_dict(data, source: str = "<map>") -> GridMap:
    if not isinstance(data, dict):
        raise InputError("not a YAML mapping of fields (see docs/MAPS.md)", source)
    wrap = data.get("wrap", False)
    if not isinstance(wrap, bool):
        raise InputError(f"must be true or false, got {wrap!r}", source, "wrap")
    if "grid" in data:
        mask = parse_grid(data["grid"], source)
    elif "obstacles" in data:
        # A room described only by continuous shapes: its grid version comes from the discretizer.
        mask = np.zeros((SIZE, SIZE), dtype=bool)
    else:
        raise InputError("missing (a 10x10 character grid)", source, "grid")
    if mask.all():
        raise InputError("has no free cell", source, "grid")
    name = data.get("name", Path(source).stem)
    return GridMap(obstacles=mask, wrap=wrap, name=str(name))


def load_map(path: str | Path) -> GridMap:
    """Read a map YAML file; every problem becomes an InputError naming the file and field."""
    return map_from_dict(read_yaml(path, error=InputError), str(path))


def random_map(n_obstacles: int, map_seed: int, wrap: bool = True, placement: str = "uniform") -> GridMap:
    """Place ``n_obstacles`` obstacle cells uniformly at random from ``map_seed``.

    placement "uniform" draws once (cells may be walled off, as the paper
    does not rule it out); "connected" redraws until all free cells are
    mutually reachable.
    """
    if not 0 <= n_obstacles < SIZE * SIZE:
        raise InputError(f"must be in [0, {SIZE * SIZE - 1}], got {n_obstacles}", None, "--obstacles")
    if placement not in ("uniform", "connected"):
        raise InputError(f"must be uniform or connected, got {placement!r}", None, "placement")
    rng = np.random.default_rng(np.random.SeedSequence([0x4D4150, map_seed]))
    for _ in range(10_000):
        mask = np.zeros(SIZE * SIZE, dtype=bool)
        mask[rng.choice(SIZE * SIZE, size=n_obstacles, replace=False)] = True
        mask = mask.reshape(SIZE, SIZE)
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
        for dr, dc in ((-1, 0), (0, 1), (1, 0), (0, -1)):
            nr, nc = r + dr, c + dc
            if wrap:
                nr %= SIZE
                nc %= SIZE
            elif not (0 <= nr < SIZE and 0 <= nc < SIZE):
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
