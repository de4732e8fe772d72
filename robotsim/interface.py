"""The hardware seam: what a robot vacuum's driver provides, simulated, real or replayed from a log.

Everything here is what a real robot's driver can give: wheel commands and
time go in; wheel-encoder odometry, a gyro, two bumper switches, body-frame
range scans with their beam angles and a dirt sensor under the brush come
out, with the hardware's limits as a typed record. Nothing is world-framed
and nothing is true: the odometry frame starts where the driver started, as
a ROS ``odom`` frame does, and a scan is a ``sensor_msgs/LaserScan`` (REP 117:
``inf`` where a beam had no echo within ``range_max``).

A robot in a fleet may also have a radio (:class:`Radio`): teammates tell
each other their estimated poses (:class:`TeammateMessage`), as a real fleet
would over Wi-Fi, with the latency and loss of a :class:`RadioSpec`. A
driver that has one offers it as its ``radio`` attribute; a lone robot's
driver has none (``radio`` absent or None), and nothing else changes.

This module imports no simulator (no pymunk, no numba), so that code written
against :class:`RobotDriver` runs unchanged on :class:`robotsim.driver.SimDriver`,
on :class:`robotsim.sensorlog.LogDriver` (a recorded log) or on a driver for
real hardware. Ground truth lives elsewhere (:mod:`robotsim.truth`), for
scoring and pictures only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

BODY_LIMITS = {
    "radius": (0.01, 1.0, "m"),
    "wheel_base": (0.01, 2.0, "m"),
    "max_wheel_speed": (0.001, 2.0, "m/s"),
    "max_wheel_accel": (0.001, 50.0, "m/s^2"),
    "brush_radius": (0.001, 1.0, "m"),
}
"""(smallest, largest, unit) of a robot's body numbers, a data sheet's and the simulated body's alike:
a robot vacuum and well beyond it (docs/LIMITS.md)."""
MAX_TICK_S = 1.0
"""Longest driver tick (s): commands take effect and readings refresh once per tick."""
MIN_TICK_S = 1e-4
"""Shortest driver tick (s): 10 kHz, past any robot's control loop."""
MAX_RANGE_M = 100.0
"""Longest reach of a range beam (m): a 100 m hall, the largest room a map can describe."""
MAX_BEAMS = 1080
"""Most beams one range sensor may have: a 1/3-degree lidar."""
MAX_RANGERS = 16
"""Most range sensors one robot may carry."""
MAX_NAME = 64
"""Longest name of a robot or a sensor (characters)."""


def _finite(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def check_name(name, what: str) -> None:
    """A printable name of 1 to MAX_NAME characters (a sensor's name is part of its array names in a log)."""
    if not isinstance(name, str) or not name or len(name) > MAX_NAME or not name.isprintable():
        raise ValueError(f"{what} must be a printable name of 1 to {MAX_NAME} characters, got {name!r}")


def check_body(owner, names) -> None:
    """``owner``'s fields ``names`` within :data:`BODY_LIMITS` (ValueError naming the field)."""
    for name in names:
        v = getattr(owner, name)
        lo, hi, unit = BODY_LIMITS[name]
        if not (_finite(v) and lo <= v <= hi):
            raise ValueError(f"{name} must be in [{lo:g}, {hi:g}] {unit} (docs/LIMITS.md), got {v!r}")


@dataclass(frozen=True)
class RangeSensorSpec:
    """One range sensor: a set of beams fixed to the body, read as a scan at ``rate_hz``."""

    name: str
    """How readings of this sensor are asked for (``driver.scan(name)``)."""
    angles: tuple[float, ...]
    """Beam directions in radians in the body frame: 0 straight ahead, positive to the robot's left."""
    range_min: float
    """Metres; nearer echoes are not reported (read ``inf``, as no echo)."""
    range_max: float
    """Metres; a beam that meets nothing within this reads ``inf``."""
    rate_hz: float
    """Scans per second."""
    sigma: float = 0.0
    """The data sheet's range accuracy (1 sigma, metres): what a localiser may assume."""

    def validate(self, tick: float | None = None) -> None:
        """ValueError for a bad field; ``tick`` (the robot's dt) bounds the rate: at most one scan per tick."""
        check_name(self.name, "a range sensor's name")
        if not 1 <= len(self.angles) <= MAX_BEAMS or not all(_finite(a) and abs(a) <= 2 * math.pi
                                                             for a in self.angles):
            raise ValueError(f"range sensor {self.name!r}: needs 1 to {MAX_BEAMS} finite beam angles in "
                             f"[-2 pi, 2 pi] rad")
        if not (_finite(self.range_min) and _finite(self.range_max)
                and 0.0 <= self.range_min < self.range_max <= MAX_RANGE_M):
            raise ValueError(f"range sensor {self.name!r}: needs 0 <= range_min < range_max <= {MAX_RANGE_M:g} m")
        top = 1 / tick if tick else 1 / MIN_TICK_S
        if not (_finite(self.rate_hz) and 0 < self.rate_hz <= top * (1 + 1e-9)):
            raise ValueError(f"range sensor {self.name!r}: rate_hz must be in (0, {top:g}] (one scan per tick at most)")
        if not (_finite(self.sigma) and 0 <= self.sigma <= self.range_max):
            raise ValueError(f"range sensor {self.name!r}: sigma must be in [0, range_max]")


@dataclass(frozen=True)
class HardwareSpec:
    """The robot's body and sensors as its data sheet gives them (SI units)."""

    name: str
    """Preset or model name, e.g. "lidar" or "ir"."""
    radius: float
    """Body radius (m)."""
    wheel_base: float
    """Distance between the drive wheels (m), the nominal value odometry uses."""
    max_wheel_speed: float
    """Largest wheel speed a command may ask for (m/s)."""
    max_wheel_accel: float
    """Largest change of a wheel's speed (m/s^2)."""
    brush_radius: float
    """Radius of the floor disc the brush cleans, centred on the body (m)."""
    dt: float
    """Seconds per driver tick: commands take effect and readings refresh at this period."""
    control_hz: float = 20.0
    """Rate at which the robot's controllers act (at most once a tick): :attr:`control_every` ticks apart."""
    bumper_arc: float = math.radians(150.0)
    """Angular extent of the front bumper, centred on the heading (rad)."""
    rangers: tuple[RangeSensorSpec, ...] = ()
    """The range sensors."""
    has_gyro: bool = True
    """A yaw-rate gyro is fitted."""
    has_dirt_sensor: bool = True
    """A dirt sensor under the brush is fitted."""
    dirt_sensor_floor: float = 0.0
    """The smallest amount of dirt (m^2 of dirty floor picked up) the dirt sensor reports."""

    @property
    def control_every(self) -> int:
        """Driver ticks per control period: the whole number nearest ``1 / (dt * control_hz)``, at least one."""
        return max(1, int(round(1.0 / (self.dt * self.control_hz))))

    def ranger(self, name: str) -> RangeSensorSpec:
        for r in self.rangers:
            if r.name == name:
                return r
        raise KeyError(f"{self.name} has no range sensor {name!r} (has: {', '.join(r.name for r in self.rangers)})")

    def validate(self) -> None:
        check_name(self.name, "the robot's name")
        try:
            check_body(self, ("radius", "wheel_base", "max_wheel_speed", "max_wheel_accel", "brush_radius"))
        except ValueError as exc:
            raise ValueError(f"{self.name}: {exc}") from None
        if not (_finite(self.dt) and MIN_TICK_S <= self.dt <= MAX_TICK_S):
            raise ValueError(f"{self.name}: dt must be in [{MIN_TICK_S:g}, {MAX_TICK_S:g}] s, got {self.dt!r}")
        if not (_finite(self.control_hz) and 0 < self.control_hz <= 1 / MIN_TICK_S):
            raise ValueError(f"{self.name}: control_hz must be in (0, {1 / MIN_TICK_S:g}] Hz, got {self.control_hz!r}")
        if self.brush_radius > self.radius:
            raise ValueError(f"{self.name}: the brush ({self.brush_radius:g} m) cannot be wider than the body")
        if not (_finite(self.bumper_arc) and 0 < self.bumper_arc <= 2 * math.pi):
            raise ValueError(f"{self.name}: bumper_arc must be in (0, 2 pi] rad, got {self.bumper_arc!r}")
        if not (_finite(self.dirt_sensor_floor) and 0 <= self.dirt_sensor_floor <= 1):
            raise ValueError(f"{self.name}: dirt_sensor_floor must be in [0, 1] m^2, got {self.dirt_sensor_floor!r}")
        if len(self.rangers) > MAX_RANGERS:
            raise ValueError(f"{self.name}: at most {MAX_RANGERS} range sensors, got {len(self.rangers)}")
        names = [r.name for r in self.rangers]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.name}: range sensor names must be unique, got {names}")
        for r in self.rangers:
            r.validate(self.dt)


RADIO_MAX_LATENCY_S = 2.0
"""A radio's one-way latency lies in [0, this] seconds: a home's Wi-Fi takes milliseconds, a congested one
hundreds; a pose two seconds old is one the robot has driven 0.7 m away from."""


@dataclass(frozen=True)
class RadioSpec:
    """A radio link between teammates: every message reaches each teammate ``latency_s`` after it was sent, or,
    with probability ``loss`` (for each teammate apart), never."""

    latency_s: float = 0.05
    """One-way latency (s), in [0, RADIO_MAX_LATENCY_S]."""
    loss: float = 0.0
    """Probability that one teammate does not receive one message, in [0, 1)."""
    rate_hz: float = 10.0
    """How often a robot broadcasts its pose (per second), in (0, 60]."""

    def validate(self) -> RadioSpec:
        if not (isinstance(self.latency_s, (int, float)) and 0.0 <= self.latency_s <= RADIO_MAX_LATENCY_S):
            raise ValueError(f"latency_s must be in [0, {RADIO_MAX_LATENCY_S:g}] s, got {self.latency_s!r}")
        if not (isinstance(self.loss, (int, float)) and 0.0 <= self.loss < 1.0):
            raise ValueError(f"loss must be in [0, 1), got {self.loss!r}")
        if not (isinstance(self.rate_hz, (int, float)) and 0.0 < self.rate_hz <= 60.0):
            raise ValueError(f"rate_hz must be in (0, 60], got {self.rate_hz!r}")
        return self


@dataclass(frozen=True)
class TeammateMessage:
    """What one robot tells its teammates: its estimated pose in the map frame and how sure it is of it."""

    sender: int
    """The sending robot's index in the fleet."""
    stamp: float
    """The sender's driver time (s) when the estimate was taken (the fleet shares one clock)."""
    x: float
    y: float
    theta: float
    sigma_xy: float
    """Position standard deviation of the estimate (m)."""
    radius: float
    """The sender's body radius (m)."""
    heading_for: tuple[int, int] | None = None
    """The grid cell (row, column) it is driving to, if it moves cell by cell."""


@runtime_checkable
class Radio(Protocol):
    """A broadcast link to the teammates (see :class:`RadioSpec`)."""

    spec: RadioSpec
    robot: int
    """This radio's robot: its index in the fleet, the ``sender`` of what it sends."""

    def send(self, message: TeammateMessage) -> None:
        """Broadcast to every teammate."""
        ...

    def receive(self) -> list[TeammateMessage]:
        """The messages that have arrived since the previous call, oldest first."""
        ...


class Odometry(NamedTuple):
    """Wheel-encoder dead reckoning, in the odometry frame (origin and heading 0 where the driver started)."""

    x: float
    y: float
    theta: float
    """Radians, not wrapped (it counts whole turns)."""
    left: float
    """Cumulative distance the left wheel's encoder has counted (m, signed)."""
    right: float
    """Cumulative distance the right wheel's encoder has counted (m, signed)."""


@dataclass(frozen=True)
class Scan:
    """One scan of one range sensor (``sensor_msgs/LaserScan`` with explicit beam angles)."""

    sensor: str
    stamp: float
    """Driver time (s) at which the scan was taken."""
    angles: np.ndarray
    """(n,) body-frame beam angles (rad)."""
    ranges: np.ndarray
    """(n,) metres; ``inf`` where the beam had no echo in [range_min, range_max]."""
    range_min: float
    range_max: float
    odometry: Odometry | None = field(default=None, compare=False)
    """The odometry at ``stamp``, when the driver knows it (it lets a consumer place the scan)."""


@runtime_checkable
class RobotDriver(Protocol):
    """Wheel commands and time in; body-frame readings out. See the module docstring."""

    spec: HardwareSpec

    @property
    def time(self) -> float:
        """Driver time in seconds since start."""
        ...

    def command(self, left: float, right: float) -> None:
        """Left and right wheel speed targets (m/s); they hold until the next command."""
        ...

    def wait(self, ticks: int = 1) -> None:
        """Let ``ticks`` driver ticks (``spec.dt`` each) pass under the current command."""
        ...

    def odometry(self) -> Odometry:
        """The encoders' dead reckoning now."""
        ...

    def yaw_rate(self) -> float:
        """The gyro's mean yaw rate (rad/s, counter-clockwise) since the previous call: the angle turned over
        the time, as an integrating gyro reports it (the last tick's rate when no tick has passed); NaN
        without a gyro."""
        ...

    def bumpers(self) -> tuple[bool, bool]:
        """(left, right): pressed at any time since the previous call."""
        ...

    def scan(self, sensor: str) -> Scan | None:
        """The newest scan of ``sensor`` not yet returned, or None when no new one has been taken."""
        ...

    def dirt(self) -> float:
        """Dirt the brush picked up since the previous call, as the dirt sensor reports it (m^2 of floor)."""
        ...
