"""Beyond the paper: one more state digit, the direction of the nearest dirty cell outside the view.

The paper's state is the 8 cells of the radius-2 cross (``neuromod.grid``).
Once those are clean every state looks alike and the agent wanders. The
``nearest-dirt`` agent's state adds one digit ``d`` in {0 none, 1 N, 2 E, 3 S, 4 W}:

- targets: the dirty cells other than the robot's own cell and its 8 view cells;
- distance: the fewest moves N/E/S/W through cells that are not obstructed
  (the torus wraps; outside a walled room is obstructed), so a target behind
  an obstacle is as far as the way around it;
- the nearest targets are those at the smallest distance D; when no target
  can be reached, ``d`` is 0 (none);
- ``d`` is 1 + the first action of N, E, S, W (action order) whose move
  starts a shortest path to one of the nearest targets, that is: it leads to a
  free cell at distance D - 1 from one of them. Ties between targets and
  between moves are thereby broken in the order N, E, S, W.

The state index is the paper's index + 3**8 * d: d = 0 leaves the paper's
index unchanged, and a Q-table has 5 * 3**8 = 32805 rows. The kernel computes
``d`` with one breadth-first search over a neighbour table built once per
episode, carrying per cell the set of first moves of its shortest paths (a
4-bit mask); ``neuromod.training_reference`` computes it the obvious way (a search
from each neighbour), and the tests compare them.
The GRN's inputs stay the paper's three.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from basekit.cells import DIRTY, OBSTRUCTED
from neuromod.grid import MOVES, N_ACTIONS, N_STATES, VIEW_LEN, VIEW_OFFSETS, encode_view, read_view

PAPER, NEAREST_DIRT = "paper", "nearest-dirt"
STATE_KINDS = (PAPER, NEAREST_DIRT)
BEYOND_PAPER = "beyond the paper"  # the label every record, help text and doc gives the nearest-dirt agent
DIGIT_NAMES = ("none", "N", "E", "S", "W")
N_DIGITS = len(DIGIT_NAMES)
N_STATES_NEAREST = N_STATES * N_DIGITS


def n_states(kind: str) -> int:
    """Rows of a Q-table for a state kind."""
    if kind not in STATE_KINDS:
        raise ValueError(f"state must be one of {', '.join(STATE_KINDS)}, got {kind!r}")
    return N_STATES if kind == PAPER else N_STATES_NEAREST


def kind_of_q(Q) -> str:
    """The state kind a Q-table was learned with, from its number of rows."""
    rows = np.shape(Q)[0]
    for kind in STATE_KINDS:
        if rows == n_states(kind):
            return kind
    raise ValueError(f"Q-table has {rows} rows: neither {N_STATES} (paper) nor {N_STATES_NEAREST} (nearest-dirt)")


class Scratch:
    """The search's work arrays for a grid of ``n_cells`` cells (allocated once, reused every step)."""

    def __init__(self, n_cells: int):
        self.nbr = np.empty((n_cells, N_ACTIONS), dtype=np.int64)
        self.dist = np.full(n_cells, -1, dtype=np.int64)
        self.mask = np.empty(n_cells, dtype=np.int64)
        self.queue = np.empty(n_cells, dtype=np.int64)
        self.view = np.empty(VIEW_LEN, dtype=np.int64)


@njit(cache=True)
def neighbour_table(cells, wrap, nbr):
    """nbr[k, a]: the flat index of the cell one move ``a`` from cell k, or -1 when that cell is obstructed
    or outside a walled grid. Obstacles hold for a whole episode, so the kernel builds it once per episode."""
    n_rows, n_cols = cells.shape
    for r in range(n_rows):
        for c in range(n_cols):
            k = r * n_cols + c
            for a in range(N_ACTIONS):
                rr = r + MOVES[a, 0]
                cc = c + MOVES[a, 1]
                if wrap:
                    rr %= n_rows
                    cc %= n_cols
                elif rr < 0 or rr >= n_rows or cc < 0 or cc >= n_cols:
                    nbr[k, a] = -1
                    continue
                nbr[k, a] = -1 if cells[rr, cc] == OBSTRUCTED else rr * n_cols + cc


@njit(cache=True)
def view_cells(row, col, wrap, n_rows, n_cols, out):
    """The flat indices of the 8 view cells of a robot at (row, col) (-1 outside a walled grid)."""
    for i in range(VIEW_LEN):
        r = row + VIEW_OFFSETS[i, 0]
        c = col + VIEW_OFFSETS[i, 1]
        if wrap:
            out[i] = (r % n_rows) * n_cols + c % n_cols
        elif 0 <= r < n_rows and 0 <= c < n_cols:
            out[i] = r * n_cols + c
        else:
            out[i] = -1


@njit(cache=True)
def nearest_dirt_digit(flat, start, nbr, view, dist, mask, queue):
    """The digit d (0 none, 1 + action otherwise) of a robot on flat cell ``start``.

    ``flat``: the ternary cells, flattened; ``nbr``: their neighbour_table;
    ``view``: view_cells of the robot; dist all -1 on entry, and so on return.
    A breadth-first search that carries per cell the set of first moves of
    its shortest paths (a 4-bit mask). FIFO order: every cell at distance d
    leaves the queue before any at d + 1, so a cell's mask is complete when
    it is dequeued; the search stops past the nearest targets' distance.
    """
    dist[start] = 0
    tail = 0
    for a in range(N_ACTIONS):
        k = nbr[start, a]
        if k < 0:
            continue
        if dist[k] < 0:
            dist[k] = 1
            mask[k] = 1 << a
            queue[tail] = k
            tail += 1
        elif dist[k] == 1:
            mask[k] |= 1 << a
    head = 0
    best = -1
    found = 0
    while head < tail:
        k = queue[head]
        head += 1
        d = dist[k]
        if best >= 0:
            if d > best:
                break
        if flat[k] == DIRTY:
            outside = True
            for i in range(VIEW_LEN):
                if view[i] == k:
                    outside = False
            if outside:
                best = d
                found |= mask[k]
        if best >= 0:
            continue
        for a in range(N_ACTIONS):
            k2 = nbr[k, a]
            if k2 < 0:
                continue
            if dist[k2] < 0:
                dist[k2] = d + 1
                mask[k2] = mask[k]
                queue[tail] = k2
                tail += 1
            elif dist[k2] == d + 1:
                mask[k2] |= mask[k]
    for i in range(tail):
        dist[queue[i]] = -1
    dist[start] = -1
    for a in range(N_ACTIONS):
        if found & (1 << a):
            return a + 1
    return 0


def digit_of(cells: np.ndarray, row: int, col: int, wrap: bool) -> int:
    """The nearest-dirt digit of a robot at (row, col) in ``cells`` (ternary)."""
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    n_rows, n_cols = cells.shape
    s = Scratch(cells.size)
    neighbour_table(cells, bool(wrap), s.nbr)
    view_cells(int(row), int(col), bool(wrap), n_rows, n_cols, s.view)
    return int(nearest_dirt_digit(cells.reshape(-1), int(row) * n_cols + int(col), s.nbr, s.view, s.dist, s.mask,
                                  s.queue))


def state_index(cells: np.ndarray, row: int, col: int, wrap: bool, view=None) -> int:
    """The nearest-dirt agent's state index: the paper's index of ``view`` (read from ``cells`` when not
    given) + 3**8 * the digit from ``cells``."""
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    if view is None:
        view = np.empty(VIEW_LEN, dtype=np.int64)
        read_view(cells, int(row), int(col), bool(wrap), view)
    return int(encode_view(np.asarray(view, dtype=np.int64))) + N_STATES * digit_of(cells, row, col, wrap)


def split_state(index: int) -> tuple[int, int]:
    """(paper state index, nearest-dirt digit) of an index of either kind."""
    if not 0 <= index < N_STATES_NEAREST:
        raise ValueError(f"state index {index} outside [0, {N_STATES_NEAREST})")
    return index % N_STATES, index // N_STATES
