"""Monte Carlo localisation on the known map: the update gate and the map -> odom pose carry (nav2 AmclNode's part).

The localiser holds the three parts (the motion model, the likelihood-field
sensor model, the particle filter) and decides when they run:

- **The update gate** (``update_min_d``, ``update_min_a``): a scan taken
  while moving is used once the odometry has moved that far since the last
  filter event (:meth:`MonteCarloLocaliser.wants_update`); a scan from rest
  is used when the caller says so. Every update first moves the particles
  by the odometry since they last moved (the motion model), then weighs
  them (the sensor model). A pressed bumper weighs them too; before it, the
  particles are moved only if the same gate has passed since they last moved.
- **The pose carry** (AMCL's map -> odom transform): after each filter event
  the estimate is anchored at the event's odometry, and between events the
  pose is that anchor moved on by the odometry since
  (:meth:`MonteCarloLocaliser.pose`). The anchor is the filter's estimate;
  when the filter took it at other odometry than the event's (a bump or a
  scan without an echo: the particles moved, the estimate was not taken
  again) it is first moved there by the noise-free odometry increment.

Only interface types come in (:class:`robotsim.interface.Scan`, odometry as
(x, y, theta) in the odometry frame, :class:`~robotsim.interface.HardwareSpec`)
and plain arrays: nothing here reads the simulator or its truth.
"""

from __future__ import annotations

import math

import numpy as np

from discretizer.localisation.config import MCLConfig
from discretizer.localisation.field import LikelihoodField
from discretizer.localisation.motion_model import motion_increment
from discretizer.localisation.particle_filter import ParticleFilter
from discretizer.localisation.sensor_model import LikelihoodFieldModel
from robotsim.interface import HardwareSpec, Scan
from robotsim.noise import PoseFrame, compose_increment, odometry_increment, wrap_angle


def _odom_pose(odom) -> tuple[float, float, float]:
    """(x, y, theta) of an odometry reading (an :class:`~robotsim.interface.Odometry` or any 3+ sequence)."""
    if type(odom) is tuple and len(odom) == 3:
        # The fused odometry's own pose, read several times a tick: three floats already, only checked.
        x, y, theta = odom
        if type(x) is float and type(y) is float and type(theta) is float and (
                -_INF < x < _INF and -_INF < y < _INF and -_INF < theta < _INF):
            return odom
    pose = x, y, theta = (float(odom[0]), float(odom[1]), float(odom[2]))
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
        raise ValueError(f"odometry must be finite, got {pose}")
    return pose


_INF = math.inf


class MonteCarloLocaliser:
    """A particle filter on the known map's likelihood field; feed it odometry, scans and bumpers.

    ``field`` is the map (:class:`~discretizer.localisation.field.LikelihoodField`),
    ``spec`` the robot's data sheet (its radius bounds where a robot can
    stand and places the bumpers). ``initial_pose`` None means a global prior
    (uniform over the free configuration space); otherwise a Gaussian of
    ``initial_sigma`` (sx, sy, stheta) around it. Particles live in the map
    frame; the odometry frame's origin is irrelevant (only increments are used).

    Use: :meth:`begin` with the first odometry; then, each tick, :meth:`wants_update`
    (the gate) before :meth:`update` with a scan and the odometry at its stamp,
    :meth:`bump` when a bumper fired, and :meth:`pose` for the estimate now.
    """

    def __init__(self, field: LikelihoodField, spec: HardwareSpec, config: MCLConfig | None = None, seed=0,
                 initial_pose: tuple[float, float, float] | None = None,
                 initial_sigma: tuple[float, float, float] = (0.05, 0.05, math.radians(5.0))):
        self.field = field
        self.spec = spec
        self.config = (config or MCLConfig()).validate()
        if spec.radius >= field.max_distance:
            raise ValueError(f"robot radius {spec.radius} m must be below the field's max_distance")
        self.sensor = LikelihoodFieldModel(field, spec, self.config)
        self.filter = ParticleFilter(self.sensor, spec.radius, self.config, seed)
        self._odom_particles: tuple[float, float, float] | None = None
        """The odometry the particles stand at (the motion model has been applied up to it)."""
        self._odom_latest: tuple[float, float, float] | None = None
        self._estimate_odom: tuple[float, float, float] | None = None
        """The odometry the particles stood at when the filter last took its estimate."""
        self._anchor = self._anchor_odom = self._gate_from = None
        self._pressed = (False, False)  # the bumper switches at the last bump() (MCLConfig.bump_onset)
        self._checked = None
        """The last odometry tuple :func:`_odom_pose` passed as it stands (the gate and the estimate read the same
        one every tick: checked once)."""
        if initial_pose is None:
            self.reset_global()
        else:
            self.reset(initial_pose, initial_sigma)

    # ---------------------------------------------------------------- the filter's state, read through

    @property
    def particles(self) -> np.ndarray:
        return self.filter.particles

    @particles.setter
    def particles(self, value) -> None:
        self.filter.particles = value

    @property
    def weights(self) -> np.ndarray:
        return self.filter.weights

    @weights.setter
    def weights(self, value) -> None:
        self.filter.weights = value

    @property
    def recoveries(self) -> int:
        """Updates at which particles were injected because the likelihood collapsed (a kidnap takes a few)."""
        return self.filter.recoveries

    @property
    def updates(self) -> int:
        """Sensor updates done."""
        return self.filter.updates

    def spread(self) -> tuple[float, float]:
        """(position std in m, heading std in rad) of the weighted particle cloud."""
        return self.filter.spread()

    def estimate(self) -> tuple[float, float, float]:
        """The filter's own estimate at its last weighting (AMCL's heaviest cluster), not carried by odometry."""
        return self.filter.estimate

    # ---------------------------------------------------------------- priors

    def reset(self, pose: tuple[float, float, float], sigma: tuple[float, float, float]) -> None:
        """Particles drawn from a Gaussian of std ``sigma`` (sx, sy, stheta) around ``pose``, standing at the
        latest odometry (odometry not yet applied is dropped)."""
        self.filter.reset(pose, sigma)
        self._after_reset()

    def reset_global(self) -> None:
        """Particles uniform over the free configuration space; the next update picks the best of many."""
        self.filter.reset_global()
        self._after_reset()

    def _after_reset(self) -> None:
        self._odom_particles = self._estimate_odom = self._odom_latest
        if self._odom_latest is not None:
            self._anchor_at(self._odom_latest)

    # ---------------------------------------------------------------- the gate and the carry

    def _gate_passed(self, since, odom) -> bool:
        """The one update gate: ``update_min_d`` metres or ``update_min_a`` radians of odometry from ``since``."""
        c = self.config
        return math.hypot(odom[0] - since[0], odom[1] - since[1]) >= c.update_min_d or abs(
            odom[2] - since[2]) >= c.update_min_a

    def _anchor_at(self, odom, gate: bool = True) -> None:
        """Anchor the pose carry at ``odom``: the filter's estimate, moved there by the noise-free increment
        from the odometry it was taken at (``gate``: the update gate restarts there too)."""
        pose = self.filter.estimate
        if self._estimate_odom is not None and odom != self._estimate_odom:
            pose = compose_increment(pose, odometry_increment(self._estimate_odom, odom))
        self._anchor = PoseFrame((pose[0], pose[1], wrap_angle(pose[2])))
        self._anchor_odom = PoseFrame(odom)
        if gate or self._gate_from is None:
            self._gate_from = odom

    def _odom(self, odom) -> tuple[float, float, float]:
        """:func:`_odom_pose` of ``odom``, remembered for the same tuple (tuples do not change)."""
        if odom is self._checked:
            return odom
        pose = _odom_pose(odom)
        if pose is odom:
            self._checked = odom
        return pose

    def _take(self, odom) -> tuple[float, float, float]:
        pose = self._odom(odom)
        self._odom_latest = pose
        if self._odom_particles is None:  # the first odometry: the particles and the estimate stand there
            self._odom_particles = self._estimate_odom = pose
            self._anchor_at(pose)
        return pose

    def _move_to(self, odom) -> None:
        """The motion model, from the odometry the particles stand at to ``odom``."""
        if odom == self._odom_particles:
            return
        self.filter.move(motion_increment(self._odom_particles, odom))
        self._odom_particles = odom

    def begin(self, odom) -> None:
        """The odometry when localising starts: the particles and the estimate stand there."""
        self._take(odom)

    def wants_update(self, odom) -> bool:
        """The update gate: has the odometry moved far enough since the last filter event for a scan to count?"""
        if self._anchor_odom is None:
            return False
        return self._gate_passed(self._gate_from, self._odom(odom))

    def update(self, scan: Scan, odom=None, teammates=None) -> bool:
        """Move the particles to ``odom`` (the odometry at the scan's stamp; default ``scan.odometry``), weigh
        them by the scan, resample or recover when due, and anchor the pose there. ``teammates``
        (:class:`~discretizer.localisation.teammates.Teammates`): leave out the beams ending on their bodies.
        Returns whether the sensor model ran (a scan with no echo, or only masked ones, moves the particles only)."""
        if odom is None:
            odom = scan.odometry
            if odom is None:
                raise ValueError(f"scan {scan.sensor!r} carries no odometry and none was given")
        pose = self._take(odom)
        self._move_to(pose)
        angles, ranges = self.sensor.beams(scan)
        mask = None
        if teammates is not None and len(ranges):
            mask = teammates.mask(self.pose(pose), angles, ranges, scan.stamp)
        ran = len(ranges) > 0 and self.filter.observe(angles, ranges, scan.range_max, mask)
        if ran:
            self._estimate_odom = self._odom_particles
        self._anchor_at(pose)
        return ran

    def bump(self, left: bool, right: bool, odom) -> None:
        """Bumper switches at ``odom`` as evidence: a pressed side means an obstacle touches that half of the
        front arc.

        With ``MCLConfig.bump_onset`` only a switch that has closed since the last call weighs (a call with both
        open marks the release), and the scans' update gate is not restarted.

        Particles whose map has nothing within ``bump_tolerance`` of a pressed
        side's arc (at the body radius) are down-weighted by
        ``bump_unexplained_weight``. An unpressed bumper is ignored: the switch
        may have missed (bump_miss), and "nothing touching" is true of almost
        every pose the filter holds, so it would carry next to no information.
        """
        pose = self._take(odom)
        if self.config.bump_onset:
            # Evidence once per closing switch (held pressed, it says nothing new), and the scans' gate left alone.
            closed = (left and not self._pressed[0], right and not self._pressed[1])
            self._pressed = (left, right)
            if not (closed[0] or closed[1]):
                return
            left, right = closed
        if self._gate_passed(self._odom_particles, pose):
            self._move_to(pose)
        if self.filter.bump(self.sensor.bump_explained(self.filter.particles, left, right)):
            self._estimate_odom = self._odom_particles
        self._anchor_at(pose, gate=not self.config.bump_onset)

    def pose(self, odom) -> tuple[float, float, float]:
        """The pose estimate at odometry ``odom``: the anchor moved on by the odometry since (map -> odom)."""
        if self._anchor is None:
            self.begin(odom)
        x, y, th = self._odom(odom)
        return self._anchor_odom.carry(self._anchor, x, y, th)
