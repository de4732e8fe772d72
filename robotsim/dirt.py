"""The dirt field: a fine floor raster that the brush cleans.

Pixels are ``cell_size / pixels_per_cell`` wide (2 cm by default); array
index ``[iy, ix]`` is the pixel centred at ``((ix + .5) * res, (iy + .5) * res)``,
so row 0 is the SOUTH edge (``cell_dirt`` flips to the grid's north-up rows).

The brush is a disc; between two control ticks the robot's path is taken
as straight, so each stamp cleans a capsule (the disc swept along a
segment). Besides cleaning, a stamp counts pixels swept for the first time
(coverage) and pixels swept at all, not counting the disc at the segment's
start that the previous stamp already swept (so "swept area" is the raster
version of brush width times path length, and unique <= swept exactly).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from basekit.errors import InputError

MAX_PIXELS_PER_CELL = 200
"""Finest dirt raster a config may ask for: 2000 x 2000 pixels over the room (2 mm on 0.4 m cells)."""


DIRT_LAYOUTS = ("full", "cells", "speckle")
"""The initial dirt layouts by name (:attr:`DirtConfig.initial`, ``--dirt-layout``)."""


@dataclass(frozen=True)
class DirtConfig:
    """How dirt is laid at episode start, removed, and (optionally) re-deposited."""

    pixels_per_cell: int = 20
    """Raster pixels along one grid cell (20 on a 0.4 m cell = 2 cm pixels)."""
    initial: str = "full"
    """Initial layout: 'full' (all floor dirty), 'cells' (whole grid cells dirty with p), 'speckle' (pixels with p)."""
    initial_fraction: float = 1.0
    """The probability p used by 'cells' and 'speckle'."""
    efficiency: float = 1.0
    """Fraction of a pixel's dirt one brush pass removes."""
    accumulate_per_s: float = 0.0
    """Dynamic rooms: expected fraction of free floor pixels soiled anew per second (0 = static)."""

    def validate(self, source: str = "dirt") -> None:
        if not isinstance(self.pixels_per_cell, int) or not 1 <= self.pixels_per_cell <= MAX_PIXELS_PER_CELL:
            raise InputError(f"must be an integer in [1, {MAX_PIXELS_PER_CELL}]", source, "pixels_per_cell")
        if self.initial not in DIRT_LAYOUTS:
            raise InputError(f"unknown layout {self.initial!r} ({', '.join(DIRT_LAYOUTS)})", source, "initial")
        for name in ("initial_fraction", "efficiency", "accumulate_per_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 1:
                raise InputError(f"must be in [0, 1], got {v!r}", source, name)


@numba.njit(cache=True, nogil=True)
def _stamp_capsule(dirt, visited, owners, sweeps, bit, free, reach, res, x0, y0, x1, y1, r, efficiency,
                   first):  # pragma: no cover
    """Clean the capsule of radius r around segment (x0,y0)-(x1,y1) for the robot whose ``owners`` bit is ``bit``.

    ``sweeps`` counts, per pixel, the stamps that swept it (saturating at 65535).
    Returns (newly visited pixels, of which in ``reach``, pixels new to this robot, of which in ``reach``,
    swept pixels, dirt removed in pixel units, pixels swept for the second time).
    """
    n_y, n_x = dirt.shape
    ix0 = max(0, int(math.floor((min(x0, x1) - r) / res)))
    ix1 = min(n_x - 1, int(math.floor((max(x0, x1) + r) / res)))
    iy0 = max(0, int(math.floor((min(y0, y1) - r) / res)))
    iy1 = min(n_y - 1, int(math.floor((max(y0, y1) + r) / res)))
    dx, dy = x1 - x0, y1 - y0
    ll = dx * dx + dy * dy
    r2 = r * r
    new = 0
    new_reach = 0
    own = 0
    own_reach = 0
    swept = 0
    twice = 0
    removed = 0.0
    for iy in range(iy0, iy1 + 1):
        py = (iy + 0.5) * res
        for ix in range(ix0, ix1 + 1):
            if not free[iy, ix]:
                continue
            px = (ix + 0.5) * res
            qx, qy = px - x0, py - y0
            if ll > 0.0:
                t = (qx * dx + qy * dy) / ll
                t = min(1.0, max(0.0, t))
            else:
                t = 0.0
            ex, ey = qx - t * dx, qy - t * dy
            if ex * ex + ey * ey <= r2:
                if first or qx * qx + qy * qy > r2:
                    swept += 1
                    k = sweeps[iy, ix]
                    if k < 65535:
                        sweeps[iy, ix] = k + 1
                        if k == 1:
                            twice += 1
                if not visited[iy, ix]:
                    visited[iy, ix] = True
                    new += 1
                    if reach[iy, ix]:
                        new_reach += 1
                if not owners[iy, ix] & bit:
                    owners[iy, ix] |= bit
                    own += 1
                    if reach[iy, ix]:
                        own_reach += 1
                d = dirt[iy, ix]
                if d > 0.0:
                    take = d * efficiency
                    dirt[iy, ix] = d - take
                    removed += take
    return new, new_reach, own, own_reach, swept, removed, twice


class Stamp(NamedTuple):
    """What one brush stamp did, in pixels (``removed``: pixel units of dirt)."""

    new: int
    """Pixels swept for the first time by any robot."""
    swept: int
    """Pixels swept, not counting the disc the previous stamp already swept."""
    removed: float
    """Dirt removed."""
    own_new: int
    """Pixels this robot swept for the first time (another robot may have swept them before)."""
    own_new_reach: int
    """Of those, pixels of the reachable floor."""
    twice: int = 0
    """Pixels swept for the second time (by any robot): the overlap's numerator grows by these."""


class DirtField:
    """Dirt and coverage rasters for one room; :meth:`reset` repopulates them per episode."""

    def __init__(self, free: np.ndarray, resolution: float, n_cells: int, config: DirtConfig):
        self.config = config
        self.res = float(resolution)
        self.n_cells = n_cells
        self.free = np.ascontiguousarray(free, dtype=np.bool_)
        self.n_free = int(self.free.sum())
        n = self.free.shape[0]
        self.ppc = n // n_cells
        self.dirt = np.zeros((n, n), dtype=np.float64)
        self._cell_dirt: np.ndarray | None = None  # cell_dirt of the raster as it stands, once computed
        self.visited = np.zeros((n, n), dtype=np.bool_)
        self.owners = np.zeros((n, n), dtype=np.uint8)
        """Per pixel, bit i set when robot i's brush has swept it (robots share one room's field)."""
        self.sweeps = np.zeros((n, n), dtype=np.uint16)
        """Per pixel, how many stamps swept it (any robot's; the disc a stamp starts on is the previous one's)."""
        self.pixel_area = self.res * self.res
        ppc = self.ppc
        # Floor pixels per cell, for per-cell fractions (north-up rows).
        self.cell_floor = self.free.reshape(n_cells, ppc, n_cells, ppc).sum(axis=(1, 3))[::-1].astype(float)
        self.reach = self.free.copy()
        """The floor that counts for coverage (set by the simulation to the reachable floor)."""
        self.changed: tuple[int, int, int, int] | None = (0, 0, n, n)
        """Raster box (iy0, ix0, iy1, ix1) whose dirt changed since a renderer last cleared it."""
        self.generation = 0
        """Counts resets, so a renderer knows when to redraw everything."""
        self.visited_count = 0
        self.reach_visited = 0
        self.swept_count = 0
        self.twice_count = 0
        """Floor pixels swept more than once (any robot's brush)."""
        self.removed = 0.0
        self.deposited = 0.0

    def reset(self, rng: np.random.Generator) -> None:
        cfg = self.config
        self.visited[:] = False
        self.owners[:] = 0
        self.sweeps[:] = 0
        self.visited_count = self.reach_visited = self.swept_count = self.twice_count = 0
        self.removed = 0.0
        self.generation += 1
        self._cell_dirt = None
        if cfg.initial == "full":
            self.dirt[:] = self.free
        elif cfg.initial == "speckle":
            self.dirt[:] = self.free & (rng.random(self.dirt.shape) < cfg.initial_fraction)
        else:
            cells = rng.random((self.n_cells, self.n_cells)) < cfg.initial_fraction
            # Cells are north-up; the raster is south-up.
            self.dirt[:] = self.free & np.kron(cells[::-1], np.ones((self.ppc, self.ppc), dtype=bool)).astype(bool)
        self.deposited = float(self.dirt.sum())
        self._touch_all()

    def _touch_all(self) -> None:
        n = self.dirt.shape[0]
        self.changed = (0, 0, n, n)

    def _touch(self, x0: float, y0: float, x1: float, y1: float, r: float) -> None:
        res = self.res
        n = self.dirt.shape[0]
        box = (max(0, int((min(y0, y1) - r) / res) - 1), max(0, int((min(x0, x1) - r) / res) - 1),
               min(n, int((max(y0, y1) + r) / res) + 2), min(n, int((max(x0, x1) + r) / res) + 2))
        c = self.changed
        self.changed = box if c is None else (min(c[0], box[0]), min(c[1], box[1]), max(c[2], box[2]),
                                              max(c[3], box[3]))

    def stamp(self, x0: float, y0: float, x1: float, y1: float, radius: float, first: bool = False,
              robot: int = 0) -> Stamp:
        """Clean along one segment with robot ``robot``'s brush (0-7); what it did."""
        new, new_reach, own, own_reach, swept, removed, twice = _stamp_capsule(
            self.dirt, self.visited, self.owners, self.sweeps, 1 << robot, self.free, self.reach, self.res, x0, y0,
            x1, y1, radius, self.config.efficiency, first)
        self.twice_count += twice
        self.visited_count += new
        self.reach_visited += new_reach
        if removed > 0.0:  # else no pixel changed (each pixel's take is d * efficiency >= 0, and removed their sum)
            self._cell_dirt = None
            self._touch(x0, y0, x1, y1, radius)
        self.swept_count += swept
        self.removed += removed
        return Stamp(new, swept, removed, own, own_reach, twice)

    def accumulate(self, seconds: float, rng: np.random.Generator) -> None:
        """Soil random floor pixels: each free pixel with probability rate * seconds."""
        p = min(1.0, self.config.accumulate_per_s * seconds)
        if p <= 0.0:
            return
        k = rng.binomial(self.n_free, p)
        if k == 0:
            return
        flat_free = np.flatnonzero(self.free.ravel())
        idx = flat_free[rng.integers(0, len(flat_free), size=k)]
        flat = self.dirt.ravel()
        self.deposited += float(np.sum(1.0 - flat[idx]))
        flat[idx] = 1.0
        self._cell_dirt = None
        self._touch_all()

    def cell_dirt(self) -> np.ndarray:
        """(n_cells, n_cells) fraction of each cell's floor still dirty, row 0 north; 0 where no floor.

        Computed once per state of the raster (a brush stamp, a deposit or a reset makes a new one; code that
        writes :attr:`dirt` itself calls :meth:`dirt_changed`), a fresh copy each call."""
        if self._cell_dirt is None:
            n = self.n_cells
            sums = self.dirt.reshape(n, self.ppc, n, self.ppc).sum(axis=(1, 3))[::-1]
            with np.errstate(invalid="ignore", divide="ignore"):
                self._cell_dirt = np.where(self.cell_floor > 0, sums / np.maximum(self.cell_floor, 1), 0.0)
        return self._cell_dirt.copy()

    def dirt_changed(self) -> None:
        """Say that :attr:`dirt` was written from outside this class (forgets the per-cell sums)."""
        self._cell_dirt = None
