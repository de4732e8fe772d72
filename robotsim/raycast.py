"""Exact range rays against the room's geometry, cast by a numba kernel.

pymunk's ``segment_query_first`` costs about 8 us per ray; a 360-beam laser
scan at that price is 2.8 ms. The room's geometry is static and simple, so
it is converted once to line segments (the room square's four inner faces,
every rectangle's and polygon's outline) and discs, and a scan is one pass
of a compiled kernel over them. A polygon is cast against its outline, not
against the convex parts pymunk splits it into: the first hit from outside
is the same, and the parts' shared inner edges cannot be hit first.

Every segment is oriented with the floor on its right (obstacle outlines
counter-clockwise, the room's walls clockwise). A ray from the floor that
first meets a segment crosses it from right to left, so its origin lies on
the segment's right: per scan, segments with the origin on their left are
skipped, and the rest (with the discs) are visited nearest first, stopping
once the nearest possible hit on the next one is beyond the best so far.
Edges shared by two obstacles (adjacent ``#`` cells, a ROS map's merged
boxes) lie inside their union, so no ray from the floor can meet them
first; they are dropped once. All of this is exact.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from basekit.geometry import polygon_signed_area
from robotsim.room import Room
from robotsim.shapes import Circle, Polygon, Rect


def room_geometry(room: Room) -> tuple[np.ndarray, np.ndarray]:
    """(segments (n, 4) as x0, y0, x1, y1; discs (m, 3) as x, y, r) of the room's walls and obstacles."""
    s = room.size
    # The room square clockwise: the floor, inside it, is on each wall's right.
    segs: list[tuple[float, float, float, float]] = [(0.0, 0.0, 0.0, s), (0.0, s, s, s), (s, s, s, 0.0),
                                                      (s, 0.0, 0.0, 0.0)]
    discs: list[tuple[float, float, float]] = []
    for shape in room.shapes:
        if isinstance(shape, Circle):
            discs.append((shape.x, shape.y, shape.r))
        elif isinstance(shape, (Rect, Polygon)):
            pts = shape.outline()
            if polygon_signed_area(pts) < 0:
                pts = pts[::-1]
            for i in range(len(pts)):
                a, b = pts[i], pts[(i + 1) % len(pts)]
                segs.append((float(a[0]), float(a[1]), float(b[0]), float(b[1])))
        else:  # pragma: no cover - Shape is a closed union
            raise TypeError(f"unknown shape {shape!r}")
    return _drop_shared_edges(np.asarray(segs, dtype=np.float64)), np.asarray(discs, dtype=np.float64).reshape(-1, 3)


def _drop_shared_edges(segs: np.ndarray) -> np.ndarray:
    # Only exact reversals of obstacle edges are dropped (the four walls, rows 0-3, are kept).
    key = {}
    for i in range(4, len(segs)):
        key.setdefault(tuple(np.round(segs[i], 12)), []).append(i)
    drop = set()
    for i in range(4, len(segs)):
        x0, y0, x1, y1 = segs[i]
        rev = tuple(np.round((x1, y1, x0, y0), 12))
        if rev in key:
            drop.add(i)
            drop.update(key[rev])
    keep = [i for i in range(len(segs)) if i not in drop]
    return np.ascontiguousarray(segs[keep])


@numba.njit(cache=True, nogil=True)
def _cast(segs, discs, x, y, theta, angles, range_max, out):  # pragma: no cover - compiled
    """Distance along theta + angles[i] from (x, y) to the first segment or disc, capped at range_max."""
    n_s = segs.shape[0]
    n_d = discs.shape[0]
    key = np.empty(n_s + n_d)
    idx = np.empty(n_s + n_d, dtype=np.int64)
    # Per candidate, what does not depend on the beam, computed once per scan with the same operations the
    # beams' tests would repeat: a segment's edge (ex, ey), its start from the origin (wx, wy) and their cross
    # product; a disc's centre offset (fx, fy) and |f|^2 - r^2.
    ca = np.empty(n_s + n_d)
    cb = np.empty(n_s + n_d)
    cc = np.empty(n_s + n_d)
    cd = np.empty(n_s + n_d)
    ce = np.empty(n_s + n_d)
    m = 0
    for j in range(n_s):
        ax, ay = segs[j, 0], segs[j, 1]
        ex = segs[j, 2] - ax
        ey = segs[j, 3] - ay
        px, py = x - ax, y - ay
        if ex * py - ey * px > 0.0:
            continue  # origin on the segment's left (obstacle) side: a first hit is impossible
        ll = ex * ex + ey * ey
        t = min(1.0, max(0.0, (px * ex + py * ey) / ll)) if ll > 0.0 else 0.0
        qx, qy = px - t * ex, py - t * ey
        key[m] = math.sqrt(qx * qx + qy * qy)  # no hit on this segment can be nearer
        idx[m] = j
        wx = ax - x
        wy = ay - y
        ca[m], cb[m], cc[m], cd[m], ce[m] = ex, ey, wx, wy, wx * ey - wy * ex
        m += 1
    for j in range(n_d):
        fx, fy = x - discs[j, 0], y - discs[j, 1]
        key[m] = math.sqrt(fx * fx + fy * fy) - discs[j, 2]
        idx[m] = -1 - j
        ca[m], cb[m], cc[m] = fx, fy, fx * fx + fy * fy - discs[j, 2] * discs[j, 2]
        m += 1
    order = np.argsort(key[:m])
    for i in range(angles.shape[0]):
        a = theta + angles[i]
        dx = math.cos(a)
        dy = math.sin(a)
        best = range_max
        for o in order:
            if key[o] >= best:
                break
            if idx[o] >= 0:
                ex = ca[o]
                ey = cb[o]
                den = dx * ey - dy * ex
                if den == 0.0:
                    continue  # parallel: a grazing ray meets the neighbouring edges instead
                t = ce[o] / den
                if t < 0.0 or t >= best:
                    continue
                u = (cc[o] * dy - cd[o] * dx) / den
                if 0.0 <= u <= 1.0:
                    best = t
            else:
                b = ca[o] * dx + cb[o] * dy
                disc = b * b - cc[o]
                if disc < 0.0:
                    continue
                t = -b - math.sqrt(disc)
                if 0.0 <= t < best:  # a start inside the disc sees no hit, as in pymunk
                    best = t
        out[i] = best
    return out


class RayCaster:
    """Casts body-frame beams from a pose against one room's static geometry.

    ``cast`` is exact (double precision) against walls, rectangles, circles
    and polygons; the reference it is tested against is pymunk's
    ``segment_query_first`` on the room's own space.
    """

    def __init__(self, room: Room):
        self.room = room
        self.segments, self.discs = room_geometry(room)

    def cast(self, x: float, y: float, theta: float, angles: np.ndarray, range_max: float,
             moving: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Distances (m) from (x, y) along ``theta + angles`` to the first hit, ``range_max`` where none is nearer.

        ``moving`` adds geometry that is not part of the room, as it stands at
        this instant: (segments (n, 4), discs (m, 3)) in the layout of
        :func:`room_geometry` (other robots, people, pets). Its segments must
        have the floor on their right, like the room's obstacle outlines.
        """
        angles = np.ascontiguousarray(angles, dtype=np.float64)
        if angles.ndim != 1:
            raise ValueError(f"angles must be a 1-d array, got shape {angles.shape}")
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
            raise ValueError(f"pose must be finite, got {x!r}, {y!r}, {theta!r}")
        if not (math.isfinite(range_max) and range_max > 0):
            raise ValueError(f"range_max must be a positive number, got {range_max!r}")
        segs, discs = self.segments, self.discs
        if moving is not None:
            extra_segs, extra_discs = (np.asarray(a, dtype=np.float64) for a in moving)
            if len(extra_segs):
                segs = np.ascontiguousarray(np.vstack([segs, extra_segs.reshape(-1, 4)]))
            if len(extra_discs):
                discs = np.ascontiguousarray(np.vstack([discs, extra_discs.reshape(-1, 3)]))
        out = np.empty(angles.shape[0], dtype=np.float64)
        return _cast(segs, discs, float(x), float(y), float(theta), angles, float(range_max), out)
