"""A simulated robot's brush and dirt sensor: :class:`Brush` (its stamps on the room's dirt field, what it swept
and removed, the path and trail they follow) and :class:`DirtSensor` (what the brush removed, as the sensor
reports it)."""

from __future__ import annotations

import math

from robotsim.dirt import DirtField
from robotsim.noise import BlockDraws, NoiseConfig

TRAIL_KEEP = 100_000
"""A long episode's trail keeps its recent positions only: at 2 * TRAIL_KEEP it drops the oldest TRAIL_KEEP
(the renderer draws a minute of it)."""


class Brush:
    """One robot's brush on the room's :class:`robotsim.dirt.DirtField` (shared by every robot in the room).

    It is stamped along the straight chord between the positions it is swept to (:meth:`sweep_to`, once per
    control period; :meth:`flush_to` brings it up to the present between them), and lifted off the floor by
    :meth:`lift_to`. Its counters are this robot's: the floor pixels it swept at least once (of them, reachable
    ones), in all, the dirt it removed, and the path it followed.
    """

    def __init__(self, dirt: DirtField, radius: float, index: int):
        self._dirt = dirt
        self._radius = radius
        self._index = index

    def reset(self, x: float, y: float) -> None:
        """Counters zero, the first disc stamped at (x, y) (the room's dirt reset first)."""
        self._from = (x, y)
        self.trail: list[tuple[float, float]] = [(x, y)]
        """Positions it was swept to at every control period since reset (the most recent ones in a long episode)."""
        self.path_length = 0.0
        """Metres of chord stamped since reset."""
        self.visited_count = self.reach_visited = self.swept_count = 0
        """Floor pixels this brush swept at least once (of them, reachable ones) and in all."""
        self.removed = 0.0
        """Dirt this brush removed (pixel units)."""
        self._stamp(x, y, x, y, first=True)

    def sweep_to(self, x: float, y: float) -> None:
        """A control period's chord: from where it was last stamped to (x, y), kept in the trail."""
        x0, y0 = self._from
        self.path_length += math.hypot(x - x0, y - y0)
        self._stamp(x0, y0, x, y)
        self._from = (x, y)
        trail = self.trail
        trail.append((x, y))
        if len(trail) > 2 * TRAIL_KEEP:
            del trail[:TRAIL_KEEP]

    def flush_to(self, x: float, y: float) -> None:
        """Stamp up to (x, y) now, between control periods (nothing when it has not moved)."""
        x0, y0 = self._from
        if (x, y) != (x0, y0):
            self.path_length += math.hypot(x - x0, y - y0)
            self._stamp(x0, y0, x, y)
            self._from = (x, y)

    def lift_to(self, x: float, y: float) -> None:
        """Carried off the floor to (x, y): nothing between is stamped (call :meth:`flush_to` first)."""
        self._from = (x, y)
        self.trail.append((x, y))

    def _stamp(self, x0: float, y0: float, x1: float, y1: float, first: bool = False) -> None:
        st = self._dirt.stamp(x0, y0, x1, y1, self._radius, first, self._index)
        self.visited_count += st.own_new
        self.reach_visited += st.own_new_reach
        self.swept_count += st.swept
        self.removed += st.removed


class DirtSensor:
    """What one robot's dirt sensor reports of the dirt its brush removed: per control period, with the sensor's
    misses and false alarms (``NoiseConfig.dirt_miss``, ``dirt_false_alarm``), in m^2 of fully dirty floor."""

    def __init__(self, noise: NoiseConfig, pixel_area: float):
        self._miss, self._false_alarm = noise.dirt_miss, noise.dirt_false_alarm
        self._pixel_area = pixel_area

    def reset(self, draws: BlockDraws, removed: float) -> None:
        """Nothing sensed yet, ``removed`` the brush's total now (its first disc); the noise from ``draws``
        (uniforms)."""
        self._draws = draws
        self._mark = removed
        self._sensed = 0.0

    def sense(self, removed: float) -> None:
        """Once per control period, ``removed`` the brush's total so far (pixel units): the period's share."""
        got = removed - self._mark
        self._mark = removed
        if self._miss > 0 or self._false_alarm > 0:
            u = self._draws.take(3)
            if got > 0.0:
                if u[0] < self._miss:
                    got = 0.0
            elif u[1] < self._false_alarm:
                got = u[2]  # up to one pixel of dirt
        self._sensed += got * self._pixel_area

    def take(self) -> float:
        """Dirt (m^2) reported since the previous call, up to the last control period."""
        out, self._sensed = self._sensed, 0.0
        return out
