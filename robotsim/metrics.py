"""What coverage means, in one place: the reachable floor, the physical limit, the coverage-over-time record.

The reachable floor (:func:`reachable_floor`) is the denominator of every
coverage figure: the floor pixels the brush can pass over given the robot's
footprint, computed once per room from the map and the start poses.

The physical limit of a room (:func:`t_min`): T_min = reachable area /
(brush width x top speed), the time no robot can beat (it would have to
sweep fresh floor at full speed all the time, turns ignored); the ideal
curve is min(1, t / T_min) (:func:`ideal_curve`).

The record (:class:`CoverageRecord`, made by :class:`CoverageRecorder`) is
what every physics run reports, sampled at a fixed cadence of simulated time
(1 s by default), from ground truth (scoring only, never fed to control):

- ``floor``: fraction of the reachable floor the brush has passed over;
- ``cells``: fraction of the cells dirty at the start that are clean now (the
  grid's score, when the run has a grid version; else None);
- ``distance_m``: distance the robot centre(s) drove (chords at 20 Hz);
- ``bumps``: bumper contact onsets so far (ground truth, before missed-bump noise);
- ``overlap``: floor swept more than once / floor swept (any floor, any robot's brush).

Derived: the first time the floor fraction reached 50 / 80 / 90 / 95 % (at
control-step resolution, read from the same counter as the curve), the area
under the floor curve (``auc_s``, in seconds; ``auc``, divided by the run's
duration) and time-to-90 % as a multiple of T_min.

``EpisodeResult`` (robotsim's own runs) holds the per-episode figures:

- floor_coverage (``FLOOR_COVERAGE``): fraction of the *reachable* floor that the brush has passed over at least
  once; floor_curve: its samples, (time, fraction) once per simulated second and at the end.
- time_to_90_s: first simulated time at which floor_coverage >= 0.9, or None.
- path_length_m: length of the robot centre's path (chords at the control rate).
- swept_area_m2: floor swept by the brush counting repeats (brush width x path
  length, plus the starting disc, rasterised).
- unique_area_m2: floor swept at least once (any floor, reachable or not).
- redundancy: swept / unique - 1 (0 means no floor was swept twice).
- bumps: number of bumper contact onsets after at least 0.1 s without contact (ground truth,
  before missed-bump noise).
- dirt_removed: fraction of all dirt that was present (initial plus deposited) removed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

CADENCE_S = 1.0
"""Default sampling period of the coverage record (simulated seconds)."""
LEVELS = (0.5, 0.8, 0.9, 0.95)
"""Floor fractions whose first-reached times every record reports."""
FLOOR_COVERAGE = "floor_coverage"
"""The record key of the fraction of the reachable floor the brush has passed over (robotsim's runs and fleets, the
bridge's records). Its cell counterpart is ``basekit.cells.CELL_COVERAGE``; a record that may sit beside a grid
record never says a bare "coverage"."""


def reachable_floor(free: np.ndarray, res: float, start, radius: float, brush_radius: float) -> np.ndarray:
    """Floor pixels the brush can reach from ``start``: the brush disc around every place the body fits, connected
    to the start.

    ``free`` is the floor raster (row 0 south, pixels ``res`` wide, True = floor; outside the room is not floor).

    1. Clearance of each pixel centre: the Euclidean distance to the nearest centre of a pixel that is not floor
       (OpenCV's exact distance transform), less half a pixel, i.e. the distance to that pixel's edge: exact for
       walls and obstacle sides along pixel edges (the rooms' walls and grid boxes); a slanted side runs somewhere
       across its boundary pixels, so there it is good to a pixel's half-diagonal.
    2. Robot centres: pixels whose clearance is at least ``radius`` (the body's disc fits there), the 8-connected
       component holding the start's pixel.
    3. The reachable floor: every floor pixel whose centre lies within ``brush_radius`` of one of those centres.

    So floor the body keeps the brush from (a strip ``radius - brush_radius`` wide along every wall and obstacle,
    behind chair legs, in sealed pockets) does not count against any controller.
    """
    import cv2

    padded = np.pad(free.astype(np.uint8), 1, constant_values=0)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1] * res - 0.5 * res
    centres = (dist >= radius - 1e-6).astype(np.uint8)  # float32 distances: a centre exactly at the radius fits
    n_y, n_x = free.shape
    sx = min(n_x - 1, max(0, int(start.x / res)))
    sy = min(n_y - 1, max(0, int(start.y / res)))
    if not centres[sy, sx]:
        # The start is legal by exact geometry; the raster may disagree by a pixel.
        centres[sy, sx] = 1
    _, labels = cv2.connectedComponents(centres, connectivity=8)
    reach_centres = (labels == labels[sy, sx]).astype(np.uint8)
    return (cv2.dilate(reach_centres, brush_kernel(brush_radius, res)) > 0) & free


def brush_kernel(brush_radius: float, res: float) -> np.ndarray:
    """(2k+1, 2k+1) uint8 disc: the pixels whose centres lie within ``brush_radius`` of the middle pixel's."""
    k = int(math.ceil(brush_radius / res))
    yy, xx = np.mgrid[-k : k + 1, -k : k + 1]
    return ((xx * res) ** 2 + (yy * res) ** 2 <= brush_radius**2).astype(np.uint8)


def t_min(reachable_area_m2: float, brush_radius: float, top_speed: float) -> float:
    """The physical limit (s): reachable area / (brush width x top speed), turns ignored.

    No robot covers the floor faster: at best it sweeps a fresh strip one brush wide at full speed all the time.
    """
    return float(reachable_area_m2) / (2.0 * brush_radius * top_speed)


def ideal_curve(times, t_min_s: float) -> np.ndarray:
    """The limit as a coverage curve: min(1, t / T_min) at each of ``times`` (s)."""
    return np.minimum(1.0, np.asarray(times, dtype=float) / t_min_s)


@dataclass
class EpisodeResult:
    """The metrics of one episode."""

    seconds: float
    """Simulated duration."""
    floor_coverage: float
    """Final fraction of reachable floor covered (``FLOOR_COVERAGE``)."""
    time_to_90_s: float | None
    """First time floor_coverage reached 0.9 (None if never)."""
    path_length_m: float
    """Robot centre path length."""
    swept_area_m2: float
    """Brush-swept floor area with repeats."""
    unique_area_m2: float
    """Brush-swept floor area without repeats."""
    redundancy: float
    """swept / unique - 1."""
    bumps: int
    """Bumper contact onsets."""
    dirt_removed: float
    """Fraction of the dirt present during the episode that was removed."""
    dirt_removed_m2: float
    """Dirt removed, as an area of fully dirty floor."""
    reachable_area_m2: float
    """Area of the coverage denominator."""
    floor_curve: list[tuple[float, float]] = field(default_factory=list)
    """(time s, floor_coverage) sampled once per simulated second."""
    max_penetration_m: float = 0.0
    """Deepest overlap of the robot's body with a wall or obstacle seen after any control step."""
    record: dict = field(default_factory=dict)
    """The run's coverage-over-time record (:meth:`CoverageRecord.to_dict`)."""

    def to_dict(self) -> dict:
        return asdict(self)

    def summary(self) -> str:
        t90 = "never" if self.time_to_90_s is None else f"{self.time_to_90_s:.1f} s"
        return (
            f"floor coverage {self.floor_coverage:.3f}  time to 90% {t90}  path {self.path_length_m:.1f} m  "
            f"redundancy {self.redundancy:.2f}  bumps {self.bumps}  dirt removed {self.dirt_removed:.3f}"
        )


class CoverageTracker:
    """Samples coverage during an episode and turns a simulation's counters into an EpisodeResult."""

    def __init__(self, sim, sample_every_s: float = CADENCE_S, cells=None):
        self.sim = sim
        self.recorder = CoverageRecorder(sim, sample_every_s, cells)
        self.every = sample_every_s
        self.next_t = 0.0
        self.curve: list[tuple[float, float]] = []
        self.t90: float | None = None
        self.max_penetration = 0.0

    def update(self) -> None:
        """Call after every control step (cheap: coverage is a running count, penetration one point query)."""
        sim = self.sim
        self.recorder.update()
        self.max_penetration = max(self.max_penetration, sim.penetration())
        c = sim.coverage()
        if self.t90 is None and c >= 0.9:
            self.t90 = sim.time
        if sim.time + 1e-9 >= self.next_t:
            self.curve.append((round(sim.time, 6), c))
            self.next_t += self.every

    def result(self) -> EpisodeResult:
        sim = self.sim
        c = sim.coverage()
        if self.t90 is None and c >= 0.9:
            self.t90 = sim.time
        if not self.curve or self.curve[-1][0] < sim.time - 1e-9:
            self.curve.append((round(sim.time, 6), c))
        d = sim.world.dirt
        pa = d.pixel_area
        unique = sim.brush.visited_count * pa
        swept = sim.brush.swept_count * pa
        return EpisodeResult(
            seconds=sim.time,
            floor_coverage=c,
            time_to_90_s=self.t90,
            path_length_m=sim.brush.path_length,
            swept_area_m2=swept,
            unique_area_m2=unique,
            redundancy=(swept / unique - 1.0) if unique > 0 else 0.0,
            bumps=sim.bumpers.bump_count,
            dirt_removed=(sim.brush.removed / d.deposited) if d.deposited > 0 else 0.0,
            dirt_removed_m2=sim.brush.removed * pa,
            reachable_area_m2=sim.n_reachable * pa,
            floor_curve=self.curve,
            max_penetration_m=self.max_penetration,
            record=self.recorder.finish().to_dict(),
        )


@dataclass
class CoverageRecord:
    """Coverage over time of one physics run (see the module docstring), sampled every ``cadence_s``."""

    cadence_s: float
    """Sampling period (simulated seconds)."""
    reachable_area_m2: float
    """The reachable floor's area (the denominator of ``floor``)."""
    t_min_s: float
    """The room's physical limit (:func:`t_min`)."""
    t: list = field(default_factory=list)
    """Sample times (s): 0, cadence, 2 cadence, ... and the run's end."""
    floor: list = field(default_factory=list)
    """Fraction of the reachable floor covered."""
    cells: list = field(default_factory=list)
    """Fraction of the cells dirty at the start cleaned (None when the run has no grid version)."""
    distance_m: list = field(default_factory=list)
    """Distance driven (m)."""
    bumps: list = field(default_factory=list)
    """Bumper contact onsets."""
    overlap: list = field(default_factory=list)
    """Floor swept more than once / floor swept."""
    reached: dict = field(default_factory=dict)
    """First time (s) the floor fraction reached each of :data:`LEVELS` (only those reached)."""

    def time_to(self, level: float) -> float | None:
        """First time (s) the floor fraction reached ``level`` (one of :data:`LEVELS`), None if never."""
        return self.reached.get(float(level))

    @property
    def seconds(self) -> float:
        return self.t[-1] if self.t else 0.0

    @property
    def auc_s(self) -> float:
        """Area under the floor curve (trapezoids between samples), in seconds of full coverage."""
        if len(self.t) < 2:
            return 0.0
        t, c = np.asarray(self.t), np.asarray(self.floor)
        return float(np.sum(np.diff(t) * 0.5 * (c[1:] + c[:-1])))

    @property
    def auc(self) -> float:
        """:attr:`auc_s` over the run's duration: the mean floor fraction over the run (1 = covered at once)."""
        return self.auc_s / self.seconds if self.seconds > 0 else 0.0

    def summary(self) -> dict:
        """The derived figures: final values, time to each level (and to 90 % in units of T_min), area under the
        curve."""
        out = {"floor": self.floor[-1] if self.floor else 0.0, "cells": self.cells[-1] if self.cells else None,
               "distance_m": self.distance_m[-1] if self.distance_m else 0.0,
               "bumps": self.bumps[-1] if self.bumps else 0, "overlap": self.overlap[-1] if self.overlap else 0.0}
        for level in LEVELS:
            out[f"time_to_{round(100 * level)}_s"] = self.time_to(level)
        t90 = self.time_to(0.9)
        out["time_to_90_over_t_min"] = None if t90 is None else t90 / self.t_min_s
        out.update({"auc_s": self.auc_s, "auc": self.auc, "t_min_s": self.t_min_s,
                    "reachable_area_m2": self.reachable_area_m2, "seconds": self.seconds})
        return out

    def to_dict(self) -> dict:
        """The summary and the curve, as plain JSON-ready data."""
        return {**self.summary(), "cadence_s": self.cadence_s,
                "curve": {"t": list(self.t), "floor": list(self.floor), "cells": list(self.cells),
                          "distance_m": list(self.distance_m), "bumps": list(self.bumps),
                          "overlap": list(self.overlap)}}


class CoverageRecorder:
    """Builds the :class:`CoverageRecord` of a run from the simulation's counters (ground truth, scoring only).

    ``robots``: one :class:`robotsim.body.Robot` (its own brush), or every robot of its world (the room's
    figures: any brush, distances and bumps summed). ``cells``: a callable giving the fraction of cells cleaned now,
    or None. Reading never stamps the brush, so recording does not change the run: figures are those of the last
    brush stamp (at most one control period old). Call :meth:`update` after every control step (it is a few
    attribute reads) and :meth:`finish` at the end.
    """

    def __init__(self, robots, cadence_s: float = CADENCE_S, cells=None):
        robots = list(robots) if isinstance(robots, (list, tuple)) else [robots]
        if not (math.isfinite(cadence_s) and cadence_s > 0):
            raise ValueError(f"the cadence must be a positive number of seconds, got {cadence_s!r}")
        world = robots[0].world
        self._room = len(robots) > 1
        if self._room and len(robots) != world.n_robots:
            raise ValueError("record one robot, or every robot of its room")
        self.robots, self.world, self.cells = robots, world, cells
        rc = world.config.robot
        area = world.n_reachable * world.dirt.pixel_area
        self.record = CoverageRecord(float(cadence_s), area, t_min(area, rc.brush_radius, rc.max_wheel_speed))
        self._next = 0.0
        self._levels = list(LEVELS)
        self.update()

    def floor(self) -> float:
        """The floor fraction covered now (by the last stamp)."""
        visited = self.world.dirt.reach_visited if self._room else self.robots[0].brush.reach_visited
        return visited / self.world.n_reachable

    def _sample(self, now: float, c: float) -> None:
        rec, d = self.record, self.world.dirt
        rec.t.append(round(now, 6))
        rec.floor.append(c)
        rec.cells.append(None if self.cells is None else float(self.cells()))
        rec.distance_m.append(float(sum(r.brush.path_length for r in self.robots)))
        rec.bumps.append(int(sum(r.bumpers.bump_count for r in self.robots)))
        rec.overlap.append(d.twice_count / d.visited_count if d.visited_count else 0.0)

    def update(self) -> None:
        world = self.world
        now = world.time
        # self.floor(), written out: this runs every control step
        c = (world.dirt.reach_visited if self._room else self.robots[0].brush.reach_visited) / world.n_reachable
        while self._levels and c >= self._levels[0]:
            self.record.reached[float(self._levels.pop(0))] = round(now, 6)
        if now + 1e-9 >= self._next:
            self._sample(now, c)
            self._next += self.record.cadence_s
            while self._next <= now + 1e-9:  # a long step: the samples it skipped are not invented
                self._next += self.record.cadence_s

    def finish(self) -> CoverageRecord:
        """The record so far, its last sample at the present (a copy: recording may go on)."""
        self.update()
        rec = self.record
        out = CoverageRecord(rec.cadence_s, rec.reachable_area_m2, rec.t_min_s,
                             *(list(getattr(rec, k)) for k in ("t", "floor", "cells", "distance_m", "bumps",
                                                               "overlap")), dict(rec.reached))
        now = round(self.world.time, 6)
        if out.t[-1] < now:
            self.record, kept = out, rec
            self._sample(now, self.floor())
            self.record = kept
        return out
