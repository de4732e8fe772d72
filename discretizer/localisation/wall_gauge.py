"""How far one scan says the estimate is off across the straight walls beside the robot: a vacuum's edge sensor.

The localiser's estimate is good to a centimetre or two (a particle filter on a 1 cm likelihood field, updated as
the robot moves); the edge pass needs the body within a few millimetres of the wall, since only a centre at the
free space's edge sweeps the reachable floor's outermost strip. A vacuum holds that distance with a side sensor;
here the lidar's own echoes off the wall serve: the beams ending within ``BAND_M`` of a straight wall of the map
(placed through the estimate) lie off its line by how far the estimate is off across it, in the mean (a beam's
range noise is 2 cm; a hundred of them put the wall to a few millimetres). A line fitted to those offsets along the
wall, read at the robot's foot on it, leaves out what a heading error adds (the echoes turn about the robot). Two
walls at an angle (a corner) fix both directions; one wall fixes the distance across it and nothing along it.

The walls are the map's, never the simulator's truth: the straight pieces of the obstacles' outlines and the room's
square, at least ``WALL_MIN_M`` long, where the floor lies on one side (:func:`map_walls`). It corrects nothing by
itself: a follower adds the fix to the estimate where it steers along a wall (``discretizer.planner.FollowPath``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from discretizer.localisation.scan_fit import endpoints

WALL_MIN_M = 0.15
"""A straight piece of the map's surface at least this long is a wall the gauge measures against (a table leg's or a
plant pot's outline is many short pieces: none)."""
REACH_M = 0.30
"""Walls whose line passes within this of the estimate, on its floor side, are measured."""
BAND_M = 0.08
"""Echoes placed through the estimate this close to a wall's line are that wall's (the estimate is good to a
centimetre or two; what stands in front of the wall is farther off it)."""
INLIER_M = 0.04
"""... and of those, the ones this close to their median offset are kept (a stray echo, or one off a corner)."""
INSET_M = 0.05
"""Echoes this close to a wall's ends are left out (at an inside corner the other wall's echoes cross its line)."""
ALONG_M = 0.30
"""Echoes at most this far along the wall from the robot's foot on it are used (beyond, a beam meets the wall at a
glancing angle)."""
MIN_ECHOES = 15
"""A wall with fewer usable echoes than this in a scan gives no fix."""
SAMPLE_M = 0.01
"""The map's outlines are tested for floor on either side this often ..."""
SIDE_M = 0.003
"""... this far off them."""


@dataclass(frozen=True)
class Walls:
    """The map's straight walls: per wall, its start ``p0`` (k, 2), unit direction ``d``, the unit normal ``n``
    pointing to the floor, and its ``length``."""

    p0: np.ndarray
    d: np.ndarray
    n: np.ndarray
    length: np.ndarray

    def __len__(self) -> int:
        return len(self.length)


def map_walls(room, min_length: float = WALL_MIN_M) -> Walls:
    """The straight walls of ``room``'s map (a ``robotsim.room.Room``): the edges of its square and of its obstacles'
    outlines (``robotsim.raycast.room_geometry``'s segments; discs have none), cut to where the floor lies on exactly
    one side (two boxes side by side share an edge that is no wall), joined where pieces run on along one line, and
    kept where at least ``min_length`` long."""
    from robotsim.raycast import room_geometry

    edges = [((x0, y0), (x1, y1)) for x0, y0, x1, y1 in room_geometry(room)[0]]
    pieces = []  # (p0, d, n, t0, t1) per piece with floor on its n side
    for a, b in edges:
        a, b = np.asarray(a), np.asarray(b)
        length = float(np.hypot(*(b - a)))
        if length <= 0.0:
            continue
        d = (b - a) / length
        left = np.array([-d[1], d[0]])
        k = max(2, int(math.ceil(length / SAMPLE_M)) + 1)
        t = np.linspace(0.0, length, k)
        q = a[None, :] + t[:, None] * d[None, :]
        on_left = room.on_floor(q[:, 0] + SIDE_M * left[0], q[:, 1] + SIDE_M * left[1])
        on_right = room.on_floor(q[:, 0] - SIDE_M * left[0], q[:, 1] - SIDE_M * left[1])
        for side, mask in ((1.0, on_left & ~on_right), (-1.0, on_right & ~on_left)):
            for lo, hi in _true_runs(mask):
                if t[hi] - t[lo] > 0.0:
                    pieces.append((a, d, side * left, float(t[lo]), float(t[hi])))
    walls = _joined(pieces)
    keep = [w for w in walls if w[3] >= min_length]
    if not keep:
        e = np.empty((0, 2))
        return Walls(e, e, e, np.empty(0))
    return Walls(np.array([w[0] for w in keep]), np.array([w[1] for w in keep]), np.array([w[2] for w in keep]),
                 np.array([w[3] for w in keep]))


def _true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), (np.flatnonzero(d == -1) - 1).tolist()))


def _joined(pieces) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """Pieces on one line with the floor on the same side, touching or overlapping, as one wall each:
    (start, direction, floor normal, length)."""
    lines: dict = {}
    for a, d, n, t0, t1 in pieces:
        # One key per line and floor side: the normal, and the line's offset along it.
        key = (round(float(n[0]), 6), round(float(n[1]), 6), round(float(np.dot(a, n)), 6))
        u = np.array([n[1], -n[0]])  # one direction per line, whichever way the edge ran
        s0, s1 = sorted((float(np.dot(a + t0 * d, u)), float(np.dot(a + t1 * d, u))))
        lines.setdefault(key, (n, u, []))[2].append((s0, s1))
    out = []
    for (_, _, off), (n, u, spans) in lines.items():
        spans.sort()
        lo, hi = spans[0]
        for s0, s1 in spans[1:] + [(math.inf, math.inf)]:
            if s0 <= hi + SAMPLE_M:
                hi = max(hi, s1)
                continue
            out.append((off * n + lo * u, u, n, hi - lo))
            lo, hi = s0, s1
    return out


def wall_fix(walls: Walls, pose, angles, ranges, reach: float = REACH_M) -> tuple[float, float] | None:
    """The shift (dx, dy, room frame) that moves the estimate ``pose`` (x, y, heading: where the scan was taken, by
    the estimate) to where one scan (body-frame ``angles``, ``ranges``) puts it across the ``walls`` within ``reach``
    of it: per wall, a line through its echoes' offsets from it, read at the robot's foot (its slope is what the
    heading's error adds: the echoes turn about the robot with it); the shifts across the walls so measured, least
    squares (one wall: across it only). None where no wall within reach has MIN_ECHOES."""
    if not len(walls):
        return None
    x, y = float(pose[0]), float(pose[1])
    rel = np.array([x, y])[None, :] - walls.p0
    across = (rel * walls.n).sum(1)
    foot = (rel * walls.d).sum(1)
    near = np.flatnonzero((across > 0.0) & (across < reach) & (foot > -reach) & (foot < walls.length + reach))
    if not len(near):
        return None
    pts = endpoints(pose, angles, ranges)
    normal = np.zeros((2, 2))
    rhs = np.zeros(2)
    for k in near:
        q = pts - walls.p0[k]
        t = q @ walls.d[k]
        e = q @ walls.n[k]
        use = ((np.abs(e) < BAND_M) & (t > INSET_M) & (t < walls.length[k] - INSET_M)
               & (np.abs(t - foot[k]) < ALONG_M))
        if use.sum() < MIN_ECHOES:
            continue
        e, t = e[use], t[use] - foot[k]
        keep = np.abs(e - np.median(e)) < INLIER_M
        if keep.sum() < MIN_ECHOES:
            continue
        e, t = e[keep], t[keep]
        # e = a + b t: the heading error tilts the echoes about the robot (b); a is the offset at its foot.
        tm, em = t.mean(), e.mean()
        var = ((t - tm) ** 2).sum()
        b = ((t - tm) * (e - em)).sum() / var if var > 1e-9 else 0.0
        offset = em - b * tm
        w = float(len(e))
        nk = walls.n[k]
        normal += w * np.outer(nk, nk)
        rhs += w * offset * nk
    if not normal.any():
        return None
    # Least squares over the walls' normals; along a lone wall (or parallel ones) nothing is known: left as it is.
    vals, vecs = np.linalg.eigh(normal)
    shift = np.zeros(2)
    for i in range(2):
        if vals[i] > 1e-6 * max(vals[1], 1e-12) and vals[i] > 1.0:
            shift += vecs[:, i] * (vecs[:, i] @ rhs) / vals[i]
    # The echoes lie off the walls by how far the estimate is off: the robot is that much the other way.
    return (float(-shift[0]), float(-shift[1]))


PARALLEL_RAD = math.radians(3.0)
"""A path's straight run within this of a wall's direction runs along it (:func:`beside`)."""


def beside(walls: Walls, a, b, near: float, within: float) -> tuple[float, float] | None:
    """The wall the straight run from ``a`` to ``b`` (room-frame points) runs along: parallel to it within
    PARALLEL_RAD, on its floor side, its line between ``near - within`` and ``near + within`` from the run's middle,
    and beside the run for at least half the run's length; the nearest such wall as (its distance from the run's
    middle, +1 when it lies on the run's left, -1 on its right), None where there is none."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    length = float(np.hypot(*(b - a)))
    if not len(walls) or length < 1e-6:
        return None
    u = (b - a) / length
    mid = 0.5 * (a + b)
    par = np.abs(walls.d[:, 0] * u[1] - walls.d[:, 1] * u[0]) < math.sin(PARALLEL_RAD)
    dist = ((mid[None, :] - walls.p0) * walls.n).sum(1)
    ta = ((a[None, :] - walls.p0) * walls.d).sum(1)
    tb = ((b[None, :] - walls.p0) * walls.d).sum(1)
    lo, hi = np.minimum(ta, tb), np.maximum(ta, tb)
    overlap = np.minimum(hi, walls.length) - np.maximum(lo, 0.0)
    ok = np.flatnonzero(par & (np.abs(dist - near) <= within) & (overlap >= 0.5 * length))
    if not len(ok):
        return None
    k = int(ok[np.argmin(dist[ok])])
    left = np.array([-u[1], u[0]])
    return float(dist[k]), (-1.0 if float(walls.n[k] @ left) > 0 else 1.0)
