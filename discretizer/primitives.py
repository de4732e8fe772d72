"""N/E/S/W as motion primitives on the wheels.

A primitive turns in place to the action's world heading, drives to the
centre of the neighbouring cell under feedback control of the wheels, and
settles. If a bumper fires on the way, the robot backs off to the centre of
the cell it started from and the move is reported blocked, as a blocked move
on the grid leaves the robot where it was. A move the robot can already see
is blocked (its view digit says obstructed) is refused without moving. Every
phase has a time-out.

All feedback uses the pose *estimate* (ground truth or odometry), never a
hidden truth, so that a real robot's driver can stand in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from neuromod.grid import MOVES

HEADINGS = (math.pi / 2, 0.0, -math.pi / 2, math.pi)  # N, E, S, W as world headings


@dataclass(frozen=True)
class PrimitiveConfig:
    """Gains, tolerances and time-outs of the motion primitives."""

    heading_tol: float = math.radians(1.5)  # radians: a turn is done within this
    position_tol: float = 0.015  # metres: a drive is done within this of the target
    late_tol: float = 0.04  # metres: after half the drive time-out, this close is close enough (noisy odometry)
    k_heading: float = 6.0  # rad/s per rad of heading error
    k_distance: float = 3.0  # m/s per m of distance to go
    settle_ticks: int = 6  # ticks at rest after a drive, to let the body stop
    turn_timeout_s: float = 4.0
    drive_timeout_s: float = 5.0
    speed_fraction: float = 0.9  # of the wheels' maximum speed, leaving room for steering


@dataclass
class PrimitiveResult:
    action: int
    success: bool  # reached the neighbouring cell's centre
    blocked: bool  # bumped (and backed off) or refused
    reason: str  # "moved", "bumped", "refused", "timeout"
    time_s: float  # simulated seconds taken
    position_error_m: float  # distance of the final pose estimate from the intended cell centre
    start_cell: tuple[int, int]
    end_cell: tuple[int, int]


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class Primitives:
    """Executes N/E/S/W on a robot that implements ``robotsim.interface.RobotInterface``."""

    def __init__(self, robot, room, pose=None, config: PrimitiveConfig | None = None, on_rest=None):
        """``pose``: a callable returning the pose estimate (default: the robot's ground truth);
        ``on_rest``: called whenever the robot has come to rest between phases (to re-localise)."""
        self.robot = robot
        self.on_rest = on_rest
        self.room = room
        self.cfg = config or PrimitiveConfig()
        self.pose = pose if pose is not None else robot.pose
        rc = robot.config.robot
        self.half_base = rc.wheel_base / 2
        self.vmax = rc.max_wheel_speed * self.cfg.speed_fraction
        self.amax = rc.max_wheel_accel
        self.dt = robot.config.dt

    def _wheels(self, v: float, omega: float) -> None:
        left, right = v - omega * self.half_base, v + omega * self.half_base
        scale = max(1.0, abs(left) / self.vmax, abs(right) / self.vmax)
        self.robot.set_wheel_speeds(left / scale, right / scale)

    def _stop(self, ticks: int) -> None:
        self.robot.set_wheel_speeds(0.0, 0.0)
        self.robot.step(ticks)

    def turn_to(self, heading: float) -> bool:
        """Turn in place to ``heading``; False on time-out."""
        deadline = self.robot.time + self.cfg.turn_timeout_s
        # The largest turn rate from which the motors can still stop within the remaining angle.
        brake = 2 * self.amax / self.half_base
        while self.robot.time < deadline:
            err = _wrap(heading - self.pose().theta)
            if abs(err) < self.cfg.heading_tol:
                self._stop(2)
                return True
            rate = min(self.cfg.k_heading * abs(err), math.sqrt(brake * abs(err)) * 0.7)
            self._wheels(0.0, math.copysign(max(rate, 0.15), err))
            self.robot.step(1)
        self._stop(2)
        return False

    def drive_to(self, x: float, y: float, heading: float, stop_on_bump: bool = True) -> str:
        """Drive to (x, y) along ``heading`` (forwards or backwards); "arrived", "bumped" or "timeout"."""
        deadline = self.robot.time + self.cfg.drive_timeout_s
        self.robot.bumpers()  # clear a latched press from before this drive
        hx, hy = math.cos(heading), math.sin(heading)
        while self.robot.time < deadline:
            p = self.pose()
            dx, dy = x - p.x, y - p.y
            along = dx * hx + dy * hy
            late = self.robot.time > deadline - 0.5 * self.cfg.drive_timeout_s
            if math.hypot(dx, dy) < (self.cfg.late_tol if late else self.cfg.position_tol):
                self._stop(self.cfg.settle_ticks)
                return "arrived"
            lateral = -dx * hy + dy * hx
            v = math.copysign(min(self.vmax, self.cfg.k_distance * abs(along),
                                  math.sqrt(2 * self.amax * abs(along)) * 0.8, ), along)
            v = math.copysign(max(abs(v), 0.02), along)
            # Steer back onto the line through the target (sign flips when reversing).
            err = _wrap(heading - p.theta) + math.copysign(1.0, along) * math.atan2(lateral, 0.15)
            self._wheels(v, self.cfg.k_heading * err)
            self.robot.step(1)
            if stop_on_bump and any(self.robot.bumpers()):
                self._stop(2)
                return "bumped"
        self._stop(self.cfg.settle_ticks)
        return "timeout"

    def execute(self, action: int, view_blocked: bool = False) -> PrimitiveResult:
        """Move one cell in direction ``action`` (0 N, 1 E, 2 S, 3 W) from the estimated cell."""
        t0 = self.robot.time
        p = self.pose()
        start = self.room.cell_of(p.x, p.y)
        target = (start[0] + int(MOVES[action, 0]), start[1] + int(MOVES[action, 1]))
        sx, sy = self.room.cell_center(*start)
        n = self.room.n_cells
        if view_blocked or not (0 <= target[0] < n and 0 <= target[1] < n):
            return PrimitiveResult(action, False, True, "refused", 0.0, math.hypot(p.x - sx, p.y - sy), start,
                                   start)
        heading = HEADINGS[action]
        tx, ty = self.room.cell_center(*target)
        turned = self.turn_to(heading)
        self._rested()
        if not turned and not self.turn_to(heading):  # one more try from the corrected estimate
            return self._result(action, False, False, "timeout", t0, start, (sx, sy))
        outcome = self.drive_to(tx, ty, heading)
        self._rested()
        if outcome == "arrived":
            return self._result(action, True, False, "moved", t0, start, (tx, ty))
        if outcome == "bumped":
            self.drive_to(sx, sy, heading, stop_on_bump=False)
            self._rested()
            return self._result(action, False, True, "bumped", t0, start, (sx, sy))
        return self._result(action, False, False, "timeout", t0, start, (tx, ty))

    def _rested(self) -> None:
        if self.on_rest is not None:
            self.on_rest()

    def _result(self, action, success, blocked, reason, t0, start, goal) -> PrimitiveResult:
        p = self.pose()
        return PrimitiveResult(action, success, blocked, reason, self.robot.time - t0,
                               math.hypot(p.x - goal[0], p.y - goal[1]), start, self.room.cell_of(p.x, p.y))
