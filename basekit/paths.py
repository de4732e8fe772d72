"""Where a moving obstacle is at time t: a scripted path through waypoints, or a seeded wander in a region.

The physical room (metres) and the grid (cells, via the room's cell size)
evaluate the same script, so a person crossing the room is in the same place
on both sides of a grid-vs-physics comparison.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

PATH_MODES = ("loop", "back_and_forth")
MAX_WANDER_LEGS = 2_000_000
"""Legs a wander draws at most in one episode (about 100 MB of them): then it stops the run with one line.

The map's limits (robotsim.movers: a region at least 10 cm a side, at most 3 m/s) keep any day-long
episode of a shipped pet far below it (docs/LIMITS.md)."""


@dataclass(frozen=True)
class ScriptedPath:
    """Constant speed along straight legs between waypoints.

    ``loop`` closes the path (last waypoint back to the first); ``back_and_forth``
    runs to the last waypoint and retraces. ``speeds`` holds one speed per leg
    (a single value applies to every leg), in waypoint units per second.
    """

    waypoints: tuple[tuple[float, float], ...]
    speeds: tuple[float, ...]
    mode: str = "loop"
    _legs: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        points = [tuple(map(float, p)) for p in self.waypoints]
        if len(points) < 2:
            raise ValueError("a scripted path needs at least two waypoints")
        if self.mode not in PATH_MODES:
            raise ValueError(f"mode must be one of {', '.join(PATH_MODES)}, got {self.mode!r}")
        if self.mode == "loop":
            route = points + points[:1]
        else:
            route = points + points[-2::-1]
        n_legs = len(route) - 1
        speeds = [float(s) for s in self.speeds]
        if len(speeds) == 1:
            speeds = speeds * n_legs
        elif self.mode == "back_and_forth" and len(speeds) == len(points) - 1:
            speeds = speeds + speeds[::-1]
        if len(speeds) != n_legs:
            raise ValueError(f"need 1 or {n_legs} speeds for {n_legs} legs, got {len(self.speeds)}")
        if not all(math.isfinite(s) and s > 0 for s in speeds):
            raise ValueError("speeds must be finite and > 0")
        legs, t = [], 0.0
        for a, b, v in zip(route[:-1], route[1:], speeds):
            duration = math.dist(a, b) / v
            legs.append((t, duration, a, b))
            t += duration
        if t <= 0:
            raise ValueError("a scripted path must not stand still (all waypoints equal)")
        object.__setattr__(self, "waypoints", tuple(points))
        object.__setattr__(self, "speeds", tuple(speeds))
        object.__setattr__(self, "_legs", tuple(legs))

    @property
    def period(self) -> float:
        """Seconds for one full loop or one there-and-back."""
        start, duration, _, _ = self._legs[-1]
        return start + duration

    def position(self, t: float) -> tuple[float, float]:
        """Where the obstacle is ``t`` seconds after the episode started."""
        t = float(t) % self.period
        for start, duration, a, b in self._legs:
            if t <= start + duration:
                f = (t - start) / duration if duration > 0 else 0.0
                return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
        return self._legs[-1][3]


class Wander:
    """A seeded random walk inside an axis-aligned region: straight legs at ``speed`` to random targets.

    The targets come from the generator of ``seed`` alone, so the same seed
    gives the same pet on the grid and in physics, whatever asks first.
    """

    def __init__(self, region: tuple[float, float, float, float], speed: float, seed, start=None,
                 where: str = "wander"):
        x0, y0, x1, y1 = map(float, region)
        if not (x1 > x0 and y1 > y0):
            raise ValueError("region must be (x_min, y_min, x_max, y_max) with max > min")
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError("speed must be finite and > 0")
        self.region, self.speed = (x0, y0, x1, y1), float(speed)
        self.where = where
        """What the cap's error names (the map file and field)."""
        self._rng = np.random.default_rng(seed)
        first = tuple(map(float, start)) if start is not None else self._target()
        self._points, self._times = [first], [0.0]

    def _target(self) -> tuple[float, float]:
        x0, y0, x1, y1 = self.region
        u = self._rng.random(2)
        return (x0 + u[0] * (x1 - x0), y0 + u[1] * (y1 - y0))

    def position(self, t: float) -> tuple[float, float]:
        """Where the wanderer is ``t`` seconds after the episode started."""
        t = max(float(t), 0.0)
        if not math.isfinite(t):
            raise ValueError(f"a wander's time must be finite, got {t}")
        while self._times[-1] < t:
            if len(self._times) > MAX_WANDER_LEGS:
                from basekit.errors import InputError

                raise InputError(f"made {MAX_WANDER_LEGS} legs in {self._times[-1]:.0f} s: its region is too "
                                 f"small for its speed to wander a run this long (docs/LIMITS.md)", field=self.where)
            nxt = self._target()
            self._times.append(self._times[-1] + math.dist(self._points[-1], nxt) / self.speed)
            self._points.append(nxt)
        i = bisect.bisect_left(self._times, t)  # np.searchsorted would copy the growing list every call
        if i == 0:
            return self._points[0]
        t0, t1 = self._times[i - 1], self._times[i]
        f = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        a, b = self._points[i - 1], self._points[i]
        return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
