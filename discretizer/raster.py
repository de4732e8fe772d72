"""A continuous room as the paper's 10x10 ternary cells.

Thresholds (documented in docs/BRIDGE.md):

- a cell is OBSTRUCTED when the robot cannot sit at its centre: a disc of the
  robot's radius plus ``clearance`` there would leave the room or touch an
  obstacle; or when it cannot drive from its centre half-way to a free
  neighbour (so every grid move between free cells is physically possible);
- a free cell is DIRTY when more than ``basekit.cells.DIRTY_THRESHOLD`` of
  its floor is still dirty (``basekit.cells.ternary_cells``).
"""

from __future__ import annotations

import numpy as np

from basekit.cells import DIRECTIONS
from neuromod.maps import GridMap

CLEARANCE = 0.005  # metres; keeps a cell whose centre the robot only just fits in from counting as free


def _half_way_clear(room, x, y, dx, dy, radius, step=0.01) -> bool:
    """True if the robot can drive from (x, y) half a cell along (dx, dy) without touching anything."""
    half = 0.5 * room.cell_size
    n = int(np.ceil(half / step))
    return all(room.point_clear(x + dx * half * k / n, y + dy * half * k / n, radius) for k in range(1, n + 1))


def obstacle_cells(room, robot_radius: float, clearance: float = CLEARANCE, check_moves: bool = True) -> np.ndarray:
    """(10, 10) bool, row 0 north: True where the robot cannot sit at the cell's centre.

    With ``check_moves`` a cell is also obstructed when the robot cannot drive
    from its centre half-way towards a free neighbour (an obstacle corner that
    pinches the way between two free centres), so that every move between two
    free cells of the grid version is one the robot can make.
    """
    n = room.n_cells
    radius = robot_radius + clearance
    blocked = np.zeros((n, n), dtype=bool)
    for r in range(n):
        for c in range(n):
            x, y = room.cell_center(r, c)
            blocked[r, c] = not room.point_clear(x, y, radius)
    if not check_moves:
        return blocked
    pinched = blocked.copy()
    for d in DIRECTIONS:
        dr, dc = d.drow, d.dcol
        dx, dy = d.unit_xy
        for r in range(n):
            for c in range(n):
                nr, nc = r + dr, c + dc
                if blocked[r, c] or not (0 <= nr < n and 0 <= nc < n) or blocked[nr, nc]:
                    continue
                x, y = room.cell_center(r, c)
                if not _half_way_clear(room, x, y, dx, dy, radius):
                    pinched[r, c] = True
    return pinched


def grid_version(room, robot_radius: float, name: str | None = None) -> GridMap:
    """The room as a walled grid map (a physical room cannot wrap)."""
    blocked = obstacle_cells(room, robot_radius)
    if blocked.all():
        from basekit.errors import InputError

        raise InputError(f"no cell has room for a {robot_radius:g} m robot at its centre", room.source, "grid")
    return GridMap(blocked, wrap=False, name=name or getattr(room, "name", "room"))

