"""The narrow robot interface: all the bridge ever asks of a robot.

``robotsim.Simulation`` implements it; a real robot's driver can stand in by
implementing the same methods. Units are SI, the room frame has x east and y
north with its origin at the south-west corner, and headings are radians
counter-clockwise from east.

Commands in:

- ``set_wheel_speeds(left, right)``: wheel ground-speed targets in m/s.
- ``step(n_ticks)``: let ``n_ticks`` control ticks of ``config.dt`` seconds pass
  (a real driver sleeps until the next sensor cycle).

Readings out:

- ``pose()``: ground truth (x, y, theta), where a motion-capture system or a
  simulator has it; ``odometry()``: the robot's own dead-reckoned estimate.
- ``bumpers()``: (left, right), pressed since the previous reading.
- ``world_ranges()``: range readings in metres along world north, east,
  south and west (a real robot rotates its scan by its heading estimate);
  ``range_max`` is their reach, read when nothing is hit.
- ``cell_dirt()``: (10, 10) fraction of each cell's floor still dirty, row 0
  north (a dirt sensor's map, or the simulator's ground truth).
- ``time``: seconds since the episode began.
- ``config.dt`` and ``config.robot`` (``radius``, ``wheel_base``,
  ``max_wheel_speed``, ``max_wheel_accel``) describe the hardware.
"""

from __future__ import annotations

from typing import Protocol


class RobotInterface(Protocol):
    time: float

    def set_wheel_speeds(self, left: float, right: float) -> None: ...

    def step(self, n_ticks: int | None = None) -> None: ...

    def pose(self): ...

    def odometry(self): ...

    def bumpers(self) -> tuple[bool, bool]: ...

    def world_ranges(self) -> tuple[float, float, float, float]: ...

    def cell_dirt(self): ...
