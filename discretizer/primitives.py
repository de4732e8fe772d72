"""N/E/S/W as tick-driven motion primitives on the wheels.

A primitive turns in place to the action's world heading, drives to the
centre of the neighbouring cell under feedback control of the wheels, and
settles. If a bumper fires on the way, the robot backs off to the centre of
the cell it started from and the move is reported blocked, as a blocked move
on the grid leaves the robot where it was. A move the robot can already see
is blocked (its view digit says obstructed) is refused without moving. Every
phase has a time-out.

:class:`ReturnToGrid` is the one motion the grid has no move for: driving
straight to a given cell's centre. The bridge uses it when the estimate
says the robot has left the cells the grid agent can reach (a person
pushed it, or a filter that jumped drove it, into furniture or a pocket
only reachable diagonally), where every N/E/S/W move would be refused.

A primitive is a controller like robotsim's classic ones: every control
period (``control_period_s``) the control loop hands it the observation every
controller reads, a :class:`robotsim.loop.Observation` (time, bumpers, the
pose *estimate*, whether the localiser has taken a reading since the robot
came to rest, the obstacles seen that the map lacks), made by the bridge's
estimator on the robot's driver, and gets wheel speeds back, so one loop
serves the simulator, a real driver and a recorded log. It never sees a
hidden truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
import numpy as np

from basekit.cells import DIRECTIONS
from robotsim.loop import Observation


@dataclass(frozen=True)
class PrimitiveConfig:
    """Gains, tolerances and time-outs of the motion primitives."""

    heading_tol: float = math.radians(1.5)  # radians: a turn is done within this
    position_tol: float = 0.015  # metres: a drive is done within this of the target
    late_tol: float = 0.04  # metres: after half the drive time-out, this close is close enough (noisy estimate)
    k_heading: float = 6.0  # rad/s per rad of heading error
    k_distance: float = 3.0  # m/s per m of distance to go
    control_period_s: float = 1 / 60  # the control loop's period: at 20 Hz the drives end centimetres off
    settle_s: float = 0.1  # at rest after a drive, to let the body stop
    pause_s: float = 1 / 30  # at rest between a turn and a drive, or a bump and the back-off
    turn_timeout_s: float = 4.0
    drive_timeout_s: float = 5.0
    rest_timeout_s: float = 0.5  # longest wait at rest for the localiser's reading (a 5 Hz lidar needs 0.2 s)
    speed_fraction: float = 0.9  # of the wheels' maximum speed, leaving room for steering
    seen_margin: float = 0.04  # metres: a seen obstacle this close to the body's sides is in the way
    seen_lookahead: float = 0.12  # metres ahead of the body: a drive stops for a seen obstacle there
    seen_wait_s: float = 1.5  # a drive stopped for a seen obstacle waits this long for it to go before backing off


_PI, _TWO_PI = math.pi, 2 * math.pi  # robotsim.noise.wrap_angle's constants: its expression is written out per tick

SEEN_WAITS = 3
"""A drive waits for an obstacle it sees in its way at most this many times before it turns back."""


@dataclass
class PrimitiveResult:
    action: int
    success: bool  # reached the neighbouring cell's centre
    blocked: bool  # bumped (and backed off) or refused
    reason: str  # "moved", "bumped", "seen" (stopped short of an obstacle the map lacks), "refused", "timeout"
    time_s: float  # seconds taken
    position_error_m: float  # distance of the final pose estimate from the intended cell centre
    start_cell: tuple[int, int]
    end_cell: tuple[int, int]


class _Motion:
    """A motion as a controller: ``act(observation) -> (left, right)`` every tick until ``done``.

    ``room`` gives the cell geometry (``cell_of``, ``cell_center``,
    ``n_cells``); ``spec`` is the robot's ``robotsim.interface.HardwareSpec``.
    Subclasses write the programme (``_run``) from the turns, drives and
    rests below and end it with ``_finish``.
    """

    action = -1

    def __init__(self, room, spec, sense: Observation, config: PrimitiveConfig | None = None):
        self.room = room
        self.cfg = config or PrimitiveConfig()
        self.half_base = spec.wheel_base / 2
        self.radius = spec.radius
        self.vmax = spec.max_wheel_speed * self.cfg.speed_fraction
        self.amax = spec.max_wheel_accel
        period = self.cfg.control_period_s
        self.settle_steps = max(1, round(self.cfg.settle_s / period))
        self.pause_steps = max(1, round(self.cfg.pause_s / period))
        self.t0 = sense.time
        self.start = room.cell_of(sense.pose[0], sense.pose[1])
        self.resting = False
        """True while the robot stands still waiting for the localiser (the loop may read a scan)."""
        self.watching = False
        """True while the robot stands waiting for an obstacle it saw to go (the loop reads the scans for it)."""
        self.result: PrimitiveResult | None = None

    def _begin(self, sense: Observation) -> None:
        self._program = self._run(sense)
        next(self._program)

    @property
    def done(self) -> bool:
        return self.result is not None

    def act(self, sense: Observation) -> tuple[float, float]:
        """Wheel speeds for the coming tick."""
        if self.result is not None:
            return 0.0, 0.0
        try:
            return self._program.send(sense)
        except StopIteration:
            return 0.0, 0.0

    # ------------------------------------------------------------------ the pieces of a programme, one yield per tick

    def _wheels(self, v: float, omega: float) -> tuple[float, float]:
        left, right = v - omega * self.half_base, v + omega * self.half_base
        vmax = self.vmax
        # max(1.0, |left| / vmax, |right| / vmax) without the call: once a tick
        scale, other = abs(left) / vmax, abs(right) / vmax
        if other > scale:
            scale = other
        if not scale > 1.0:
            return left, right  # left / 1.0, right / 1.0
        return left / scale, right / scale

    def _finish(self, s: Observation, success, blocked, reason, goal) -> None:
        x, y, _ = s.pose
        self.resting = False
        self.result = PrimitiveResult(self.action, success, blocked, reason, s.time - self.t0,
                                      math.hypot(x - goal[0], y - goal[1]), self.start, self.room.cell_of(x, y))

    def _stop(self, s: Observation, steps: int):
        for _ in range(steps):
            s = yield (0.0, 0.0)
        return s

    def _rest(self, s: Observation, steps: int):
        """Stand still ``steps`` control periods, then until the localiser has a reading from rest (or a time-out)."""
        s = yield from self._stop(s, steps)
        self.resting = True
        deadline = s.time + self.cfg.rest_timeout_s
        s = yield (0.0, 0.0)  # the localiser hears of the rest with this step; its answer comes with the next
        while not s.settled and s.time < deadline:
            s = yield (0.0, 0.0)
        self.resting = False
        return s

    def _back_off(self, s: Observation, x: float, y: float, heading: float):
        """After a bump: pause, reverse along ``heading`` to (x, y), settle."""
        s = yield from self._stop(s, self.pause_steps)
        _, s = yield from self._drive(s, x, y, heading, stop_on_bump=False)
        return (yield from self._rest(s, self.settle_steps))

    def _in_the_way(self, s: Observation, hx: float, hy: float, to_go: float) -> bool:
        """A seen obstacle within ``seen_lookahead`` of the body's front, along a drive heading (hx, hy) with
        ``to_go`` metres left, no farther out to the side than the body and ``seen_margin``."""
        pts = s.seen
        if pts is None or len(pts) == 0 or to_go <= 0.0:
            return False
        px, py = s.pose[0], s.pose[1]
        rx, ry = pts[:, 0] - px, pts[:, 1] - py
        ahead = rx * hx + ry * hy
        side = np.abs(-rx * hy + ry * hx)
        reach = min(to_go + self.radius, self.radius + self.cfg.seen_lookahead)
        return bool(np.any((ahead > 0.0) & (ahead < reach) & (side < self.radius + self.cfg.seen_margin)))

    def _wait_clear(self, s: Observation, x: float, y: float, heading: float):
        """Stand still until no seen obstacle is in the way to (x, y) any more (True) or ``seen_wait_s`` pass."""
        hx, hy = math.cos(heading), math.sin(heading)
        deadline = s.time + self.cfg.seen_wait_s
        self.watching = True
        clear = False
        while s.time < deadline:
            along = (x - s.pose[0]) * hx + (y - s.pose[1]) * hy
            if not self._in_the_way(s, hx, hy, along):
                clear = True
                break
            s = yield (0.0, 0.0)
        self.watching = False
        return clear, s

    def _turn(self, s: Observation, heading: float):
        deadline = s.time + self.cfg.turn_timeout_s
        # The largest turn rate from which the motors can still stop within the remaining angle.
        brake = 2 * self.amax / self.half_base
        while s.time < deadline:
            err = (heading - s.pose[2] + _PI) % _TWO_PI - _PI  # wrap_angle, written out: once a tick
            if abs(err) < self.cfg.heading_tol:
                return True, s
            rate = min(self.cfg.k_heading * abs(err), math.sqrt(brake * abs(err)) * 0.7)
            s = yield self._wheels(0.0, math.copysign(max(rate, 0.15), err))
        return False, s

    def _drive(self, s: Observation, x: float, y: float, heading: float, stop_on_bump: bool):
        """Drive to (x, y) along ``heading`` (forwards or backwards): "arrived", "bumped" or "timeout"."""
        cfg = self.cfg
        deadline = s.time + cfg.drive_timeout_s
        hx, hy = math.cos(heading), math.sin(heading)
        while s.time < deadline:
            if stop_on_bump and s.bumped:
                return "bumped", s
            px, py, pth = s.pose
            dx, dy = x - px, y - py
            along = dx * hx + dy * hy
            if stop_on_bump and self._in_the_way(s, hx, hy, along):
                return "seen", s
            late = s.time > deadline - 0.5 * cfg.drive_timeout_s
            if math.hypot(dx, dy) < (cfg.late_tol if late else cfg.position_tol):
                return "arrived", s
            lateral = -dx * hy + dy * hx
            v = min(self.vmax, cfg.k_distance * abs(along), math.sqrt(2 * self.amax * abs(along)) * 0.8)
            v = math.copysign(max(v, 0.02), along)
            # Steer back onto the line through the target (sign flips when reversing).
            err = (heading - pth + _PI) % _TWO_PI - _PI + math.copysign(1.0, along) * math.atan2(lateral, 0.15)
            s = yield self._wheels(v, cfg.k_heading * err)
        return "timeout", s


class Primitive(_Motion):
    """One N/E/S/W move (``action`` in 0..3) from the cell of the pose estimate to its neighbour."""

    def __init__(self, action: int, room, spec, sense: Observation, view_blocked: bool = False,
                 config: PrimitiveConfig | None = None):
        super().__init__(room, spec, sense, config)
        self.action = int(action)
        direction = DIRECTIONS[self.action]
        self.target = (self.start[0] + direction.drow, self.start[1] + direction.dcol)
        n = room.n_cells
        self.refused = view_blocked or not (0 <= self.target[0] < n and 0 <= self.target[1] < n)
        if self.refused:
            x, y, _ = sense.pose
            sx, sy = room.cell_center(*self.start)
            self.result = PrimitiveResult(self.action, False, True, "refused", 0.0, math.hypot(x - sx, y - sy),
                                          self.start, self.start)
        else:
            self._begin(sense)

    def _run(self, sense: Observation):
        s = yield None
        heading = DIRECTIONS[self.action].heading
        sx, sy = self.room.cell_center(*self.start)
        tx, ty = self.room.cell_center(*self.target)
        turned, s = yield from self._turn(s, heading)
        # The localiser keeps up during the drive; only a turn that timed out waits for a reading.
        pause = self.pause_steps
        s = yield from (self._stop(s, pause) if turned else self._rest(s, pause))
        if not turned:  # one more try from the corrected estimate
            turned, s = yield from self._turn(s, heading)
            s = yield from self._stop(s, pause)
            if not turned:
                return self._finish(s, False, False, "timeout", (sx, sy))
        outcome, s = yield from self._drive(s, tx, ty, heading, stop_on_bump=True)
        waits = 0
        while outcome == "seen":
            # Something the map lacks is in the way (a person, the cat): wait for it to go, else turn back.
            clear, s = yield from self._wait_clear(s, tx, ty, heading)
            waits += 1
            if not clear or waits > SEEN_WAITS:
                s = yield from self._back_off(s, sx, sy, heading)
                return self._finish(s, False, True, "seen", (sx, sy))
            outcome, s = yield from self._drive(s, tx, ty, heading, stop_on_bump=True)
        if outcome == "bumped":
            s = yield from self._back_off(s, sx, sy, heading)
            return self._finish(s, False, True, "bumped", (sx, sy))
        s = yield from self._rest(s, self.settle_steps)
        if outcome == "arrived":
            return self._finish(s, True, False, "moved", (tx, ty))
        return self._finish(s, False, False, "timeout", (tx, ty))


class ReturnToGrid(_Motion):
    """Along ``waypoints`` (room-frame points, the last the centre of ``goal``, a cell) from wherever the estimate
    says the robot is: at each, turn to face the next and drive to it; settle at the end. A bump ends it (the
    robot backs off to where that leg began); its result's ``action`` is -1."""

    def __init__(self, goal: tuple[int, int], waypoints, room, spec, sense: Observation,
                 config: PrimitiveConfig | None = None):
        super().__init__(room, spec, sense, config)
        self.target = (int(goal[0]), int(goal[1]))
        self.waypoints = [(float(x), float(y)) for x, y in waypoints]
        self.bumped_at: tuple[float, float] | None = None
        """Where the bumper fired, if it did: the front of the body by the estimate then."""
        self._begin(sense)

    def _run(self, sense: Observation):
        s = yield None
        tx, ty = self.room.cell_center(*self.target)
        pause = self.pause_steps
        for wx, wy in self.waypoints:
            x0, y0, _ = s.pose
            if math.hypot(wx - x0, wy - y0) < self.cfg.position_tol:
                continue
            heading = math.atan2(wy - y0, wx - x0)
            turned, s = yield from self._turn(s, heading)
            s = yield from self._stop(s, pause)
            if not turned:
                return self._finish(s, False, False, "timeout", (tx, ty))
            outcome, s = yield from self._drive(s, wx, wy, heading, stop_on_bump=True)
            if outcome == "seen":
                clear, s = yield from self._wait_clear(s, wx, wy, heading)
                outcome, s = (yield from self._drive(s, wx, wy, heading, stop_on_bump=True)) if clear else (
                    "seen", s)
            if outcome in ("bumped", "seen"):
                bx, by, bth = s.pose
                self.bumped_at = (bx + self.radius * math.cos(bth), by + self.radius * math.sin(bth))
                s = yield from self._back_off(s, x0, y0, heading)
                return self._finish(s, False, True, outcome, (tx, ty))
            if outcome == "timeout":
                s = yield from self._rest(s, self.settle_steps)
                return self._finish(s, False, False, "timeout", (tx, ty))
        s = yield from self._rest(s, self.settle_steps)
        return self._finish(s, True, False, "moved", (tx, ty))
