"""The cells of the coverage grid and the moves between them: the one owner of these facts.

The paper's world is a 10x10 grid of cells, each CLEAN, DIRTY or OBSTRUCTED;
the agent moves N, E, S or W. Row 0 is the north edge, so north is -1 row and
east +1 column. ``neuromod`` (the grid world, the state encoding), ``robotsim``
(ground-truth cell states, pictures) and ``discretizer`` (the physical room as
cells, the motion primitives) all import these rather than write them again.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

GRID_SIZE = 10
"""Cells per side of the grid (the paper's 10x10)."""

CLEAN, DIRTY, OBSTRUCTED = 0, 1, 2
CELL_NAMES = ("clean", "dirty", "obstructed")
"""Name of each cell code, indexed by the code."""

DIRTY_THRESHOLD = 0.5
"""A free cell is DIRTY when more than this fraction of its floor is still dirty.

The agent's meaning, for the robot's belief, the simulator's ground truth and
its pictures alike: a robot driving through a cell's centre sweeps a 0.30 m
swath of the 0.40 m cell and leaves about a quarter of it, an untouched cell
has all of it; one half lies between the two (docs/BRIDGE.md).
"""

CELL_COVERAGE = "cell_coverage"
"""The record key of the paper's score, on the grid and in physics alike: the fraction of the cells dirty at the
start (the robots' start cells excepted) that are clean now. Its floor counterpart is
``robotsim.metrics.FLOOR_COVERAGE``; a record that may sit beside a physics record never says a bare "coverage"."""


class Direction(NamedTuple):
    """One of the four moves: its name, its action index and its step on the grid."""

    name: str
    index: int
    drow: int
    dcol: int

    @property
    def unit_xy(self) -> tuple[float, float]:
        """The unit vector of this direction in a room frame with x east and y north."""
        return (float(self.dcol), float(-self.drow))

    @property
    def heading(self) -> float:
        """This direction as a world heading (radians from east, counter-clockwise)."""
        return math.atan2(-self.drow, self.dcol)


DIRECTIONS = (Direction("N", 0, -1, 0), Direction("E", 1, 0, 1), Direction("S", 2, 1, 0), Direction("W", 3, 0, -1))
"""The actions in index order: N, E, S, W."""
DIRECTION_NAMES = tuple(d.name for d in DIRECTIONS)
MOVES = tuple((d.drow, d.dcol) for d in DIRECTIONS)
"""(drow, dcol) per action index."""


def ternary_cells(obstacles: np.ndarray, cell_dirt: np.ndarray, dirty_threshold: float = DIRTY_THRESHOLD) -> np.ndarray:
    """Ternary cell codes (int64) from an obstacle mask and each cell's dirty fraction of its floor."""
    states = np.where(np.asarray(cell_dirt) > dirty_threshold, DIRTY, CLEAN).astype(np.int64)
    states[np.asarray(obstacles, dtype=bool)] = OBSTRUCTED
    return states
