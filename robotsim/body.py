"""One simulated robot in a world: :class:`Robot`, the parts it is made of and the public calls between it and
its world; a controller reads it through a driver (:class:`robotsim.driver.SimDriver`).

Its parts, each in a module of its own: the differential drive with its encoders and odometry
(:class:`robotsim.drive.DifferentialDrive`), the gyro (:class:`robotsim.gyro.Gyro`), the bumper switches
(:class:`robotsim.bumpers.BumperSwitches`), the range rays (:class:`robotsim.rays.RangeRays`), the brush and the
dirt sensor (:class:`robotsim.brush.Brush`, :class:`robotsim.brush.DirtSensor`), on the pymunk chassis
(:class:`robotsim.robot.RobotBody`). They talk through public methods only; the Robot hands each its streams
and chassis and runs them in their order.

Timing: the world calls the drive's ``drive()`` before each tick's physics (the motors slew toward the
commanded speeds and hand the control body the wheels' velocity) and :meth:`Robot.sense` after it
(encoders, gyro, bumpers every tick; odometry noise at its period; the brush, the dirt sensor and the
wheel noise at the control rate). See docs/ROBOTSIM.md for why these rates.
"""

from __future__ import annotations

import math

import numpy as np

from basekit.cells import ternary_cells
from robotsim.brush import Brush, DirtSensor
from robotsim.bumpers import BumperSwitches
from robotsim.drive import DifferentialDrive
from robotsim.gyro import Gyro
from robotsim.noise import BlockDraws
from robotsim.pmfast import body_get_angle, body_get_position, nearest_distance
from robotsim.rays import RangeRays, Ranges
from robotsim.robot import RobotBody
from robotsim.room import OBSTACLE_FILTER, Pose

_NEVER = 1 << 62


class Robot:
    """One simulated robot vacuum in a :class:`robotsim.world.World`: the parts it is made of, and its readings.

    Its own: the pymunk chassis (:attr:`chassis`, a :class:`robotsim.robot.RobotBody`) and its parts, made when
    it joins a world: :attr:`drive` (motors, wheel and slip noise, encoders, odometry), :attr:`gyro`,
    :attr:`bumpers` (the switches), :attr:`rays` (the fan and world-axis rays, what moves), :attr:`brush` (its
    stamps, counters and trail) and :attr:`dirt_sensor`; its tick hooks (a driver's range sensors) and the seed
    streams all of these draw from. A part is read and commanded through its own public calls
    (``robot.drive.set_wheel_speeds``, ``robot.bumpers.take``, ``robot.brush.path_length``...); the Robot
    composes them, seeds them and runs them in their order. The room, its space, dirt field, movers, ray caster
    and clock are the :attr:`world`'s:
    :meth:`step` and :meth:`reset` act on the whole world. A :class:`robotsim.sim.Simulation` is a Robot with a
    world of its own.

    Between the two, the world calls :meth:`join` once, then per episode :meth:`reset_streams`,
    :meth:`place`, :meth:`reset_state`, and per tick ``drive.drive()`` (before the physics), :meth:`sense`
    (after it) and :meth:`fire_hooks` (when :attr:`next_hook_tick` is due); :meth:`flush_stamp` brings the
    brush up to the present. The robot reads the world's public attributes only.
    """

    def __init__(self, world=None, index: int = 0):
        if world is not None:
            self.join(world, index)

    def join(self, world, index: int) -> None:
        """Become robot ``index`` of ``world``: its constant parts (the world's reset then calls
        :meth:`reset_streams`, :meth:`place` and :meth:`reset_state`)."""
        self.world = world
        """The :class:`robotsim.world.World` this robot is in."""
        self.index = index
        """This robot's place in ``world.robots``."""
        self.room = world.room
        self.config = cfg = world.config
        self.start = world.starts[index]
        self.reachable = world.reachable
        """Boolean raster of the floor the brush can reach from the starts (the coverage denominator)."""
        self.n_reachable = world.n_reachable
        self.range_max = world.range_max
        self._dt = cfg.dt
        self._control_every = cfg.control_every
        self.drive = DifferentialDrive(cfg)
        """Motors, wheel-speed and slip noise, encoders, odometry (:class:`robotsim.drive.DifferentialDrive`)."""
        self.gyro = Gyro(cfg)
        """The yaw-rate gyro (:class:`robotsim.gyro.Gyro`)."""
        self.bumpers = BumperSwitches(cfg)
        """The left and right bumper switches (:class:`robotsim.bumpers.BumperSwitches`)."""
        self.rays = RangeRays(world)
        """The range rays: fan, world axes, what moves (:class:`robotsim.rays.RangeRays`)."""
        self.brush = Brush(world.dirt, cfg.robot.brush_radius, index)
        """The brush on the room's dirt field (:class:`robotsim.brush.Brush`)."""
        self.dirt_sensor = DirtSensor(cfg.noise, world.dirt.pixel_area)
        """What the brush removed, as the sensor reports it (:class:`robotsim.brush.DirtSensor`)."""
        # The parts' per-tick calls, bound once (sense runs every tick).
        self._count, self._press = self.drive.count, self.bumpers.sense

    # ------------------------------------------------------------------ lifecycle

    def reset(self, seed=None) -> None:
        """Start a new episode for the whole room: fresh space, robots at their starts, dirt repopulated."""
        self.world.reset(seed)

    def reset_streams(self, ss: np.random.SeedSequence) -> np.random.Generator:
        """Draw this robot's noise streams from ``ss``; returns the layout's dirt stream (robot 0's lays the dirt)."""
        (wheel, slip, odom, rng_range, bump, dirt) = (np.random.default_rng(c) for c in ss.spawn(6))
        self.drive.reset_streams(wheel, slip, odom)
        self.rays.reset_stream(rng_range)
        self.bumpers.reset_stream(bump)
        # Sources added later spawn further children, so the six above keep their streams.
        gyro_ss, dirt_sensor_ss, self.scan_seed = ss.spawn(3)
        """The scan noise root: scan k of range sensor i draws from (its entropy, spawn_key + (i, k))."""
        self.gyro.reset_stream(gyro_ss)
        self._dirt_sensor_draws = BlockDraws(np.random.default_rng(dirt_sensor_ss), "uniform")
        return dirt

    def place(self, space) -> None:
        """Put this robot's chassis into ``space`` at its start (the world adds robots in their order)."""
        self.chassis = RobotBody(space, self.config.robot, self.start, self.index)
        """The pymunk body, shapes, drive joints and bumper contact state (:class:`robotsim.robot.RobotBody`)."""

    def reset_state(self) -> None:
        """This robot at its start, at rest, its counters zero, its first brush disc stamped."""
        chassis, s = self.chassis, self.start
        self._cp_body = chassis.body._body  # its chipmunk body (pmfast)
        self.drive.reset(chassis, s)
        self.gyro.reset(chassis, self.drive)
        self.bumpers.reset(chassis)
        self.rays.reset(chassis)
        self.brush.reset(s.x, s.y)
        self.dirt_sensor.reset(self._dirt_sensor_draws, self.brush.removed)
        self.robot_collisions = 0
        """Contact onsets with another robot's body (ground truth)."""
        self._hooks: list = []
        self.next_hook_tick = _NEVER
        """The tick at which a tick hook is next due (the world calls :meth:`fire_hooks` then)."""

    @property
    def tick(self) -> int:
        """Ticks since reset (the room's clock)."""
        return self.world.tick

    @property
    def time(self) -> float:
        """Simulated seconds since reset."""
        return self.world.tick * self._dt

    @property
    def control_every(self) -> int:
        """Ticks per control period."""
        return self._control_every

    # ------------------------------------------------------------------ commands and ticks

    def step(self, n_ticks: int | None = None, duration: float | None = None) -> None:
        """Advance the room (every robot in it) by ``n_ticks`` ticks, or by ``duration`` seconds rounded to whole
        ticks (default 1 tick)."""
        self.world.step(n_ticks, duration)

    def sense(self, tick: int) -> None:
        """After the tick's physics: encoders, gyro, bumpers; odometry and the brush at their rates."""
        self._count(tick)
        gyro = self.gyro
        if gyro.integrating:
            gyro.integrate(tick)
        self._press(tick)
        if tick % self._control_every == 0:
            p = body_get_position(self._cp_body)
            brush = self.brush
            brush.sweep_to(p.x, p.y)
            self.dirt_sensor.sense(brush.removed)
            self.drive.redraw_noise()

    def add_tick_hook(self, hook) -> None:
        """Call ``hook.fire(self)`` at tick ``hook.next_tick`` (now, if due), then at the tick it returns.

        For sensors that sample the state at their own rate (a scan takes its
        pose at its tick, whatever the caller's step size). Hooks last until
        :meth:`reset`.
        """
        self._hooks.append(hook)
        self.fire_hooks()

    def fire_hooks(self) -> None:
        """Fire the hooks due at this tick; :attr:`next_hook_tick` becomes the next one's tick."""
        nxt = _NEVER
        for h in self._hooks:
            if h.next_tick <= self.tick:
                h.next_tick = h.fire(self)
            nxt = min(nxt, h.next_tick)
        self.next_hook_tick = nxt

    # ------------------------------------------------------------------ readings

    def pose(self) -> Pose:
        """Ground-truth pose (metres, radians, theta not wrapped)."""
        b = self._cp_body  # robot.body's position and angle, through robotsim.pmfast
        p = body_get_position(b)
        return Pose(p.x, p.y, body_get_angle(b))

    def position(self) -> tuple[float, float]:
        """Ground-truth (x, y) of the body's centre (what the world's movers wait for)."""
        p = body_get_position(self._cp_body)
        return (p.x, p.y)

    def velocity(self) -> tuple[float, float, float]:
        """Ground-truth (vx, vy, omega) in the room frame."""
        b = self.chassis.body
        v = b.velocity
        return (v.x, v.y, b.angular_velocity)

    def cell_dirt(self) -> np.ndarray:
        """(10, 10) fraction of each cell's floor still dirty, row 0 north (0 for cells with no floor)."""
        self.world.flush()
        return self.world.dirt.cell_dirt()

    def cell_states(self) -> np.ndarray:
        """(10, 10) ternary ground-truth cell codes (``basekit.cells``), row 0 north.

        A cell is obstructed when this robot cannot sit at its centre or drive from it half-way to a free
        neighbour in the room as arranged now (``Room.obstructed_cells``, the grid version's rule), and
        dirty when more than ``basekit.cells.DIRTY_THRESHOLD`` of its floor is dirty.
        """
        self.world.flush()
        world = self.world
        return ternary_cells(world.arranged.obstructed_cells(self.config.robot.radius), world.dirt.cell_dirt())

    def coverage(self) -> float:
        """Fraction of the reachable floor this robot's brush has passed over (``World.coverage``: any robot's)."""
        self.flush_stamp()
        return self.brush.reach_visited / self.n_reachable

    def flush_stamp(self) -> None:
        """Stamp the brush up to the present (between control ticks it has moved but not been stamped yet)."""
        p = body_get_position(self._cp_body)
        self.brush.flush_to(p.x, p.y)

    def carry_to(self, x: float, y: float, theta: float) -> None:
        """Lift the robot and set it down at (x, y, theta), at rest (a kidnapping: the encoders see nothing).

        The brush is off the floor on the way, so nothing between the two poses is cleaned.
        """
        rc = self.config.robot
        if not all(math.isfinite(v) for v in (x, y, theta)):
            raise ValueError("the pose must be finite")
        if not self.world.arranged.point_clear(x, y, rc.radius):
            raise ValueError(f"({x:g}, {y:g}) puts the {rc.radius:g} m robot inside a wall or obstacle")
        for other in self.world.robots:
            q = other.chassis.body.position
            if other is not self and math.hypot(x - q.x, y - q.y) < 2 * rc.radius:
                raise ValueError(f"({x:g}, {y:g}) puts the robot on top of robot {other.index}")
        self.flush_stamp()
        body, ctrl = self.chassis.body, self.chassis.control
        for b in (body, ctrl):
            b.position = (x, y)
            b.angle = theta
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        self.world.space.reindex_shapes_for_body(body)
        self.drive.stop()
        self.brush.lift_to(x, y)

    def penetration(self) -> float:
        """How deep (m) the robot's body currently overlaps the nearest wall, obstacle or other robot (0 if none)."""
        p = body_get_position(self._cp_body)
        r = self.config.robot.radius
        distance = nearest_distance(self.world.space, p.x, p.y, r, OBSTACLE_FILTER)  # space.point_query_nearest's
        deepest = 0.0 if distance is None else max(0.0, r - distance)
        for other in self.world.robots:
            if other is not self:
                q = other.chassis.body.position
                deepest = max(deepest, 2 * r - math.hypot(p.x - q.x, p.y - q.y))
        return deepest
