"""Pose estimates for the primitives: ground truth, raw odometry, or odometry corrected by range rays.

With noise, dead reckoning drifts and the robot soon believes itself in the
wrong cell. ``RayLocaliser`` corrects the odometry after every primitive by
matching the range readings against the known room (the map the robot was
given): the forward fan's readings fix the heading (a 1-D search over
heading offsets), then the four world-direction rays fix x and y (a ray that
reads d where the map predicts D from the estimate means the robot is D - d
further along that ray). Readings that hit nothing, or disagree with the map
by more than ``gate``, are ignored, so furniture the map lacks and dropouts
do not drag the estimate.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

ESTIMATORS = ("truth", "odometry", "odometry+rays")
WORLD_ANGLES = (math.pi / 2, 0.0, -math.pi / 2, math.pi)  # N, E, S, W


class Estimate(NamedTuple):
    x: float
    y: float
    theta: float


class MapRays:
    """Ray casts on the room's known geometry."""

    def __init__(self, room):
        from robotsim.room import OBSTACLE_FILTER

        self.space = room.space
        self.filter = OBSTACLE_FILTER

    def cast(self, x: float, y: float, angle: float, max_range: float) -> float:
        end = (x + max_range * math.cos(angle), y + max_range * math.sin(angle))
        hit = self.space.segment_query_first((x, y), end, 0.0, self.filter)
        return max_range if hit is None else hit.alpha * max_range


class RayLocaliser:
    """Odometry with a correction (dx, dy, dtheta) refreshed from the range rays."""

    def __init__(self, robot, room, heading_window: float = math.radians(20), heading_step: float = math.radians(0.25),
                 gate: float = 0.25, iterations: int = 2, min_hits: int = 3):
        self.robot = robot
        self.rays = MapRays(room)
        rc = robot.config.robot
        self.fan = [math.radians(a) for a in rc.fan_angles_deg]
        self.fan_max = rc.fan_range_max
        self.world_max = robot.range_max
        self.offsets = np.arange(-heading_window, heading_window + 1e-12, heading_step)
        self.gate = gate
        self.iterations = iterations
        self.min_hits = min_hits
        self.correction = (0.0, 0.0, 0.0)

    def pose(self) -> Estimate:
        o = self.robot.odometry()
        dx, dy, dth = self.correction
        return Estimate(o.x + dx, o.y + dy, o.theta + dth)

    def _heading(self, est: Estimate, fan: tuple[float, ...]) -> float:
        if sum(1 for f in fan if f < self.fan_max - 1e-6) < self.min_hits:
            return 0.0  # too little in view to tell a turn from a shift
        best, best_cost, zero_cost = 0.0, math.inf, math.inf
        for off in self.offsets:
            cost = 0.0
            for phi, measured in zip(self.fan, fan):
                expected = self.rays.cast(est.x, est.y, est.theta + off + phi, self.fan_max)
                cost += min(abs(expected - measured), self.gate)
            # Prefer the smallest correction among equally good ones (a wall seen square-on is symmetric).
            if abs(off) < 1e-12:
                zero_cost = cost
            if cost < best_cost - 1e-9 or (abs(cost - best_cost) <= 1e-9 and abs(off) < abs(best)):
                best, best_cost = off, cost
        # Only a clear improvement moves the heading: a flat cost means the view cannot tell.
        return float(best) if best_cost < 0.5 * zero_cost else 0.0

    def _position(self, est: Estimate, world: tuple[float, ...]) -> tuple[float, float]:
        shifts: tuple[list[float], list[float]] = ([], [])  # x from the E/W rays, y from the N/S rays
        for angle, measured in zip(WORLD_ANGLES, world):
            if measured >= self.world_max - 1e-6:
                continue
            expected = self.rays.cast(est.x, est.y, angle, self.world_max)
            if expected >= self.world_max - 1e-6 or abs(expected - measured) > self.gate:
                continue
            along = expected - measured
            c, s = round(math.cos(angle)), round(math.sin(angle))
            (shifts[0] if c else shifts[1]).append(along * (c or s))
        return (float(np.mean(shifts[0])) if shifts[0] else 0.0, float(np.mean(shifts[1])) if shifts[1] else 0.0)

    def correct(self) -> None:
        """Re-estimate the pose from the rays now (the robot should be at rest).

        The world rays do not depend on the heading, so x and y come first
        (from the odometry's position), then the heading from the fan at the
        corrected position, then x and y once more.
        """
        fan = self.robot.fan_ranges()
        world = self.robot.world_ranges()
        for _ in range(self.iterations):
            dx, dy, dth = self.correction
            sx, sy = self._position(self.pose(), world)
            self.correction = (dx + sx, dy + sy, dth)
            dth += self._heading(self.pose(), fan)
            self.correction = (self.correction[0], self.correction[1], dth)


def pose_function(robot, room, estimator: str):
    """(pose callable, localiser or None) for an estimator name."""
    if estimator == "truth":
        return robot.pose, None
    if estimator == "odometry":
        return robot.odometry, None
    if estimator == "odometry+rays":
        loc = RayLocaliser(robot, room)
        return loc.pose, loc
    raise ValueError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")
