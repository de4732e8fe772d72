"""The bridge's one door to ground truth: what a robot's run scores, read from what only the simulator knows.

:class:`TruthScore` is the only part of :class:`~discretizer.env_physics.PhysicsCoverageEnv` that holds the
robot's :class:`robotsim.truth.GroundTruth`: the true cells and the coverage of the cells dirty at reset, the
cells movers and teammates truly held, the coverage record and the truth-reading part of the step's ``info``.
The environment makes one when its robot has a ground truth (the simulator) and none for a robot without one
(a real robot, a log); nothing on the control path reads it, except the labelled ``oracle`` upper bound.
"""

from __future__ import annotations

import math

import numpy as np

from basekit.cells import CELL_COVERAGE, DIRTY, ternary_cells
from discretizer.sensing import belief_accuracy
from robotsim.metrics import FLOOR_COVERAGE
from robotsim.room import CELL_CLEARANCE

HELD_EVERY = 6  # control periods between samples of the cells moving things hold


class CellCoverage:
    """The paper's score in the physical room, from ground truth: the fraction of the cells dirty when it was
    made (but those in ``standing``, where the robots start, as on the grid) that are clean now, 1 if none was.

    ``truth``: the ground truth whose dirt is read; ``obstacles``: the room's grid version; ``threshold``: the
    sensing's dirty threshold. Every physics run's cell score is one of these (the agent's environment, the
    classic controllers beside it, fleets, the study).
    """

    def __init__(self, truth, obstacles: np.ndarray, threshold: float, standing=()):
        self.truth, self.obstacles, self.threshold = truth, obstacles, threshold
        self.start_dirty = self.true_cells() == DIRTY
        for cell in standing:
            self.start_dirty[tuple(cell)] = False

    def true_cells(self) -> np.ndarray:
        """The true ternary cells (``basekit.cells``): obstructed on the grid, dirty by the true dirt."""
        return ternary_cells(self.obstacles, self.truth.cell_dirt(), self.threshold)

    def counts(self, true: np.ndarray | None = None) -> tuple[int, int]:
        """(cleaned, present): the cells dirty at the start that are not dirty in ``true`` (default: now), and
        how many were dirty at the start."""
        true = self.true_cells() if true is None else true
        return int((self.start_dirty & (true != DIRTY)).sum()), int(self.start_dirty.sum())

    def __call__(self) -> float:
        cleaned, present = self.counts()
        return cleaned / present if present else 1.0


class TruthScore:
    """Scoring of one episode of one robot against its ground truth ``truth``.

    ``obstacles``: the room's grid version, ``dirty_threshold`` the sensing's, ``radius`` the robot's.
    :meth:`start` begins the score once the robot has taken its first reading; the coverage record
    (``robotsim.metrics.CoverageRecorder``) then samples the simulator's counters as :meth:`record` is called.
    """

    def __init__(self, truth, room, obstacles: np.ndarray, dirty_threshold: float, radius: float):
        self.truth = truth
        """The robot's ground truth: for scoring, pictures and the experimenter (``kidnap``), never control."""
        self.room = room
        self.obstacles = obstacles
        self.dirty_threshold = dirty_threshold
        self.radius = radius
        self._held: set = set()
        self._centres = None
        self.cells_cleaned = self.recorder = None

    def start(self, start_cell) -> None:
        """Begin the score with the robot standing in ``start_cell`` (not counted dirty, as on the grid)."""
        from robotsim.metrics import CoverageRecorder

        self.cells_cleaned = CellCoverage(self.truth, self.obstacles, self.dirty_threshold, (start_cell,))
        """The fraction of the cells dirty at reset that are clean now (a :class:`CellCoverage`)."""
        self.recorder = CoverageRecorder(self.truth.sim_view(), cells=self.cells_cleaned)

    def true_cells(self) -> np.ndarray:
        """The true ternary cells (``basekit.cells``): obstructed on the grid, dirty by the true dirt."""
        return ternary_cells(self.obstacles, self.truth.cell_dirt(), self.dirty_threshold)

    def info(self, est_pose, believed_cells: np.ndarray, cell) -> dict:
        """The truth-reading part of a step's ``info``, beside the estimate ``est_pose``, the believed cells and
        the believed ``cell`` (see ``PhysicsCoverageEnv``); clears the held cells."""
        true = self.true_cells()
        cleaned, present = self.cells_cleaned.counts(true)
        p = self.truth.pose()
        cx, cy = self.room.cell_center(*cell)
        return {"true_cells": true, "true_position": self.room.cell_of(p[0], p[1]),
                "held_cells": self.held_cells(),
                "localisation_error_m": float(math.hypot(p[0] - est_pose[0], p[1] - est_pose[1])),
                "cell_offset_m": float(math.hypot(p[0] - cx, p[1] - cy)),
                "belief_accuracy": belief_accuracy(believed_cells, true),
                CELL_COVERAGE: cleaned / present if present else 1.0, "cleaned": cleaned, "present": present,
                FLOOR_COVERAGE: self.truth.coverage()}

    def held_cells(self) -> list[tuple[int, int]]:
        """The cells a moving obstacle or another robot truly held at some time during the last primitive
        (sampled every HELD_EVERY control periods, and now): the robot's disc at the centre would touch it, so
        the dynamic grid too would refuse a move there. Cleared with each call."""
        self.note_held()
        cells = sorted(self._held)
        self._held = set()
        return cells

    def note_held(self) -> None:
        """Sample the cells the moving things hold now."""
        things = self.truth.moving_obstacles()
        if not things:
            return
        n = self.room.n_cells
        if self._centres is None:
            self._centres = np.array([self.room.cell_center(r, c) for r in range(n) for c in range(n)])
        t = np.asarray(things)
        d = np.hypot(self._centres[:, None, 0] - t[None, :, 0], self._centres[:, None, 1] - t[None, :, 1])
        for k in np.flatnonzero((d < self.radius + CELL_CLEARANCE + t[None, :, 2]).any(axis=1)):
            self._held.add((int(k // n), int(k % n)))

    def sample(self, control_periods: int) -> None:
        """At the end of the ``control_periods``-th control period since reset, before the robot is read: the
        held cells, every HELD_EVERY periods."""
        if control_periods % HELD_EVERY == 0:
            self.note_held()

    def record(self) -> None:
        """At the end of a control period, once the robot is read: the coverage record's sample."""
        self.recorder.update()

    def coverage_record(self):
        """The run's coverage record so far (``robotsim.metrics.CoverageRecord``)."""
        return self.recorder.finish()
