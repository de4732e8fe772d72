"""A simulated robot's differential drive: :class:`DifferentialDrive`, its motors, wheels, encoders and odometry.

Per tick, :meth:`DifferentialDrive.drive` (before the physics) slews the motors toward the commanded speeds
and hands the chassis's control body the velocity the wheels give; :meth:`DifferentialDrive.count` (after it)
counts the encoders, dead-reckons from them and, at the odometry period, draws the odometry's noise. Once per
control period :meth:`DifferentialDrive.redraw_noise` draws the wheel-speed and slip factors of the next one.
"""

from __future__ import annotations

import math

import numpy as np

from robotsim.config import SimConfig
from robotsim.noise import BlockDraws, PoseFrame, odometry_increment, perturb_odometry
from robotsim.pmfast import (body_get_angle, body_get_position, body_set_angular_velocity, body_set_position,
                             body_set_velocity)
from robotsim.room import Pose


class DifferentialDrive:
    """Two driven wheels on one axle: the motors' slew, the wheel-speed and slip noise, the encoders, the odometry.

    The body turns with the true wheel base (``NoiseConfig.wheel_base_error``) and the true wheel radii
    (``wheel_scale_left``/``right``) and drifts on carpet; the encoders count the wheels' turning at the
    nominal ones, so slip and these errors are what makes the odometry drift. The odometry is the encoders'
    dead reckoning, through the alpha model (``odom_alpha``) at ``odom_period_s`` when that is on.

    Lifecycle: :meth:`reset_streams` once per episode (its noise streams), then :meth:`reset` with the chassis
    (a :class:`robotsim.robot.RobotBody`) and the start pose.
    """

    def __init__(self, config: SimConfig):
        rc, nz = config.robot, config.noise
        self.dt = config.dt
        """Seconds per tick."""
        self._dv = rc.max_wheel_accel * config.dt
        self._vmax = rc.max_wheel_speed
        self._inv_b = 1.0 / rc.wheel_base
        # The body turns with the true base; the encoders are integrated with the nominal one.
        self._inv_b_true = (self._inv_b if nz.wheel_base_error == 0
                            else 1.0 / (rc.wheel_base * (1.0 + nz.wheel_base_error)))
        self._drift = nz.carpet_drift
        self._wheel_k = (1.0 + nz.wheel_scale_left, 1.0 + nz.wheel_scale_right)  # true / nominal wheel radius
        self._wheel_sigma, self._slip_sigma = nz.wheel_speed_sigma, nz.slip_sigma
        self._odom_every = max(1, int(round(nz.odom_period_s / config.dt)))
        self._alpha = nz.odom_alpha
        self._alpha_on = any(a > 0 for a in nz.odom_alpha)

    def reset_streams(self, wheel: np.random.Generator, slip: np.random.Generator,
                      odometry: np.random.Generator) -> None:
        """The episode's noise streams: wheel-speed factors, slip factors, odometry noise."""
        # Drawn a few per control period: in blocks, the same numbers (each stream has this one consumer).
        self._wheel_draws = BlockDraws(wheel, "normal")
        self._slip_draws = BlockDraws(slip, "normal")
        self._odom_draws = BlockDraws(odometry, "normal")

    def reset(self, chassis, start: Pose) -> None:
        """At rest at ``start`` on ``chassis`` (a :class:`robotsim.robot.RobotBody`), the encoders at zero."""
        self._cp_body, self._cp_ctrl = chassis.body._body, chassis.control._body  # their chipmunk bodies (pmfast)
        self._target = (0.0, 0.0)
        self._wheel = [0.0, 0.0]  # motor (wheel surface) speeds after slew limiting
        self._enc_l = self._enc_r = 0.0
        self._gain = (1.0, 1.0)  # wheel-speed noise factors, per control period
        self._slip = (1.0, 1.0)  # ground / wheel speed, per control period
        self._enc_pose = (start.x, start.y, start.theta)  # clean dead reckoning from encoders
        self._odo_base = self._enc_pose  # noisy estimate at the last odometry update
        self._enc_base = self._enc_pose
        self._odo_frame, self._enc_frame = PoseFrame(self._odo_base), PoseFrame(self._enc_base)
        self._enc_dist = (0.0, 0.0)  # cumulative encoder counts, left and right (m)
        self.heading_before = start.theta
        """The true heading at the start of the last tick (the gyro's reading spans the tick from it)."""

    def set_wheel_speeds(self, left: float, right: float) -> None:
        """Wheel speed targets in m/s (clamped to the maximum); the motors slew toward them."""
        vmax = self._vmax
        if not (math.isfinite(left) and math.isfinite(right)):
            raise ValueError(f"wheel speeds must be finite, got {left!r}, {right!r}")
        # min(vmax, max(-vmax, v)) without the calls: once a tick
        left, right = float(left), float(right)
        self._target = (vmax if left > vmax else (-vmax if left < -vmax else left),
                        vmax if right > vmax else (-vmax if right < -vmax else right))

    def stop(self) -> None:
        """Motors and targets at zero at once (the robot was lifted and set down)."""
        self._wheel[0] = self._wheel[1] = 0.0
        self._target = (0.0, 0.0)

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
        self.heading_before = th
        body_set_position(ctrl, body_get_position(body))  # keep the pivot anchors together (no lever arm)
        body_set_velocity(ctrl, (v * math.cos(th), v * math.sin(th)))
        if self._drift == 0.0:
            body_set_angular_velocity(ctrl, (gr - gl) * self._inv_b_true)
        else:
            body_set_angular_velocity(ctrl, (gr - gl) * self._inv_b_true + self._drift * abs(v))

    def count(self, tick: int) -> None:
        """After the tick's physics: the encoders count the tick, the dead reckoning follows; the odometry's
        noise at its period."""
        # Encoders count wheel rotation, so slip (wheels turning, robot not moving) goes
        # unseen: that is what makes odometry drift.
        dt = self.dt
        dl, dr = self._enc_l * dt, self._enc_r * dt
        cl, cr = self._enc_dist
        self._enc_dist = (cl + dl, cr + dr)
        ds = 0.5 * (dl + dr)
        dth = (dr - dl) * self._inv_b
        ex, ey, eth = self._enc_pose
        mid = eth + 0.5 * dth
        self._enc_pose = (ex + ds * math.cos(mid), ey + ds * math.sin(mid), eth + dth)
        if self._alpha_on and tick % self._odom_every == 0:
            inc = odometry_increment(self._enc_base, self._enc_pose)
            # sample_odometry's arithmetic on the stream's next three normals
            self._odo_base = perturb_odometry(self._odo_base, inc, self._alpha, self._odom_draws.take(3))
            self._enc_base = self._enc_pose
            self._odo_frame, self._enc_frame = PoseFrame(self._odo_base), PoseFrame(self._enc_base)

    def redraw_noise(self) -> None:
        """The wheel-speed and slip factors of the next control period."""
        if self._wheel_sigma > 0:
            # Python floats: a numpy scalar here would make every tick's arithmetic numpy-scalar slow.
            g0, g1 = self._wheel_draws.take(2)
            sigma = self._wheel_sigma
            self._gain = (1.0 + g0 * sigma, 1.0 + g1 * sigma)
        if self._slip_sigma > 0:
            s0, s1 = self._slip_draws.take(2)
            sigma = self._slip_sigma
            # max(0.0, 1.0 - |s| sigma) without the call: once a control period
            f0, f1 = 1.0 - abs(s0) * sigma, 1.0 - abs(s1) * sigma
            self._slip = (f0 if f0 > 0.0 else 0.0, f1 if f1 > 0.0 else 0.0)

    def encoder_distances(self) -> tuple[float, float]:
        """Cumulative distance the left and right encoders have counted since reset (m, signed)."""
        return self._enc_dist

    def wheel_speeds(self) -> tuple[float, float]:
        """Encoder wheel speeds (m/s) during the last tick."""
        return (self._enc_l, self._enc_r)

    def odometry(self) -> Pose:
        """Dead-reckoned pose estimate from the wheel encoders, through the alpha model when it is on."""
        if not self._alpha_on:
            return Pose(*self._enc_pose)
        return Pose(*self._odo_frame.compose(*self._enc_frame.relative(*self._enc_pose)))

    def reading(self) -> tuple[float, float, float, float, float]:
        """(x, y, theta) of :meth:`odometry` and the two :meth:`encoder_distances`, as one tuple of floats: what a
        driver reads every tick, without the calls between."""
        ex, ey, eth = self._enc_pose
        cl, cr = self._enc_dist
        if not self._alpha_on:
            return (ex, ey, eth, cl, cr)
        # self._odo_frame.compose(*self._enc_frame.relative(ex, ey, eth)), written out: the same arithmetic
        f = self._enc_frame
        c, s = f.c, f.s
        dx, dy = ex - f.x, ey - f.y
        rx, ry, rth = c * dx + s * dy, -s * dx + c * dy, eth - f.theta
        o = self._odo_frame
        c, s = o.c, o.s
        return (o.x + c * rx - s * ry, o.y + s * rx + c * ry, o.theta + rth, cl, cr)
