"""Where the robots of a shared room start: the map's start for robot 0, a fixed rule for the others.

The rule (``fleet_starts``): the robots spread out, as vacuums sent to
clean one room should. Robot i > 0 starts at the centre of the cell, among
those whose centre has room for the body plus 1 cm (``robotsim.room.START_CLEARANCE``), that lies
farthest from the nearest robot already placed (farthest-point order; ties go
north, then west); it faces robot 0's heading. Given poses are checked instead: each
must be clear of walls and obstacles, and no two bodies may overlap.
"""

from __future__ import annotations

import math

from basekit.errors import InputError
from basekit.team import MAX_ROBOTS
from robotsim.room import START_CLEARANCE, Pose, Room

GAP_M = 0.02  # between two bodies the rule sets side by side


def check_robot_count(n, source: str | None, field: str = "robots") -> int:
    """``n`` as an int if a room can hold that many robots, else an InputError naming ``field``."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ROBOTS:
        raise InputError(f"a room holds 1 to {MAX_ROBOTS} robots, got {n!r}", source, field)
    return n


def fleet_starts(room: Room, radius: float, n: int, first: Pose | None = None, clear=None) -> list[Pose]:
    """Start poses of ``n`` robots: ``first`` (default: the map's start) and the module's rule for the rest.

    ``clear(x, y) -> bool`` replaces the rule's test of a cell centre (a grid version of the room has its own)."""
    check_robot_count(n, room.source)
    starts = [first if first is not None else room.default_start(radius)]
    free = []
    for r in range(room.n_cells):
        for c in range(room.n_cells):
            x, y = room.cell_center(r, c)
            if room.point_clear(x, y, radius + START_CLEARANCE) if clear is None else clear(x, y):
                free.append((x, y))
    while len(starts) < n:
        gap, x, y = max(((min(math.hypot(x - p.x, y - p.y) for p in starts), x, y) for x, y in free),
                        key=lambda t: t[0], default=(0.0, 0.0, 0.0))  # max keeps the first (north-west) of ties
        if gap < 2 * radius + GAP_M:
            raise InputError(f"only {len(starts)} cells have room for a robot apart from the others; "
                            f"give the start poses", room.source, "robots")
        starts.append(Pose(x, y, starts[0].theta))
    return starts


def check_starts(room: Room, radius: float, starts: list[Pose], fleet: bool = False) -> None:
    """A InputError naming the start (``start`` for a lone robot, ``starts[i]`` otherwise or for a ``fleet``'s
    starts however many) that is not finite, not clear of walls and obstacles, or overlaps another robot's body."""
    check_robot_count(len(starts), room.source)
    for i, s in enumerate(starts):
        field = "start" if len(starts) == 1 and not fleet else f"starts[{i}]"
        if not all(math.isfinite(v) for v in s):
            raise InputError("start pose must be finite", room.source, field)
        if not room.point_clear(s.x, s.y, radius):
            raise InputError(f"start pose ({s.x:g}, {s.y:g}) puts the {radius:g} m robot inside a wall or obstacle",
                            room.source, field)
        for j in range(i):
            d = math.hypot(s.x - starts[j].x, s.y - starts[j].y)
            if d < 2 * radius:
                raise InputError(f"overlaps robot {j}'s start: centres {d:.3g} m apart, closer than the "
                                f"{2 * radius:g} m body diameter", room.source, field)
    from robotsim.living import check_movers_clear

    check_movers_clear(room, [(s.x, s.y) for s in starts], radius)  # found now, not when the world is built
