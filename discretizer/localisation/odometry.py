"""Fused odometry: the encoders' distance turned through the gyro's heading, as a vacuum's firmware fuses them.

The localiser's motion model is given this odometry, not the encoders' own:
encoders measure distance well and heading badly (the realistic preset's
carpet makes each in-place turn fall about 10 degrees short of what they
say), the gyro sees the true turn.
"""

from __future__ import annotations

import math
from collections import deque

from robotsim.interface import Odometry


class FusedOdometry:
    """Wheel odometry with the heading from the gyro, as a vacuum's firmware fuses them.

    Encoders measure distance well but heading badly: a wheel-radius or
    wheel-base error, or carpet, bends every turn by degrees, while a gyro
    sees the true rotation. So each tick's distance comes from the encoders'
    pose increment and its rotation from the gyro, less the gyro's bias,
    which is learnt whenever the wheels have not moved (a zero-velocity
    update). Without a gyro (a NaN yaw rate) the encoders' heading is kept.
    """

    HISTORY = 64  # updates kept (3 s at 20 Hz): older scans are placed at the newest pose instead
    BIAS_RATE = 0.05  # per resting update

    def __init__(self, driver):
        self.driver = driver
        self._time = driver.time
        o = driver.odometry()
        self._enc = (o.x, o.y, o.theta)
        self.pose = (0.0, 0.0, 0.0)
        self.bias = 0.0
        self._counts = (o.left, o.right)
        self.history: deque = deque(maxlen=self.HISTORY)
        self.history.append((driver.time, self.pose))

    def update(self) -> None:
        """Take the encoders and the gyro since the previous update."""
        # Once per tick: locals and tuple slices rather than attribute look-ups (it is the loop's hot path).
        driver = self.driver
        now = driver.time
        elapsed, self._time = now - self._time, now
        x1, y1, th1, left, right = driver.odometry()
        # robotsim.noise.relative_pose(self._enc, (x1, y1, th1)), written out: once a tick
        ex, ey, eth = self._enc
        c, s = math.cos(eth), math.sin(eth)
        dx, dy = x1 - ex, y1 - ey
        ix, iy, ith = c * dx + s * dy, -s * dx + c * dy, th1 - eth
        still = left == self._counts[0] and right == self._counts[1]
        self._enc, self._counts = (x1, y1, th1), (left, right)
        rate = driver.yaw_rate()
        if math.isfinite(rate):
            if still:
                self.bias += self.BIAS_RATE * (rate - self.bias)
                dth = 0.0
            else:
                dth = (rate - self.bias) * elapsed
        else:
            dth = ith
        # The encoders' translation, turned through the fused heading at mid-tick.
        ds = math.copysign(math.hypot(ix, iy), ix) if ix or iy else 0.0
        x, y, th = self.pose
        mid = th + 0.5 * dth
        self.pose = pose = (x + ds * math.cos(mid), y + ds * math.sin(mid), th + dth)
        self.history.append((now, pose))

    def odometry(self, pose=None) -> Odometry:
        x, y, th = self.pose if pose is None else pose
        return Odometry(x, y, th, *self._counts)

    def at(self, stamp: float) -> tuple[float, float, float]:
        """The fused pose at ``stamp``, interpolated between the updates around it (the newest if too old)."""
        later = None
        for t, pose in reversed(self.history):
            if t <= stamp + 1e-9:
                if later is None or abs(t - stamp) <= 1e-9:
                    return pose
                t1, p1 = later
                f = (stamp - t) / (t1 - t)
                return (pose[0] + f * (p1[0] - pose[0]), pose[1] + f * (p1[1] - pose[1]),
                        pose[2] + f * (p1[2] - pose[2]))
            later = (t, pose)
        return self.pose
