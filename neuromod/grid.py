"""The paper's state encoding over the coverage world's cells.

The cells and moves themselves (grid size, cell codes, N/E/S/W) are owned by
``basekit.cells``; this module derives the numba-ready arrays from them. The
agent sees the 8 cells at distance
1 and 2 along the von Neumann cross; each is a ternary digit of the state
index. ``encode_view`` is the one owner of that encoding: the grid kernels and
the physical robot's discretizer both call it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from basekit.cells import DIRECTIONS, OBSTRUCTED

N_ACTIONS = len(DIRECTIONS)
# Module-level arrays, not the owner's tuples: numba reads globals at compile time.
MOVES = np.array([(d.drow, d.dcol) for d in DIRECTIONS], dtype=np.int64)
VIEW_DEPTH = 2  # cells seen along each direction
VIEW_LEN = N_ACTIONS * VIEW_DEPTH
N_STATES = 3**VIEW_LEN
# Digit i of the state index is the cell VIEW_OFFSETS[i] away from the robot:
# N1, N2, E1, E2, S1, S2, W1, W2. Digit 0 is the least significant.
VIEW_OFFSETS = np.array(
    [(d.drow * k, d.dcol * k) for d in DIRECTIONS for k in range(1, VIEW_DEPTH + 1)], dtype=np.int64
)
# The direction (action index) each view digit looks along.
VIEW_DIRECTION = np.repeat(np.arange(N_ACTIONS, dtype=np.int64), VIEW_DEPTH)
# The view digit of the cell adjacent in the direction of each action.
ADJACENT_DIGIT = np.arange(N_ACTIONS, dtype=np.int64) * VIEW_DEPTH


@njit(cache=True)
def encode_view(view):
    """State index in [0, 3**8) of 8 ternary cell values in VIEW_OFFSETS order."""
    index = 0
    for i in range(VIEW_LEN - 1, -1, -1):
        index = index * 3 + view[i]
    return index


@njit(cache=True)
def cell_at(cells, row, col, wrap):
    """The value of cell (row, col); outside a walled grid is obstructed."""
    n_rows, n_cols = cells.shape
    if wrap:
        return cells[row % n_rows, col % n_cols]
    if row < 0 or row >= n_rows or col < 0 or col >= n_cols:
        return OBSTRUCTED
    return cells[row, col]


@njit(cache=True)
def read_view(cells, row, col, wrap, view):
    """Fill ``view`` (8 ints) with what a robot at (row, col) sees."""
    for i in range(VIEW_LEN):
        view[i] = cell_at(cells, row + VIEW_OFFSETS[i, 0], col + VIEW_OFFSETS[i, 1], wrap)


def state_index(cells: np.ndarray, row: int, col: int, wrap: bool) -> int:
    """The paper's state index of a robot at (row, col) in ``cells``."""
    view = np.zeros(VIEW_LEN, dtype=np.int64)
    read_view(np.asarray(cells, dtype=np.int64), row, col, wrap, view)
    return int(encode_view(view))


def decode_state(index: int) -> np.ndarray:
    """The 8 ternary view values of a state index (inverse of encode_view)."""
    if not 0 <= index < N_STATES:
        raise ValueError(f"state index {index} outside [0, {N_STATES})")
    view = np.zeros(VIEW_LEN, dtype=np.int64)
    for i in range(VIEW_LEN):
        view[i] = index % 3
        index //= 3
    return view
