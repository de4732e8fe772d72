"""The robot vacuum's body: a circular differential-drive base with a front bumper.

Drive model (pymunk's ``examples/tank.py`` pattern): the robot is a dynamic
body tied to a kinematic *control body* by a PivotJoint and a GearJoint,
both with ``max_bias = 0`` (they match velocities, never yank positions) and
a bounded ``max_force`` (the tyres' friction circle: mu * m * g). Each tick
the control body is given the velocity the wheels ask for, along the robot's
heading, so the robot follows it unless something pushes back harder than
the tyres can grip. Contacts therefore win against the motors, the robot
never slides sideways in free driving, and its velocity is never
overwritten.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from basekit.errors import InputError
from robotsim.interface import BODY_LIMITS, MAX_BEAMS, MAX_RANGE_M
from robotsim.pmfast import arbiter_contact_points, body_world_to_local
from robotsim.room import (
    CATEGORY_BUMPER,
    CATEGORY_OBSTACLE,
    CATEGORY_ROBOT,
    COLLISION_BUMPER,
    COLLISION_ROBOT,
    Pose,
)

GRAVITY = 9.81


MAX_FAN_RAYS = MAX_BEAMS
"""Most range rays a robot may cast per scan: a 1/3-degree lidar; each ray is cast every control step."""
LIMITS = {
    **BODY_LIMITS,
    "mass": (0.01, 100.0, "kg"),
    "traction_mu": (0.001, 5.0, ""),
    "fan_range_max": (0.001, MAX_RANGE_M, "m"),
}
"""(smallest, largest, unit) of the robot's numbers: the body's (``robotsim.interface.BODY_LIMITS``, which a
data sheet shares) and the simulated robot's own (docs/LIMITS.md). Outside them the drive joints' forces or
the sensors' reach stop making sense (a mass of 1e300 made the physics NaN)."""
MAX_BUMPER_TRAVEL = 0.05
"""How far the bumper shell may stand proud of the body (m)."""


@dataclass(frozen=True)
class RobotConfig:
    """Physical parameters of the vacuum (SI units; defaults are a typical 34 cm robot)."""

    radius: float = 0.17
    """Body radius in metres."""
    mass: float = 3.5
    """Body mass in kilograms."""
    wheel_base: float = 0.235
    """Distance between the two drive wheels in metres."""
    max_wheel_speed: float = 0.35
    """Largest wheel ground speed in m/s (commands are clamped to it)."""
    max_wheel_accel: float = 1.0
    """Largest change of a wheel's speed in m/s^2 (the motor's slew limit)."""
    traction_mu: float = 0.6
    """Tyre friction coefficient; bounds the drive force at mu * m * g."""
    bumper_travel: float = 0.005
    """How far the bumper shell stands proud of the body (m): contacts within it trigger."""
    bumper_arc_deg: float = 150.0
    """Angular extent of the front bumper, centred on the heading (degrees).

    Less than 180 so that rubbing along a wall beside the robot does not
    read as a bump (a real bumper needs to be pushed in, not brushed)."""
    bumper_centre_deg: float = 15.0
    """Contacts within +/- this angle of the heading press both switches (degrees)."""
    brush_radius: float = 0.15
    """Radius of the disc the brush cleans, centred on the body (m)."""
    range_max: float | None = None
    """Reach of the four world-direction rays in m; None means 2 cells of the room."""
    fan_angles_deg: tuple[float, ...] = (-90.0, -45.0, 0.0, 45.0, 90.0)
    """Directions of the forward fan of range rays relative to the heading (degrees, left positive)."""
    fan_range_max: float = 1.0
    """Reach of the forward fan rays in m."""

    def validate(self, source: str = "robot") -> None:
        for name, (lo, hi, unit) in LIMITS.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"must be a positive number, got {v!r}", source, name)
            if not lo <= v <= hi:
                raise InputError(f"must be in [{lo:g}, {hi:g}]{' ' + unit if unit else ''} (docs/LIMITS.md), got {v!r}",
                                 source, name)
        for name, v in (("bumper_travel", self.bumper_travel), ("bumper_arc_deg", self.bumper_arc_deg),
                        ("bumper_centre_deg", self.bumper_centre_deg)):
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise InputError(f"must be a finite number, got {v!r}", source, name)
        if not 0 <= self.bumper_travel <= MAX_BUMPER_TRAVEL:
            raise InputError(f"must be in [0, {MAX_BUMPER_TRAVEL:g}] m, got {self.bumper_travel!r}", source,
                             "bumper_travel")
        if self.range_max is not None and not (isinstance(self.range_max, (int, float))
                                               and 0 < self.range_max <= MAX_RANGE_M):
            raise InputError(f"must be in (0, {MAX_RANGE_M:g}] m or None, got {self.range_max!r}", source,
                             "range_max")
        if self.brush_radius > self.radius:
            raise InputError("brush cannot be wider than the body", source, "brush_radius")
        if self.wheel_base > 2 * self.radius:
            raise InputError(f"the wheels ({self.wheel_base:g} m apart) must fit under the {self.radius:g} m body",
                             source, "wheel_base")
        if not 1 <= len(self.fan_angles_deg) <= MAX_FAN_RAYS:
            raise InputError(f"needs 1 to {MAX_FAN_RAYS} rays, got {len(self.fan_angles_deg)}", source,
                             "fan_angles_deg")
        for i, a in enumerate(self.fan_angles_deg):
            if not (isinstance(a, (int, float)) and math.isfinite(a) and -180 <= a <= 180):
                raise InputError(f"must be an angle in [-180, 180] degrees, got {a!r}", source, f"fan_angles_deg[{i}]")
        if not 0 < self.bumper_arc_deg <= 360:
            raise InputError("must be in (0, 360]", source, "bumper_arc_deg")
        if not 0 <= self.bumper_centre_deg <= self.bumper_arc_deg / 2:
            raise InputError(f"must be in [0, bumper_arc_deg / 2 = {self.bumper_arc_deg / 2:g}] degrees, got "
                             f"{self.bumper_centre_deg!r}", source, "bumper_centre_deg")


class RobotBody:
    """The pymunk side of the robot: body, shapes, drive joints, bumper contact state.

    :class:`robotsim.body.Robot` owns one and drives it; nothing else
    should write to these pymunk objects. The space's owner routes this
    bumper's contacts to :meth:`on_bumper`.
    """

    def __init__(self, space: pymunk.Space, config: RobotConfig, pose: Pose, index: int = 0):
        self.config = config
        self.space = space
        r = config.radius
        moment = pymunk.moment_for_circle(config.mass, 0.0, r)
        self.body = pymunk.Body(config.mass, moment)
        self.body.position = (pose.x, pose.y)
        self.body.angle = pose.theta
        self.shape = pymunk.Circle(self.body, r)
        # Low friction: the bumper is smooth plastic and slides along walls.
        self.shape.friction = 0.1
        self.shape.elasticity = 0.0
        self.shape.collision_type = COLLISION_ROBOT
        # Robots sharing a room push each other, and each one's bumper feels the others' bodies.
        self.shape.filter = pymunk.ShapeFilter(categories=CATEGORY_ROBOT,
                                               mask=CATEGORY_OBSTACLE | CATEGORY_ROBOT | CATEGORY_BUMPER)

        # The bumper: a sensor shell over the front arc, slightly larger than
        # the body so it touches first. A convex fan polygon; which switch a
        # contact presses is decided from the contact point (see on_bumper).
        rb = r + config.bumper_travel
        half = math.radians(config.bumper_arc_deg) / 2
        n = 12
        pts = [(0.0, 0.0)] + [
            (rb * math.cos(-half + 2 * half * i / n), rb * math.sin(-half + 2 * half * i / n)) for i in range(n + 1)
        ]
        self.bumper = pymunk.Poly(self.body, pts)
        self.bumper.sensor = True
        # One collision type per robot's bumper, so each robot's contacts go straight to it.
        self.bumper.collision_type = COLLISION_BUMPER if index == 0 else (COLLISION_BUMPER << 8) + index
        self.bumper.filter = pymunk.ShapeFilter(categories=CATEGORY_BUMPER, mask=CATEGORY_OBSTACLE | CATEGORY_ROBOT)

        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position = self.body.position
        self.control.angle = pose.theta
        grip = config.traction_mu * config.mass * GRAVITY
        self.pivot = pymunk.PivotJoint(self.control, self.body, (0, 0), (0, 0))
        self.pivot.max_bias = 0.0
        self.pivot.max_force = grip
        self.gear = pymunk.GearJoint(self.control, self.body, 0.0, 1.0)
        self.gear.max_bias = 0.0
        # Turning torque the tyres can transmit: the grip at each wheel times half the base.
        self.gear.max_force = grip * config.wheel_base / 2
        space.add(self.body, self.shape, self.bumper, self.control, self.pivot, self.gear)

        self._centre_cos = math.cos(math.radians(config.bumper_centre_deg))
        self.contact_left = False
        self.contact_right = False

    def on_bumper(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data) -> None:
        """Record which switch a contact of this robot's bumper (``arbiter.shapes[0]``) presses.

        The space's owner (:class:`robotsim.world.World`) makes it the pre-solve
        handler of this bumper's collision type, against walls, obstacles and other robots."""
        # Sensor shapes never push back; this only records which side is pressed.
        if self.contact_left and self.contact_right:
            return  # nothing more this tick could press
        # Straight to chipmunk (robotsim.pmfast): the contact points and world_to_local pymunk's
        # arbiter.contact_point_set and body.world_to_local read, without their Python objects.
        cps = arbiter_contact_points(arbiter._arbiter)
        n = cps.count
        if not n:
            return
        px = py = 0.0
        for i in range(n):
            q = cps.points[i].pointA
            px += q.x
            py += q.y
        local = body_world_to_local(self.body._body, (px / n, py / n))
        norm = math.hypot(local.x, local.y)
        if norm == 0.0:
            self.contact_left = self.contact_right = True
            return
        if local.x / norm >= self._centre_cos:
            self.contact_left = self.contact_right = True
        elif local.y > 0:
            self.contact_left = True
        else:
            self.contact_right = True
