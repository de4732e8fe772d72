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

The robot's other belief is of what it has seen that its map does not hold
(:class:`ObstacleBelief`): a person, a pet, a teammate, a chair moved since
the map was drawn. Beam endpoints that lie off the map's surfaces, placed
through the pose estimate, are kept on a 5 cm raster for a few seconds, or
until a later beam passes through them; the cells they cover are believed
obstructed, the way back to the grid plans around them and a drive stops
short of one in its way instead of bumping into it.
"""

from __future__ import annotations

import math

import numba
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
        f.dirt_changed()  # the per-cell sums are taken again (a stamp that removed nothing keeps them)
        f.changed = (0, 0, f.dirt.shape[0], f.dirt.shape[1])
        self.corrections += 1

    def cell_dirt(self) -> np.ndarray:
        """(10, 10) believed fraction of each cell's floor still dirty, row 0 north."""
        return self.field.cell_dirt()

    def cells(self) -> np.ndarray:
        """(10, 10) believed ternary cells (map obstacles, believed dirt)."""
        return ternary_cells(self.obstacles, self.cell_dirt(), self.threshold)


LIVE_RESOLUTION_M = 0.05
"""Pixel of the live-obstacle raster (m): the way back's planning pitch."""
MAPPED_TOLERANCE_M = 0.10
"""A beam ending this close to the map's surfaces (m) saw the map; farther, something the map does not hold (range
noise, 2 cm under the realistic preset, and a centimetre of estimate error stay well inside it)."""
HOLD_S = 5.0
"""Seconds a seen obstacle stays in the belief unless a later beam passes through where it was."""


@numba.njit(cache=True)
def _see(expiry, res, x, y, th, angles, ranges, field_padded, f_inv_res, f_margin, tolerance, until):  # pragma: no cover
    """Mark the endpoints of beams (through the pose (x, y, th)) that lie off the map's surfaces with ``until``;
    clear the marks the beams passed through (their pixels before the endpoint's). Returns how many were marked."""
    n = expiry.shape[0]
    fn = field_padded.shape[0]
    marked = 0
    for j in range(ranges.shape[0]):
        r = ranges[j]
        if not math.isfinite(r):
            continue
        bx = math.cos(th + angles[j])
        by = math.sin(th + angles[j])
        ex, ey = x + r * bx, y + r * by
        # Free space along the beam, up to a pixel and a half short of its end: whatever was there has gone.
        t = 0.0
        stop = r - 1.5 * res
        while t < stop:
            ix = int(math.floor((x + t * bx) / res))
            iy = int(math.floor((y + t * by) / res))
            if 0 <= ix < n and 0 <= iy < n:
                expiry[iy, ix] = -math.inf
            t += res
        ix = int(math.floor(ex / res))
        iy = int(math.floor(ey / res))
        if not (0 <= ix < n and 0 <= iy < n):
            continue
        fx = int(math.floor(ex * f_inv_res + f_margin))
        fy = int(math.floor(ey * f_inv_res + f_margin))
        d = field_padded[fy, fx] if 0 <= fx < fn and 0 <= fy < fn else math.inf
        if d > tolerance:
            expiry[iy, ix] = until
            marked += 1
    return marked


class ObstacleBelief:
    """What the robot has seen that its map does not hold: a 5 cm raster of beam endpoints off the map's surfaces,
    each kept for ``hold_s`` seconds or until a later beam passes through it.

    The robot's believed cells add those a seen obstacle covers (:meth:`cells`: the robot's disc at the cell's
    centre would touch one), the way back plans around them (:meth:`discs`), and a drive stops short of one in
    its way (:mod:`discretizer.primitives`). ``field`` is the map's
    :class:`~discretizer.localisation.field.LikelihoodField`; ``radius`` the robot's radius plus its margin.
    """

    def __init__(self, room, field, radius: float, hold_s: float = HOLD_S, tolerance: float = MAPPED_TOLERANCE_M,
                 resolution: float = LIVE_RESOLUTION_M):
        self.room = room
        self.field = field
        self.radius = float(radius)
        self.hold_s = float(hold_s)
        self.tolerance = float(tolerance)
        self.res = float(resolution)
        n = int(math.ceil(room.size / self.res))
        self.expiry = np.full((n, n), -math.inf)
        """Per pixel (row 0 south), the time until which it holds a seen obstacle."""
        centres = np.array([room.cell_center(r, c) for r in range(room.n_cells) for c in range(room.n_cells)])
        self._centres = centres.reshape(room.n_cells, room.n_cells, 2)
        self._points = np.empty((0, 2))
        self._points_at = -math.inf
        self.marked = 0
        """Beam endpoints marked so far."""
        self.unexplained = 0.0
        """Of the last scan's echoes, the fraction off the map's surfaces (a person beside the robot is a sixth of a
        lidar's; most of them: the estimate is wrong, not the room)."""

    def reset(self) -> None:
        self.expiry[:] = -math.inf
        self._points, self._points_at, self.marked, self.unexplained = np.empty((0, 2)), -math.inf, 0, 0.0

    def see(self, pose, scans, now: float) -> None:
        """Take ``scans`` (body-frame, :class:`robotsim.interface.Scan`) placed through the pose estimate."""
        f = self.field
        for s in scans:
            ranges = np.ascontiguousarray(s.ranges, dtype=np.float64)
            marked = int(_see(self.expiry, self.res, float(pose[0]), float(pose[1]), float(pose[2]),
                              np.ascontiguousarray(s.angles, dtype=np.float64), ranges, f.padded, f.inv_resolution,
                              float(f.margin), self.tolerance, now + self.hold_s))
            self.marked += marked
            self.unexplained = marked / max(1, int(np.isfinite(ranges).sum()))
        self._points_at = -math.inf

    def points(self, now: float) -> np.ndarray:
        """(k, 2) room-frame centres of the pixels that hold a seen obstacle at ``now``."""
        if now != self._points_at:
            iy, ix = np.nonzero(self.expiry > now)
            self._points = np.column_stack(((ix + 0.5) * self.res, (iy + 0.5) * self.res))
            self._points_at = now
        return self._points

    def cells(self, now: float) -> np.ndarray:
        """(10, 10) bool, row 0 north: the cells the robot cannot sit at the centre of for a seen obstacle."""
        pts = self.points(now)
        if len(pts) == 0:
            return np.zeros(self._centres.shape[:2], dtype=bool)
        c = self._centres.reshape(-1, 1, 2)
        d2 = ((c - pts[None, :, :]) ** 2).sum(axis=2)
        return (d2.min(axis=1) < self.radius * self.radius).reshape(self._centres.shape[:2])

    def discs(self, now: float, radius: float) -> list[tuple[float, float, float]]:
        """The seen obstacles as (x, y, ``radius``) discs for the way back to avoid."""
        return [(float(x), float(y), float(radius)) for x, y in self.points(now)]
