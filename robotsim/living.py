"""Moving obstacles in the physics: pymunk kinematic bodies that follow their scripts and wait for the robot.

Each mover of the map (``robotsim.movers``) is a kinematic body whose shapes
are in the obstacle collision category, so the robot's body collides with it
and its bumper fires on it exactly as on furniture, and pymunk's segment
queries see it. Every tick its velocity is set so that it reaches the next
point of its script at the end of the tick (its position is never written
after the start, which would defeat contact resolution).

The waiting rule (a person stops for a robot vacuum): a mover advances only
if, at its next point, it would stay at least :data:`MOVER_CLEARANCE` from
the robot's body, or if that step takes it farther from the robot. Otherwise
it stands still for the tick and its script's clock stops, so it resumes the
script where it paused (it runs late by the time it waited). A mover
therefore never pushes the robot, and cannot squeeze it into a wall. After
:data:`PATIENCE_S` of standing it turns back: its clock runs backwards (it
retraces its script) until it has to wait that long again, or reaches the
script's start. Without that, a person at the mouth of a dead end and a robot
inside it wait for each other for ever. Movers pass through furniture and
each other (the map's paths are meant to keep to the floor).
"""

from __future__ import annotations

import numpy as np
import pymunk

from basekit.errors import InputError
from robotsim.pmfast import body_get_position, body_set_velocity
from robotsim.room import CATEGORY_OBSTACLE, COLLISION_OBSTACLE
from robotsim.shapes import Circle

MOVER_CLEARANCE = 0.01
"""Gap (m) a mover keeps from the robot's body: more than the robot travels in one tick (0.35 m/s / 60 Hz)."""
PATIENCE_S = 3.0
"""Seconds a mover stands waiting for the robot before it turns back along its script."""
START_SEARCH_S = 120.0
"""How far along its script a mover that would start on the robot is moved until it is clear (s)."""


class MovingObstacles:
    """The movers of one episode in one pymunk space: bodies, script clocks, the geometry range sensors see.

    ``seed`` (a SeedSequence) gives each mover its own child, used by a wander only.
    """

    def __init__(self, space: pymunk.Space, movers, seed: np.random.SeedSequence, robots_xy, robot_radius: float,
                 source: str = ""):
        self.movers = tuple(movers)
        self.paths = [m.path(s) for m, s in zip(self.movers, seed.spawn(len(self.movers)))]
        """Where each mover's script puts it at time t (``.position(t)``): the grid counterpart's scripts."""
        self.reach = robot_radius + MOVER_CLEARANCE
        self.clocks = [0.0] * len(self.movers)
        """Each mover's script time (s): the episode's time less the time it waited (and walked back)."""
        self.directions = [1.0] * len(self.movers)
        """+1 while a mover's script runs forwards, -1 while it retraces it."""
        self._standing = [0] * len(self.movers)
        self.waited_ticks = [0] * len(self.movers)
        """Ticks each mover has stood waiting for the robot."""
        self.bodies: list[pymunk.Body] = []
        for i, (mover, path) in enumerate(zip(self.movers, self.paths)):
            self.clocks[i] = self._clear_start(i, robots_xy, source)
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = path.position(self.clocks[i])
            shapes = mover.footprint.pymunk_shapes(body)
            for s in shapes:
                s.friction = 0.5
                s.elasticity = 0.0
                s.collision_type = COLLISION_OBSTACLE
                s.filter = pymunk.ShapeFilter(categories=CATEGORY_OBSTACLE)
            space.add(body, *shapes)
            self.bodies.append(body)
        self._rows = [(i, mover.clearance, path.position, body._body)
                      for i, (mover, path, body) in enumerate(zip(self.movers, self.paths, self.bodies))]

    def _clear_start(self, i: int, robots_xy, source: str) -> float:
        """The first script time from 0 (in 50 ms steps) at which mover i is clear of every robot's start."""
        return clear_start_time(self.movers[i], self.paths[i], robots_xy, self.reach, source)

    def advance(self, dt: float, robots_xy) -> None:
        """Set every mover's velocity for the coming tick of ``dt`` seconds (the waiting rule above, for every
        robot of ``robots_xy``, their centres now)."""
        # Once per tick for every mover: one pass over flat lists, positions and velocities straight through
        # chipmunk (robotsim.pmfast), the same arithmetic and the same calls of each path and clearance as
        # _may_step's, in the same order.
        patience = int(round(PATIENCE_S / dt))
        reach = self.reach
        clocks, directions, standing, waited = self.clocks, self.directions, self._standing, self.waited_ticks
        robots = [(xy[0], xy[1]) for xy in robots_xy]
        for i, clearance, position, cp in self._rows:
            p = body_get_position(cp)
            px, py = p.x, p.y
            t = clocks[i] + directions[i] * dt
            if t < 0.0:  # back at the script's start: forwards again
                directions[i] = 1.0
                t = clocks[i] + dt
            there = position(t)
            here = (px, py)
            for xy in robots:
                gap = clearance(there, xy)
                if not (gap >= reach or gap > clearance(here, xy)):
                    break
            else:
                nx, ny = there
                body_set_velocity(cp, ((nx - px) / dt, (ny - py) / dt))
                clocks[i] = t
                standing[i] = 0
                continue
            body_set_velocity(cp, (0.0, 0.0))
            waited[i] += 1
            standing[i] += 1
            if standing[i] >= patience:
                directions[i] = -directions[i]
                standing[i] = 0

    def _may_step(self, mover, here, there, robot_xy) -> bool:
        gap = mover.clearance(there, robot_xy)
        return gap >= self.reach or gap > mover.clearance(here, robot_xy)

    def positions(self) -> list[tuple[float, float]]:
        """Every mover's centre now (m)."""
        return [(b.position.x, b.position.y) for b in self.bodies]

    def placed(self) -> list:
        """Every mover's footprint where it stands now (``robotsim.shapes`` in the room frame)."""
        return [m.placed(p) for m, p in zip(self.movers, self.positions())]

    def geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """(segments (n, 4), discs (m, 3)) where the movers stand now, for ``Robot.rays.add_moving_geometry``.

        A box's outline runs counter-clockwise, so the floor is on each edge's right (``robotsim.raycast``).
        """
        segs, discs = [], []
        for shape in self.placed():
            if isinstance(shape, Circle):
                discs.append((shape.x, shape.y, shape.r))
            else:
                pts = shape.outline()  # counter-clockwise for an unrotated rectangle
                segs.extend((*pts[k], *pts[(k + 1) % len(pts)]) for k in range(len(pts)))
        return np.asarray(segs, dtype=np.float64).reshape(-1, 4), np.asarray(discs, dtype=np.float64).reshape(-1, 3)


def clear_start_time(mover, path, robots_xy, reach: float, source: str) -> float:
    """The first script time from 0 (in 50 ms steps) at which ``mover`` on ``path`` is ``reach`` clear of every
    robot's start; an InputError when it is not within :data:`START_SEARCH_S`."""
    for k in range(int(START_SEARCH_S / 0.05) + 1):
        t = 0.05 * k
        at = path.position(t)
        if all(mover.clearance(at, xy) >= reach for xy in robots_xy):
            return t
    raise InputError(f"{mover.name!r} stays on the robot's start for {START_SEARCH_S:g} s", source, "movers")


def check_movers_clear(room, robots_xy, robot_radius: float) -> None:
    """Before anything runs: each mover with a scripted path clears every robot's start within
    :data:`START_SEARCH_S`, as :class:`MovingObstacles` will require; a wander (whose legs depend on the
    episode's seed) has somewhere in its region clear of every start."""
    from robotsim.movers import Wandering

    reach = robot_radius + MOVER_CLEARANCE
    for i, mover in enumerate(room.movers):
        if not isinstance(mover.motion, Wandering):
            clear_start_time(mover, mover.path(None), robots_xy, reach, room.source)
            continue
        # The clearance is a convex function of the mover's centre, so it is largest at a corner of the region.
        x0, y0, x1, y1 = mover.motion.region
        corners = ((x0, y0), (x0, y1), (x1, y0), (x1, y1))
        for xy in robots_xy:
            if all(mover.clearance(c, xy) < reach for c in corners):
                raise InputError(f"{mover.name!r} can never leave the robot's start ({xy[0]:g}, {xy[1]:g}): "
                                 f"everywhere in its region it comes within {reach:g} m of the robot's centre",
                                 room.source, f"movers[{i}].wander.region")
