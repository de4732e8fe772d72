"""The way back to the grid: a path through the known map from the pose estimate to a cell a grid agent can stand in.

The bridge needs it when the estimate ends a step in a cell the grid never
enters (:func:`discretizer.env_physics.movable_cells`): a person pushed the
robot, or a filter that jumped drove it, into a row of furniture cells or a
pocket only reachable diagonally. A straight line back usually runs into the
furniture that made the cell obstructed, so the way is planned on the map:
the shortest 4-connected path over a 5 cm raster of the places where the
robot's disc clears every obstacle (SciPy's Dijkstra from every target cell
centre at once), thinned to waypoints 20 cm apart. Where a bumper fired on
the way (a person, a chair moved since the map was drawn), the next try
plans around that spot.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

STEP_M = 0.05
"""Raster pitch of the planner (m): a fifth of a drive's 0.4 m, several pixels across any gap the robot fits."""
WAYPOINT_EVERY = 4
"""Pixels between waypoints (20 cm): short enough legs that a turn at each keeps the robot on the planned path."""
START_SEARCH_M = 0.3
"""The path starts at the clear pixel nearest the estimate, if one is this close (the robot may sit nearer an
obstacle than the planner's clearance)."""


class ReturnPlanner:
    """Shortest ways from anywhere clear to the nearest of ``goals`` (cells), on ``field``'s distance raster.

    ``field`` is a :class:`discretizer.localisation.field.LikelihoodField` of the room; a pixel is clear when the
    map's distance at its centre is at least ``clearance`` (m).
    """

    def __init__(self, room, field, goals, clearance: float):
        self.room = room
        k = max(1, int(round(STEP_M / field.resolution)))
        # Pixel centres of the coarse raster, sampled from the fine one's (row 0 south, as the field).
        d = field.distance[k // 2::k, k // 2::k]
        self.step = k * field.resolution
        self.shape = d.shape
        clear = d >= clearance
        self.clear = clear
        targets = []
        for g in goals:
            # A goal whose centre the 1 cm field puts a few mm inside the clearance is left out (two cells of
            # the furnished room): the way back ends at another.
            p = self._pixel(*room.cell_center(int(g[0]), int(g[1])))
            if p is not None and clear[p]:
                targets.append(p)
        self._targets = {t[0] * self.shape[1] + t[1] for t in targets}
        self._plan(clear)

    def _plan(self, clear: np.ndarray) -> None:
        """Distances to the nearest target and the way there, over the ``clear`` pixels."""
        self.clear_now = clear
        n_y, n_x = self.shape
        idx = np.arange(n_y * n_x).reshape(self.shape)
        rows, cols = [], []
        for a, b in ((clear[:, :-1] & clear[:, 1:], (idx[:, :-1], idx[:, 1:])),
                     (clear[:-1, :] & clear[1:, :], (idx[:-1, :], idx[1:, :]))):
            rows.append(b[0][a])
            cols.append(b[1][a])
        i, j = np.concatenate(rows), np.concatenate(cols)
        graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(idx.size, idx.size)).tocsr()
        targets = sorted(t for t in self._targets if clear.flat[t])
        if targets:
            self.dist, self.pred = dijkstra(graph, directed=False, indices=targets, min_only=True,
                                            return_predecessors=True)[:2]
        else:
            self.dist = np.full(idx.size, np.inf)

    def _pixel(self, x: float, y: float):
        iy, ix = int(math.floor(y / self.step)), int(math.floor(x / self.step))
        if 0 <= iy < self.shape[0] and 0 <= ix < self.shape[1]:
            return iy, ix
        return None

    def _centre(self, flat: int) -> tuple[float, float]:
        iy, ix = divmod(int(flat), self.shape[1])
        return ((ix + 0.5) * self.step, (iy + 0.5) * self.step)

    def path(self, x: float, y: float, blocked=()):
        """(goal cell, waypoints ending at its centre) from (x, y), or None when no clear way leads to a goal.

        ``blocked``: (x, y, radius) discs the way must avoid besides the map (where a bumper just fired:
        a person, a chair moved since the map was drawn)."""
        clear = self.clear
        if blocked:
            cy, cx = (np.indices(self.shape) + 0.5) * self.step
            clear = clear.copy()
            for bx, by, r in blocked:
                clear &= np.hypot(cx - bx, cy - by) > r
        if clear is not self.clear_now and not np.array_equal(clear, self.clear_now):
            self._plan(clear)
        n_y, n_x = self.shape
        reach = int(math.ceil(START_SEARCH_M / self.step))
        here = self._pixel(min(max(x, 0.0), n_x * self.step - 1e-9), min(max(y, 0.0), n_y * self.step - 1e-9))
        best, best_d = None, math.inf
        for iy in range(max(0, here[0] - reach), min(n_y, here[0] + reach + 1)):
            for ix in range(max(0, here[1] - reach), min(n_x, here[1] + reach + 1)):
                flat = iy * n_x + ix
                if not clear[iy, ix] or not math.isfinite(self.dist[flat]):
                    continue
                cx, cy = self._centre(flat)
                d = math.hypot(cx - x, cy - y)
                if d <= START_SEARCH_M and d < best_d:
                    best, best_d = flat, d
        if best is None:
            return None
        chain = [best]
        while chain[-1] not in self._targets:
            chain.append(int(self.pred[chain[-1]]))
        goal_xy = self._centre(chain[-1])
        goal = self.room.cell_of(*goal_xy)
        # From the clear pixel by the robot, every WAYPOINT_EVERY-th pixel of the way, to the goal's centre.
        points = [self._centre(f) for f in chain[::WAYPOINT_EVERY]]
        points.append(self.room.cell_center(*goal))
        return goal, points
