"""Ground truth of a simulated episode: the one door to what the simulator knows and a robot does not.

:func:`robotsim.driver.make_sim_driver` (and :func:`robotsim.fleet.make_fleet`, per robot) hands out a
:class:`GroundTruth` beside the driver; the driver itself reports nothing true. What may go through it:

- scoring: the true pose, cells, dirt, coverage, bumps, path, collisions, the cells movers and other
  robots hold (``transfer``'s scores; in the bridge through ``discretizer.scoring.TruthScore``, which fills
  ``PhysicsCoverageEnv``'s ``info`` and record), and :meth:`GroundTruth.sim_view`
  for robotsim's coverage recorders (``robotsim.metrics.CoverageRecorder``, ``CoverageTracker``);
- pictures: :meth:`GroundTruth.sim_view` for robotsim's renderer (``robotsim.render.Renderer.frame``);
- the experimenter's hand: :meth:`GroundTruth.teleport` (a kidnapping, ``discretizer.app.transfer.kidnap``);
- the ``oracle`` estimator, labelled as the upper bound it is (``discretizer.localisation.estimators``).

The control path (controllers, the loop, localisers, beliefs, primitives) never reads it:
``tests/discretizer/test_honest_robot.py`` runs the agent with and without it and gets the same actions, and
``tests/robotsim/test_loop.py`` runs a classic controller on the driver interface alone.

Reading it never changes the simulation: the dirt figures are those of the
last brush stamp (at most one control period old), where
``Simulation.cell_dirt()`` would first stamp the brush up to the present and
so move the dirt the robot's sensor later reports.
"""

from __future__ import annotations

import numpy as np

from basekit.cells import DIRECTIONS
from robotsim.room import Pose


class GroundTruth:
    """What the simulator knows and a robot does not: true pose, the dirt raster, coverage, overlap."""

    def __init__(self, sim):
        self._sim = sim

    @property
    def time(self) -> float:
        """Simulated seconds since reset."""
        return self._sim.time

    @property
    def trail(self) -> list[tuple[float, float]]:
        """True positions at every control tick (the recent ones in a long episode)."""
        return self._sim.brush.trail

    @property
    def room(self):
        """The room the robot is in."""
        return self._sim.room

    def pose(self) -> Pose:
        """The true pose in the room frame (theta not wrapped)."""
        return self._sim.pose()

    def cell_dirt(self) -> np.ndarray:
        """(10, 10) fraction of each cell's floor still dirty, row 0 north (0 for cells with no floor)."""
        return self._sim.world.dirt.cell_dirt()

    def cell_states(self) -> np.ndarray:
        """(10, 10) ternary cell codes (``basekit.cells``), row 0 north, as ``Simulation.cell_states``."""
        return self._sim.cell_states()

    def dirt_raster(self) -> np.ndarray:
        """A copy of the dirt raster (row 0 SOUTH, values in [0, 1], 0 off the floor)."""
        return self._sim.world.dirt.dirt.copy()

    def coverage(self) -> float:
        """Fraction of the reachable floor this robot's brush has passed over."""
        return self._sim.brush.reach_visited / self._sim.n_reachable

    def room_coverage(self) -> float:
        """Fraction of the reachable floor any robot's brush has passed over (this one's, when it is alone)."""
        return self._sim.world.dirt.reach_visited / self._sim.n_reachable

    @property
    def robot_collisions(self) -> int:
        """Contact onsets of this robot's body with another robot's."""
        return self._sim.robot_collisions

    def penetration(self) -> float:
        """How deep (m) the body overlaps the nearest wall or obstacle now (0 if none)."""
        return self._sim.penetration()

    def world_ranges(self) -> tuple[float, float, float, float]:
        """True distances along the world's N, E, S, W axes whatever the heading (no noise, no dropout):
        no real sensor gives these."""
        rm = self._sim.range_max
        return tuple(self._sim.rays.cast_rays([d.heading for d in DIRECTIONS], rm))

    @property
    def world_range_max(self) -> float:
        """Reach of :meth:`world_ranges`; a ray that hits nothing reads this."""
        return self._sim.range_max

    def teleport(self, x: float, y: float, theta: float) -> None:
        """Carry the robot to a new pose unknown to it (a kidnapping; see ``Simulation.carry_to``)."""
        self._sim.carry_to(x, y, theta)

    def mover_paths(self) -> list:
        """The scripts of this episode's moving obstacles (``.position(t)``, wanders seeded), for a grid counterpart."""
        movers = self._sim.world.movers
        return [] if movers is None else list(movers.paths)

    def moving_obstacles(self) -> list[tuple[float, float, float]]:
        """Where the things the map does not hold stand now, as (x, y, r) discs bounding them: the moving
        obstacles (a box by its half-diagonal) and the other robots of the room (scoring only)."""
        sim = self._sim
        out = []
        if sim.world.movers is not None:
            for mover, (x, y) in zip(sim.world.movers.movers, sim.world.movers.positions()):
                hx, hy = mover.half_extent
                r = hx if getattr(mover.footprint, "r", None) is not None else (hx * hx + hy * hy) ** 0.5
                out.append((float(x), float(y), float(r)))
        for other in sim.world.robots:
            if other is not sim:
                p = other.pose()
                out.append((float(p.x), float(p.y), float(other.config.robot.radius)))
        return out

    def sim_view(self):
        """The simulated robot itself (a :class:`robotsim.body.Robot`), for robotsim's renderer and coverage
        recorders: pictures and scoring only, never a control input."""
        return self._sim

    @property
    def bump_count(self) -> int:
        """Bumper contact onsets so far, before missed-bump noise."""
        return self._sim.bumpers.bump_count

    @property
    def path_length(self) -> float:
        """Length of the centre's path so far (m, chords at the control rate)."""
        return self._sim.brush.path_length
