"""One control loop and one observation for every controller, on any robot driver.

A controller acts on an :class:`Observation`: ``time``, ``bumpers``,
``bumped``, ``odometry``, ``wheel_speeds``, ``fan`` (forward range rays at
``RobotConfig.fan_angles_deg``) and ``pose``, ``settled``, ``seen`` (the
estimate it steers by). :class:`ControlLoop` ticks a classic one
(:mod:`robotsim.controllers`): observe, act, command the wheels, let
``control_every`` ticks pass. The bridge's motion primitives
(``discretizer.primitives``) read the same type, made by its estimators
(``discretizer.localisation.estimators``) on the same driver with the
localiser's pose.

:class:`DriverLoop` feeds the classic loop from any :class:`robotsim.interface.RobotDriver` (the
simulator's, a real robot's or a recorded log, open loop): the fan from the newest scan of one of its range
sensors, the beam nearest each fan angle (taken when the controller first reads the fan), no echo reading
the fan's reach; odometry in the driver's odometry frame. The bridge runs its classic controllers so, beside
the agent on the same driver; ``robotsim run`` and ``render`` (``robotsim.episode.run_episode``) run them so
on ``robotsim.driver.fan_driver``, whose fan is the robot's own rays and whose odometry is in the room frame.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from robotsim.noise import wrap_angle
from robotsim.room import Pose


class Observation:
    """What a controller sees at a control tick, from the robot's readings only: a classic controller's and the
    bridge's motion primitives' alike.

    ``odometry``, ``wheel_speeds`` and ``fan`` are values, or callables that read them on first use (a simulated
    robot casts its fan rays only if the controller reads them; the bridge's estimators read the driver's
    odometry only then). A lazy field describes the moment it is read: read it before the robot moves on.
    ``pose`` is the estimate the controller steers by: a localiser's in the map frame when the loop has one
    (the bridge's estimators), else the odometry. ``settled`` says that estimate includes a reading taken since
    the robot came to rest (always, without a localiser); ``seen`` holds room-frame points (k, 2) of obstacles
    seen that the map lacks (None: none known).
    """

    __slots__ = ("time", "bumpers", "bumped", "pose", "settled", "seen", "_odometry", "_wheel_speeds", "_fan")

    def __init__(self, time: float, bumpers: tuple[bool, bool], odometry, wheel_speeds, fan, pose=None,
                 settled: bool = True, seen: np.ndarray | None = None):
        self.time = time
        """Seconds since the episode started."""
        self.bumpers = bumpers
        """(left, right): pressed at any time since the previous observation (as reported, noise included)."""
        self.bumped = bumpers[0] or bumpers[1]
        """Either bumper was pressed since the previous observation."""
        self._odometry, self._wheel_speeds, self._fan = odometry, wheel_speeds, fan
        self.pose = self.odometry if pose is None else pose
        """The pose estimate (x, y, theta) the controller steers by (the robot does not know its true pose)."""
        self.settled = settled
        """The estimate includes a reading taken since the robot came to rest."""
        self.seen = seen
        """(k, 2) room-frame points of obstacles seen that the map lacks; None: none known."""

    @property
    def odometry(self) -> Pose:
        """Dead-reckoned pose estimate (the robot does not know its true pose)."""
        o = self._odometry
        if callable(o):
            o = self._odometry = o()
        return o

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        """Mean encoder wheel speeds (m/s) since the previous observation."""
        w = self._wheel_speeds
        if callable(w):
            w = self._wheel_speeds = w()
        return w

    @property
    def fan(self) -> tuple[float, ...]:
        """Ranges along the forward fan (m), at most the fan's reach; empty when the loop reads no fan."""
        f = self._fan
        if callable(f):
            f = self._fan = f()
        return f


class ControlLoop:
    """Ticks a controller every ``control_every`` ticks of ``dt`` seconds: ``observe()`` gives its
    :class:`Observation`, ``command(left, right)`` takes its wheel speeds, ``wait(ticks)`` lets ticks pass."""

    def __init__(self, observe: Callable[[], Observation], command: Callable[[float, float], None],
                 wait: Callable[[int], None], dt: float, control_every: int = 3):
        self.observe = observe
        self.command = command
        self.wait = wait
        self.dt = dt
        self.control_every = int(control_every)

    def steps(self, seconds: float) -> int:
        """Control steps in ``seconds`` (rounded)."""
        return int(round(seconds / (self.dt * self.control_every)))

    def run(self, controller, seconds: float, rng: np.random.Generator, on_step=None) -> int:
        """Reset ``controller`` with ``rng`` and drive it for ``seconds``; ``on_step(k)`` after each control step.
        Returns the number of control steps taken."""
        controller.reset(rng)
        steps = self.steps(seconds)
        observe, act, command, wait, ce = self.observe, controller.act, self.command, self.wait, self.control_every
        for k in range(steps):
            left, right = act(observe())
            command(left, right)
            wait(ce)
            if on_step is not None:
                on_step(k)
        return steps

    def ticks(self, controller):
        """The controller as a tick programme, for ever: command the wheels, yield the ticks to let pass.

        :meth:`run` lets them pass alone; a shared room lets them pass for every robot at once."""
        while True:
            left, right = controller.act(self.observe())
            self.command(left, right)
            yield self.control_every


class DriverLoop(ControlLoop):
    """The control loop on a :class:`robotsim.interface.RobotDriver`; ``fan_sensor`` (default: its first range
    sensor) feeds the fan; ``control_every`` (default: the driver's own, ``spec.control_every``) ticks per
    control period."""

    def __init__(self, driver, fan_angles_deg, fan_range_max: float, fan_sensor: str | None = None,
                 control_every: int | None = None):
        spec = driver.spec
        super().__init__(self.observe, driver.command, driver.wait, spec.dt,
                         spec.control_every if control_every is None else control_every)
        self.driver = driver
        spec = driver.spec
        name = fan_sensor or (spec.rangers[0].name if spec.rangers else None)
        self.fan_sensor = name
        self.fan_max = float(fan_range_max)
        if name is None:
            self._beams = None
        else:
            angles = np.asarray(spec.ranger(name).angles, dtype=float)
            wanted = np.radians(np.asarray(fan_angles_deg, dtype=float))
            if angles.shape == wanted.shape and np.allclose(angles, wanted, rtol=0.0, atol=1e-12):
                self._beams = np.arange(len(angles))  # the sensor is the fan: each beam is its own ray
            else:
                diff = np.abs(wrap_angle(angles[None, :] - wanted[:, None]))
                self._beams = diff.argmin(axis=1)
        self._fan = tuple(self.fan_max for _ in fan_angles_deg)
        o = driver.odometry()
        self._counts = (o.left, o.right, driver.time)

    def _read_fan(self, scan) -> tuple[float, ...]:
        """The fan from ``scan`` (None: no new one, the last fan stands)."""
        if scan is not None:
            r = np.asarray(scan.ranges, dtype=float)[self._beams]
            self._fan = tuple(float(min(v, self.fan_max)) if math.isfinite(v) else self.fan_max for v in r)
        return self._fan

    def observe(self, scans: dict | None = None) -> Observation:
        """The driver's readings now as an observation; ``scans``: the newest scan by sensor name when the caller
        took them from the driver already (a localiser's), else the fan's newest scan is taken from the driver
        when the controller first reads the fan (a controller that never reads it costs no scan), before the
        driver waits on."""
        d = self.driver
        if self._beams is None:
            fan = self._fan
        elif scans is not None:
            fan = self._read_fan(scans.get(self.fan_sensor))
        else:
            t = d.time

            def fan() -> tuple[float, ...]:
                # A scan taken later would describe a different moment.
                if d.time != t:
                    raise RuntimeError("observation is stale: read its fan before the driver waits on")
                return self._read_fan(d.scan(self.fan_sensor))
        o = d.odometry()
        left, right, t0 = self._counts
        dt = d.time - t0
        speeds = ((o.left - left) / dt, (o.right - right) / dt) if dt > 0 else (0.0, 0.0)
        self._counts = (o.left, o.right, d.time)
        return Observation(d.time, d.bumpers(), Pose(o.x, o.y, o.theta), speeds, fan)
