"""How far one scan says the pose estimate is off: the small shift that lays its beam endpoints onto the map.

The particle filter can sit 10-20 cm off for seconds while the scan, placed
through its estimate, shows the map's own walls that far from where the map
has them (a corridor's walls constrain the estimate across it, not along it;
the filter updates only after the robot has moved). A decision that asks "is
this thing I see, or bumped, on the map?" can ask the scan itself: search the
rigid shifts within ``reach`` of the estimate (translations on a grid, a few
small turns about the scan's origin) for the one whose endpoints lie nearest
the map's surfaces (a truncated quadratic on the map's distance field, capped
at ``tolerance``, so beams that end on something the map lacks weigh no more
than a miss), coarse first, then finer round the best. What lies within
``tolerance`` of the map under that shift is the map seen through the
estimate's error; what does not is something the map lacks.

It corrects nothing: the estimate stays the localiser's
(:mod:`discretizer.localisation.localiser`); the fit only answers that
question, for the ``planner`` (:mod:`discretizer.planner`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

REACH_M = 0.3
"""Largest shift searched (m): the static rooms' estimates stray up to about this far before the filter catches up;
beyond it the robot is lost, which the share of the scan off the map says (``discretizer.planner.LOST_UNEXPLAINED``)."""
COARSE_M = 0.04
"""The first grid's step (m), well inside the cost's basin (``tolerance``, 10 cm) ..."""
FINE_M = 0.01
"""... and the second's, round the first's best."""
COARSE_BEAMS = 3
"""The first grid weighs every this many echoes (a wall is a hundred of them; the second grid weighs all)."""
TURN_RAD = math.radians(3.0)
"""Largest turn searched (a heading 3 degrees off moves a wall 2 m away by 10 cm; searching 10 degrees found more
fits, and in the living room some of them wrong: docs/COVERAGE.md) ..."""
TURN_STEP_RAD = math.radians(1.0)
"""... in steps of this on the first grid, a quarter of it on the second."""


@dataclass(frozen=True)
class ScanFit:
    """The shift (``dx``, ``dy``, then a turn ``dth`` about the scan's origin ``ox``, ``oy``) of a scan placed
    through the estimate that best lays it on the map; ``explained``, the fraction of its echoes within the
    tolerance of the map's surfaces under that shift, ``explained_before`` unshifted."""

    dx: float
    dy: float
    dth: float
    ox: float
    oy: float
    explained: float
    explained_before: float

    def apply(self, points) -> np.ndarray:
        """Room-frame points placed through the estimate, moved where the fit puts them."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        c, s = math.cos(self.dth), math.sin(self.dth)
        rx, ry = p[:, 0] - self.ox, p[:, 1] - self.oy
        return np.column_stack((self.ox + self.dx + c * rx - s * ry, self.oy + self.dy + s * rx + c * ry))

    def pose(self, x: float, y: float, th: float) -> tuple[float, float, float]:
        """A pose estimate near the scan's, moved as the fit moves the scan."""
        (px, py), = self.apply([(x, y)])
        return float(px), float(py), float(th + self.dth)


def endpoints(pose, angles, ranges) -> np.ndarray:
    """(k, 2) room-frame endpoints of the beams with an echo, placed through ``pose`` (x, y, heading)."""
    r = np.asarray(ranges, dtype=float)
    ok = np.isfinite(r)
    th = pose[2] + np.asarray(angles, dtype=float)[ok]
    return np.column_stack((pose[0] + r[ok] * np.cos(th), pose[1] + r[ok] * np.sin(th)))


def _distance(field, x, y) -> np.ndarray:
    """``field.at(x, y)`` within the padded raster; beyond it the value of its outer ring (within a pixel of
    ``max_distance``, far beyond any tolerance), by clipping instead of masking."""
    last = field.padded.shape[0] - 1
    ix = np.clip(field.padded_index(x), 0, last).astype(np.intp)
    iy = np.clip(field.padded_index(y), 0, last).astype(np.intp)
    return field.padded[iy, ix]


def _costs(field, pts, ox, oy, turns, shifts, cap):
    """Per (turn, shift): the truncated quadratic cost of ``pts`` turned about (ox, oy) and shifted."""
    out = np.empty((len(turns), len(shifts)))
    rx, ry = pts[:, 0] - ox, pts[:, 1] - oy
    for i, t in enumerate(turns):
        c, s = math.cos(t), math.sin(t)
        qx, qy = ox + c * rx - s * ry, oy + s * rx + c * ry
        d = _distance(field, qx[None, :] + shifts[:, :1], qy[None, :] + shifts[:, 1:])
        out[i] = (np.minimum(d, cap) ** 2).sum(axis=1)
    return out


def _grid(cx: float, cy: float, half: float, step: float) -> np.ndarray:
    k = int(round(half / step))
    g = np.arange(-k, k + 1) * step
    return np.column_stack((cx + np.repeat(g, len(g)), cy + np.tile(g, len(g))))


def fit_scan(field, pose, angles, ranges, tolerance: float, reach: float = REACH_M) -> ScanFit | None:
    """The :class:`ScanFit` of one scan (body-frame ``angles`` and ``ranges``) taken at the estimate ``pose``, on
    the map's distance ``field`` (:class:`discretizer.localisation.field.LikelihoodField`); None for a scan with no
    echo. Shifts within ``reach`` on a COARSE_M grid and turns within TURN_RAD in TURN_STEP_RAD first, then FINE_M and
    quarter steps round the best."""
    pts = endpoints(pose, angles, ranges)
    if len(pts) == 0:
        return None
    ox, oy = float(pose[0]), float(pose[1])
    n_turn = int(round(TURN_RAD / TURN_STEP_RAD))
    turns = np.arange(-n_turn, n_turn + 1) * TURN_STEP_RAD
    shifts = _grid(0.0, 0.0, reach, COARSE_M)
    cost = _costs(field, pts[::COARSE_BEAMS], ox, oy, turns, shifts, tolerance)
    i, j = np.unravel_index(int(np.argmin(cost)), cost.shape)
    fine_turns = turns[i] + np.array([-0.5, -0.25, 0.0, 0.25, 0.5]) * TURN_STEP_RAD
    fine = _grid(shifts[j, 0], shifts[j, 1], COARSE_M, FINE_M)
    cost = _costs(field, pts, ox, oy, fine_turns, fine, tolerance)
    i, j = np.unravel_index(int(np.argmin(cost)), cost.shape)
    before = float((_distance(field, pts[:, 0], pts[:, 1]) <= tolerance).mean())
    fit = ScanFit(float(fine[j, 0]), float(fine[j, 1]), float(fine_turns[i]), ox, oy, 0.0, before)
    q = fit.apply(pts)
    return replace(fit, explained=float((_distance(field, q[:, 0], q[:, 1]) <= tolerance).mean()))
