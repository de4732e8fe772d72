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
"""

from __future__ import annotations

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
        self.distance = np.ascontiguousarray(np.minimum(field, self.max_distance), dtype=np.float64)

        self._tables: dict[tuple[float, float, float], np.ndarray] = {}

    def log_beam_table(self, z_hit: float, z_rand_density: float, sigma_hit: float) -> np.ndarray:
        """Per pixel, log(z_hit * exp(-d^2 / (2 sigma^2)) + z_rand_density): a beam's log-likelihood
        when it ends there; computed once per parameter set (a lookup beats exp and log per beam)."""
        key = (float(z_hit), float(z_rand_density), float(sigma_hit))
        table = self._tables.get(key)
        if table is None:
            d = self.distance
            table = np.log(z_hit * np.exp(-d * d * (1.0 / (2.0 * sigma_hit * sigma_hit))) + z_rand_density)
            self._tables[key] = table = np.ascontiguousarray(table)
        return table

    @classmethod
    def from_room(cls, room, resolution: float = DEFAULT_RESOLUTION,
                  max_distance: float = DEFAULT_MAX_DISTANCE) -> LikelihoodField:
        """The field of a :class:`robotsim.room.Room` (its obstacles, and its walls at the boundary)."""
        return cls(room.occupancy(resolution), resolution, max_distance)

    @property
    def size(self) -> float:
        """Side of the room in metres."""
        return self.distance.shape[0] * self.resolution

    def at(self, x, y) -> np.ndarray:
        """Field distance at points (x, y) (arrays or scalars): the pixel's value, outside the room the
        distance to the room's square (clipped at ``max_distance``)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        n = self.distance.shape[0]
        ix = np.floor(x / self.resolution)
        iy = np.floor(y / self.resolution)
        inside = (ix >= 0) & (ix < n) & (iy >= 0) & (iy < n)
        size = self.size
        out = np.array(np.minimum(np.hypot(np.maximum(0.0, np.maximum(-x, x - size)),
                                           np.maximum(0.0, np.maximum(-y, y - size))), self.max_distance))
        out[inside] = self.distance[iy[inside].astype(np.intp), ix[inside].astype(np.intp)]
        return out

    def free_pixels(self, clearance: float) -> np.ndarray:
        """(k, 2) indices (iy, ix) of free pixels whose centre is at least ``clearance`` from every obstacle
        and wall: where a robot of that radius may stand."""
        if clearance >= self.max_distance:
            raise ValueError(f"clearance {clearance} m must be below the field's max_distance {self.max_distance} m")
        return np.argwhere(~self.occupied & (self.distance >= clearance))
