"""The physical robot's sensing as the paper's state index.

The robot's cell comes from its pose estimate (ground truth or odometry).
Obstacle digits come from the rasterised room (the robot knows its room's
map, as a map_server map gives it) and, when ``obstacles_from`` is
"map+rays", also from the four world-direction range rays: a ray that hits
something before the centre of the k-th cell marks that cell obstructed.
Rays only add obstacles: a ray slipping past a table leg does not clear a
cell the robot cannot sit in. Dirt digits come from the per-cell dirt
readings with an optional misread probability. The index itself is computed
by ``neuromod.grid``'s encoding, never a copy of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from discretizer.raster import DIRTY_THRESHOLD, cell_states
from neuromod.grid import CLEAN, DIRTY, OBSTRUCTED, VIEW_LEN, VIEW_OFFSETS, encode_view, read_view

POSE_SOURCES = ("truth", "odometry", "odometry+rays")
OBSTACLE_SOURCES = ("map", "map+rays")
# World rays are read N, E, S, W; VIEW_OFFSETS digits 0-1 are N, 2-3 E, 4-5 S, 6-7 W.
RAY_OF_DIGIT = np.array([0, 0, 1, 1, 2, 2, 3, 3])
DIRECTIONS = np.array([(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)])  # unit (x, y) of N, E, S, W


@dataclass(frozen=True)
class SensingConfig:
    """How the robot's readings become cells."""

    pose_source: str = "truth"  # "truth", "odometry", or "odometry+rays" (corrected by the range rays)
    obstacles_from: str = "map+rays"  # "map", or "map+rays": range rays add obstacles
    dirty_threshold: float = DIRTY_THRESHOLD  # a cell is dirty above this dirty fraction of its floor
    dirt_misread: float = 0.0  # probability that one cell's dirt reading is flipped
    ranger_reach_m: float | None = None  # reach of the world and fan rays; None keeps the robot's (2 cells, 1 m)

    def validate(self) -> SensingConfig:
        if self.pose_source not in POSE_SOURCES:
            raise ValueError(f"pose_source must be one of {POSE_SOURCES}, got {self.pose_source!r}")
        if self.obstacles_from not in OBSTACLE_SOURCES:
            raise ValueError(f"obstacles_from must be one of {OBSTACLE_SOURCES}, got {self.obstacles_from!r}")
        if self.ranger_reach_m is not None and not self.ranger_reach_m > 0:
            raise ValueError(f"ranger_reach_m must be positive, got {self.ranger_reach_m!r}")
        if not 0.0 <= self.dirty_threshold <= 1.0 or not 0.0 <= self.dirt_misread <= 1.0:
            raise ValueError("dirty_threshold and dirt_misread must be in [0, 1]")
        return self


@dataclass
class Percept:
    cell: tuple[int, int]  # the robot's cell by its pose estimate
    cells: np.ndarray  # (10, 10) ternary cells as the robot believes them
    view: np.ndarray  # (8,) the state's digits
    state: int  # the paper's state index


def perceive(robot, room, obstacles: np.ndarray, cfg: SensingConfig, rng: np.random.Generator | None = None,
             pose=None) -> Percept:
    """What the robot believes about its cell and its 8 view cells now, ``pose`` being its estimate."""
    if pose is None:
        pose = robot.pose() if cfg.pose_source == "truth" else robot.odometry()
    row, col = room.cell_of(pose.x, pose.y)
    dirt = np.asarray(robot.cell_dirt(), dtype=np.float64)
    cells = cell_states(obstacles, dirt, cfg.dirty_threshold)
    if cfg.dirt_misread > 0 and rng is not None:
        flip = (rng.random(cells.shape) < cfg.dirt_misread) & (cells != OBSTRUCTED)
        cells[flip] = np.where(cells[flip] == DIRTY, CLEAN, DIRTY)
    view = np.empty(VIEW_LEN, dtype=np.int64)
    read_view(cells, row, col, False, view)
    if cfg.obstacles_from == "map+rays":
        ranges = robot.world_ranges()
        # A ray at its maximum saw nothing: it must not block a cell that lies just beyond its reach.
        reach = getattr(robot, "range_max", np.inf) - 1e-6
        for digit in range(VIEW_LEN):
            d = RAY_OF_DIGIT[digit]
            k = abs(int(VIEW_OFFSETS[digit, 0])) + abs(int(VIEW_OFFSETS[digit, 1]))
            r, c = row + VIEW_OFFSETS[digit, 0], col + VIEW_OFFSETS[digit, 1]
            if not (0 <= r < cells.shape[0] and 0 <= c < cells.shape[1]):
                continue
            cx, cy = room.cell_center(int(r), int(c))
            along = (cx - pose.x) * DIRECTIONS[d, 0] + (cy - pose.y) * DIRECTIONS[d, 1]
            if ranges[d] < min(along, reach) and (k == 1 or view[digit - 1] != OBSTRUCTED):
                view[digit] = OBSTRUCTED
    return Percept(cell=(int(row), int(col)), cells=cells, view=view, state=int(encode_view(view)))
