"""The coverage world's cells, moves and the paper's state encoding.

A cell is CLEAN, DIRTY or OBSTRUCTED. The agent sees the 8 cells at distance
1 and 2 along the von Neumann cross; each is a ternary digit of the state
index. ``encode_view`` is the one owner of that encoding: the grid kernels and
the physical robot's discretizer both call it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

CLEAN, DIRTY, OBSTRUCTED = 0, 1, 2
N_ACTIONS = 4
ACTION_NAMES = ("N", "E", "S", "W")
# (d_row, d_col) per action; row 0 is north.
MOVES = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)], dtype=np.int64)
VIEW_LEN = 8
N_STATES = 3**VIEW_LEN
# Digit i of the state index is the cell VIEW_OFFSETS[i] away from the robot:
# N1, N2, E1, E2, S1, S2, W1, W2. Digit 0 is the least significant.
VIEW_OFFSETS = np.array(
    [(-1, 0), (-2, 0), (0, 1), (0, 2), (1, 0), (2, 0), (0, -1), (0, -2)], dtype=np.int64
)
# The view digit of the cell adjacent in the direction of each action.
ADJACENT_DIGIT = np.array([0, 2, 4, 6], dtype=np.int64)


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
