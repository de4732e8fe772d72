"""Several robots in one room: how many a room holds, and the colour each is drawn in (grid and physics alike)."""

from __future__ import annotations

MAX_ROBOTS = 4
"""A room holds 1 to this many robots (the grid's MultiGrid and the physics' SharedRoom alike)."""

ROBOT_COLOURS = ((30, 90, 220), (220, 60, 40), (40, 160, 60), (200, 140, 0))
"""RGB colour of robot i, its trail and its marks, in every picture of a room."""


def agent_names(n: int) -> list[str]:
    """The PettingZoo agent names of an ``n``-robot room: robot_0 ... robot_{n-1}."""
    return [f"robot_{i}" for i in range(n)]
