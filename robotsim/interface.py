"""The narrow robot interface: what the bridge may ask of a robot, simulated or real.

:class:`robotsim.sim.Simulation` implements it; a driver for a real vacuum
would implement the same methods (``step`` then waits for real time to pass,
``pose`` comes from an external tracker or is the odometry, ``cell_dirt``
from a dirt sensor or a map). Code written against this protocol, not
against ``Simulation``, can be pointed at either.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from robotsim.room import Pose
from robotsim.sim import Ranges


@runtime_checkable
class RobotInterface(Protocol):
    """Wheel commands in; pose, odometry, bumpers, ranges, per-cell dirt and time out (SI units)."""

    @property
    def time(self) -> float:
        """Seconds since the episode began."""
        ...

    def set_wheel_speeds(self, left: float, right: float) -> None:
        """Left and right wheel speed targets in m/s."""
        ...

    def step(self, n_ticks: int | None = None, duration: float | None = None) -> None:
        """Let the robot act on the current command for ``n_ticks`` ticks or ``duration`` seconds."""
        ...

    def pose(self) -> Pose:
        """Ground-truth (x, y, theta) in the room frame."""
        ...

    def odometry(self) -> Pose:
        """The robot's own dead-reckoned estimate of its pose."""
        ...

    def bumpers(self) -> tuple[bool, bool]:
        """(left, right) bumper switches."""
        ...

    def ranges(self) -> Ranges:
        """Range readings: world N/E/S/W up to 2 cells, and the forward fan."""
        ...

    def world_ranges(self) -> tuple[float, float, float, float]:
        """Only the world N/E/S/W rays (what the bridge reads after every move)."""
        ...

    def fan_ranges(self) -> tuple[float, ...]:
        """Only the forward fan, relative to the heading."""
        ...

    @property
    def range_max(self) -> float:
        """Reach of the world rays; a ray that hits nothing reads this."""
        ...

    @property
    def config(self):
        """``config.dt`` (seconds per tick) and ``config.robot`` (radius, wheel_base, speed and
        acceleration limits, fan angles) describe the hardware."""
        ...

    def cell_dirt(self) -> np.ndarray:
        """(10, 10) fraction of each cell's floor still dirty, row 0 north."""
        ...
