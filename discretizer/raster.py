"""A continuous room as the paper's 10x10 ternary cells.

Thresholds (documented in docs/BRIDGE.md):

- a cell is OBSTRUCTED when the robot cannot sit at its centre or cannot drive from it half-way to a
  free neighbour: ``robotsim.room.Room.obstructed_cells``, the one meaning of an obstructed cell in the
  physical room, which the simulator's true cell codes and pictures use too;
- a free cell is DIRTY when more than ``basekit.cells.DIRTY_THRESHOLD`` of
  its floor is still dirty (``basekit.cells.ternary_cells``).
"""

from __future__ import annotations

from neuromod.maps import GridMap


def grid_version(room, robot_radius: float, name: str | None = None) -> GridMap:
    """The room as a walled grid map (a physical room cannot wrap)."""
    blocked = room.obstructed_cells(robot_radius)
    if blocked.all():
        from basekit.errors import InputError

        raise InputError(f"no cell has room for a {robot_radius:g} m robot at its centre", room.source, "grid")
    return GridMap(blocked, wrap=False, name=name or getattr(room, "name", "room"))
