"""A continuous room as the paper's 10x10 ternary cells.

Thresholds (documented in docs/BRIDGE.md):

- a cell is OBSTRUCTED when the robot cannot sit at its centre or cannot drive from it half-way to a
  free neighbour: ``robotsim.room.Room.obstructed_cells``, the one meaning of an obstructed cell in the
  physical room, which the simulator's true cell codes and pictures use too;
- a free cell is DIRTY when more than ``basekit.cells.DIRTY_THRESHOLD`` of
  its floor is still dirty (``basekit.cells.ternary_cells``).
"""

from __future__ import annotations

import numpy as np

from neuromod.maps import GridMap


def grid_version(room, robot_radius: float, name: str | None = None) -> GridMap:
    """The room as a walled grid map (a physical room cannot wrap)."""
    blocked = room.obstructed_cells(robot_radius)
    if blocked.all():
        from basekit.errors import InputError

        raise InputError(f"no cell has room for a {robot_radius:g} m robot at its centre", room.source, "grid")
    return GridMap(blocked, wrap=False, name=name or getattr(room, "name", "room"))


def grid_ceiling(room, reachable: np.ndarray, res: float, start, robot_radius: float,
                 brush_radius: float) -> dict:
    """The most any agent on the room's grid version can cover, whatever it learns and however long it runs.

    An agent on the paper's grid moves N/E/S/W from a free cell's centre to a free neighbour's, so it
    can only ever stand on the free cells 4-connected to the start's cell (``component_cells`` of
    ``free_cells``), and its brush can only ever pass over the floor within ``brush_radius`` of the
    segments joining neighbouring centres there. Returns ``floor``: that floor over the ``reachable``
    raster (row 0 south, pixels ``res`` wide, :func:`robotsim.metrics.reachable_floor`), to a quarter
    pixel; ``cells``: ``component_cells / free_cells``. What lies outside is floor that only a
    robot off the grid's moves (a recovery, a push) can sweep.
    """
    from scipy import ndimage

    blocked = room.obstructed_cells(robot_radius)
    labels, _ = ndimage.label(~blocked)  # the default structure is the N/E/S/W cross
    row, col = room.cell_of(start.x, start.y)
    component = labels == labels[row, col] if labels[row, col] else np.zeros_like(blocked)
    segments = []
    n = room.n_cells
    for r, c in zip(*np.nonzero(component)):
        a = room.cell_center(r, c)
        segments.append((a, a))
        for dr, dc in ((0, 1), (1, 0)):
            if r + dr < n and c + dc < n and component[r + dr, c + dc]:
                segments.append((a, room.cell_center(r + dr, c + dc)))
    free_cells = int((~blocked).sum())
    return {"floor": moves_sweep(reachable, res, segments, brush_radius),
            "cells": float(component.sum() / max(1, free_cells)),
            "component_cells": int(component.sum()), "free_cells": free_cells}


def moves_sweep(reachable: np.ndarray, res: float, segments, brush_radius: float) -> float:
    """The share of the ``reachable`` floor (row 0 south, pixels ``res`` wide) within ``brush_radius`` of any of
    ``segments``, axis-aligned ``((x0, y0), (x1, y1))`` in metres (a point when both ends are one)."""
    # Each pixel sampled at four points a quarter pixel off its centre: the brush's edge runs exactly through
    # the centres of whole rows of pixels where cells are a whole number of pixels (0.15 m from a centre line at
    # 0.2 m, pixels centred at 0.01 m + 2 cm k), which so count half, as an edge through their middle does.
    n_y, n_x = reachable.shape
    q = np.array([0.25, 0.75])
    ys = ((np.arange(n_y)[:, None] + q[None, :]) * res).ravel()
    xs = ((np.arange(n_x)[:, None] + q[None, :]) * res).ravel()
    swept = np.zeros((2 * n_y, 2 * n_x), dtype=bool)
    reach = brush_radius + res
    for (x0, y0), (x1, y1) in segments:  # axis-aligned: the distance to a segment is the clamped offset
        lo_x, hi_x = min(x0, x1), max(x0, x1)
        lo_y, hi_y = min(y0, y1), max(y0, y1)
        cols = slice(*np.searchsorted(xs, (lo_x - reach, hi_x + reach)))
        rows = slice(*np.searchsorted(ys, (lo_y - reach, hi_y + reach)))
        px, py = xs[cols][None, :], ys[rows][:, None]
        dx = np.maximum(np.maximum(lo_x - px, px - hi_x), 0.0)
        dy = np.maximum(np.maximum(lo_y - py, py - hi_y), 0.0)
        swept[rows, cols] |= dx**2 + dy**2 <= brush_radius**2
    share = swept.reshape(n_y, 2, n_x, 2).mean(axis=(1, 3))
    return float(share[reachable].sum() / max(1, int(reachable.sum())))


def room_grid_ceiling(room, start=None, config=None) -> dict:
    """:func:`grid_ceiling` of ``room`` for a robot of ``config`` (``robotsim.SimConfig``; default) starting at
    ``start`` (a pose; the map's start by default), on the reachable floor as the simulator counts it."""
    from robotsim.config import SimConfig
    from robotsim.metrics import reachable_floor

    config = config if config is not None else SimConfig()
    rc = config.robot
    start = start if start is not None else room.default_start(rc.radius)
    res = room.cell_size / config.dirt.pixels_per_cell
    reachable = reachable_floor(~room.occupancy(res), res, start, rc.radius, rc.brush_radius)
    return grid_ceiling(room, reachable, res, start, rc.radius, rc.brush_radius)
