"""The physical robot's percept as the paper's state index.

The robot's cell is the cell of its pose estimate. Its cells are ternary:
obstacle digits come from the rasterised room (the robot knows its room's
map, as a map_server map gives it) and from the range readings projected
through the estimate — a beam that ends near a view cell's centre, where
the map says the robot could sit, marks that cell obstructed (the second
cell along a direction only if the first is free). Readings only add
obstacles: a beam slipping past a table leg does not clear a cell the robot
cannot sit in. Dirt digits come from the robot's own dirt belief
(:mod:`discretizer.belief`). The index itself is computed by
``neuromod.grid``'s encoding, never a copy of it.

``mode="oracle"`` is the labelled upper bound: the true pose, the true dirt
of every cell and true distances along the world axes (noiseless). No real
robot has them; it is kept to measure what the honest modes lose.

``state="nearest-dirt"`` (beyond the paper) adds ``neuromod.nearest_dirt``'s
digit to the index: the direction of the nearest believed-dirty cell outside
the view, searched on the robot's believed cells (the map's obstacles and its
own dirt belief, with the view cells its readings found obstructed) exactly as
the grid searches its cells, so a Q-table learned on the grid runs unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from basekit.cells import CLEAN, DIRECTIONS, DIRTY, DIRTY_THRESHOLD, OBSTRUCTED, ternary_cells
from discretizer.localisation.scan_fit import endpoints
from neuromod.grid import VIEW_DIRECTION, VIEW_LEN, VIEW_OFFSETS, encode_view, read_view
from neuromod.nearest_dirt import NEAREST_DIRT, PAPER, STATE_KINDS
from neuromod.nearest_dirt import state_index as nearest_index

SENSING_MODES = ("oracle", "lidar", "ir")
HONEST_MODES = tuple(m for m in SENSING_MODES if m != "oracle")  # the robot presets: what a real robot senses
# World rays are read N, E, S, W (action order); each view digit looks along one of them.
UNIT_XY = np.array([d.unit_xy for d in DIRECTIONS])


@dataclass(frozen=True)
class SensingConfig:
    """How the robot's readings become cells."""

    mode: str = "lidar"  # "lidar" or "ir" (the robot presets), or "oracle" (true pose and dirt: the upper bound)
    dirty_threshold: float = DIRTY_THRESHOLD  # a cell is dirty above this dirty fraction of its floor
    dirt_misread: float = 0.0  # oracle only: probability that one cell's dirt reading is flipped
    hit_radius: float = 0.12  # metres: a beam ending this close to a view cell's centre obstructs it

    def validate(self) -> SensingConfig:
        if self.mode not in SENSING_MODES:
            raise ValueError(f"sensing must be one of {', '.join(SENSING_MODES)}, got {self.mode!r}")
        if not 0.0 <= self.dirty_threshold <= 1.0 or not 0.0 <= self.dirt_misread <= 1.0:
            raise ValueError("dirty_threshold and dirt_misread must be in [0, 1]")
        if not self.hit_radius > 0:
            raise ValueError(f"hit_radius must be positive, got {self.hit_radius!r}")
        return self

    @property
    def honest(self) -> bool:
        return self.mode != "oracle"


@dataclass
class Percept:
    cell: tuple[int, int]  # the robot's cell by its pose estimate
    cells: np.ndarray  # (10, 10) ternary cells as the robot believes them
    view: np.ndarray  # (8,) the state's digits
    state: int  # the state index: the paper's, or with the nearest-dirt digit


def state_of(cells: np.ndarray, view: np.ndarray, row: int, col: int, kind: str = PAPER) -> int:
    """The state index of a percept: the paper's index of ``view``, or (``nearest-dirt``) with the digit searched
    on ``cells`` where the view's obstructed digits are obstructed too (what the readings found)."""
    if kind == PAPER:
        return int(encode_view(view))
    if kind != NEAREST_DIRT:
        raise ValueError(f"state must be one of {', '.join(STATE_KINDS)}, got {kind!r}")
    seen = cells.copy()
    for digit in range(VIEW_LEN):
        r, c = row + VIEW_OFFSETS[digit, 0], col + VIEW_OFFSETS[digit, 1]
        if view[digit] == OBSTRUCTED and 0 <= r < seen.shape[0] and 0 <= c < seen.shape[1]:
            seen[r, c] = OBSTRUCTED
    return nearest_index(seen, row, col, False, view)


def _view(cells: np.ndarray, row: int, col: int) -> np.ndarray:
    view = np.empty(VIEW_LEN, dtype=np.int64)
    read_view(cells, row, col, False, view)
    return view


def _mark(view: np.ndarray, digit: int, k: int) -> None:
    # The second cell along a direction is seen only past a free first one.
    if k == 1 or view[digit - 1] != OBSTRUCTED:
        view[digit] = OBSTRUCTED


def beam_endpoints(pose, scans) -> np.ndarray:
    """(m, 2) room-frame end points of every beam that echoed, placed through the pose estimate."""
    pts = [endpoints(pose, s.angles, s.ranges) for s in scans]
    return np.concatenate(pts) if pts else np.empty((0, 2))


def perceive_scans(room, obstacles: np.ndarray, belief_dirt: np.ndarray, pose, scans,
                   cfg: SensingConfig, state: str = PAPER) -> Percept:
    """The honest percept: the pose estimate, the robot's dirt belief and its body-frame scans."""
    row, col = room.cell_of(pose[0], pose[1])
    cells = ternary_cells(obstacles, belief_dirt, cfg.dirty_threshold)
    view = _view(cells, row, col)
    ends = beam_endpoints(pose, scans)
    if len(ends):
        r2 = cfg.hit_radius * cfg.hit_radius
        for digit in range(VIEW_LEN):
            k = abs(int(VIEW_OFFSETS[digit, 0])) + abs(int(VIEW_OFFSETS[digit, 1]))
            r, c = row + VIEW_OFFSETS[digit, 0], col + VIEW_OFFSETS[digit, 1]
            if view[digit] == OBSTRUCTED or not (0 <= r < cells.shape[0] and 0 <= c < cells.shape[1]):
                continue
            cx, cy = room.cell_center(int(r), int(c))
            d2 = (ends[:, 0] - cx) ** 2 + (ends[:, 1] - cy) ** 2
            if np.any(d2 < r2):
                _mark(view, digit, k)
    return Percept(cell=(int(row), int(col)), cells=cells, view=view, state=state_of(cells, view, row, col, state))


def perceive_oracle(room, obstacles: np.ndarray, true_dirt: np.ndarray, pose, world_ranges, range_max: float,
                    cfg: SensingConfig, rng: np.random.Generator | None = None, state: str = PAPER) -> Percept:
    """The upper bound: the true pose, every cell's true dirt, world-axis rays (N, E, S, W)."""
    row, col = room.cell_of(pose[0], pose[1])
    cells = ternary_cells(obstacles, true_dirt, cfg.dirty_threshold)
    if cfg.dirt_misread > 0 and rng is not None:
        flip = (rng.random(cells.shape) < cfg.dirt_misread) & (cells != OBSTRUCTED)
        cells[flip] = np.where(cells[flip] == DIRTY, CLEAN, DIRTY)
    view = _view(cells, row, col)
    # A ray at its maximum saw nothing: it must not block a cell that lies just beyond its reach.
    reach = range_max - 1e-6
    for digit in range(VIEW_LEN):
        d = VIEW_DIRECTION[digit]
        k = abs(int(VIEW_OFFSETS[digit, 0])) + abs(int(VIEW_OFFSETS[digit, 1]))
        r, c = row + VIEW_OFFSETS[digit, 0], col + VIEW_OFFSETS[digit, 1]
        if not (0 <= r < cells.shape[0] and 0 <= c < cells.shape[1]):
            continue
        cx, cy = room.cell_center(int(r), int(c))
        along = (cx - pose[0]) * UNIT_XY[d, 0] + (cy - pose[1]) * UNIT_XY[d, 1]
        if world_ranges[d] < min(along, reach):
            _mark(view, digit, k)
    return Percept(cell=(int(row), int(col)), cells=cells, view=view, state=state_of(cells, view, row, col, state))


def belief_accuracy(believed: np.ndarray, true: np.ndarray) -> float:
    """Fraction of cells whose believed ternary state equals the truth."""
    return float(np.mean(np.asarray(believed) == np.asarray(true)))

