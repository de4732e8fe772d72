"""Obstacle shapes in the room frame (metres, x east, y north).

Each shape knows three things the rest of the package needs: its pymunk
shapes (for collisions and ray casts), which raster points it covers (for the
dirt field and the free-floor mask), and its outline (for drawing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk
from pymunk.autogeometry import convex_decomposition

from basekit.geometry import polygon_signed_area


def _points_in_polygon(xs: np.ndarray, ys: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule, vectorised over the query points (works for concave polygons)."""
    inside = np.zeros(np.broadcast(xs, ys).shape, dtype=bool)
    n = len(poly)
    for i in range(n):
        x0, y0 = poly[i]
        x1, y1 = poly[(i + 1) % n]
        if y0 == y1:
            continue
        crosses = (ys >= min(y0, y1)) & (ys < max(y0, y1))
        x_at = x0 + (ys - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (xs < x_at)
    return inside


@dataclass(frozen=True)
class Rect:
    """A rectangle: centre (x, y), width along its own x, height along its own y, angle in radians."""

    x: float
    y: float
    w: float
    h: float
    angle: float = 0.0

    def outline(self) -> np.ndarray:
        c, s = math.cos(self.angle), math.sin(self.angle)
        hw, hh = self.w / 2, self.h / 2
        local = np.array([[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.array([self.x, self.y])

    def covers(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.angle), math.sin(self.angle)
        dx, dy = xs - self.x, ys - self.y
        u = c * dx + s * dy
        v = -s * dx + c * dy
        return (np.abs(u) <= self.w / 2) & (np.abs(v) <= self.h / 2)

    def bounds(self) -> tuple[float, float, float, float]:
        o = self.outline()
        return float(o[:, 0].min()), float(o[:, 1].min()), float(o[:, 0].max()), float(o[:, 1].max())

    def pymunk_shapes(self, body: pymunk.Body) -> list[pymunk.Shape]:
        return [pymunk.Poly(body, [tuple(p) for p in self.outline()])]


@dataclass(frozen=True)
class Circle:
    """A disc: centre (x, y) and radius r (e.g. a table leg)."""

    x: float
    y: float
    r: float

    def outline(self, n: int = 32) -> np.ndarray:
        t = np.linspace(0, 2 * math.pi, n, endpoint=False)
        return np.stack([self.x + self.r * np.cos(t), self.y + self.r * np.sin(t)], axis=1)

    def covers(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        return (xs - self.x) ** 2 + (ys - self.y) ** 2 <= self.r**2

    def bounds(self) -> tuple[float, float, float, float]:
        return self.x - self.r, self.y - self.r, self.x + self.r, self.y + self.r

    def pymunk_shapes(self, body: pymunk.Body) -> list[pymunk.Shape]:
        return [pymunk.Circle(body, self.r, (self.x, self.y))]


@dataclass(frozen=True)
class Polygon:
    """A simple polygon (convex or not) given by its vertices, counter-clockwise after loading."""

    points: tuple[tuple[float, float], ...]

    def outline(self) -> np.ndarray:
        return np.asarray(self.points, dtype=float)

    def covers(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        return _points_in_polygon(xs, ys, self.outline())

    def bounds(self) -> tuple[float, float, float, float]:
        o = self.outline()
        return float(o[:, 0].min()), float(o[:, 1].min()), float(o[:, 0].max()), float(o[:, 1].max())

    def pymunk_shapes(self, body: pymunk.Body) -> list[pymunk.Shape]:
        pts = [tuple(p) for p in self.points]
        # pymunk.Poly takes the convex hull, which would fill an L-shaped sofa's
        # notch; split concave outlines into convex parts instead.
        if is_convex(self.outline()):
            return [pymunk.Poly(body, pts)]
        parts = convex_decomposition(pts + [pts[0]], 0.0)
        return [pymunk.Poly(body, [tuple(v) for v in part[:-1]]) for part in parts]


def is_convex(points: np.ndarray) -> bool:
    d = np.roll(points, -1, axis=0) - points
    cross = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
    return bool(np.all(cross >= -1e-12) or np.all(cross <= 1e-12))


def make_polygon(points: np.ndarray) -> Polygon:
    """Normalise winding to counter-clockwise (pymunk's decomposition needs it)."""
    if polygon_signed_area(points) < 0:
        points = points[::-1]
    return Polygon(tuple((float(x), float(y)) for x, y in points))


Shape = Rect | Circle | Polygon
