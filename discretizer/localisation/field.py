"""The known map's distance field: what a likelihood-field sensor model looks up.

``distance[iy, ix]`` is, for a free pixel, the distance (m) from its centre to
the centre of the nearest occupied pixel, clipped at ``max_distance`` (AMCL's
``laser_likelihood_max_dist``). The raster follows robotsim's convention:
pixel [iy, ix] is centred at ``((ix + .5) * res, (iy + .5) * res)``, row 0 is
SOUTH, the room spans ``[0, size]^2`` and everything outside it is wall, so
the raster is padded with one ring of occupied pixels before the transform.
Both transforms are ``scipy.ndimage.distance_transform_edt``, computed once.

Inside an obstacle the field reads the distance to the nearest free pixel,
and outside the room the distance to the room's square, rather than AMCL's
flat value: a beam that ends 3 cm inside a wall then scores as badly as one
that ends 3 cm short of it, so particles are not drawn towards walls (with a
flat 0 inside, every particle shifted towards a wall would explain that
wall's beams perfectly).

Outside the room the field is a raster too: a margin of ``margin`` pixels
(``max_distance`` wide) holds each pixel centre's distance to the room's
square, and beyond it every point is ``max_distance`` away. A quarter of a
tracking filter's beam endpoints fall just beyond the walls, so a lookup
there, rather than a square root, an exponential and a logarithm per beam,
halves the sensor model's time. Point ``x`` lies in padded pixel column
``floor(x / resolution + margin)`` (:meth:`LikelihoodField.padded_index`),
the one convention the numba kernel and the plain-Python reference share.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import distance_transform_edt

DEFAULT_RESOLUTION = 0.01
"""Metres per pixel: 1 cm keeps the raster's own error (<= half a pixel) well under the range noise."""
DEFAULT_MAX_DISTANCE = 2.0
"""Metres, as AMCL's ``laser_likelihood_max_dist``."""


class LikelihoodField:
    """Distance from every pixel centre of the room to the nearest occupied pixel (m), walls included."""

    def __init__(self, occupied: np.ndarray, resolution: float, max_distance: float = DEFAULT_MAX_DISTANCE):
        occupied = np.asarray(occupied)
        if occupied.ndim != 2 or occupied.shape[0] != occupied.shape[1] or occupied.shape[0] < 1:
            raise ValueError(f"occupied must be a square 2-D raster, got shape {occupied.shape}")
        if occupied.dtype != bool:
            raise ValueError(f"occupied must be boolean, got {occupied.dtype}")
        if not (np.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be a positive number of metres, got {resolution!r}")
        if not (np.isfinite(max_distance) and max_distance > 0):
            raise ValueError(f"max_distance must be a positive number of metres, got {max_distance!r}")
        self.resolution = float(resolution)
        self.max_distance = float(max_distance)
        self.occupied = occupied.copy()
        # The walls: one ring of occupied pixels just outside the room.
        padded = np.pad(occupied, 1, constant_values=True)
        to_occupied = distance_transform_edt(~padded, sampling=self.resolution)[1:-1, 1:-1]
        # An all-occupied raster has no free pixel: its depth is "everywhere deep".
        to_free = (distance_transform_edt(occupied, sampling=self.resolution) if (~occupied).any()
                   else np.full(occupied.shape, self.max_distance))
        field = np.where(occupied, to_free, to_occupied)
        self.inv_resolution = 1.0 / self.resolution
        self.margin = int(math.ceil(self.max_distance / self.resolution))
        """Pixels of the padded raster on each side of the room: past them everything is max_distance away."""
        n, m = occupied.shape[0], self.margin
        centre = (np.arange(-m, n + m) + 0.5) * self.resolution
        outside = np.maximum(0.0, np.maximum(-centre, centre - n * self.resolution))
        padded = np.minimum(np.hypot(outside[:, None], outside[None, :]), self.max_distance)
        padded[m:m + n, m:m + n] = np.minimum(field, self.max_distance)
        self.padded = np.ascontiguousarray(padded, dtype=np.float64)
        """The distance raster with the margin around it (row, column = padded_index of y, x)."""
        self.distance = self.padded[m:m + n, m:m + n]
        """The room's part of the padded raster (a view: [iy, ix] as in the module docstring)."""
        self._tables: dict[tuple[float, float, float], tuple[np.ndarray, float]] = {}
        self._indexed: dict[tuple[float, float, float], tuple[np.ndarray, np.ndarray, float]] = {}
        self._march: np.ndarray | None = None

    def log_beam_table(self, z_hit: float, z_rand_density: float, sigma_hit: float) -> tuple[np.ndarray, float]:
        """Per padded pixel, log(z_hit * exp(-d^2 / (2 sigma^2)) + z_rand_density): a beam's log-likelihood
        when it ends there, and the same for past the margin (d = max_distance); computed once per
        parameter set (a lookup beats exp and log per beam)."""
        key = (float(z_hit), float(z_rand_density), float(sigma_hit))
        got = self._tables.get(key)
        if got is None:
            def term(d):
                return np.log(z_hit * np.exp(-d * d * (1.0 / (2.0 * sigma_hit * sigma_hit))) + z_rand_density)

            got = self._tables[key] = (np.ascontiguousarray(term(self.padded)),
                                       float(term(np.array([self.max_distance]))[0]))
        return got

    def log_beam_index(self, z_hit: float, z_rand_density: float,
                       sigma_hit: float) -> tuple[np.ndarray, np.ndarray, float]:
        """:meth:`log_beam_table` as (index, values, far): ``values`` the table's distinct numbers (a few thousand:
        the field's distances are few), ``index`` per padded pixel the position of its number in ``values``
        (uint16 while they fit), so ``values[index]`` is the table bit for bit. A sensor update's look-ups scatter
        over the raster; at a quarter of the table's bytes, with ``values`` small enough to stay cached, they
        miss the caches far less (the weighting kernel takes half the time). Computed once per parameter set."""
        key = (float(z_hit), float(z_rand_density), float(sigma_hit))
        got = self._indexed.get(key)
        if got is None:
            table, far = self.log_beam_table(z_hit, z_rand_density, sigma_hit)
            # Distinct bit patterns, not distinct values: -0.0 and 0.0 stay apart, every entry comes back exact.
            bits, index = np.unique(table.view(np.int64), return_inverse=True)
            dtype = np.uint16 if len(bits) <= 1 << 16 else np.uint32
            got = self._indexed[key] = (np.ascontiguousarray(index.reshape(table.shape), dtype=dtype),
                                        np.ascontiguousarray(bits.view(np.float64)), far)
        return got

    def log_term(self, d: float, z_hit: float, z_rand_density: float, sigma_hit: float) -> float:
        """The table's expression at distance ``d`` (m): log(z_hit * exp(-d^2 / (2 sigma^2)) + z_rand_density)."""
        return math.log(z_hit * math.exp(-d * d / (2.0 * sigma_hit * sigma_hit)) + z_rand_density)

    def march_steps(self) -> np.ndarray:
        """Per room pixel, how far a ray may go from anywhere in it without reaching an occupied pixel (m),
        -1 on occupied pixels: sphere tracing's step, the centre's distance less 1.5 pixels (the point's
        and the obstacle's offsets from their pixel centres), at least half a pixel. Computed once."""
        if self._march is None:
            step = np.maximum(self.distance - 1.5 * self.resolution, 0.5 * self.resolution)
            self._march = np.ascontiguousarray(np.where(self.occupied, -1.0, step))
        return self._march

    @classmethod
    def from_room(cls, room, resolution: float = DEFAULT_RESOLUTION,
                  max_distance: float = DEFAULT_MAX_DISTANCE) -> LikelihoodField:
        """The field of a :class:`robotsim.room.Room` (its obstacles, and its walls at the boundary)."""
        return cls(room.occupancy(resolution), resolution, max_distance)

    @property
    def size(self) -> float:
        """Side of the room in metres."""
        return self.distance.shape[0] * self.resolution

    def padded_index(self, v):
        """The padded raster's column (of x) or row (of y) holding ``v``, as a float (floor taken)."""
        return np.floor(np.asarray(v, dtype=np.float64) * self.inv_resolution + self.margin)

    def at(self, x, y) -> np.ndarray:
        """Field distance at points (x, y) (arrays or scalars): the padded pixel's value, past the margin
        ``max_distance``."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        n = self.padded.shape[0]
        ix, iy = self.padded_index(x), self.padded_index(y)
        inside = (ix >= 0) & (ix < n) & (iy >= 0) & (iy < n)
        out = np.full(x.shape, self.max_distance)
        out[inside] = self.padded[iy[inside].astype(np.intp), ix[inside].astype(np.intp)]
        return out

    def free_pixels(self, clearance: float) -> np.ndarray:
        """(k, 2) indices (iy, ix) of free pixels whose centre is at least ``clearance`` from every obstacle
        and wall: where a robot of that radius may stand."""
        if clearance >= self.max_distance:
            raise ValueError(f"clearance {clearance} m must be below the field's max_distance {self.max_distance} m")
        return np.argwhere(~self.occupied & (self.distance >= clearance))
