"""Classic coverage controllers: random bounce, spiral then bounce, wall following, boustrophedon.

A controller is any object with ``reset(rng)`` and ``act(obs) -> (vl, vr)``
(wheel speed targets in m/s), called at the control rate with a
:class:`robotsim.loop.Observation` by :class:`robotsim.loop.ControlLoop`, on a
robot driver or a simulation. These use only what a real robot has:
bumpers, range rays and the odometry estimate, never the true pose, so they
degrade under noise the way real ones do. None needs to know the room.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from basekit.errors import InputError
from robotsim.noise import wrap_angle
from robotsim.robot import RobotConfig
from robotsim.loop import Observation


CORNER_MARGIN_M = 0.08  # a wall within the follower's distance and this much, ahead and on the right: a corner


class Controller(Protocol):
    def reset(self, rng: np.random.Generator) -> None: ...

    def act(self, obs: Observation) -> tuple[float, float]: ...


class _Driver:
    """Shared helpers: unicycle commands, heading hold, back-up-and-turn manoeuvres."""

    name = "base"

    def __init__(self, robot: RobotConfig, speed: float = 0.3):
        self.robot = robot
        self.speed = min(speed, robot.max_wheel_speed)
        self.turn_rate = 2.0  # rad/s; well inside the 3 rad/s the wheels allow
        self.rng = np.random.default_rng(0)
        self._plan: list = []  # queued manoeuvres: ("back", until_t) / ("turn", heading, until_t)
        self._seen: set[tuple[int, int]] = set()
        self._last_new = 0.0

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self._plan = []
        self._seen: set[tuple[int, int]] = set()
        self._last_new = 0.0

    def no_news(self, obs: Observation, window: float = 45.0, cell: float = 0.3) -> bool:
        """True when the odometry has entered no new ``cell``-sized square for ``window`` seconds.

        A map-less robot can still notice that it is going round in circles;
        this is how the systematic controllers break out of limit cycles.
        """
        o = obs.odometry
        key = (int(o.x // cell), int(o.y // cell))
        if key not in self._seen:
            self._seen.add(key)
            self._last_new = obs.time
        if obs.time - self._last_new > window:
            self._last_new = obs.time
            return True
        return False

    def wheels(self, v: float, w: float) -> tuple[float, float]:
        half = self.robot.wheel_base / 2
        vl, vr = v - w * half, v + w * half
        m = max(abs(vl), abs(vr))
        vmax = self.robot.max_wheel_speed
        if m > vmax:
            # Keep the curvature, lose speed: the path matters more than the pace.
            vl, vr = vl * vmax / m, vr * vmax / m
        return vl, vr

    def steer(self, obs: Observation, heading: float, v: float | None = None) -> tuple[float, float]:
        """Drive along ``heading`` (odometry frame), turning on the spot first if far off."""
        err = wrap_angle(heading - obs.odometry.theta)
        w = max(-self.turn_rate, min(self.turn_rate, 4.0 * err))
        v = self.speed if v is None else v
        if abs(err) > 0.4:
            v = 0.0
        return self.wheels(v, w)

    def queue_escape(self, obs: Observation, turn: float, back_s: float = 0.3) -> None:
        """Back off briefly, then turn by ``turn`` radians."""
        t = obs.time
        self._plan = [("back", t + back_s), ("turn", obs.odometry.theta + turn, t + back_s + 4.0)]

    def run_plan(self, obs: Observation) -> tuple[float, float] | None:
        """The wheel command of the current manoeuvre, or None when the plan is done."""
        while self._plan:
            step = self._plan[0]
            if step[0] == "back":
                if obs.time < step[1]:
                    return self.wheels(-0.15, 0.0)
            elif step[0] == "turn":
                err = wrap_angle(step[1] - obs.odometry.theta)
                if abs(err) > math.radians(3) and obs.time < step[2]:
                    w = max(-self.turn_rate, min(self.turn_rate, 4.0 * err))
                    return self.wheels(0.0, w)
            self._plan.pop(0)
        return None

    def bounce_turn(self, obs: Observation) -> float:
        """A random turn away from the pressed side: 45..180 degrees."""
        left, right = obs.bumpers
        angle = self.rng.uniform(math.pi / 4, math.pi)
        if left and not right:
            return -angle
        if right and not left:
            return angle
        return angle if self.rng.random() < 0.5 else -angle


class RandomBounce(_Driver):
    """Drive straight; after a bump, back off and turn a random angle away from it."""

    name = "bounce"

    def reset(self, rng):
        super().reset(rng)
        self.heading: float | None = None

    def act(self, obs):
        cmd = self.run_plan(obs)
        if cmd is not None:
            return cmd
        if obs.bumped:
            self.queue_escape(obs, self.bounce_turn(obs))
            self.heading = None
            return self.run_plan(obs) or self.wheels(0.0, 0.0)
        if self.heading is None:
            self.heading = obs.odometry.theta
        return self.steer(obs, self.heading)


class SpiralBounce(RandomBounce):
    """An outward Archimedean spiral until the first bump, then random bounce for a while, repeat.

    The spiral's pitch is 90% of the brush width, so its turns just overlap.
    """

    name = "spiral"

    def __init__(self, robot: RobotConfig, speed: float = 0.25, bounce_s: float = 45.0, max_radius: float = 1.6):
        super().__init__(robot, speed)
        self.pitch = 1.8 * robot.brush_radius
        self.bounce_s = bounce_s
        self.max_radius = max_radius

    def reset(self, rng):
        super().reset(rng)
        self.mode = "spiral"
        self.phase = 0.0
        self.mode_until = 0.0
        self._last_t = 0.0

    def act(self, obs):
        if self.mode == "spiral":
            if obs.bumped:
                self.mode, self.mode_until = "bounce", obs.time + self.bounce_s
                return super().act(obs)
            r = max(0.12, self.pitch * self.phase / (2 * math.pi))
            dt = obs.time - self._last_t
            self._last_t = obs.time
            w = self.speed / max(r, 0.15)
            self.phase += w * dt
            if r > self.max_radius:
                self.mode, self.mode_until = "bounce", obs.time + self.bounce_s
            return self.wheels(self.speed, w)
        cmd = super().act(obs)
        if obs.time >= self.mode_until and not self._plan:
            self.mode, self.phase, self._last_t = "spiral", 0.0, obs.time
        return cmd


class WallFollow(_Driver):
    """Keep a wall on the right at a set distance (fan rays); every lap time, move on.

    With a fixed distance a wall follower only ever cleans the skirting of
    the first obstacle it meets. So every ``lap_s`` seconds it either steps
    its line one brush width inward (concentric loops: good in open rooms)
    or, with probability ``p_cross``, turns away by a random angle and
    crosses to whatever wall it meets next (good among many small obstacles).
    """

    name = "wall"

    def __init__(self, robot: RobotConfig, speed: float = 0.25, lap_s: float = 60.0, p_cross: float = 0.5,
                 distance: float | None = None):
        super().__init__(robot, speed)
        self.lap_s = lap_s
        self.p_cross = p_cross
        # From the centre: 3 cm off the rim, unless the rays cannot read that close (an IR fan's minimum range).
        self.base = robot.radius + 0.03 if distance is None else float(distance)
        self.step_in = 1.6 * robot.brush_radius
        self.max_offset = max(0.0, min(0.75, robot.fan_range_max - 0.2) - self.base)
        angles = list(robot.fan_angles_deg)
        # Nearest fan rays to right, front-right and front.
        self._ir = int(np.argmin([abs(a + 90) for a in angles]))
        self._ifr = int(np.argmin([abs(a + 45) for a in angles]))
        self._if = int(np.argmin([abs(a) for a in angles]))
        self._fr_angle = math.radians(angles[self._ifr])

    def reset(self, rng):
        super().reset(rng)
        self.mode = "seek"
        self.offset = 0.0
        self.next_step = self.lap_s

    def act(self, obs):
        stuck = self.no_news(obs)
        if (obs.time >= self.next_step or stuck) and not self._plan:
            self.next_step = obs.time + self.lap_s
            if stuck or self.rng.random() < self.p_cross:
                self.offset, self.mode = 0.0, "seek"
                self.queue_escape(obs, self.rng.uniform(math.pi / 2, math.pi), back_s=0.0)
            else:
                self.offset = self.offset + self.step_in if self.offset + self.step_in <= self.max_offset else 0.0
        cmd = self.run_plan(obs)
        if cmd is not None:
            return cmd
        if obs.bumped:
            self.queue_escape(obs, math.radians(35), back_s=0.2)
            self.mode = "follow"
            return self.run_plan(obs) or self.wheels(0.0, 0.0)
        fan = obs.fan
        d = self.base + self.offset
        front, right = fan[self._if], fan[self._ir]
        front_right = fan[self._ifr] * abs(math.cos(self._fr_angle + math.pi / 2))
        if self.mode == "seek":
            if front < d + 0.05:
                self.mode = "follow"
            else:
                return self.wheels(self.speed, 0.0)
        if front < d + 0.03:
            return self.wheels(0.0, self.turn_rate)  # inner corner: turn left on the spot
        side = min(right, front_right)
        err = side - d  # > 0: too far from the wall, steer right
        w = max(-self.speed / max(d, 0.2), min(self.turn_rate, -5.0 * err))
        v = self.speed * (0.5 if abs(err) > 0.1 else 1.0)
        return self.wheels(v, w)


    def at_corner(self, obs) -> bool:
        """Following a wall with another ahead: an inner corner (where the follower turns left on the spot)."""
        if self.mode != "follow":
            return False
        fan = obs.fan
        d = self.base + self.offset
        side = min(fan[self._ir], fan[self._ifr] * abs(math.cos(self._fr_angle + math.pi / 2)))
        return fan[self._if] < d + CORNER_MARGIN_M and side < d + CORNER_MARGIN_M


class Boustrophedon(_Driver):
    """Back-and-forth rows along the odometry x axis, shifting one row spacing between them.

    A row ends at a bump or an obstacle ahead; the shift goes north until it is
    blocked, then the sweep reverses south (and back). Repeatedly blocked shifts
    trigger a random bounce to get out of pockets, so it works in any room.
    """

    name = "boustrophedon"

    def __init__(self, robot: RobotConfig, speed: float = 0.3, spacing: float | None = None):
        super().__init__(robot, speed)
        self.spacing = spacing if spacing is not None else 1.8 * robot.brush_radius
        self.clearance = robot.radius + 0.05

    def reset(self, rng):
        super().reset(rng)
        self.mode = "start"
        self.row_dir = 0.0  # heading of the current row: 0 (east) or pi (west)
        self.shift_dir = 1.0  # +1 north, -1 south
        self.failed_shifts = 0
        self.shift_from: tuple[float, float] | None = None
        self.escape_until = 0.0

    def _ahead_blocked(self, obs, heading: float) -> bool:
        fan = obs.fan
        aligned = abs(wrap_angle(heading - obs.odometry.theta)) < 0.3
        return obs.bumped or (aligned and fan[len(fan) // 2] < self.clearance)

    def _approach_speed(self, obs, top: float) -> float:
        # Slow down toward an obstacle ahead: at 20 Hz and 1 m/s^2 a robot at
        # full speed needs about 6 cm to stop, more than the clearance leaves.
        ahead = obs.fan[len(obs.fan) // 2]
        return min(top, max(0.08, 1.5 * (ahead - self.clearance)))

    def _turn_to(self, obs, heading: float, back: bool) -> None:
        t = obs.time
        back_s = 0.35 if back else 0.0
        self._plan = [("back", t + back_s), ("turn", heading, t + back_s + 4.0)]

    def act(self, obs):
        cmd = self.run_plan(obs)
        if cmd is not None:
            return cmd
        o = obs.odometry
        if self.mode == "start":
            self.mode = "row"
            self.row_dir = 0.0 if self.rng.random() < 0.5 else math.pi
        if self.no_news(obs) and self.mode != "escape":
            # Going round a loop of rows: wander off for a while, then sweep from wherever it ends.
            self.mode, self.escape_until = "escape", obs.time + 20.0
            self.queue_escape(obs, self.rng.uniform(-math.pi, math.pi), back_s=0.0)
            return self.run_plan(obs) or self.wheels(0.0, 0.0)
        if self.mode == "escape":
            if obs.bumped:
                self.queue_escape(obs, self.bounce_turn(obs))
                return self.run_plan(obs) or self.wheels(0.0, 0.0)
            if obs.time < self.escape_until:
                return self.wheels(self.speed, 0.0)
            self.mode, self.failed_shifts = "row", 0
            self.row_dir = 0.0 if math.cos(o.theta) >= 0 else math.pi
        if self.mode == "row":
            if not self._ahead_blocked(obs, self.row_dir):
                return self.steer(obs, self.row_dir, v=self._approach_speed(obs, self.speed))
            self.mode, self.shift_from = "shift", None
            self._turn_to(obs, self.shift_dir * math.pi / 2, obs.bumped)
            return self.run_plan(obs) or self.wheels(0.0, 0.0)
        # shift: sidestep one row spacing, then run the next row the other way.
        heading = self.shift_dir * math.pi / 2
        if self.shift_from is None:
            self.shift_from = (o.x, o.y)
        moved = math.hypot(o.x - self.shift_from[0], o.y - self.shift_from[1])
        blocked = self._ahead_blocked(obs, heading)
        if moved < self.spacing and not blocked:
            return self.steer(obs, heading, v=self._approach_speed(obs, 0.2))
        if blocked and moved < 0.5 * self.spacing:
            # This side is done: sweep back the other way.
            self.shift_dir = -self.shift_dir
            self.failed_shifts += 1
            if self.failed_shifts >= 3:
                self.mode, self.escape_until = "escape", obs.time + 4.0
                self.queue_escape(obs, self.bounce_turn(obs))
                return self.run_plan(obs) or self.wheels(0.0, 0.0)
        else:
            self.failed_shifts = 0
        self.row_dir = math.pi - self.row_dir
        self.mode = "row"
        self._turn_to(obs, self.row_dir, obs.bumped)
        return self.run_plan(obs) or self.wheels(0.0, 0.0)


CONTROLLERS: dict[str, type] = {
    "bounce": RandomBounce,
    "spiral": SpiralBounce,
    "wall": WallFollow,
    "boustrophedon": Boustrophedon,
}


def make_controller(name: str, robot: RobotConfig | None = None, **kwargs) -> Controller:
    """A classic controller by name: bounce, spiral, wall, boustrophedon."""
    cls = CONTROLLERS.get(name)
    if cls is None:
        raise InputError(f"unknown controller {name!r} (choose from {', '.join(CONTROLLERS)})", field="controller")
    return cls(robot if robot is not None else RobotConfig(), **kwargs)
