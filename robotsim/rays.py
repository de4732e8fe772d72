"""A simulated robot's range rays: :class:`RangeRays` (noiseless casts from the chassis, the forward fan and the
world axes with their noise, the geometry that moves) and their readings (:class:`Ranges`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from basekit.cells import DIRECTIONS


class Ranges(NamedTuple):
    """Range readings in metres from the robot's centre; a ray that hits nothing reads its maximum."""

    world: tuple[float, float, float, float]
    """Along world north, east, south, west (up to ``range_max``, 2 cells by default)."""
    fan: tuple[float, ...]
    """Along the forward fan (``RobotConfig.fan_angles_deg``, relative to the heading)."""


class RangeRays:
    """Rays from one robot's centre through its world's ray caster (``World.ray_caster``, the room's static
    geometry) and what moves (other robots, people, pets: :meth:`add_moving_geometry`).

    :meth:`cast_rays` is noiseless; :meth:`fan_ranges` (the forward fan, ``RobotConfig.fan_angles_deg`` up to
    ``fan_range_max``) and :meth:`world_ranges` (world N, E, S, W up to the world's ``range_max``) add the
    range noise and dropouts (``NoiseConfig.range_sigma``, ``range_dropout``). Lifecycle: :meth:`reset_stream`
    per episode, then :meth:`reset` with the chassis (which forgets the moving geometry).
    """

    def __init__(self, world):
        self._world = world
        cfg = world.config
        self.range_max = world.range_max
        """Reach of the world-axis rays (m)."""
        self._fan = world.fan_angles
        self._fan_max = cfg.robot.fan_range_max
        self._sigma, self._dropout = cfg.noise.range_sigma, cfg.noise.range_dropout

    def reset_stream(self, rng: np.random.Generator) -> None:
        """The episode's stream of range noise."""
        self._rng = rng

    def reset(self, chassis) -> None:
        """Cast from ``chassis`` (a :class:`robotsim.robot.RobotBody`); nothing moving registered."""
        self._chassis_body = chassis.body
        self._moving: list = []

    def add_moving_geometry(self, provider) -> None:
        """Register ``provider() -> (segments (n, 4), discs (m, 3))``: geometry that moves, as it stands now; the
        rays see it beside the room's. Lasts until :meth:`reset`."""
        self._moving.append(provider)

    def moving_geometry(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Every registered provider's geometry now, stacked; None when nothing moves."""
        if not self._moving:
            return None
        parts = [provider() for provider in self._moving]
        segs = [np.asarray(s, dtype=np.float64).reshape(-1, 4) for s, _ in parts]
        discs = [np.asarray(d, dtype=np.float64).reshape(-1, 3) for _, d in parts]
        return np.vstack(segs), np.vstack(discs)

    def cast_rays(self, angles, max_range: float) -> list[float]:
        """Noiseless distances from the centre to the first obstacle along each world angle of ``angles``."""
        p = self._chassis_body.position
        return self._world.ray_caster.cast(p.x, p.y, 0.0, np.asarray(angles, dtype=np.float64), max_range,
                                           self.moving_geometry()).tolist()

    def ranges(self) -> Ranges:
        """Range readings now: the four world directions (N, E, S, W), then the forward fan, noise applied."""
        return Ranges(self.world_ranges(), self.fan_ranges())

    def world_ranges(self) -> tuple[float, float, float, float]:
        """Ranges along world N, E, S, W (up to :attr:`range_max`), noise applied."""
        rm = self.range_max
        world = self.cast_rays([d.heading for d in DIRECTIONS], rm)
        if self._sigma > 0 or self._dropout > 0:
            world = self._noisy(world, rm)
        return tuple(world)

    def fan_ranges(self) -> tuple[float, ...]:
        """Ranges along the forward fan, noise applied."""
        th = self._chassis_body.angle
        fm = self._fan_max
        fan = self.cast_rays([th + a for a in self._fan], fm)
        if self._sigma > 0 or self._dropout > 0:
            fan = self._noisy(fan, fm)
        return tuple(fan)

    def _noisy(self, values: list[float], max_range: float) -> list[float]:
        rng = self._rng
        k = len(values)
        e = rng.standard_normal(k) * self._sigma
        drop = rng.random(k) < self._dropout
        return [max_range if drop[i] else min(max_range, max(0.0, values[i] + e[i])) for i in range(k)]
