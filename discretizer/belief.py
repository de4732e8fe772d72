"""The robot's own dirt belief: which floor it thinks it has cleaned.

The paper's state needs the dirt of cells up to two away, which no real
robot can see. What it can know: the room was dirty when it set off (the
episode repopulates the dirt), and its brush cleans a known disc around it.
So every floor pixel of the known map starts dirty, and the brush footprint
is laid along the robot's *estimated* path; a cell is believed dirty by the
same threshold the truth uses. The raster and the footprint kernel are
robotsim's :class:`robotsim.dirt.DirtField`, fed with the estimate instead of
the true path, so belief and truth differ only by where the robot thinks it
went.

The dirt sensor under the brush corrects the cell under the robot: when it
reports a clear amount of dirt picked up (``surprise_m2``, a few pixels'
worth: slivers at the edge of the swath come from millimetres of estimate
error) where the belief expected under a quarter of it, in ``confirm``
control periods running (one false alarm is not evidence), the belief was wrong (dirt came back, or the robot was not
where it thought when it cleaned there); that cell's floor outside the
brush is believed dirty again. Each such correction is counted.

That rule is for rooms whose dirt comes back (``dirt_returns=True``). In a
static room the same surprise means something else: the belief once swept
floor the robot did not truly reach (wheel slip against an obstacle carries
the estimate ahead of the body), and the sensor now finds that dirt as the
brush truly passes; the sweep itself already puts that right, and
re-dirtying the cell would wrong the rest of it (measured: under the
realistic preset it did so twice in 200 primitives and changed the agent's
path). So by default surprises are only counted (``surprises``).
"""

from __future__ import annotations

import numpy as np

from basekit.cells import DIRTY_THRESHOLD, ternary_cells
from robotsim.dirt import DirtConfig, DirtField


class DirtBelief:
    """A dirt raster on the known map, swept along the pose estimate (``shared_map``: sweep another robot's
    belief raster instead of one's own, as robots sharing their dirt maps do)."""

    def __init__(self, room, obstacles: np.ndarray, brush_radius: float, pixels_per_cell: int = 20,
                 dirty_threshold: float = DIRTY_THRESHOLD, sensor_floor: float = 0.0, confirm: int = 3,
                 surprise_pixels: float = 5.0, dirt_returns: bool = False, shared_map: "DirtBelief | None" = None):
        self.room = room
        self.obstacles = np.asarray(obstacles, dtype=bool)
        self.brush_radius = float(brush_radius)
        self.threshold = float(dirty_threshold)
        self.sensor_floor = float(sensor_floor)
        res = room.cell_size / pixels_per_cell
        # Sharing another robot's raster is exchanging maps over Wi-Fi: each robot's sweeps clean both.
        self._owns_field = shared_map is None
        self.field = (DirtField(room.free_mask(pixels_per_cell), res, room.n_cells, DirtConfig())
                      if shared_map is None else shared_map.field)
        self.confirm = int(confirm)
        self.dirt_returns = bool(dirt_returns)
        self.surprises = 0
        self.surprise_m2 = max(self.sensor_floor, surprise_pixels * self.field.pixel_area)
        self.corrections = 0
        self._surprises = 0
        self._last = None

    def reset(self, pose) -> None:
        """Every floor pixel dirty (unless the raster is another robot's), then the brush disc under the robot at
        ``pose`` cleaned."""
        if self._owns_field:
            self.field.reset(np.random.default_rng(0))  # the 'full' layout draws nothing
        self.corrections = self._surprises = self.surprises = 0
        x, y = pose[0], pose[1]
        self.field.stamp(x, y, x, y, self.brush_radius, first=True)
        self._last = (x, y)

    def sweep(self, pose, sensed_dirt: float | None = None) -> float:
        """Lay the brush from the previous estimate to ``pose``; returns the dirt the belief expected to remove.

        ``sensed_dirt``: what the dirt sensor reported over the same stretch (m^2), or None without one.
        """
        x0, y0 = self._last
        x, y = pose[0], pose[1]
        removed = self.field.stamp(x0, y0, x, y, self.brush_radius).removed
        self._last = (x, y)
        expected = removed * self.field.pixel_area
        if sensed_dirt is not None:
            surprised = sensed_dirt > self.surprise_m2 and expected < 0.25 * sensed_dirt
            self._surprises = self._surprises + 1 if surprised else 0
            if self._surprises >= self.confirm:
                self.surprises += 1
                if self.dirt_returns:
                    self._redirty_cell(x, y)
                self._surprises = 0
        return expected

    def _redirty_cell(self, x: float, y: float) -> None:
        f = self.field
        row, col = self.room.cell_of(x, y)
        ppc = f.ppc
        iy0 = (self.room.n_cells - 1 - row) * ppc
        ix0 = col * ppc
        block = f.dirt[iy0:iy0 + ppc, ix0:ix0 + ppc]
        res = f.res
        yy, xx = np.mgrid[iy0:iy0 + ppc, ix0:ix0 + ppc]
        outside = (((xx + 0.5) * res - x) ** 2 + ((yy + 0.5) * res - y) ** 2) > self.brush_radius ** 2
        block[outside & f.free[iy0:iy0 + ppc, ix0:ix0 + ppc]] = 1.0
        f.changed = (0, 0, f.dirt.shape[0], f.dirt.shape[1])
        self.corrections += 1

    def cell_dirt(self) -> np.ndarray:
        """(10, 10) believed fraction of each cell's floor still dirty, row 0 north."""
        return self.field.cell_dirt()

    def cells(self) -> np.ndarray:
        """(10, 10) believed ternary cells (map obstacles, believed dirt)."""
        return ternary_cells(self.obstacles, self.cell_dirt(), self.threshold)
