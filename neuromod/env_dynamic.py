"""``DynamicGridCoverageEnv``: the coverage grid with obstacles that move between steps."""

from __future__ import annotations

import numpy as np

from basekit.cells import OBSTRUCTED
from neuromod.env_grid import GridCoverageEnv
from neuromod.grid import MOVES, cell_at
from neuromod.moving_cells import MovingCells

MOVER_COLOUR = (170, 40, 170)


class DynamicGridCoverageEnv(GridCoverageEnv):
    """``GridCoverageEnv`` plus moving obstacles (``neuromod.moving_cells``).

    At step k the movers' cells are obstructed: the robot sees them so and
    cannot enter them; the dirt under a mover stays until the robot reaches
    the cell after the mover has gone. A mover passing over the robot leaves
    it where it is (the grid has no pushing). Everything else, including the
    observation and reward, is as in ``GridCoverageEnv``; ``info`` adds
    ``movers`` (the cells they hold) and ``blocked_by_movers`` (moves refused
    because a mover held the target cell).
    """

    def __init__(self, movers: MovingCells, **kwargs):
        super().__init__(**kwargs)
        self.movers = movers
        self.steps, self.blocked_by_movers = 0, 0

    def _seen(self) -> np.ndarray:
        return self.movers.overlay(self.cells, self.steps, keep_free=[self.position])

    def _info(self) -> dict:
        info = super()._info()
        info["movers"] = self.movers.cells(self.steps)
        info["blocked_by_movers"] = self.blocked_by_movers
        return info

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self.steps, self.blocked_by_movers = 0, 0
        return super().reset(seed=seed, options=options)

    def step(self, action):
        if self.action_space.contains(action):
            r, c = self.position + MOVES[int(action)]
            wrap = self.grid_map.wrap
            if cell_at(self._seen(), r, c, wrap) == OBSTRUCTED and cell_at(self.cells, r, c, wrap) != OBSTRUCTED:
                self.blocked_by_movers += 1
        return super().step(action)

    def render(self):
        frame = super().render()
        if frame is None:
            return None
        px, inset = self.cell_pixels, self.cell_pixels // 6
        for r, c in self.movers.cells(self.steps):
            frame[r * px + inset:(r + 1) * px - inset, c * px + inset:(c + 1) * px - inset] = MOVER_COLOUR
        return frame
