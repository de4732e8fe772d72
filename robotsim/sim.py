"""The simulation: robots in a room (one, or up to four sharing it: :class:`SharedRoom`), stepped at a fixed rate.

This is the narrow robot interface the bridge (and a real robot driver
standing in for it) talks to::

    sim = Simulation(room, SimConfig(), seed=7)
    sim.set_wheel_speeds(0.2, 0.2)       # m/s targets, left and right
    sim.step(n_ticks=6)                  # or sim.step(duration=0.1)
    sim.pose(), sim.odometry()           # ground truth / dead reckoning, Pose(x, y, theta)
    sim.bumpers(), sim.ranges()          # (left, right) bools; Ranges(world N/E/S/W, fan)
    sim.cell_dirt(), sim.time            # (10, 10) dirty fraction, row 0 north; seconds

Timing: one *tick* is ``dt`` (1/60 s); each tick runs ``substeps`` pymunk
steps (2, so physics runs at 120 Hz). Wheel slew, odometry and the control
body are updated per tick; controllers act every ``control_every`` ticks
(20 Hz); the brush is stamped along the straight chord between control
ticks. See docs/ROBOTSIM.md for why these rates.

A living room (docs/MAPS.md: ``movers``, ``displaced``) adds, per episode,
the map's furniture moved by a seeded draw (``sim.world``; ``sim.room``
stays the map, whose floor the dirt and coverage are counted on) and its
moving obstacles (``sim.movers``, :mod:`robotsim.living`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import NamedTuple

import numpy as np

from basekit.cells import DIRECTIONS
from basekit.errors import InputError
from robotsim.dirt import DirtConfig, DirtField
from robotsim.interface import MAX_TICK_S
from robotsim.living import MovingObstacles
from robotsim.metrics import reachable_floor
from robotsim.movers import displace
from robotsim.noise import BlockDraws, NoiseConfig, PoseFrame, odometry_increment, sample_odometry
from robotsim.pmfast import (body_get_angle, body_get_position, body_set_angular_velocity, body_set_position,
                             body_set_velocity, nearest_distance, space_stepper)
from robotsim.robot import RobotBody, RobotConfig
from robotsim.room import COLLISION_OBSTACLE, COLLISION_ROBOT, OBSTACLE_FILTER, Pose, Room
from robotsim.sensors import GyroError

_NEVER = 1 << 62
_NO_SEGMENTS = np.zeros((0, 4))
_NO_CONTACT = (False, False)


MAX_DT = MAX_TICK_S
"""Longest tick a config may ask for (s): the drive and odometry update once per tick."""
MAX_PHYSICS_HZ = 20_000
"""Most physics steps per simulated second (substeps / dt): 170x the default 120 Hz (docs/LIMITS.md)."""
MAX_PHYSICS_STEP_S = 1 / 30
"""Longest physics step (dt / substeps, s): the default is 1/120 s. A robot at 0.35 m/s sank 9 mm into the
furniture at 1/30 s and 0.30 m at 1 s (docs/LIMITS.md)."""
MAX_STEP_TRAVEL_M = 0.006
"""Farthest the robot may drive in one physics step (max_wheel_speed * dt / substeps, m): contacts are
resolved once per step, so this is about how deep it can sink into an obstacle (4.3 mm measured at
5.8 mm a step) and it must stay near the 5 mm bumper travel."""
MAX_MOVER_STEP_M = 0.05
"""Farthest a moving obstacle may go in one tick (its speed * dt, m): the mover waits for the robot tick by
tick, so a longer step could jump across the robot's 34 cm body."""


@dataclass(frozen=True)
class SimConfig:
    """Everything that defines a simulated episode except the room and the seed."""

    dt: float = 1 / 60
    """Tick length in seconds: wheel commands, odometry and the drive joints update per tick."""
    substeps: int = 2
    """pymunk steps per tick (physics runs at substeps / dt Hz)."""
    control_hz: float = 20.0
    """Rate at which controllers act and the brush is stamped; must divide 1/dt."""
    robot: RobotConfig = field(default_factory=RobotConfig)
    """The robot's physical parameters."""
    dirt: DirtConfig = field(default_factory=DirtConfig)
    """Dirt layout and dynamics."""
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    """Sensor and actuator noise (all off by default)."""

    @property
    def control_every(self) -> int:
        return int(round(1.0 / (self.dt * self.control_hz)))

    def validate(self, source: str = "config") -> None:
        """Raise InputError naming ``source`` and the dotted field for any bad value."""
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and 0 < self.dt <= MAX_DT):
            raise InputError(f"must be in (0, {MAX_DT:g}] s", source, "dt")
        if not isinstance(self.substeps, int) or isinstance(self.substeps, bool) or self.substeps < 1:
            raise InputError("must be a positive integer", source, "substeps")
        if self.substeps / self.dt > MAX_PHYSICS_HZ:
            raise InputError(f"substeps / dt is {self.substeps / self.dt:g} physics steps per second, more than the "
                            f"{MAX_PHYSICS_HZ} limit", source, "substeps")
        if self.dt / self.substeps > MAX_PHYSICS_STEP_S * (1 + 1e-9):
            fewest = math.ceil(self.dt / MAX_PHYSICS_STEP_S - 1e-9)
            raise InputError(f"dt / substeps is a {1000 * self.dt / self.substeps:g} ms physics step, longer than the "
                             f"{1000 * MAX_PHYSICS_STEP_S:.3g} ms limit (docs/LIMITS.md): give substeps >= {fewest}",
                             source, "substeps")
        if not (isinstance(self.control_hz, (int, float)) and math.isfinite(self.control_hz) and self.control_hz > 0):
            raise InputError("must be > 0", source, "control_hz")
        ce = 1.0 / (self.dt * self.control_hz)
        if abs(ce - round(ce)) > 1e-6 or round(ce) < 1:
            raise InputError(f"1/dt ({1 / self.dt:g} Hz) must be a multiple of control_hz ({self.control_hz:g})",
                            source, "control_hz")
        for name in ("robot", "dirt", "noise"):
            try:
                getattr(self, name).validate()
            except InputError as exc:
                raise InputError(exc.message, source, f"{name}.{exc.field}") from None
        travel = self.robot.max_wheel_speed * self.dt / self.substeps
        if travel > MAX_STEP_TRAVEL_M * (1 + 1e-9):
            fewest = math.ceil(self.robot.max_wheel_speed * self.dt / MAX_STEP_TRAVEL_M - 1e-9)
            raise InputError(f"robot.max_wheel_speed * dt / substeps is {1000 * travel:.3g} mm per physics step, more "
                             f"than the {1000 * MAX_STEP_TRAVEL_M:g} mm limit (docs/LIMITS.md): give substeps >= "
                             f"{fewest}", source, "substeps")

    def check_movers(self, room) -> None:
        """Every mover of ``room`` goes at most :data:`MAX_MOVER_STEP_M` per tick of this config."""
        for mover in room.movers:
            step = mover.top_speed * self.dt
            if step > MAX_MOVER_STEP_M * (1 + 1e-9):
                raise InputError(f"its top speed {mover.top_speed:g} m/s is {100 * step:.3g} cm per tick of "
                                 f"{self.dt:g} s (the config's dt), more than the {100 * MAX_MOVER_STEP_M:g} cm limit "
                                 "(docs/LIMITS.md): slow it or shorten dt", None, mover.where or room.source)

    @classmethod
    def from_dict(cls, data: dict, source: str = "config") -> "SimConfig":
        """Build from a mapping shaped like :meth:`to_dict` (missing fields keep their defaults)."""
        cfg = dataclass_from_dict(cls, data, source)
        cfg.validate(source)
        return cfg

    @classmethod
    def from_yaml(cls, path: str) -> "SimConfig":
        """Load a YAML file holding a (partial) config mapping, or a result.json (its ``config`` is used)."""
        from basekit.mapfile import read_yaml_mapping

        data = read_yaml_mapping(path)
        if isinstance(data.get("config"), dict) and "metrics" in data:
            data = data["config"]
        return cls.from_dict(data, path)

    def to_dict(self) -> dict:
        return asdict(self)


def dataclass_from_dict(cls, data, source: str, prefix: str = ""):
    """A (nested) config dataclass from plain YAML/JSON data, refusing unknown or mistyped fields."""
    import typing
    from dataclasses import fields, is_dataclass

    if not isinstance(data, dict):
        raise InputError(f"must be a mapping, got {type(data).__name__}", source, prefix.rstrip(".") or None)
    from basekit.userfiles import check_known_keys

    hints = typing.get_type_hints(cls)
    check_known_keys(data, [f.name for f in fields(cls)], source, prefix.rstrip(".") or None, error=InputError)
    kwargs = {}
    for f in fields(cls):
        if f.name not in data:
            continue
        value, hint, fld = data[f.name], hints[f.name], f"{prefix}{f.name}"
        if is_dataclass(hint):
            kwargs[f.name] = dataclass_from_dict(hint, value, source, fld + ".")
            continue
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            kwargs[f.name] = None
            continue
        base = typing.get_origin(hint) or hint
        if base is tuple or tuple in (typing.get_origin(a) for a in args):
            if not isinstance(value, (list, tuple)) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
            ):
                raise InputError(f"must be a list of numbers, got {value!r}", source, fld)
            kwargs[f.name] = tuple(_finite(v, source, f"{fld}[{i}]") for i, v in enumerate(value))
        elif hint is int:
            if not isinstance(value, int) or isinstance(value, bool):
                raise InputError(f"must be an integer, got {value!r}", source, fld)
            kwargs[f.name] = value
        elif hint is str:
            if not isinstance(value, str):
                raise InputError(f"must be a string, got {value!r}", source, fld)
            kwargs[f.name] = value
        else:  # float or float | None
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"must be a number, got {value!r}", source, fld)
            kwargs[f.name] = _finite(value, source, fld)
    return cls(**kwargs)


def _finite(value, source: str, fld: str) -> float:
    try:
        v = float(value)
    except OverflowError:  # an integer beyond any float
        v = math.inf
    if not math.isfinite(v):
        raise InputError(f"must be a finite number, got {value!r}", source, fld)
    return v


class Ranges(NamedTuple):
    """Range readings in metres from the robot's centre; a ray that hits nothing reads its maximum."""

    world: tuple[float, float, float, float]
    """Along world north, east, south, west (up to ``range_max``, 2 cells by default)."""
    fan: tuple[float, ...]
    """Along the forward fan (``RobotConfig.fan_angles_deg``, relative to the heading)."""


class Observation:
    """What a controller sees at a control tick. Range rays are cast only if read."""

    __slots__ = ("time", "bumpers", "odometry", "wheel_speeds", "_sim", "_tick", "_ranges", "_fan")

    def __init__(self, sim: "Simulation", bumpers: tuple[bool, bool]):
        self.time = sim.time
        """Simulated seconds since reset."""
        self.bumpers = bumpers
        """(left, right): pressed at any time since the previous observation (as reported, noise included)."""
        self.odometry = sim.odometry()
        """Dead-reckoned pose estimate (the robot does not know its true pose)."""
        self.wheel_speeds = (sim._enc_l, sim._enc_r)
        """Encoder wheel speeds (m/s) during the last tick."""
        self._sim = sim
        self._tick = sim.tick
        self._ranges: Ranges | None = None
        self._fan: tuple[float, ...] | None = None

    def _check_fresh(self) -> None:
        # Lazy rays cast later would describe a different moment.
        if self._sim.tick != self._tick:
            raise RuntimeError("observation is stale: read its ranges before stepping the simulation")

    @property
    def ranges(self) -> Ranges:
        """All range readings (world N/E/S/W and the fan), cast on first access."""
        if self._ranges is None:
            self._check_fresh()
            self._ranges = self._sim.ranges()
            self._fan = self._ranges.fan
        return self._ranges

    @property
    def fan(self) -> tuple[float, ...]:
        """The forward fan only (cheaper than :attr:`ranges` when the world rays are not needed)."""
        if self._fan is None:
            self._check_fresh()
            self._fan = self._sim.fan_ranges()
        return self._fan

    @property
    def bumped(self) -> bool:
        return self.bumpers[0] or self.bumpers[1]


class Simulation:
    """One robot vacuum in a room; see the module docstring for the interface.

    A lone ``Simulation(room, ...)`` is a :class:`SharedRoom` of one; the robots of
    a shared room are Simulations too (``SharedRoom.robots``). The room, its
    pymunk space, dirt field and clock belong to :attr:`shared`; everything else
    here (body, noise streams, encoders, gyro, bumper latch, dirt sensed, trail)
    is this robot's own. :meth:`step` and :meth:`reset` act on the whole room.
    """

    def __init__(self, room: Room, config: SimConfig | None = None, seed=None, start: Pose | None = None):
        SharedRoom(room, config, starts=[start], seed=seed, _robots=[self])

    def _join(self, shared: "SharedRoom", index: int) -> None:
        """Become robot ``index`` of ``shared``: its constant parts (``_reset_streams``, ``_reset_state`` follow)."""
        self.shared = shared
        """The :class:`SharedRoom` this robot is in."""
        self.index = index
        """This robot's place in ``shared.robots``."""
        self.room = shared.room
        self.config = shared.config
        self.start = shared.starts[index]
        self.reachable = shared.reachable
        """Boolean raster of the floor the brush can reach from the starts (the coverage denominator)."""
        self.n_reachable = shared.n_reachable
        self.range_max = shared.range_max
        self._fan = shared.fan_angles
        cfg = self.config
        rc, nz = cfg.robot, cfg.noise
        self._dt = cfg.dt
        self._dv = rc.max_wheel_accel * cfg.dt
        self._vmax = rc.max_wheel_speed
        self._inv_b = 1.0 / rc.wheel_base
        # The body turns with the true base; the encoders are integrated with the nominal one.
        self._inv_b_true = (self._inv_b if nz.wheel_base_error == 0
                            else 1.0 / (rc.wheel_base * (1.0 + nz.wheel_base_error)))
        self._drift = nz.carpet_drift
        self._control_every = cfg.control_every
        self._odom_every = max(1, int(round(nz.odom_period_s / cfg.dt)))
        self._debounce = max(1, int(round(0.1 / cfg.dt)))
        self._alpha_on = any(a > 0 for a in nz.odom_alpha)
        self._wheel_k = (1.0 + nz.wheel_scale_left, 1.0 + nz.wheel_scale_right)  # true / nominal wheel radius

    # ------------------------------------------------------------------ lifecycle

    def reset(self, seed=None) -> None:
        """Start a new episode for the whole room: fresh space, robots at their starts, dirt repopulated."""
        self.shared.reset(seed)

    def _reset_streams(self, ss: np.random.SeedSequence) -> np.random.Generator:
        """Draw this robot's noise streams from ``ss``; returns the layout's dirt stream (robot 0's lays the dirt)."""
        (wheel, slip, odom, rng_range, bump, dirt) = (np.random.default_rng(c) for c in ss.spawn(6))
        self._rng_odom = odom
        self._rng_range, self._rng_bump = rng_range, bump
        # Sources added later spawn further children, so the six above keep their streams.
        self._gyro_ss, dirt_sensor_ss, self.scan_seed = ss.spawn(3)
        """The scan noise root: scan k of range sensor i draws from (its entropy, spawn_key + (i, k))."""
        # Drawn a few per control period: in blocks, the same numbers (each stream has this one consumer).
        self._wheel_draws = BlockDraws(wheel, "normal")
        self._slip_draws = BlockDraws(slip, "normal")
        self._dirt_sensor_draws = BlockDraws(np.random.default_rng(dirt_sensor_ss), "uniform")
        return dirt

    def _reset_state(self) -> None:
        """This robot at its start, at rest, its counters zero, its first brush disc stamped."""
        cfg = self.config
        self._body, self._ctrl = self.robot.body, self.robot.control
        self._cp_body, self._cp_ctrl = self._body._body, self._ctrl._body  # their chipmunk bodies (pmfast)
        self._target = (0.0, 0.0)
        self._wheel = [0.0, 0.0]  # motor (wheel surface) speeds after slew limiting
        self._enc_l = self._enc_r = 0.0
        self._gain = (1.0, 1.0)  # wheel-speed noise factors, per control period
        self._slip = (1.0, 1.0)  # ground / wheel speed, per control period
        s = self.start
        self._enc_pose = (s.x, s.y, s.theta)  # clean dead reckoning from encoders
        self._odo_base = self._enc_pose  # noisy estimate at the last odometry update
        self._enc_base = self._enc_pose
        self._odo_frame, self._enc_frame = PoseFrame(self._odo_base), PoseFrame(self._enc_base)
        self._stamp_from = (s.x, s.y)
        self.trail: list[tuple[float, float]] = [(s.x, s.y)]
        """True positions at every control tick since reset (the most recent ~1.4 h of them)."""
        self.path_length = 0.0
        self.bump_count = 0
        self.robot_collisions = 0
        """Contact onsets with another robot's body (ground truth)."""
        self.visited_count = self.reach_visited = self.swept_count = 0
        """Floor pixels this robot's brush swept at least once (of them, reachable ones) and in all."""
        self.removed = 0.0
        """Dirt this robot's brush removed (pixel units)."""
        self._bump_latch = [False, False]
        self._true_contact = (False, False)
        self._true_prev_any = False
        self._last_contact_tick = -(10**9)
        self._masked = [False, False]
        self._prev_sides = (False, False)
        self._stamp(s.x, s.y, s.x, s.y, first=True)
        self._enc_dist = (0.0, 0.0)  # cumulative encoder counts, left and right (m)
        self._angle_before = s.theta  # true heading at the start of the last tick
        self._gyro_sum, self._gyro_n = 0.0, 0
        self.integrate_gyro = False
        self._gyro = GyroError(cfg.noise, cfg.dt, self._gyro_ss)
        self._dirt_mark = self.removed
        self._dirt_sensed = 0.0
        self._hooks: list = []
        self._next_hook = _NEVER
        self._moving: list = []

    @property
    def space(self):
        """The room's pymunk space (shared by every robot in it)."""
        return self.shared.space

    @property
    def dirt(self) -> DirtField:
        """The room's dirt field (shared by every robot in it)."""
        return self.shared.dirt

    @property
    def world(self) -> Room:
        """The room as it stands this episode: the map's (``room``) with its displaced furniture moved."""
        return self.shared.world

    @property
    def movers(self) -> MovingObstacles | None:
        """The episode's moving obstacles (shared by every robot in the room), None in a room without."""
        return self.shared.movers

    @property
    def seed_sequence(self) -> np.random.SeedSequence:
        """The SeedSequence the room's episode draws from (its entropy is the seed actually used)."""
        return self.shared.seed_sequence

    @property
    def tick(self) -> int:
        """Ticks since reset (the room's clock)."""
        return self.shared.tick

    @property
    def time(self) -> float:
        """Simulated seconds since reset."""
        return self.shared.tick * self._dt

    @property
    def control_every(self) -> int:
        """Ticks per control period."""
        return self._control_every

    # ------------------------------------------------------------------ commands

    def set_wheel_speeds(self, left: float, right: float) -> None:
        """Wheel speed targets in m/s (clamped to the maximum); the motors slew toward them."""
        vmax = self._vmax
        if not (math.isfinite(left) and math.isfinite(right)):
            raise ValueError(f"wheel speeds must be finite, got {left!r}, {right!r}")
        # min(vmax, max(-vmax, v)) without the calls: once a tick
        left, right = float(left), float(right)
        self._target = (vmax if left > vmax else (-vmax if left < -vmax else left),
                        vmax if right > vmax else (-vmax if right < -vmax else right))

    def step(self, n_ticks: int | None = None, duration: float | None = None) -> None:
        """Advance the room (every robot in it) by ``n_ticks`` ticks, or by ``duration`` seconds rounded to whole
        ticks (default 1 tick)."""
        if duration is None and type(n_ticks) is int:
            self.shared._run(n_ticks)  # what SharedRoom.step does with a whole number of ticks
        else:
            self.shared.step(n_ticks, duration)

    def _drive(self) -> None:
        """Before the tick's physics: slew the motors, hand the control body the wheels' velocity."""
        dv = self._dv
        wheel = self._wheel
        wl, wr = wheel
        tl, tr = self._target
        # Motors cannot jump to a new speed: slew within the acceleration limit.
        d = tl - wl
        wl += dv if d > dv else (-dv if d < -dv else d)
        d = tr - wr
        wr += dv if d > dv else (-dv if d < -dv else d)
        wheel[0], wheel[1] = wl, wr
        gain, slip, k = self._gain, self._slip, self._wheel_k
        al, ar = wl * gain[0], wr * gain[1]  # wheel speeds the encoders count
        self._enc_l, self._enc_r = al, ar
        gl, gr = al * k[0] * slip[0], ar * k[1] * slip[1]  # ground speeds under the wheels
        v = 0.5 * (gl + gr)
        # Straight to chipmunk (robotsim.pmfast): what body.angle, ctrl.position = body.position,
        # ctrl.velocity = ... and ctrl.angular_velocity = ... call, without pymunk's Python layer.
        body, ctrl = self._cp_body, self._cp_ctrl
        th = body_get_angle(body)
        self._angle_before = th
        body_set_position(ctrl, body_get_position(body))  # keep the pivot anchors together (no lever arm)
        body_set_velocity(ctrl, (v * math.cos(th), v * math.sin(th)))
        if self._drift == 0.0:
            body_set_angular_velocity(ctrl, (gr - gl) * self._inv_b_true)
        else:
            body_set_angular_velocity(ctrl, (gr - gl) * self._inv_b_true + self._drift * abs(v))
        robot = self.robot
        robot.contact_left = robot.contact_right = False

    def _sense(self, tick: int) -> None:
        """After the tick's physics: encoders, gyro, bumpers; odometry and the brush at their rates."""
        # Encoders count wheel rotation, so slip (wheels turning, robot not moving) goes
        # unseen: that is what makes odometry drift.
        dt = self._dt
        dl, dr = self._enc_l * dt, self._enc_r * dt
        cl, cr = self._enc_dist
        self._enc_dist = (cl + dl, cr + dr)
        ds = 0.5 * (dl + dr)
        dth = (dr - dl) * self._inv_b
        ex, ey, eth = self._enc_pose
        mid = eth + 0.5 * dth
        self._enc_pose = (ex + ds * math.cos(mid), ey + ds * math.sin(mid), eth + dth)
        if self.integrate_gyro:
            # The same reading yaw_rate() gives for this tick, summed for a driver's mean rate.
            gyro = self._gyro
            rate = (body_get_angle(self._cp_body) - self._angle_before) / dt
            self._gyro_sum += rate + gyro.error(tick) if gyro.on else rate
            self._gyro_n += 1
        robot = self.robot
        left, right = robot.contact_left, robot.contact_right
        if left or right:
            self._sense_bumpers(left, right)
        else:  # no contact: what _sense_bumpers does then
            self._true_prev_any = False
            self._true_contact = self._prev_sides = _NO_CONTACT
            masked = self._masked
            masked[0] = masked[1] = False
        if self._alpha_on and tick % self._odom_every == 0:
            self._odometry_update()
        if tick % self._control_every == 0:
            self._control_boundary()

    def add_moving_geometry(self, provider) -> None:
        """Register ``provider() -> (segments (n, 4), discs (m, 3))``: geometry that moves (other robots,
        people, pets), as it stands now; the range sensors see it beside the room's. Lasts until :meth:`reset`."""
        self._moving.append(provider)

    def moving_geometry(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Every registered provider's geometry now, stacked; None when nothing moves."""
        if not self._moving:
            return None
        parts = [provider() for provider in self._moving]
        segs = [np.asarray(s, dtype=np.float64).reshape(-1, 4) for s, _ in parts]
        discs = [np.asarray(d, dtype=np.float64).reshape(-1, 3) for _, d in parts]
        return np.vstack(segs), np.vstack(discs)

    def add_tick_hook(self, hook) -> None:
        """Call ``hook.fire(self)`` at tick ``hook.next_tick`` (now, if due), then at the tick it returns.

        For sensors that sample the state at their own rate (a scan takes its
        pose at its tick, whatever the caller's step size). Hooks last until
        :meth:`reset`.
        """
        self._hooks.append(hook)
        self._fire_hooks()

    def _fire_hooks(self) -> None:
        nxt = _NEVER
        for h in self._hooks:
            if h.next_tick <= self.tick:
                h.next_tick = h.fire(self)
            nxt = min(nxt, h.next_tick)
        self._next_hook = nxt

    def _sense_bumpers(self, left: bool, right: bool) -> None:
        any_now = left or right
        if any_now:
            # Contacts that flicker while the robot slides along a wall are one
            # bump: a new one counts only after 0.1 s without contact.
            if not self._true_prev_any and self.tick - self._last_contact_tick > self._debounce:
                self.bump_count += 1
            self._last_contact_tick = self.tick
        self._true_prev_any = any_now
        self._true_contact = (left, right)
        p = self.config.noise.bump_miss
        prev = self._prev_sides
        for i, c in enumerate((left, right)):
            if not c:
                self._masked[i] = False
            elif p > 0 and not prev[i] and self._rng_bump.random() < p:
                # A missed bump stays missed while that contact lasts, as a stuck switch would.
                self._masked[i] = True
            if c and not self._masked[i]:
                self._bump_latch[i] = True
        self._prev_sides = (left, right)

    def _sense_dirt(self) -> None:
        # Per control period: what the brush removed, through the sensor's misses and false alarms.
        removed = self.removed - self._dirt_mark
        self._dirt_mark = self.removed
        n = self.config.noise
        if n.dirt_miss > 0 or n.dirt_false_alarm > 0:
            u = self._dirt_sensor_draws.take(3)
            if removed > 0.0:
                if u[0] < n.dirt_miss:
                    removed = 0.0
            elif u[1] < n.dirt_false_alarm:
                removed = u[2]  # up to one pixel of dirt
        self._dirt_sensed += removed * self.dirt.pixel_area

    def take_dirt_sensed(self) -> float:
        """Dirt (m^2 of fully dirty floor) the dirt sensor reported since the previous call.

        Counted per control period, up to the last brush stamp, with the
        sensor's misses and false alarms (``NoiseConfig.dirt_miss``,
        ``dirt_false_alarm``) applied.
        """
        out, self._dirt_sensed = self._dirt_sensed, 0.0
        return out

    def yaw_rate(self) -> float:
        """The gyro: true yaw rate over the last tick plus its noise and drifting bias (rad/s)."""
        if self.tick == 0:
            true = 0.0
        else:
            true = (self.robot.body.angle - self._angle_before) / self.config.dt
        return true + self._gyro.error(self.tick) if self._gyro.on else true

    def take_gyro_mean(self) -> float:
        """The gyro's mean reading since the previous call (the last tick's when none has passed).

        Summed tick by tick only while ``integrate_gyro`` is set (a driver sets it)."""
        if self._gyro_n == 0:
            return self.yaw_rate()
        rate = self._gyro_sum / self._gyro_n
        self._gyro_sum, self._gyro_n = 0.0, 0
        return rate

    def gyro_bias(self) -> float:
        """The gyro's bias during the last tick (rad/s): simulator truth, for tests and scoring."""
        return self._gyro.bias(self.tick)

    def encoder_counts(self) -> tuple[float, float]:
        """Cumulative distance the left and right encoders have counted since reset (m, signed)."""
        return (float(self._enc_dist[0]), float(self._enc_dist[1]))

    def take_bumpers(self) -> tuple[bool, bool]:
        """(left, right) pressed at any time since the previous call (as reported); clears the latch."""
        latch = self._bump_latch
        out = (latch[0], latch[1])
        latch[0] = latch[1] = False
        return out

    @property
    def ray_caster(self):
        """The numba :class:`robotsim.raycast.RayCaster` of this room's static geometry (built on first use)."""
        return self.shared.ray_caster

    def _odometry_update(self) -> None:
        if not self._alpha_on:
            return
        inc = odometry_increment(self._enc_base, self._enc_pose)
        self._odo_base = sample_odometry(self._odo_base, inc, self.config.noise.odom_alpha, self._rng_odom)
        self._enc_base = self._enc_pose
        self._odo_frame, self._enc_frame = PoseFrame(self._odo_base), PoseFrame(self._enc_base)

    def _control_boundary(self) -> None:
        p = body_get_position(self._cp_body)
        x, y = p.x, p.y
        x0, y0 = self._stamp_from
        seg = math.hypot(x - x0, y - y0)
        self.path_length += seg
        self._stamp(x0, y0, x, y)
        self._stamp_from = (x, y)
        self._sense_dirt()
        self.trail.append((x, y))
        if len(self.trail) > 200_000:
            # Long episodes: keep the recent path only (the renderer draws a minute of it).
            del self.trail[:100_000]
        n = self.config.noise
        if n.wheel_speed_sigma > 0:
            # Python floats: a numpy scalar here would make every tick's arithmetic numpy-scalar slow.
            g0, g1 = self._wheel_draws.take(2)
            sigma = n.wheel_speed_sigma
            self._gain = (1.0 + g0 * sigma, 1.0 + g1 * sigma)
        if n.slip_sigma > 0:
            s0, s1 = self._slip_draws.take(2)
            sigma = n.slip_sigma
            self._slip = (max(0.0, 1.0 - abs(s0) * sigma), max(0.0, 1.0 - abs(s1) * sigma))

    def _stamp(self, x0: float, y0: float, x1: float, y1: float, first: bool = False) -> None:
        st = self.shared.dirt.stamp(x0, y0, x1, y1, self.config.robot.brush_radius, first, self.index)
        self.visited_count += st.own_new
        self.reach_visited += st.own_new_reach
        self.swept_count += st.swept
        self.removed += st.removed

    # ------------------------------------------------------------------ readings

    def pose(self) -> Pose:
        """Ground-truth pose (metres, radians, theta not wrapped)."""
        b = self._cp_body  # robot.body's position and angle, through robotsim.pmfast
        p = body_get_position(b)
        return Pose(p.x, p.y, body_get_angle(b))

    def velocity(self) -> tuple[float, float, float]:
        """Ground-truth (vx, vy, omega) in the room frame."""
        b = self.robot.body
        v = b.velocity
        return (v.x, v.y, b.angular_velocity)

    def odometry(self) -> Pose:
        """Dead-reckoned pose estimate from the wheel encoders, through the alpha model when it is on."""
        if not self._alpha_on:
            return Pose(*self._enc_pose)
        return Pose(*self._odo_frame.compose(*self._enc_frame.relative(*self._enc_pose)))

    def wheel_speeds(self) -> tuple[float, float]:
        """Encoder wheel speeds (m/s) during the last tick."""
        return (self._enc_l, self._enc_r)

    def bumpers(self) -> tuple[bool, bool]:
        """(left, right) bumper switches during the last tick, as reported (missed bumps applied)."""
        left, right = self._true_contact
        return (left and not self._masked[0], right and not self._masked[1])

    def true_bumpers(self) -> tuple[bool, bool]:
        """(left, right) bumper contact during the last tick, before any missed-bump noise."""
        return self._true_contact

    def observe(self) -> Observation:
        """An observation for a controller; bumpers are latched since the previous observe()."""
        return Observation(self, self.take_bumpers())

    def cast(self, angle: float, max_range: float) -> float:
        """Noiseless distance from the robot's centre to the first obstacle (or other robot) along a world angle."""
        return self.cast_rays((angle,), max_range)[0]

    def cast_rays(self, angles, max_range: float) -> list[float]:
        """Noiseless distances from the robot's centre to the first obstacle along each world angle of ``angles``,
        through the room's one ray caster (:attr:`ray_caster`), as every range sensor; geometry that moves (other
        robots: ``add_moving_geometry``) is hit too."""
        p = self.robot.body.position
        return self.ray_caster.cast(p.x, p.y, 0.0, np.asarray(angles, dtype=np.float64), max_range,
                                    self.moving_geometry()).tolist()

    def ranges(self) -> Ranges:
        """Range readings now: four world directions (N, E, S, W) and the forward fan, noise applied."""
        return Ranges(self.world_ranges(), self.fan_ranges())

    def world_ranges(self) -> tuple[float, float, float, float]:
        """Ranges along world N, E, S, W (up to ``range_max``), noise applied."""
        rm = self.range_max
        world = self.cast_rays([d.heading for d in DIRECTIONS], rm)
        n = self.config.noise
        if n.range_sigma > 0 or n.range_dropout > 0:
            world = self._noisy(world, rm)
        return tuple(world)

    def fan_ranges(self) -> tuple[float, ...]:
        """Ranges along the forward fan (``RobotConfig.fan_angles_deg``), noise applied."""
        th = self.robot.body.angle
        fm = self.config.robot.fan_range_max
        fan = self.cast_rays([th + a for a in self._fan], fm)
        n = self.config.noise
        if n.range_sigma > 0 or n.range_dropout > 0:
            fan = self._noisy(fan, fm)
        return tuple(fan)

    def _noisy(self, values: list[float], max_range: float) -> list[float]:
        n = self.config.noise
        rng = self._rng_range
        k = len(values)
        e = rng.standard_normal(k) * n.range_sigma
        drop = rng.random(k) < n.range_dropout
        return [max_range if drop[i] else min(max_range, max(0.0, values[i] + e[i])) for i in range(k)]

    def cell_dirt(self) -> np.ndarray:
        """(10, 10) fraction of each cell's floor still dirty, row 0 north (0 for cells with no floor)."""
        self.shared.flush()
        return self.dirt.cell_dirt()

    def cell_states(self, obstructed_below: float = 0.5) -> np.ndarray:
        """(10, 10) ternary ground-truth cell codes (``basekit.cells``), row 0 north.

        A cell is obstructed when less than ``obstructed_below`` of it is floor, and
        dirty when more than ``basekit.cells.DIRTY_THRESHOLD`` of its floor is dirty.
        """
        self.shared.flush()
        return self.dirt.cell_states(obstructed_below)

    def coverage(self) -> float:
        """Fraction of the reachable floor this robot's brush has passed over (``SharedRoom.coverage``: any robot's)."""
        self._flush_stamp()
        return self.reach_visited / self.n_reachable

    def _flush_stamp(self) -> None:
        # Between control ticks the brush has moved but not been stamped yet.
        p = body_get_position(self._cp_body)
        x0, y0 = self._stamp_from
        if (p.x, p.y) != (x0, y0):
            self.path_length += math.hypot(p.x - x0, p.y - y0)
            self._stamp(x0, y0, p.x, p.y)
            self._stamp_from = (p.x, p.y)

    def carry_to(self, x: float, y: float, theta: float) -> None:
        """Lift the robot and set it down at (x, y, theta), at rest (a kidnapping: the encoders see nothing).

        The brush is off the floor on the way, so nothing between the two poses is cleaned.
        """
        rc = self.config.robot
        if not all(math.isfinite(v) for v in (x, y, theta)):
            raise ValueError("the pose must be finite")
        if not self.world.point_clear(x, y, rc.radius):
            raise ValueError(f"({x:g}, {y:g}) puts the {rc.radius:g} m robot inside a wall or obstacle")
        for other in self.shared.robots:
            q = other.robot.body.position
            if other is not self and math.hypot(x - q.x, y - q.y) < 2 * rc.radius:
                raise ValueError(f"({x:g}, {y:g}) puts the robot on top of robot {other.index}")
        self._flush_stamp()
        body, ctrl = self.robot.body, self.robot.control
        for b in (body, ctrl):
            b.position = (x, y)
            b.angle = theta
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(body)
        self._wheel[0] = self._wheel[1] = 0.0
        self._target = (0.0, 0.0)
        self._stamp_from = (x, y)
        self.trail.append((x, y))

    def penetration(self) -> float:
        """How deep (m) the robot's body currently overlaps the nearest wall, obstacle or other robot (0 if none)."""
        p = body_get_position(self._cp_body)
        r = self.config.robot.radius
        distance = nearest_distance(self.space, p.x, p.y, r, OBSTACLE_FILTER)  # space.point_query_nearest's
        deepest = 0.0 if distance is None else max(0.0, r - distance)
        for other in self.shared.robots:
            if other is not self:
                q = other.robot.body.position
                deepest = max(deepest, 2 * r - math.hypot(p.x - q.x, p.y - q.y))
        return deepest


class SharedRoom:
    """One room that 1 to ``MAX_ROBOTS`` robots share: the pymunk space, the dirt field and the clock.

    :meth:`step` steps the space once per tick with every robot in it; each
    robot is a :class:`Simulation` in :attr:`robots`, driven and read as a lone
    one is. Robots are dynamic bodies that collide with each other; a bumper
    fires on another robot as on a wall, and each robot's contacts are
    reported to it only. Every robot's range readings see the others, as
    discs, through ``Simulation.add_moving_geometry``.

    ``starts``: one pose per robot; ``None`` places one by the rule of
    :func:`robotsim.starts.fleet_starts` (robot 0: the map's start).
    Seeds: robot 0 draws exactly the streams a lone Simulation draws from
    ``seed``, so a room of one is that simulation bit for bit; robot i > 0
    draws the same layout from child i - 1 of a further spawn.
    """

    def __init__(self, room: Room, config: SimConfig | None = None, starts=(None,), seed=None, _robots=None):
        from robotsim.starts import check_robot_count, check_starts, fleet_starts

        self.room = room
        self.config = config = config if config is not None else SimConfig()
        config.validate()
        config.check_movers(room)
        rc = config.robot
        n = check_robot_count(len(starts), room.source)
        starts = list(starts)
        if any(s is None for s in starts):
            rule = fleet_starts(room, rc.radius, n, starts[0])
            starts = [rule[i] if s is None else s for i, s in enumerate(starts)]
        self.starts = starts
        check_starts(room, rc.radius, self.starts)
        res = room.cell_size / config.dirt.pixels_per_cell
        free = ~room.occupancy(res)
        reach = reachable_floor(free, res, self.starts[0], rc.radius, rc.brush_radius)
        for s in self.starts[1:]:
            reach |= reachable_floor(free, res, s, rc.radius, rc.brush_radius)
        self.reachable = reach
        """Boolean raster of the floor a brush can reach from the starts (the coverage denominator)."""
        self.n_reachable = max(1, int(reach.sum()))
        self.dirt = DirtField(free, res, room.n_cells, config.dirt)
        self.dirt.reach = np.ascontiguousarray(reach)
        self.range_max = rc.range_max if rc.range_max is not None else 2 * room.cell_size
        self.fan_angles = [math.radians(a) for a in rc.fan_angles_deg]
        self._caster = None
        self.robots: list[Simulation] = _robots if _robots is not None else [object.__new__(Simulation)
                                                                              for _ in range(n)]
        """The robots, in order; robot i's streams and colour follow its place."""
        for i, robot in enumerate(self.robots):
            robot._join(self, i)
        self.reset(seed)

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    @property
    def time(self) -> float:
        """Simulated seconds since reset."""
        return self.tick * self.config.dt

    @property
    def ray_caster(self):
        """The numba :class:`robotsim.raycast.RayCaster` of the room's static geometry as it stands (built on first
        use per episode arrangement)."""
        if self._caster is None:
            from robotsim.raycast import RayCaster

            self._caster = RayCaster(self.world)
        return self._caster

    def reset(self, seed=None) -> None:
        """Start a new episode: fresh space, every robot at its start, dirt repopulated."""
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self._runner = None  # the tick loop is made for this episode's space on the first step
        self.seed_sequence = ss
        """The SeedSequence this episode draws from (its entropy is the seed actually used)."""
        robots = self.robots
        self._rng_dirt = robots[0]._reset_streams(ss)
        for robot, child in zip(robots[1:], ss.spawn(len(robots) - 1) if len(robots) > 1 else ()):
            robot._reset_streams(child)
        displace_ss, movers_ss = ss.spawn(1)[0].spawn(2)  # the living room's (robotsim.movers) own stream
        cfg = self.config
        world = self._arrange(displace_ss)
        if world is not getattr(self, "world", None):
            self._caster = None
        self.world = world
        """The room as it stands this episode: the map's (``room``) with its displaced furniture moved."""
        self.space = space = world.build_space()
        for robot in robots:
            robot.robot = RobotBody(space, cfg.robot, robot.start, robot.index)
        self.dirt.reset(self._rng_dirt)
        self.tick = 0
        self.collisions = 0
        """Contact onsets between two robots' bodies (ground truth)."""
        for robot in robots:
            body = robot.robot
            space.on_collision(body.bumper.collision_type, COLLISION_OBSTACLE, pre_solve=body.on_bumper)
            if len(robots) > 1:
                space.on_collision(body.bumper.collision_type, COLLISION_ROBOT, pre_solve=body.on_bumper)
        if len(robots) > 1:
            index = {robot.robot.body: robot.index for robot in robots}
            touching = self._touching = set()

            def robots_touch(arbiter, space_, data):
                a, b = (index[s.body] for s in arbiter.shapes)
                touching.add((min(a, b), max(a, b)))

            space.on_collision(COLLISION_ROBOT, COLLISION_ROBOT, pre_solve=robots_touch)
            self._touched: set = set()
            self._last_touch: dict = {}
        for robot in robots:
            robot._reset_state()
        for robot in robots:
            if len(robots) > 1:
                robot.add_moving_geometry(self._others_of(robot.index))
        self.movers = None
        """The episode's moving obstacles (``robotsim.living.MovingObstacles``), None in a room without."""
        if self.room.movers:
            self.movers = MovingObstacles(space, self.room.movers, movers_ss, [(s.x, s.y) for s in self.starts],
                                          cfg.robot.radius, self.room.source)
            for robot in robots:
                robot.add_moving_geometry(self.movers.geometry)

    def _arrange(self, seed: np.random.SeedSequence) -> Room:
        """The map's room with its displaced furniture moved by a draw from ``seed`` (the room itself if none)."""
        if not self.room.displaced:
            return self.room
        clear = [(s.x, s.y, self.config.robot.radius + 0.01) for s in self.starts]
        return replace(self.room, shapes=displace(self.room, np.random.default_rng(seed), clear))

    def _others_of(self, index: int):
        """A moving-geometry provider: every robot's body but robot ``index``'s, as discs (x, y, r)."""
        r = self.config.robot.radius
        others = [robot.robot.body for robot in self.robots if robot.index != index]

        def geometry():
            return _NO_SEGMENTS, np.array([(b.position.x, b.position.y, r) for b in others])

        return geometry

    def step(self, n_ticks: int | None = None, duration: float | None = None) -> None:
        """Advance by ``n_ticks`` ticks, or by ``duration`` seconds rounded to whole ticks (default 1 tick)."""
        if duration is not None:
            n_ticks = int(round(duration / self.config.dt))
        elif n_ticks is None:
            n_ticks = 1
        self._run(int(n_ticks))

    def _run(self, n: int) -> None:
        run = self._runner
        if run is None:
            run = self._runner = self._make_runner()
        run(n)

    def _make_runner(self):
        """The tick loop of this episode's space and robots (made once per reset, not per step)."""
        cfg = self.config
        substeps = cfg.substeps
        space_step = space_stepper(self.space, cfg.dt / substeps, substeps)
        robots = self.robots
        several = len(robots) > 1
        ce = cfg.control_every
        accumulate = cfg.dirt.accumulate_per_s > 0
        drives = [robot._drive for robot in robots]
        senses = [robot._sense for robot in robots]
        movers, bodies, dt = self.movers, [robot._cp_body for robot in robots], cfg.dt
        if not several and movers is None and not accumulate:
            # One robot in a still room (the common case): the same steps as below, fewer tests.
            robot = robots[0]
            drive, sense = drives[0], senses[0]

            def run_one(n: int) -> None:
                for _ in range(n):
                    drive()
                    space_step()
                    tick = self.tick = self.tick + 1
                    sense(tick)
                    if tick >= robot._next_hook:
                        robot._fire_hooks()

            return run_one

        def run(n: int) -> None:
            for _ in range(n):
                for drive in drives:
                    drive()
                if movers is not None:
                    movers.advance(dt, [(p.x, p.y) for p in map(body_get_position, bodies)])
                if several:
                    self._touching.clear()
                space_step()
                self.tick += 1
                tick = self.tick
                for sense in senses:
                    sense(tick)
                if several:
                    self._count_collisions(tick)
                if accumulate and tick % ce == 0:
                    self.dirt.accumulate(ce * cfg.dt, self._rng_dirt)
                for robot in robots:
                    if tick >= robot._next_hook:
                        robot._fire_hooks()

        return run

    def _count_collisions(self, tick: int) -> None:
        # As with bumps: contacts that flicker while two robots slide past each other are one
        # collision; a new one counts only after 0.1 s without contact.
        now, last = self._touching, self._last_touch
        debounce = self.robots[0]._debounce
        for pair in now:
            if pair not in self._touched and tick - last.get(pair, -(10**9)) > debounce:
                self.collisions += 1
                for i in pair:
                    self.robots[i].robot_collisions += 1
            last[pair] = tick
        self._touched = set(now)

    def flush(self) -> None:
        """Stamp every robot's brush up to the present (reading the dirt does this first)."""
        for robot in self.robots:
            robot._flush_stamp()

    def coverage(self) -> float:
        """Fraction of the reachable floor any robot's brush has passed over."""
        self.flush()
        return self.dirt.reach_visited / self.n_reachable

    def robot_overlap(self) -> float:
        """How deep (m) the two most overlapping robot bodies overlap now (0 if none touch)."""
        r = self.config.robot.radius
        ps = [robot.robot.body.position for robot in self.robots]
        return max([0.0] + [2 * r - math.hypot(a.x - b.x, a.y - b.y)
                            for i, a in enumerate(ps) for b in ps[i + 1:]])
