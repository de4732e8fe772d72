"""Pose estimates for the control loop: Monte Carlo localisation, dead reckoning, or the oracle.

Each estimator is ticked once per control period with ``observe(resting)`` and
then answers ``sense()``: a :class:`robotsim.loop.Observation`, the one every
controller reads, with the estimate as its ``pose``. The
honest ones read only the driver (:class:`robotsim.interface.RobotDriver`),
through the fused odometry (:class:`~discretizer.localisation.odometry.FusedOdometry`):

- ``MCLEstimator``: the driver's scans and bumpers handed to a
  :class:`~discretizer.localisation.localiser.MonteCarloLocaliser`, which
  holds the update gate and the pose carry: while the robot moves a scan is
  taken when the localiser's gate says so, and once each time the robot
  comes to rest.
- ``OdometryEstimator``: dead reckoning from the known start pose.

``OracleEstimator`` reads the simulator's ground truth: the labelled upper
bound, never a localiser.
"""

from __future__ import annotations

import math

from discretizer.localisation.odometry import FusedOdometry
from robotsim.loop import Observation
from robotsim.noise import compose_pose as compose
from robotsim.room import Pose

ESTIMATORS = ("mcl", "odometry")


class _DriverEstimator:
    """Shared tick bookkeeping: bumpers, fused odometry and the rest flag."""

    def __init__(self, driver):
        self.driver = driver
        self.odom = FusedOdometry(driver)
        self.bumped = False
        self.bumpers = (False, False)
        self.settled = True
        self.last_scans: dict = {}
        self.newest_scans: dict = {}
        """Per range sensor, the newest scan the driver has given (:meth:`newest`)."""
        self._pending: dict = {}  # per range sensor, its newest scan the filter has not taken yet
        self.updates = 0
        o = driver.odometry()
        self._counts = (o.left, o.right, driver.time)  # encoder counts when the wheel speeds were last read

    def _bumpers(self) -> None:
        self.bumpers = self.driver.bumpers()
        self.bumped = self.bumpers[0] or self.bumpers[1]

    def sense(self, seen=None) -> Observation:
        """The observation a controller acts on now: the bumpers of the last period, the estimate as ``pose``,
        whether it is settled, ``seen`` (room-frame points of obstacles the map lacks); the driver's odometry and
        wheel speeds read when first asked for, no fan."""
        return Observation(self.driver.time, self.bumpers, self._odometry, self._wheel_speeds, (), self.pose(),
                           self.settled, seen)

    def _odometry(self) -> Pose:
        o = self.driver.odometry()
        return Pose(o.x, o.y, o.theta)

    def _wheel_speeds(self) -> tuple[float, float]:
        # Since the previous read (every observation's, for a controller that reads them each time).
        d = self.driver
        o = d.odometry()
        left, right, t0 = self._counts
        self._counts = (o.left, o.right, d.time)
        dt = d.time - t0
        return ((o.left - left) / dt, (o.right - right) / dt) if dt > 0 else (0.0, 0.0)

    def look(self) -> None:
        """Take the new scans into ``last_scans`` without filtering them: for what the robot sees while it stands
        waiting, when the filter (at rest, already settled) would take none."""
        self._take_scans()

    def _pull(self) -> None:
        """The driver's new scans into the ones the filter has not taken yet, and into ``newest_scans``."""
        for r in self.driver.spec.rangers:
            s = self.driver.scan(r.name)
            if s is not None:
                self._pending[r.name] = s
                self.newest_scans[r.name] = s

    def newest(self) -> dict:
        """Per range sensor, its newest scan, whether or not the filter has taken it (the filter takes one only when
        the robot has moved far enough; a follower steering by what the lidar sees wants every one). Asking changes
        nothing the filter or ``last_scans`` get."""
        self._pull()
        return self.newest_scans

    def _take_scans(self) -> list:
        self._pull()
        scans = []
        for r in self.driver.spec.rangers:
            s = self._pending.pop(r.name, None)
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

    def pose_at(self, stamp: float) -> tuple[float, float, float]:
        """The estimate at ``stamp`` (a scan's), from the odometry then."""
        return compose(self.start, self.odom.at(stamp))


class MCLEstimator(_DriverEstimator):
    """Monte Carlo localisation on the known map, gated on motion as AMCL is (the gate is the localiser's).

    A driver with a radio (``driver.radio``, a :class:`robotsim.interface.Radio`) makes the robot one of a
    team: it broadcasts its estimate ``radio.spec.rate_hz`` times a second (with ``heading_for``, the cell
    it is driving to, which the control loop sets) and its localiser leaves out the beams that end on a
    teammate's believed body (:class:`~discretizer.localisation.teammates.Teammates`).
    """

    name = "mcl"

    def __init__(self, driver, localiser):
        super().__init__(driver)
        self.loc = localiser
        self.loc.begin(self.odom.pose)
        self._rest_since = None
        self._pose = None
        self._held = False  # the bumper was pressed at the last period, and the localiser wants its release
        self.heading_for: tuple[int, int] | None = None
        radio = getattr(driver, "radio", None)
        self.team = None
        if radio is not None:
            from discretizer.localisation.teammates import Teammates

            self.team = Teammates(radio, radio.robot, driver.spec.max_wheel_speed)
            self._tell_period = 1.0 / radio.spec.rate_hz
            self._next_tell = -math.inf

    def _tell(self) -> None:
        from robotsim.interface import TeammateMessage

        x, y, th = self.pose()
        self.team.tell(TeammateMessage(self.team.me, self.driver.time, x, y, th, self.loc.spread()[0],
                                       self.driver.spec.radius, self.heading_for))

    def _update(self, scans) -> bool:
        updated = False
        for s in scans:
            # The filter is told the fused odometry at the scan's stamp; the scan's own (encoder) odometry
            # would mix frames.
            updated |= bool(self.loc.update(s, self.odom.at(s.stamp), self.team))
        if updated:
            self.updates += 1
        return updated

    def observe(self, resting: bool) -> None:
        if self.team is None:
            self._observe(resting)
            return
        # The teammates' newest word before the filter's update; this robot's own estimate after it.
        self.team.hear()
        self._observe(resting)
        if self.driver.time >= self._next_tell - 1e-9:
            self._next_tell = self.driver.time + self._tell_period
            self._tell()

    def _observe(self, resting: bool) -> None:
        self.odom.update()
        self._pose = None
        bumpers = self.bumpers = self.driver.bumpers()  # self._bumpers(), written out: once a tick
        self.bumped = bumpers[0] or bumpers[1]
        odom = self.odom.pose
        if self.bumped or self._held:
            self.loc.bump(*self.bumpers, odom)  # with MCLConfig.bump_onset, the release too (the next press counts)
        self._held = self.bumped and self.loc.config.bump_onset
        if resting:
            if self._rest_since is None:
                self._rest_since = self.driver.time
                self.settled = False
            if not self.settled:
                fresh = [s for s in self._take_scans() if s.stamp >= self._rest_since - 1e-9]
                if fresh:
                    self._update(fresh)
                    self.settled = True
            return
        self._rest_since = None
        self.settled = True
        if self.loc.wants_update(odom):
            scans = self._take_scans()
            if scans:
                self._update(scans)

    def pose(self) -> tuple[float, float, float]:
        # Asked several times a tick (the primitive, the belief, the percept): computed once.
        if self._pose is None:
            self._pose = self.loc.pose(self.odom.pose)
        return self._pose

    def pose_at(self, stamp: float) -> tuple[float, float, float]:
        """The estimate at ``stamp`` (a scan's): the filter's pose carried by the odometry then, so a scan taken
        during a turn is placed where the robot stood when it was taken."""
        return self.loc.pose(self.odom.at(stamp))


class OracleEstimator(_DriverEstimator):
    """The labelled upper bound: the simulator's true pose. Not available on a real robot."""

    name = "oracle"

    def __init__(self, driver, truth):
        super().__init__(driver)
        self.truth = truth

    def observe(self, resting: bool) -> None:
        bumpers = self.bumpers = self.driver.bumpers()  # self._bumpers(), written out: once a tick
        self.bumped = bumpers[0] or bumpers[1]

    def pose(self) -> tuple[float, float, float]:
        p = self.truth.pose()
        return (p[0], p[1], p[2])
