"""One simulated robot in a world: :class:`Robot` (drive, encoders, gyro, odometry, bumpers, range rays,
dirt sensor, brush) and its range readings (:class:`Ranges`); a controller reads it through
:meth:`Robot.observe` (a :class:`robotsim.loop.Observation`).

Timing: the world calls :meth:`Robot.drive` before each tick's physics (the motors slew toward the
commanded speeds and hand the control body the wheels' velocity) and :meth:`Robot.sense` after it
(encoders, gyro, bumpers every tick; odometry noise at its period; the brush, the dirt sensor and the
wheel noise at the control rate). See docs/ROBOTSIM.md for why these rates.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from basekit.cells import DIRECTIONS, ternary_cells
from robotsim.dirt import DirtField
from robotsim.living import MovingObstacles
from robotsim.loop import Observation
from robotsim.noise import BlockDraws, PoseFrame, odometry_increment, sample_odometry
from robotsim.pmfast import (body_get_angle, body_get_position, body_set_angular_velocity, body_set_position,
                             body_set_velocity, nearest_distance)
from robotsim.robot import RobotBody
from robotsim.room import OBSTACLE_FILTER, Pose
from robotsim.sensors import GyroError

_NEVER = 1 << 62
_NO_CONTACT = (False, False)

DEBOUNCE_S = 0.1
"""Contacts that flicker (a bumper sliding along a wall, two robots rubbing) are one event: a new one counts
only after this long without contact."""


def debounce_ticks(dt: float) -> int:
    """:data:`DEBOUNCE_S` in whole ticks of ``dt`` (at least one)."""
    return max(1, int(round(DEBOUNCE_S / dt)))


class Ranges(NamedTuple):
    """Range readings in metres from the robot's centre; a ray that hits nothing reads its maximum."""

    world: tuple[float, float, float, float]
    """Along world north, east, south, west (up to ``range_max``, 2 cells by default)."""
    fan: tuple[float, ...]
    """Along the forward fan (``RobotConfig.fan_angles_deg``, relative to the heading)."""


class Robot:
    """One simulated robot vacuum in a :class:`robotsim.world.World`: its drive, sensors and brush.

    Its own: the pymunk chassis (:attr:`chassis`, a :class:`robotsim.robot.RobotBody`), the motors' slew and
    the wheel-speed and slip noise, the encoders and odometry (the alpha model), the gyro, the bumper latch
    with its debounce and missed bumps, the range rays of its fan and of the world axes, the dirt sensor, the
    brush's stamps and counters, its trail, its tick hooks (a driver's range sensors) and the seed streams all
    of these draw from. The room, its space, dirt field, movers, ray caster and clock are the :attr:`world`'s:
    :meth:`step` and :meth:`reset` act on the whole world. A :class:`robotsim.sim.Simulation` is a Robot with
    a world of its own.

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
        self.config = world.config
        self.start = world.starts[index]
        self.reachable = world.reachable
        """Boolean raster of the floor the brush can reach from the starts (the coverage denominator)."""
        self.n_reachable = world.n_reachable
        self.range_max = world.range_max
        self._fan = world.fan_angles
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
        self._debounce = debounce_ticks(cfg.dt)
        self._alpha_on = any(a > 0 for a in nz.odom_alpha)
        self._wheel_k = (1.0 + nz.wheel_scale_left, 1.0 + nz.wheel_scale_right)  # true / nominal wheel radius

    # ------------------------------------------------------------------ lifecycle

    def reset(self, seed=None) -> None:
        """Start a new episode for the whole room: fresh space, robots at their starts, dirt repopulated."""
        self.world.reset(seed)

    def reset_streams(self, ss: np.random.SeedSequence) -> np.random.Generator:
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

    def place(self, space) -> None:
        """Put this robot's chassis into ``space`` at its start (the world adds robots in their order)."""
        self.chassis = RobotBody(space, self.config.robot, self.start, self.index)
        """The pymunk body, shapes, drive joints and bumper contact state (:class:`robotsim.robot.RobotBody`)."""

    def reset_state(self) -> None:
        """This robot at its start, at rest, its counters zero, its first brush disc stamped."""
        cfg = self.config
        self._body, self._ctrl = self.chassis.body, self.chassis.control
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
        self._observed = (0.0, 0.0, 0)  # encoder counts and tick at the last observe()
        self._angle_before = s.theta  # true heading at the start of the last tick
        self._gyro_sum, self._gyro_n = 0.0, 0
        self.integrate_gyro = False
        self._gyro = GyroError(cfg.noise, cfg.dt, self._gyro_ss)
        self._dirt_mark = self.removed
        self._dirt_sensed = 0.0
        self._hooks: list = []
        self.next_hook_tick = _NEVER
        """The tick at which a tick hook is next due (the world calls :meth:`fire_hooks` then)."""
        self._moving: list = []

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
        self.world.step(n_ticks, duration)

    def drive(self) -> None:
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
        chassis = self.chassis
        chassis.contact_left = chassis.contact_right = False

    def sense(self, tick: int) -> None:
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
        chassis = self.chassis
        left, right = chassis.contact_left, chassis.contact_right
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
        self.fire_hooks()

    def fire_hooks(self) -> None:
        """Fire the hooks due at this tick; :attr:`next_hook_tick` becomes the next one's tick."""
        nxt = _NEVER
        for h in self._hooks:
            if h.next_tick <= self.tick:
                h.next_tick = h.fire(self)
            nxt = min(nxt, h.next_tick)
        self.next_hook_tick = nxt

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
            true = (self.chassis.body.angle - self._angle_before) / self.config.dt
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
        return self.world.ray_caster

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
        st = self.world.dirt.stamp(x0, y0, x1, y1, self.config.robot.brush_radius, first, self.index)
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
        """An observation for a controller: bumpers latched and wheel speeds averaged since the previous
        observe(), odometry in the room frame, the fan cast when first read (before the next step)."""
        tick = self.tick

        def fan() -> tuple[float, ...]:
            # Lazy rays cast later would describe a different moment.
            if self.tick != tick:
                raise RuntimeError("observation is stale: read its fan before stepping the simulation")
            return self.fan_ranges()

        cl, cr = self._enc_dist
        l0, r0, t0 = self._observed
        self._observed = (cl, cr, tick)
        span = (tick - t0) * self._dt
        speeds = ((cl - l0) / span, (cr - r0) / span) if span > 0 else (0.0, 0.0)
        return Observation(tick * self._dt, self.take_bumpers(), self.odometry(), speeds, fan)

    def cast(self, angle: float, max_range: float) -> float:
        """Noiseless distance from the robot's centre to the first obstacle (or other robot) along a world angle."""
        return self.cast_rays((angle,), max_range)[0]

    def cast_rays(self, angles, max_range: float) -> list[float]:
        """Noiseless distances from the robot's centre to the first obstacle along each world angle of ``angles``,
        through the room's one ray caster (:attr:`ray_caster`), as every range sensor; geometry that moves (other
        robots: ``add_moving_geometry``) is hit too."""
        p = self.chassis.body.position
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
        th = self.chassis.body.angle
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
        return self.reach_visited / self.n_reachable

    def flush_stamp(self) -> None:
        """Stamp the brush up to the present (between control ticks it has moved but not been stamped yet)."""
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
        for other in self.world.robots:
            if other is not self:
                q = other.chassis.body.position
                deepest = max(deepest, 2 * r - math.hypot(p.x - q.x, p.y - q.y))
        return deepest
