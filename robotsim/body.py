"""One simulated robot in a world: :class:`Robot`, the parts it is made of and the public calls between it and
its world; a controller reads it through a driver (:class:`robotsim.driver.SimDriver`).

Its parts, each in a module of its own: the differential drive with its encoders and odometry
(:class:`robotsim.drive.DifferentialDrive`), the gyro (:class:`robotsim.gyro.Gyro`), the bumper switches
(:class:`robotsim.bumpers.BumperSwitches`), the range rays (:class:`robotsim.rays.RangeRays`), the brush and the
dirt sensor (:class:`robotsim.brush.Brush`, :class:`robotsim.brush.DirtSensor`), on the pymunk chassis
(:class:`robotsim.robot.RobotBody`). They talk through public methods only; the Robot hands each its streams
and chassis and runs them in their order.

Timing: the world calls :meth:`Robot.drive` before each tick's physics (the motors slew toward the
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
from robotsim.dirt import DirtField
from robotsim.drive import DifferentialDrive
from robotsim.gyro import Gyro
from robotsim.living import MovingObstacles
from robotsim.noise import BlockDraws
from robotsim.pmfast import body_get_angle, body_get_position, nearest_distance
from robotsim.rays import RangeRays, Ranges
from robotsim.robot import RobotBody
from robotsim.room import OBSTACLE_FILTER, Pose

_NEVER = 1 << 62


class Robot:
    """One simulated robot vacuum in a :class:`robotsim.world.World`: the parts it is made of, and its readings.

    Its own: the pymunk chassis (:attr:`chassis`, a :class:`robotsim.robot.RobotBody`) and its parts, made when
    it joins a world: :attr:`diff_drive` (motors, wheel and slip noise, encoders, odometry), :attr:`gyro`,
    :attr:`switches` (the bumpers), :attr:`rays` (the fan and world-axis rays, what moves), :attr:`brush` and
    :attr:`dirt_sensor`; its trail, its tick hooks (a driver's range sensors) and the seed streams all of these
    draw from. The room, its space, dirt field, movers, ray caster and clock are the :attr:`world`'s:
    :meth:`step` and :meth:`reset` act on the whole world. A :class:`robotsim.sim.Simulation` is a Robot with a
    world of its own.

    Between the two, the world calls :meth:`join` once, then per episode :meth:`reset_streams`,
    :meth:`place`, :meth:`reset_state`, and per tick :meth:`drive` (before the physics), :meth:`sense`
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
        self.diff_drive = DifferentialDrive(cfg)
        """Motors, wheel-speed and slip noise, encoders, odometry (:class:`robotsim.drive.DifferentialDrive`)."""
        self.gyro = Gyro(cfg)
        """The yaw-rate gyro (:class:`robotsim.gyro.Gyro`)."""
        self.switches = BumperSwitches(cfg)
        """The left and right bumper switches (:class:`robotsim.bumpers.BumperSwitches`)."""
        self.rays = RangeRays(world)
        """The range rays: fan, world axes, what moves (:class:`robotsim.rays.RangeRays`)."""
        self.brush = Brush(world.dirt, cfg.robot.brush_radius, index)
        """The brush on the room's dirt field (:class:`robotsim.brush.Brush`)."""
        self.dirt_sensor = DirtSensor(cfg.noise, world.dirt.pixel_area)
        """What the brush removed, as the sensor reports it (:class:`robotsim.brush.DirtSensor`)."""
        # The parts' per-tick calls, bound once (sense runs every tick).
        self._count, self._press = self.diff_drive.count, self.switches.sense

    # ------------------------------------------------------------------ lifecycle

    def reset(self, seed=None) -> None:
        """Start a new episode for the whole room: fresh space, robots at their starts, dirt repopulated."""
        self.world.reset(seed)

    def reset_streams(self, ss: np.random.SeedSequence) -> np.random.Generator:
        """Draw this robot's noise streams from ``ss``; returns the layout's dirt stream (robot 0's lays the dirt)."""
        (wheel, slip, odom, rng_range, bump, dirt) = (np.random.default_rng(c) for c in ss.spawn(6))
        self.diff_drive.reset_streams(wheel, slip, odom)
        self.rays.reset_stream(rng_range)
        self.switches.reset_stream(bump)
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
        self.diff_drive.reset(chassis, s)
        self.gyro.reset(chassis, self.diff_drive)
        self.switches.reset(chassis)
        self.rays.reset(chassis)
        self.brush.reset(s.x, s.y)
        self.dirt_sensor.reset(self._dirt_sensor_draws, self.brush.removed)
        self.robot_collisions = 0
        """Contact onsets with another robot's body (ground truth)."""
        self._hooks: list = []
        self.next_hook_tick = _NEVER
        """The tick at which a tick hook is next due (the world calls :meth:`fire_hooks` then)."""

    @property
    def space(self):
        """The room's pymunk space (shared by every robot in it)."""
        return self.world.space

    @property
    def dirt(self) -> DirtField:
        """The room's dirt field (shared by every robot in it)."""
        return self.world.dirt

    @property
    def movers(self) -> MovingObstacles | None:
        """The episode's moving obstacles (shared by every robot in the room), None in a room without."""
        return self.world.movers

    @property
    def seed_sequence(self) -> np.random.SeedSequence:
        """The SeedSequence the room's episode draws from (its entropy is the seed actually used)."""
        return self.world.seed_sequence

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

    @property
    def ray_caster(self):
        """The numba :class:`robotsim.raycast.RayCaster` of this room's static geometry (built on first use)."""
        return self.world.ray_caster

    # ------------------------------------------------------------------ the brush's and the switches' counts

    @property
    def trail(self) -> list[tuple[float, float]]:
        """True positions at every control tick since reset (the most recent ~1.4 h of them)."""
        return self.brush.trail

    @property
    def path_length(self) -> float:
        """Metres the brush has followed since reset."""
        return self.brush.path_length

    @property
    def visited_count(self) -> int:
        """Floor pixels this robot's brush swept at least once."""
        return self.brush.visited_count

    @property
    def reach_visited(self) -> int:
        """Reachable floor pixels this robot's brush swept at least once."""
        return self.brush.reach_visited

    @property
    def swept_count(self) -> int:
        """Floor pixels this robot's brush swept, counted per stamp."""
        return self.brush.swept_count

    @property
    def removed(self) -> float:
        """Dirt this robot's brush removed (pixel units)."""
        return self.brush.removed

    @property
    def bump_count(self) -> int:
        """Bumper contact onsets (debounced; ground truth)."""
        return self.switches.bump_count

    # ------------------------------------------------------------------ commands and ticks

    def set_wheel_speeds(self, left: float, right: float) -> None:
        """Wheel speed targets in m/s (clamped to the maximum); the motors slew toward them."""
        self.diff_drive.set_wheel_speeds(left, right)

    def step(self, n_ticks: int | None = None, duration: float | None = None) -> None:
        """Advance the room (every robot in it) by ``n_ticks`` ticks, or by ``duration`` seconds rounded to whole
        ticks (default 1 tick)."""
        self.world.step(n_ticks, duration)

    def drive(self) -> None:
        """Before the tick's physics: slew the motors, hand the control body the wheels' velocity."""
        self.diff_drive.drive()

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
            self.diff_drive.redraw_noise()

    def add_moving_geometry(self, provider) -> None:
        """Register ``provider() -> (segments (n, 4), discs (m, 3))``: geometry that moves (other robots,
        people, pets), as it stands now; the range sensors see it beside the room's. Lasts until :meth:`reset`."""
        self.rays.add_moving_geometry(provider)

    def moving_geometry(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Every registered provider's geometry now, stacked; None when nothing moves."""
        return self.rays.moving_geometry()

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

    def take_dirt_sensed(self) -> float:
        """Dirt (m^2 of fully dirty floor) the dirt sensor reported since the previous call.

        Counted per control period, up to the last brush stamp, with the
        sensor's misses and false alarms (``NoiseConfig.dirt_miss``,
        ``dirt_false_alarm``) applied.
        """
        return self.dirt_sensor.take()

    def yaw_rate(self) -> float:
        """The gyro: true yaw rate over the last tick plus its noise and drifting bias (rad/s)."""
        return self.gyro.yaw_rate(self.tick)

    def take_gyro_mean(self) -> float:
        """The gyro's mean reading since the previous call (the last tick's when none has passed).

        Summed tick by tick only while ``gyro.integrating`` is set (a driver sets it)."""
        return self.gyro.take_mean(self.tick)

    def gyro_bias(self) -> float:
        """The gyro's bias during the last tick (rad/s): simulator truth, for tests and scoring."""
        return self.gyro.bias(self.tick)

    def encoder_counts(self) -> tuple[float, float]:
        """Cumulative distance the left and right encoders have counted since reset (m, signed)."""
        cl, cr = self.diff_drive.encoder_distances()
        return (float(cl), float(cr))

    def take_bumpers(self) -> tuple[bool, bool]:
        """(left, right) pressed at any time since the previous call (as reported); clears the latch."""
        return self.switches.take()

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

    def odometry(self) -> Pose:
        """Dead-reckoned pose estimate from the wheel encoders, through the alpha model when it is on."""
        return self.diff_drive.odometry()

    def wheel_speeds(self) -> tuple[float, float]:
        """Encoder wheel speeds (m/s) during the last tick."""
        return self.diff_drive.wheel_speeds()

    def bumpers(self) -> tuple[bool, bool]:
        """(left, right) bumper switches during the last tick, as reported (missed bumps applied)."""
        return self.switches.reported()

    def true_bumpers(self) -> tuple[bool, bool]:
        """(left, right) bumper contact during the last tick, before any missed-bump noise."""
        return self.switches.contact()

    def cast(self, angle: float, max_range: float) -> float:
        """Noiseless distance from the robot's centre to the first obstacle (or other robot) along a world angle."""
        return self.rays.cast_rays((angle,), max_range)[0]

    def cast_rays(self, angles, max_range: float) -> list[float]:
        """Noiseless distances from the robot's centre to the first obstacle along each world angle of ``angles``,
        through the room's one ray caster (:attr:`ray_caster`), as every range sensor; geometry that moves (other
        robots: ``add_moving_geometry``) is hit too."""
        return self.rays.cast_rays(angles, max_range)

    def ranges(self) -> Ranges:
        """Range readings now: four world directions (N, E, S, W) and the forward fan, noise applied."""
        return Ranges(self.world_ranges(), self.fan_ranges())

    def world_ranges(self) -> tuple[float, float, float, float]:
        """Ranges along world N, E, S, W (up to ``range_max``), noise applied."""
        return self.rays.world_ranges()

    def fan_ranges(self) -> tuple[float, ...]:
        """Ranges along the forward fan (``RobotConfig.fan_angles_deg``), noise applied."""
        return self.rays.fan_ranges()

    def cell_dirt(self) -> np.ndarray:
        """(10, 10) fraction of each cell's floor still dirty, row 0 north (0 for cells with no floor)."""
        self.world.flush()
        return self.dirt.cell_dirt()

    def cell_states(self) -> np.ndarray:
        """(10, 10) ternary ground-truth cell codes (``basekit.cells``), row 0 north.

        A cell is obstructed when this robot cannot sit at its centre or drive from it half-way to a free
        neighbour in the room as arranged now (``Room.obstructed_cells``, the grid version's rule), and
        dirty when more than ``basekit.cells.DIRTY_THRESHOLD`` of its floor is dirty.
        """
        self.world.flush()
        return ternary_cells(self.world.arranged.obstructed_cells(self.config.robot.radius), self.dirt.cell_dirt())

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
        self.space.reindex_shapes_for_body(body)
        self.diff_drive.stop()
        self.brush.lift_to(x, y)

    def penetration(self) -> float:
        """How deep (m) the robot's body currently overlaps the nearest wall, obstacle or other robot (0 if none)."""
        p = body_get_position(self._cp_body)
        r = self.config.robot.radius
        distance = nearest_distance(self.space, p.x, p.y, r, OBSTACLE_FILTER)  # space.point_query_nearest's
        deepest = 0.0 if distance is None else max(0.0, r - distance)
        for other in self.world.robots:
            if other is not self:
                q = other.chassis.body.position
                deepest = max(deepest, 2 * r - math.hypot(p.x - q.x, p.y - q.y))
        return deepest
