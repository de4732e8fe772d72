"""Several robots in one room: how many a room holds, and the colour each is drawn in (grid and physics alike)."""

from __future__ import annotations

MAX_ROBOTS = 4
"""A room holds 1 to this many robots (the grid's MultiGrid and the physics' World alike)."""

ROBOT_COLOURS = ((30, 90, 220), (220, 60, 40), (40, 160, 60), (200, 140, 0))
"""RGB colour of robot i, its trail and its marks, in every picture of a room."""


def agent_names(n: int) -> list[str]:
    """The PettingZoo agent names of an ``n``-robot room: robot_0 ... robot_{n-1}."""
    return [f"robot_{i}" for i in range(n)]


def check_actions(env, actions: dict) -> None:
    """A ValueError unless ``actions`` holds a valid N/E/S/W move for every live agent of a parallel ``env``."""
    missing = [a for a in env.agents if a not in actions]
    if missing:
        raise ValueError(f"no action for {', '.join(missing)}")
    for a in env.agents:
        if not env.action_space(a).contains(actions[a]):
            raise ValueError(f"{a}: action must be 0..3 (N, E, S, W), got {actions[a]!r}")
