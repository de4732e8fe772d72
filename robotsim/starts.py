"""Where the robots of a shared room start: the map's start for robot 0, a fixed rule for the others.

The rule (``fleet_starts``): robot i > 0 starts at the centre of the cell
nearest robot 0's start (by distance between cell centres; ties go north,
then west) whose centre has room for the body plus 1 cm, and that is at
least a body diameter plus 2 cm from every robot already placed; it faces
robot 0's heading. Given poses are checked instead: each must be clear of
walls and obstacles, and no two bodies may overlap.
"""

from __future__ import annotations

import math

from basekit.fleet import MAX_ROBOTS
from robotsim.errors import RoomError
from robotsim.room import Pose, Room

GAP_M = 0.02  # between two bodies the rule sets side by side


def check_robot_count(n, source: str | None, field: str = "robots") -> int:
    """``n`` as an int if a room can hold that many robots, else a RoomError naming ``field``."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ROBOTS:
        raise RoomError(f"a room holds 1 to {MAX_ROBOTS} robots, got {n!r}", source, field)
    return n


def fleet_starts(room: Room, radius: float, n: int, first: Pose | None = None, clear=None) -> list[Pose]:
    """Start poses of ``n`` robots: ``first`` (default: the map's start) and the module's rule for the rest.

    ``clear(x, y) -> bool`` replaces the rule's test of a cell centre (a grid version of the room has its own)."""
    check_robot_count(n, room.source)
    starts = [first if first is not None else room.default_start(radius)]
    x0, y0 = starts[0].x, starts[0].y
    cells = sorted(((r, c) for r in range(room.n_cells) for c in range(room.n_cells)),
                   key=lambda rc: (math.dist(room.cell_center(*rc), (x0, y0)), rc[0], rc[1]))
    for r, c in cells:
        if len(starts) == n:
            break
        x, y = room.cell_center(r, c)
        ok = room.point_clear(x, y, radius + 0.01) if clear is None else clear(x, y)
        if ok and all(
                math.hypot(x - p.x, y - p.y) >= 2 * radius + GAP_M for p in starts):
            starts.append(Pose(x, y, starts[0].theta))
    if len(starts) < n:
        raise RoomError(f"only {len(starts)} cells have room for a robot apart from the others; "
                        f"give the start poses", room.source, "robots")
    return starts


def check_starts(room: Room, radius: float, starts: list[Pose]) -> None:
    """A RoomError naming the start (``start`` for a lone robot, ``starts[i]`` otherwise) that is not finite,
    not clear of walls and obstacles, or overlaps another robot's body."""
    check_robot_count(len(starts), room.source)
    for i, s in enumerate(starts):
        field = "start" if len(starts) == 1 else f"starts[{i}]"
        if not all(math.isfinite(v) for v in s):
            raise RoomError("start pose must be finite", room.source, field)
        if not room.point_clear(s.x, s.y, radius):
            raise RoomError(f"start pose ({s.x:g}, {s.y:g}) puts the {radius:g} m robot inside a wall or obstacle",
                            room.source, field)
        for j in range(i):
            d = math.hypot(s.x - starts[j].x, s.y - starts[j].y)
            if d < 2 * radius:
                raise RoomError(f"overlaps robot {j}'s start: centres {d:.3g} m apart, closer than the "
                                f"{2 * radius:g} m body diameter", room.source, field)
