"""Pose estimates for the control loop: Monte Carlo localisation, dead reckoning, or the oracle.

Each estimator is ticked once per driver tick with ``observe(resting)`` and
then answers ``sense()`` (a :class:`discretizer.primitives.Sense`). The
honest ones read only the driver (:class:`robotsim.interface.RobotDriver`):

- ``MCLEstimator``: odometry increments and range scans through
  :class:`discretizer.mcl.MonteCarloLocaliser` on the known map. As ROS AMCL
  does, the filter runs only when the odometry says the robot moved more than
  the update gates (and once each time the robot comes to rest); between
  updates the estimate is the filter's pose carried forward by the odometry
  since then (AMCL's map -> odom transform).
- ``OdometryEstimator``: dead reckoning from the known start pose.

``OracleEstimator`` reads the simulator's ground truth: the labelled upper
bound, never a localiser.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

from discretizer.primitives import Sense
from robotsim.interface import Odometry
from robotsim.noise import PoseFrame
from robotsim.noise import compose_pose as compose
from robotsim.noise import relative_pose as relative

ESTIMATORS = ("mcl", "odometry")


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
        ix, iy, ith = relative(self._enc, (x1, y1, th1))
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


class _DriverEstimator:
    """Shared tick bookkeeping: bumpers, fused odometry and the rest flag."""

    def __init__(self, driver):
        self.driver = driver
        self.odom = FusedOdometry(driver)
        self.bumped = False
        self.bumpers = (False, False)
        self.settled = True
        self.last_scans: dict = {}
        self.updates = 0

    def _bumpers(self) -> None:
        self.bumpers = self.driver.bumpers()
        self.bumped = self.bumpers[0] or self.bumpers[1]

    def sense(self) -> Sense:
        return Sense(self.driver.time, self.pose(), self.bumped, self.settled)

    def _take_scans(self) -> list:
        scans = []
        for r in self.driver.spec.rangers:
            s = self.driver.scan(r.name)
            if s is not None:
                self.last_scans[r.name] = s
                scans.append(s)
        return scans


class OdometryEstimator(_DriverEstimator):
    """Dead reckoning: the known start pose carried forward by the wheel odometry."""

    name = "odometry"

    def __init__(self, driver, start_pose):
        super().__init__(driver)
        self.start = tuple(start_pose)

    def observe(self, resting: bool) -> None:
        self.odom.update()
        self._bumpers()
        if resting:
            self._take_scans()  # the percept still projects the scans through the estimate

    def pose(self) -> tuple[float, float, float]:
        return compose(self.start, self.odom.pose)


class MCLEstimator(_DriverEstimator):
    """Monte Carlo localisation on the known map, gated on motion as AMCL is."""

    name = "mcl"

    def __init__(self, driver, localiser):
        super().__init__(driver)
        self.loc = localiser
        cfg = localiser.config
        self.gate_d, self.gate_a = cfg.update_min_d, cfg.update_min_a
        self.loc.predict(self.odom.odometry())
        self._rest_since = None
        self._rebase(self.loc.estimate(), self.odom.pose)

    def _rebase(self, base, base_odom) -> None:
        """The filter's pose at its last predict, and the odometry then: the estimate is base (+) the odometry
        since base_odom (AMCL's map -> odom transform)."""
        self._base, self._base_odom = tuple(base), base_odom
        self._base_frame, self._base_odom_frame = PoseFrame(self._base), PoseFrame(base_odom)
        self._pose = None

    def _moved(self, odom) -> bool:
        # The distance moved is the same in either frame: no need to turn it into the base's.
        b = self._base_odom
        return math.hypot(odom[0] - b[0], odom[1] - b[1]) >= self.gate_d or abs(odom[2] - b[2]) >= self.gate_a

    def _update(self, scans, force: bool) -> bool:
        updated = False
        for s in scans:
            base_odom = self.odom.at(s.stamp)
            self.loc.predict(self.odom.odometry(base_odom))
            # The filter is told the fused odometry; the scan's own (encoder) odometry would mix frames.
            updated |= bool(self.loc.update(replace(s, odometry=None), force=True))
            self._rebase(self.loc.estimate(), base_odom)
        if updated:
            self.updates += 1
        return updated

    def observe(self, resting: bool) -> None:
        self.odom.update()
        self._pose = None
        self._bumpers()
        odom = self.odom.pose
        if self.bumped:
            self.loc.predict(self.odom.odometry())
            self.loc.bump(*self.bumpers)
            self._rebase(self.loc.estimate(), odom)
        if resting:
            if self._rest_since is None:
                self._rest_since = self.driver.time
                self.settled = False
            if not self.settled:
                fresh = [s for s in self._take_scans() if s.stamp >= self._rest_since - 1e-9]
                if fresh:
                    self._update(fresh, force=True)
                    self.settled = True
            return
        self._rest_since = None
        self.settled = True
        if self._moved(odom):
            scans = self._take_scans()
            if scans:
                self._update(scans, force=False)

    def pose(self) -> tuple[float, float, float]:
        # Asked several times a tick (the primitive, the belief, the percept): computed once.
        if self._pose is None:
            self._pose = self._base_frame.compose(*self._base_odom_frame.relative(*self.odom.pose))
        return self._pose


class OracleEstimator(_DriverEstimator):
    """The labelled upper bound: the simulator's true pose. Not available on a real robot."""

    name = "oracle"

    def __init__(self, driver, truth):
        super().__init__(driver)
        self.truth = truth

    def observe(self, resting: bool) -> None:
        self._bumpers()

    def pose(self) -> tuple[float, float, float]:
        p = self.truth.pose()
        return (p[0], p[1], p[2])
