"""Plane geometry of outlines: the one copy of the polygon formulas the map parser and robotsim share."""

from __future__ import annotations

import numpy as np


def polygon_signed_area(points: np.ndarray) -> float:
    """Shoelace area of the closed outline ``points`` (n, 2): positive when counter-clockwise."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def segments_intersect_properly(points: np.ndarray) -> bool:
    """True if two non-adjacent edges of the closed polygon cross (a self-intersecting outline)."""
    n = len(points)

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    for i in range(n):
        a, b = points[i], points[(i + 1) % n]
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            c, d = points[j], points[(j + 1) % n]
            o1, o2 = orient(a, b, c), orient(a, b, d)
            o3, o4 = orient(c, d, a), orient(c, d, b)
            if o1 * o2 < 0 and o3 * o4 < 0:
                return True
    return False
