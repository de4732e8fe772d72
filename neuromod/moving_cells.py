"""Obstacles that move between grid steps: the cells that scripted or wandering movers hold at step k.

A mover is anything with ``position(t) -> (x, y)`` in room metres (x east,
y north, origin at the south-west corner, as in docs/MAPS.md), such as
``basekit.paths.ScriptedPath`` or ``Wander``. At step k (time k *
``step_seconds``) it holds the cell that contains its centre; positions off
the grid hold nothing.
"""

from __future__ import annotations

import math

import numpy as np

from basekit.cells import GRID_SIZE, OBSTRUCTED


class MovingCells:
    """The grid cells held by ``movers`` at each step of an episode."""

    def __init__(self, movers, cell_size: float, step_seconds: float, shape: tuple[int, int] = (GRID_SIZE, GRID_SIZE)):
        if not (math.isfinite(cell_size) and cell_size > 0):
            raise ValueError(f"cell_size must be finite and > 0, got {cell_size}")
        if not (math.isfinite(step_seconds) and step_seconds > 0):
            raise ValueError(f"step_seconds must be finite and > 0, got {step_seconds}")
        self.movers = list(movers)
        self.cell_size = float(cell_size)
        self.step_seconds = float(step_seconds)
        self.shape = tuple(shape)

    def cells(self, step: int) -> list[tuple[int, int]]:
        """(row, col) of every cell a mover holds at ``step``."""
        rows, cols = self.shape
        held = []
        for mover in self.movers:
            x, y = mover.position(step * self.step_seconds)
            col, row = math.floor(x / self.cell_size), rows - 1 - math.floor(y / self.cell_size)
            if 0 <= row < rows and 0 <= col < cols:
                held.append((row, col))
        return held

    def overlay(self, cells: np.ndarray, step: int, keep_free=()) -> np.ndarray:
        """A copy of ``cells`` with the movers' cells obstructed (``keep_free``: cells never marked, e.g. a robot's)."""
        seen = np.array(cells, copy=True)
        keep = {tuple(int(v) for v in p) for p in keep_free}
        for p in self.cells(step):
            if p not in keep:
                seen[p] = OBSTRUCTED
        return seen
