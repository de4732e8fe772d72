"""One control loop for any robot driver: a classic controller on a ``RobotDriver``.

The classic controllers (:mod:`robotsim.controllers`) act on an observation
with ``time``, ``bumpers``, ``bumped``, ``odometry`` and ``fan`` (forward
range rays at ``RobotConfig.fan_angles_deg``). :class:`DriverObservation`
builds that from what a driver reports — the fan from the newest scan of one
of its range sensors, the beam nearest each fan angle, no echo reading the
fan's reach — so the same controllers run on the simulator's driver, a real
robot's or a recorded log (open loop), like the bridge's motion primitives.
"""

from __future__ import annotations

import math

import numpy as np

from robotsim.noise import wrap_angle
from robotsim.room import Pose


class DriverObservation:
    """What a classic controller sees at a control tick, from a driver's readings only."""

    __slots__ = ("time", "bumpers", "odometry", "wheel_speeds", "fan")

    def __init__(self, time, bumpers, odometry, wheel_speeds, fan):
        self.time = time
        self.bumpers = bumpers
        self.odometry = odometry
        self.wheel_speeds = wheel_speeds
        self.fan = fan

    @property
    def bumped(self) -> bool:
        return self.bumpers[0] or self.bumpers[1]


class DriverLoop:
    """Ticks a controller on ``driver`` every ``control_every`` ticks; ``fan_sensor`` feeds its fan."""

    def __init__(self, driver, fan_angles_deg, fan_range_max: float, fan_sensor: str | None = None,
                 control_every: int = 3):
        self.driver = driver
        self.control_every = int(control_every)
        spec = driver.spec
        name = fan_sensor or (spec.rangers[0].name if spec.rangers else None)
        self.fan_sensor = name
        self.fan_max = float(fan_range_max)
        if name is None:
            self._beams = None
        else:
            angles = np.asarray(spec.ranger(name).angles, dtype=float)
            wanted = np.radians(np.asarray(fan_angles_deg, dtype=float))
            diff = np.abs(wrap_angle(angles[None, :] - wanted[:, None]))
            self._beams = diff.argmin(axis=1)
        self._fan = tuple(self.fan_max for _ in fan_angles_deg)
        o = driver.odometry()
        self._counts = (o.left, o.right, driver.time)

    def observe(self, scans: dict | None = None) -> DriverObservation:
        """The controller's observation now; ``scans``: the newest scan by sensor name when the caller took them
        from the driver already (a localiser's), else the fan's scan is taken here."""
        d = self.driver
        if self._beams is not None:
            s = d.scan(self.fan_sensor) if scans is None else scans.get(self.fan_sensor)
            if s is not None:
                r = np.asarray(s.ranges, dtype=float)[self._beams]
                self._fan = tuple(float(min(v, self.fan_max)) if math.isfinite(v) else self.fan_max for v in r)
        o = d.odometry()
        left, right, t0 = self._counts
        dt = d.time - t0
        speeds = ((o.left - left) / dt, (o.right - right) / dt) if dt > 0 else (0.0, 0.0)
        self._counts = (o.left, o.right, d.time)
        return DriverObservation(d.time, d.bumpers(), Pose(o.x, o.y, o.theta), speeds, self._fan)

    def run(self, controller, seconds: float, rng: np.random.Generator, on_step=None) -> int:
        """Drive ``controller`` for ``seconds`` of driver time; the number of control steps taken."""
        controller.reset(rng)
        steps = int(round(seconds / (self.driver.spec.dt * self.control_every)))
        program = self.ticks(controller)
        for k in range(steps):
            self.driver.wait(next(program))
            if on_step is not None:
                on_step(k)
        return steps

    def ticks(self, controller):
        """The controller as a tick programme, for ever: command the wheels, yield the ticks to let pass.

        :meth:`run` lets them pass alone; a shared room lets them pass for every robot at once."""
        while True:
            left, right = controller.act(self.observe())
            self.driver.command(left, right)
            yield self.control_every
