"""The simulated robot behind the hardware seam: :class:`SimDriver` implements :class:`robotsim.interface.RobotDriver`.

It gives exactly what a real vacuum's driver gives (encoders, gyro, bumpers,
body-frame scans, the dirt sensor, time) and nothing true: the simulation
it runs is private. Scoring and pictures read :class:`robotsim.truth.GroundTruth`,
which :func:`make_sim_driver` returns beside the driver::

    driver, truth = make_sim_driver(room, preset="lidar", noise="realistic", seed=7)
    driver.command(0.2, 0.2)
    driver.wait(12)
    scan = driver.scan("lidar")      # newest scan not yet returned, or None
    odo = driver.odometry()          # odometry frame: starts at (0, 0, 0)

robotsim's own runs (``robotsim run``, ``render``: :func:`robotsim.episode.run_episode`) drive the robot the
classic controllers were made for through the same seam: :func:`fan_driver`, its forward fan of range rays
(:func:`robotsim.hardware.fan_robot`) and its odometry from its known start.
"""

from __future__ import annotations

import math

import numpy as np

from basekit.errors import InputError

from robotsim.hardware import FAN, fan_robot
from robotsim.interface import HardwareSpec, Odometry, RangeSensorSpec, Scan
from robotsim.noise import NoiseConfig, PoseFrame, noise_preset
from robotsim.room import Pose, Room
from robotsim.sensors import RangeSensor
from robotsim.config import SimConfig
from robotsim.sim import Simulation
from robotsim.truth import GroundTruth


class SimDriver:
    """A :class:`RobotDriver` on a :class:`Simulation` (one episode: make a new driver after ``sim.reset``).

    The odometry frame is the odometry's pose when the driver was made,
    expressed relative to itself, so it starts at (0, 0, 0) with the encoder
    counts at 0. Range sensors follow ``spec.rangers`` and the simulation's
    noise config (``range_sigma``, ``range_dropout``); the gyro and the dirt
    sensor likewise (see :mod:`robotsim.noise`). In a fleet with a radio the fleet gives it a ``radio``
    attribute (a :class:`robotsim.interface.Radio` of :class:`robotsim.radio.RadioChannel`); alone it has none.

    ``odometry_in_room``: the robot is told its start pose, so its odometry frame is the room's (robotsim's own
    runs, whose controllers steer by room-frame headings) instead of starting at (0, 0, 0). ``fan``: the range
    sensor of ``spec`` that the robot's own fan rays serve (:class:`FanScans`), instead of scheduled scans.
    """

    def __init__(self, sim: Simulation, spec: HardwareSpec, odometry_in_room: bool = False, fan: str | None = None):
        try:
            spec.validate()
        except ValueError as exc:
            raise InputError(str(exc), field="spec") from None
        rc = sim.config.robot
        for name, have in (("radius", rc.radius), ("wheel_base", rc.wheel_base),
                           ("max_wheel_speed", rc.max_wheel_speed), ("max_wheel_accel", rc.max_wheel_accel),
                           ("brush_radius", rc.brush_radius), ("dt", sim.config.dt)):
            if getattr(spec, name) != have:
                raise InputError(f"{getattr(spec, name)!r} differs from the simulated robot's {have!r}",
                                field=f"spec.{name}")
        if spec.control_every != sim.control_every:
            raise InputError(f"{spec.control_hz!r} Hz is a control period of {spec.control_every} ticks, the "
                             f"simulated robot's is {sim.control_every}", field="spec.control_hz")
        self.spec = spec
        self._has_gyro = spec.has_gyro
        self._sim = sim
        # The parts' per-tick reads, bound once (the estimators read them every tick).
        self._world, self._dt = sim.world, sim.config.dt
        self._reading, self._gyro_mean, self._take_bumpers = sim.drive.reading, sim.gyro.take_mean, sim.bumpers.take
        self._origin = None if odometry_in_room else PoseFrame(sim.drive.odometry())
        self._count0 = tuple(float(c) for c in sim.drive.encoder_distances())
        sim.bumpers.take()
        sim.dirt_sensor.take()
        if fan is not None:
            spec.ranger(fan)  # a KeyError naming the sensors it has
        self._rangers: dict[str, RangeSensor | FanScans] = {}
        for i, r in enumerate(spec.rangers):
            if r.name == fan:
                self._rangers[r.name] = FanScans(sim, r, snapshot=self.odometry)
                continue
            sensor = RangeSensor(r, i, sim.world.ray_caster, sim.config.noise, sim.config.dt, sim.scan_seed,
                                 snapshot=self.odometry)
            self._rangers[r.name] = sensor
            sim.add_tick_hook(sensor)
        if self._has_gyro:  # integrating costs a little every tick; a robot without a gyro skips it
            sim.gyro.integrating = True
            sim.gyro.take_mean(sim.tick)

    @property
    def time(self) -> float:
        """Simulated seconds since the episode started."""
        return self._world.tick * self._dt  # sim.time

    def command(self, left: float, right: float) -> None:
        """Wheel speed targets (m/s), clamped to ``spec.max_wheel_speed``; a non-finite one is a ValueError."""
        self._sim.drive.set_wheel_speeds(left, right)

    def wait(self, ticks: int = 1) -> None:
        """Let ``ticks`` ticks of ``spec.dt`` pass under the current command."""
        if type(ticks) is not int or ticks < 0:  # not a bool, nor an int subclass
            if isinstance(ticks, bool) or not isinstance(ticks, int) or ticks < 0:
                raise ValueError(f"ticks must be a non-negative integer, got {ticks!r}")
        self._sim.step(ticks)

    def odometry(self) -> Odometry:
        """Wheel-encoder dead reckoning in the odometry frame, with the cumulative encoder counts."""
        x, y, th, cl, cr = self._reading()  # sim.drive.odometry() and encoder_distances(): Python floats all through
        c0 = self._count0
        o = self._origin
        if o is None:
            return Odometry(x, y, th, cl - c0[0], cr - c0[1])
        # o.relative(x, y, th), written out: read every tick
        c, s = o.c, o.s
        dx, dy = x - o.x, y - o.y
        return Odometry(c * dx + s * dy, -s * dx + c * dy, th - o.theta, cl - c0[0], cr - c0[1])

    def yaw_rate(self) -> float:
        """The gyro's mean rate since the previous call (rad/s); NaN when the spec has no gyro."""
        rate = self._gyro_mean(self._world.tick)  # sim.gyro.take_mean(sim.tick)
        return rate if self._has_gyro else math.nan

    def bumpers(self) -> tuple[bool, bool]:
        """(left, right) pressed at any time since the previous call (missed bumps applied)."""
        return self._take_bumpers()

    def scan(self, sensor: str) -> Scan | None:
        """The newest scan of ``sensor`` not yet returned (with the odometry at its stamp), or None."""
        r = self._rangers.get(sensor)
        if r is None:
            raise KeyError(f"{self.spec.name} has no range sensor {sensor!r} (has: {', '.join(self._rangers)})")
        return r.take()

    def dirt(self) -> float:
        """Dirt picked up since the previous call as the sensor reports it (m^2); NaN without a dirt sensor."""
        got = self._sim.dirt_sensor.take()
        if not self.spec.has_dirt_sensor:
            return math.nan
        return got if got >= self.spec.dirt_sensor_floor else 0.0


class FanScans:
    """A range sensor served by the simulated robot's own fan rays (:meth:`robotsim.rays.RangeRays.fan_ranges`):
    a scan is cast when taken, at most once a tick, from the pose of that moment, its noise drawn from the
    robot's range-noise stream in the order scans are taken (a fan that is never read draws nothing). A ray that
    meets nothing reads the fan's reach, as an IR proximity sensor saturates; dropouts read it too.

    ``spec`` must hold the fan's beams (``RobotConfig.fan_angles_deg``, in radians) and its reach
    (``RobotConfig.fan_range_max``)."""

    def __init__(self, sim: Simulation, spec: RangeSensorSpec, snapshot):
        rc = sim.config.robot
        if len(spec.angles) != len(rc.fan_angles_deg) or spec.range_max != rc.fan_range_max:
            raise InputError(f"range sensor {spec.name!r} is not the robot's fan ({len(rc.fan_angles_deg)} beams "
                             f"to {rc.fan_range_max:g} m)", field="spec.rangers")
        self.spec = spec
        self._sim = sim
        self._rays = sim.rays
        self._angles = np.asarray(spec.angles, dtype=np.float64)
        self._snapshot = snapshot
        self._taken = -1

    def take(self) -> Scan | None:
        """The fan's readings now, or None when this tick's were taken already."""
        sim = self._sim
        tick = sim.tick
        if tick == self._taken:
            return None
        self._taken = tick
        ranges = np.array(self._rays.fan_ranges(), dtype=np.float64)
        return Scan(self.spec.name, sim.time, self._angles.copy(), ranges, self.spec.range_min, self.spec.range_max,
                    odometry=self._snapshot())


def fan_driver(sim: Simulation) -> tuple[SimDriver, GroundTruth]:
    """The simulated robot as robotsim's own runs drive it (``robotsim run``, ``render``,
    :func:`robotsim.episode.run_episode`): (its driver, its ground truth).

    The driver's spec is :func:`robotsim.hardware.fan_robot` (bumpers, encoders, the dirt sensor and the
    forward fan ``"fan"``, no gyro), its fan the robot's own rays (:class:`FanScans`) and its odometry in the
    room frame (the robot is told its start pose). Make it right after ``sim`` is made or reset.
    """
    return SimDriver(sim, fan_robot(sim.config), odometry_in_room=True, fan=FAN), GroundTruth(sim)


def make_sim_driver(room: Room, preset: str = "lidar", noise: str | NoiseConfig = "none", seed=0,
                    start: Pose | None = None, config: SimConfig | None = None) -> tuple[SimDriver, GroundTruth]:
    """A fresh simulated robot of ``preset`` in ``room``: (the driver, its ground truth).

    ``noise`` is a preset name or a :class:`NoiseConfig`; it replaces the
    noise of ``config`` (default :class:`SimConfig`). ``seed`` is an int or
    a ``numpy.random.SeedSequence``.
    """
    from dataclasses import replace

    from robotsim.hardware import robot_preset

    base = config if config is not None else SimConfig()
    cfg = replace(base, noise=noise_preset(noise) if isinstance(noise, str) else noise)
    spec = robot_preset(preset, cfg)
    sim = Simulation(room, cfg, seed=seed, start=start)
    return SimDriver(sim, spec), GroundTruth(sim)
