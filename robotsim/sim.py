"""One robot in a room of its own: :class:`Simulation`, a :class:`robotsim.body.Robot` with its own
:class:`robotsim.world.World`, stepped at a fixed rate.

This is the interface the tests and the tools talk to; controllers, robotsim's own runs' and the bridge's,
talk to a :class:`robotsim.interface.RobotDriver` on it (:mod:`robotsim.driver`)::

    sim = Simulation(room, SimConfig(), seed=7)
    sim.drive.set_wheel_speeds(0.2, 0.2)         # m/s targets, left and right
    sim.step(n_ticks=6)                          # or sim.step(duration=0.1)
    sim.pose(), sim.drive.odometry()             # ground truth / dead reckoning, Pose(x, y, theta)
    sim.bumpers.reported(), sim.rays.ranges()    # (left, right) bools; Ranges(world N/E/S/W, fan)
    sim.cell_dirt(), sim.time                    # (10, 10) dirty fraction, row 0 north; seconds

A robot's parts are read and commanded through their own calls (``sim.drive``, ``sim.bumpers``,
``sim.rays``, ``sim.gyro``, ``sim.brush``, ``sim.dirt_sensor``: :class:`robotsim.body.Robot`).

Several robots sharing a room are a :class:`robotsim.world.World` of several; each of its ``robots`` is
read and driven as a Simulation is.

Timing: one *tick* is ``dt`` (1/60 s); each tick runs ``substeps`` pymunk
steps (2, so physics runs at 120 Hz). Wheel slew, odometry and the control
body are updated per tick; controllers act every ``control_every`` ticks
(20 Hz); the brush is stamped along the straight chord between control
ticks. See docs/ROBOTSIM.md for why these rates.

A living room (docs/MAPS.md: ``movers``, ``displaced``) adds, per episode,
the map's furniture moved by a seeded draw (``sim.world.arranged``;
``sim.room`` stays the map, whose floor the dirt and coverage are counted on)
and its moving obstacles (``sim.world.movers``, :mod:`robotsim.living`).
"""

from __future__ import annotations

from robotsim.body import Robot
from robotsim.config import SimConfig
from robotsim.room import Pose, Room
from robotsim.world import World


class Simulation(Robot):
    """One robot vacuum in a room of its own: a :class:`World` of one robot, this one (``sim.world``).

    Everything a robot offers (:class:`robotsim.body.Robot`); :meth:`step` and
    :meth:`reset` act on its world. ``start`` None: the map's start.
    """

    def __init__(self, room: Room, config: SimConfig | None = None, seed=None, start: Pose | None = None):
        World(room, config, starts=[start], seed=seed, robots=[self])
