"""The ``planner`` controller: what a lidar vacuum runs, for the honest robot.

It plans a complete coverage path on the KNOWN MAP (:mod:`discretizer.coverage_plan`:
an edge pass along every wall and obstacle, Choset's boustrophedon cellular
decomposition over what it leaves, then the floor both left) and follows it on
the LOCALISER'S ESTIMATE through the ``RobotDriver`` seam, continuously
(:class:`FollowPath`, built on the bridge's motion code,
:class:`discretizer.primitives._Motion`: full speed where the path runs
straight, slowing through bends, turning on the spot only at sharp corners),
as the grid agent's moves run: a :class:`discretizer.env_physics.PhysicsCoverageEnv`
gives it the driver, the estimator (MCL on the lidar by default; the oracle
as its labelled upper bound) and the control loop.

What the map does not show (people, pets, furniture moved since the map was
drawn) it first sees: the robot keeps the lidar's beam endpoints that lie off
the map's surfaces (:class:`discretizer.belief.ObstacleBelief`, placed through
the pose estimate, never the simulator's truth), and where such points stand in
its way, within its stopping distance and ``SEEN_AHEAD_M`` of its front, it
stops short of them and watches for up to ``SEEN_WAIT_S``: a person or the cat
who walks on is let by, and the sweep goes on without a bump; what is still
there then and moved while it watched (someone who keeps coming back into its
way) ends the sweep there, that place taken out of the free space for a while
and the rest of the sweep driven next, round it, as after a bump; what is still
there and stood still is driven on past, the bumper the judge. What it meets with the
bumper (its lidar missed it, or it stayed): the place where the bumper fired is taken
out of the free space for ``BLOCK_S`` seconds, unless the map has an obstacle
there (the body's front within ``KNOWN_BUMP_M`` of it, or any point of the
bumper's arc within ``KNOWN_SIDE_M``: the map's wall, met a little early or
grazed by an estimate a few centimetres off; blocking it would close a
corridor only a little wider than the robot); the rest of that sweep is driven
next, from where it leaves the block, reached by a route round it, and every
later route is planned on the free space as it now stands (a later sweep whose
path runs through a block is driven up to it and its part beyond reached round
it). A follow stalled pressed against what the map has there is the map's, once:
stalled so again where one stalled before (``PRESSED_AGAIN_M``), it is a bump
all the same (a gap the map shows a little wider than the body, narrowed by a
displaced chair). A sweep no route leads to while a block stands waits, the rest
of the plan driven meanwhile, until a block expires (then the sweeps waiting come
first) or nothing else is left (then the blocks are forgotten and they are
driven: in a room the map shows, a block that cuts the plan off is the
estimate's mistake).

Whether a bump, or a point seen in the way, is the map's is also asked of the
newest scan (:mod:`discretizer.localisation.scan_fit`): the filter's estimate
sits 5-20 cm off for seconds at a time, along a corridor most, and the map's
own walls then lie that far from where the bumper or the lidar meets them. The
small shift that lays the scan onto the map says where the robot is; judged
there, the wall is the map's, so the robot neither takes a corridor out of
its free space nor stops for it. Only while that shift leaves almost the whole
scan on the map (``FIT_UNEXPLAINED``): with a person or the cat in sight the
bump and the points are judged at the estimate alone. When the plan is done it plans once more,
over the floor its own estimate says it has not swept, with what it found
blocked forgotten (people move on), and drives that too.

The edge pass is driven by the walls, as a vacuum drives its edge with a side
sensor (``EDGE_FOLLOW``): the body's place across the map's straight walls beside
it is taken from the lidar's echoes off them
(:mod:`discretizer.localisation.wall_gauge`, a few millimetres where the filter
is 1-2 cm off), the straight runs along a wall held at the plan's margin from
it, and the corners turned at on the spot moved clear only of what the bumper
sweeps there, so the runs between them keep to the wall.

It never reads ground truth: the plan is made from the map, followed on the
estimate, and the floor it believes swept is the brush laid along the
estimate. The simulator's truth only scores it (the coverage record).

Several robots split one plan (:func:`split_plan`): the legs of the whole
room's plan (its lanes not joined by U-turns, which would make them one
leg), in order, are cut into as many runs of equal estimated time as
there are robots, each robot drives its own run (its first route planned from
where it stands) and then the floor of its run it has missed; the room of
several planners is :func:`discretizer.physics_fleet.run_planner_fleet`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from discretizer.coverage_plan import STRAIGHT_ON, CoveragePlanner, Leg, Motion
from discretizer.env_physics import PhysicsCoverageEnv
from discretizer.localisation.scan_fit import ScanFit, fit_scan
from discretizer.localisation.wall_gauge import beside, map_walls, wall_fix
from discretizer.pace import CAUTIOUS, DEFAULT_PACE, MOTORS, PACES, Pace, pace_of  # noqa: F401 (the planner's names)
from discretizer.primitives import PrimitiveResult, _Motion
from robotsim.noise import wrap_angle

PLANNER = "planner"
"""The controller's name wherever controllers are chosen."""
BLOCK_S = 60.0
"""How long a place where the bumper fired stays out of the free space (s) ..."""
SEEN_BLOCK_S = 20.0
"""... and how long if the lidar saw something the map lacks there too (within SEEN_NEAR_M: a person or the cat,
who move on; in the living room 60 s covered less, docs/COVERAGE.md); also how long the place of what moved and
stayed in the robot's way is out (SEEN_MOVED_M)."""
SEEN_NEAR_M = 0.15
"""A point seen this close to where the bumper fired is the thing bumped."""
BLOCK_M = 0.08
"""Centres this close to where the bumper fired (beyond the body's radius) are out of the free space."""
END_BUMP_M = 0.06
"""A bump this close to a lane's end is the lane's end (a wall the estimate put a little farther)."""
BACK_OFF_M = 0.05
"""After a bump the robot backs off this far along the way it came."""
FINAL_PASSES = 2
"""Plans over the floor believed unswept, after the first plan's legs are done."""
FINAL_MIN_GAIN_PX = 6
"""The later plans visit only places that would sweep this many pixels believed unswept (the estimate's
brush and the plan's differ by a pixel or two along every edge)."""
KNOWN_BUMP_M = 0.05
"""A bump whose place (the body's front, by the estimate) is this close to the map's obstacles is the map's wall,
met a little early: nothing is taken out of the free space."""
KNOWN_SIDE_M = 0.035
"""A bump with the map's obstacles this close to any point of the bumper's arc is a wall grazed beside the path:
nothing is taken out either (the clearance is read on 2 cm pixels and the estimate is 1-3 cm off: at 2 cm, about
five grazes a run in the static rooms count as something the map lacks, and the block each puts across a 0.4 m
corridor sends the robot round the room)."""
BUMPER_PROBES = 11
"""Points along the bumper's arc that test a bump against the map."""
OFF_PATH_M = 0.04
"""A lane begun farther than this from where the estimate puts the robot is reached by a route first."""
FOLLOW_SPEED_FRACTION = 0.97
"""Of the top wheel speed, the forward speed on straight path (a little room to steer), where the pace's wheel limit
allows it (:class:`Pace`: at the CAUTIOUS pace the wheels stop at 0.9)."""
START_TURN_RAD = math.radians(30)
"""A path leaving more than this off the robot's heading starts with a turn on the spot."""
SPIN_TOL_RAD = math.radians(3)
"""A turn on the spot ends this close to its heading (the steering takes the rest out while driving)."""


PIVOT_TOL_RAD = math.radians(20)
"""Two corners are a turn-about (:func:`pivoted`) when their turns add up to 180 degrees within this ..."""
PIVOT_BACK_M = 0.007
"""... the half circle drawn this far short of them (the bumper stands 5 mm proud of the body and the path keeps the
body 5 mm from the map's obstacles: turning, the bumper keeps off the wall) ..."""
PIVOT_STEP = math.radians(12)
"""... through a point every this much of its turn."""
CURVE_ACCEL = 0.6
"""Largest sideways acceleration in bends (m/s^2)."""
BRAKE = 0.5
"""Deceleration the speed profile plans with (m/s^2, half the motors' limit: the control loop lags)."""
MIN_SPEED = 0.04
"""Slowest forward speed while a stop is still ahead (m/s)."""
NEAR_M = 0.03
"""Points of a path this close to where it begins are not driven to."""
STOP_TOL_M = 0.008
"""A stop is reached this close (the profile has slowed the robot to a few cm/s there)."""
STEER_M = 0.15
"""The steering aims back onto the path this far ahead ..."""
MAX_PULL_RAD = math.radians(8)
"""... at most this much off the path's heading."""
LOOKAHEAD_M = 0.25
"""How far ahead along the path the robot's place on it is searched for."""
GRACE_M = 0.05
"""A bumper still pressed at a motion's start (by what the last one backed off from) is a bump only this far on."""
SPIN_CLEARANCE_M = 0.012
"""Where the robot turns on the spot, the body keeps this far from the map's obstacles (the bumper is 5 mm proud and
rubbing a wall while turning throws odometry, and the localiser with it, off)."""
RETURN_M = 0.1
"""On the edge pass a corner turned at on the spot is moved clear only of what the bumper sweeps turning there
(:meth:`PlannedCoverage._swept_clear`), and the runs either side keep to their line up to this far from it (a run
along a wall keeps its distance from it: only there does the brush reach the wall's outermost strip)."""
SWEEP_STEP_RAD = math.radians(1.0)
"""The map's obstacles the bumper sweeps turning are found by rays this far apart."""
GRAZE_S = 0.4
"""A bump against the map's obstacles beside the path: for this long ..."""
GRAZE_RAD = math.radians(4)
"""... the robot steers this much away from them, driving on."""
KNOWN_BACK_OFF_M = 0.02
"""After a bump against the map's obstacles the robot backs off this far and drives on."""
CORNER_BUMP_M = 0.05
"""A bump against the map's obstacles this close before a stop is the corner's wall: the stop is reached."""
STALL_S = 3.0
"""A follow that gets no farther along its path for this long gives up (timeout)."""
STALL_PUSH = True
"""A follow that stalls with the bumper pressed backs off and, where the map has nothing at the bumper, ends as a bump
there (the place taken out, the rest driven round it); a stalled follow that got less than STALL_MIN_M along its path
leaves no rest to drive next (the rest would start where it stalled: the living room's robot pushed a displaced chair
leg for 130 s through thirteen rests in a row, docs/COVERAGE.md)."""
STALL_MIN_M = 0.05
"""... (m)."""
PRESSED_AGAIN_M = 0.15
"""A follow stalled with the bumper pressed against what the map has there, within this of where one stalled so
before, ends as a bump there all the same (the place taken out): a gap the map shows a few centimetres wider than the
body, narrowed by a displaced chair, has the map's obstacles beside the bumper wherever the robot presses into it, and
the living room's robot pressed into one for 35 s, four stalls, and again from the other side later (seed 0); a
vacuum remembers where it stuck (:meth:`PlannedCoverage._pressed_again`)."""
RESUMED = ("loop", "lane")
"""Legs whose rest, after the bumper stopped them, is driven next (from the first corner beyond the bump)."""
SEEN_AHEAD_M = 0.10
"""Something the lidar sees that the map lacks (:class:`discretizer.belief.ObstacleBelief`) this far ahead of the
body's front, beyond the distance the robot needs to stop, is in the way ..."""
SEEN_SIDE_M = 0.03
"""... if it is no farther out to the side than the body and this."""
SEEN_MIN_PX = 2
"""... and covers at least this many pixels of the raster (a person or the cat covers several; a lone misread one)."""
SEEN_PASS_M = 0.3
"""What is still in the way after SEEN_WAIT_S is not looked for again until the robot is this far past its farthest
point seen (the robot's body and a margin)."""
SEEN_WAIT_S = 6.0
"""The robot stands this long for what it sees in its way to go (a person waits 3 s for a robot in theirs and then
turns back; in the living room 2, 4 and 8 s covered less: docs/COVERAGE.md)."""
SEEN_MOVED_M = 0.08
"""What is still in the way after SEEN_WAIT_S and whose points seen in the way moved this far (their mean) while the
robot stood is someone who keeps coming back there (the living room's person, turning back at the end of their walk
each time the robot stands in it): the sweep ends and the place is taken out of the free space for SEEN_BLOCK_S, as
a bump where the lidar saw the thing bumped, instead of driving into them. What stood still (a chair moved, the map's
wall seen through the estimate's error) is driven on past. In the living room 0.04 and 0.12 covered less, and so did
every stop that outlasted its wait ending the sweep, which also cut a static room's corridor (docs/COVERAGE.md)."""

LOST_UNEXPLAINED = 0.3
"""A scan of which more than this fraction lies off the map's surfaces says the estimate is wrong: the robot does not
stop for what it sees then."""
FIT_UNEXPLAINED = 0.03
"""A bump or a point seen is judged where the newest scan's fit to the map puts the robot only when that fit leaves at
most this fraction of the scan's echoes off the map: nothing the map lacks is in sight then (a person or the cat
near the robot is a tenth of the echoes or more), so what it bumps or sees is the map's wall met with the estimate
off (static rooms: 0.99-1.0 of the echoes explained)."""
FIT_SCAN_AGE_S = 0.8
"""... and only on a scan at most this old (the odometry keeps about a second of poses to place a scan by,
``FusedOdometry.HISTORY`` at the 60 Hz control loop: an older one would be placed where the robot is now)."""
EDGE_FOLLOW = True
"""On the edge pass (the "loop" legs) the follower drives by the walls, as a vacuum's edge sensor does: it steers on
the estimate moved to where the newest scan's echoes off the map's straight walls beside the robot put it
(:func:`discretizer.localisation.wall_gauge.wall_fix`, to a few millimetres where the filter is 1-2 cm off), holds
the body WALL_HOLD_M from the wall a straight run goes along, and turns on the spot clear only of what its bumper
sweeps (RETURN_M). Off: the edge pass is followed as every other leg (docs/COVERAGE.md has both)."""
WALL_HOLD_M = 0.175
"""The body's distance from the wall a straight run of the edge pass goes along: where the plan puts it, the body's
radius and ``coverage_plan.MARGIN_M`` (the brush then reaches the wall's outermost strip of floor with 5 mm to spare
either way; the figures of docs/COVERAGE.md were measured with this number, not the sum, which differs in the last
bit and so, the runs being chaotic, changes them)."""
WALL_HOLD_WITHIN_M = 0.012
"""A straight run of the edge pass is held at the margin from the wall it goes along where it lies within this of
that distance from it (the plan's raster puts runs along a box's side 0-5 mm nearer, and a corner turned at on the
spot 7 mm farther)."""
WALL_FIX_AGE_S = 0.5
"""The wall fix is taken from a scan at most this old (the lidar turns at 5 Hz)."""
CLEAR_UNEXPLAINED = 0.03
"""A pace's clear wheel limit (:attr:`Pace.clear_wheel_limit`) applies only once every scan has left at most this
fraction of its echoes off the map ..."""
CLEAR_S = 10.0
"""... and the robot's obstacle belief has held no point seen off the map, for this long (s): the room has looked as the
map shows it. In the living room (a person, the cat, chairs moved) that is seldom so (its runs of seeds 0-5 are the
same with and without it); in the static rooms it is so about 60 % of a run (docs/COVERAGE.md)."""
BUMP_ONSET = True
"""The planner's robot localises with the bumper as evidence once per press (``MCLConfig.bump_onset``): held pressed
against what it pushes, the filter went on taking scans instead of collapsing onto the particles whose map has an
obstacle at the bumper and sliding with the slipping wheels (docs/COVERAGE.md)."""
CLUSTER_BY_MASS = True
"""... and takes its estimate from the cluster of the most weight (``MCLConfig.cluster_by_mass``), not the heaviest
particle's."""
LIVE_OBSTACLES = True
"""The planner's robot marks what its lidar sees that the map lacks (``PhysicsCoverageEnv(live_obstacles=True)``)."""

TRACE_EVERY = 3
"""Ticks between the estimated positions the believed-swept floor is laid along (20 Hz at 60 Hz ticks)."""


def pivoted(pts: np.ndarray, max_m: float) -> np.ndarray:
    """``pts`` (a path, room-frame points) with every turn-about, two corners turning the same way (each by more
    than STRAIGHT_ON, together 180 degrees within PIVOT_TOL_RAD) at most ``max_m`` apart, where the path comes back
    the way it went (a corridor's dead end, a thin obstacle's end), replaced by a half circle between the two runs,
    PIVOT_BACK_M short of the corners: the robot turns about a point on its axle beside the body, both wheels
    driving, where it stopped, turned on the spot, edged across and turned again. The half circle keeps between
    the runs and short of the corners' chord, so on the free space where they are; the brush does not reach the
    outer few centimetres beyond the corners (the end wall's strip, left to the plan's last phase)."""
    if max_m <= 0.0 or len(pts) < 4:
        return pts
    out = [tuple(pts[0])]
    i = 1
    while i < len(pts) - 1:
        if i + 2 < len(pts):
            p0, a, b, p1 = out[-1], pts[i], pts[i + 1], pts[i + 2]
            h0, hm, h1 = (math.atan2(q[1] - p[1], q[0] - p[0]) for p, q in ((p0, a), (a, b), (b, p1)))
            t1, t2 = wrap_angle(hm - h0), wrap_angle(h1 - hm)
            d = math.hypot(b[0] - a[0], b[1] - a[1])
            back = 0.5 * d + PIVOT_BACK_M
            if (t1 * t2 > 0 and min(abs(t1), abs(t2)) > STRAIGHT_ON and abs(abs(t1 + t2) - math.pi) < PIVOT_TOL_RAD
                    and d <= max_m and math.hypot(a[0] - p0[0], a[1] - p0[1]) > back
                    and math.hypot(p1[0] - b[0], p1[1] - b[1]) > back):
                a2 = (a[0] - back * math.cos(h0), a[1] - back * math.sin(h0))
                b2 = (b[0] + back * math.cos(h1), b[1] + back * math.sin(h1))
                c = (0.5 * (a2[0] + b2[0]), 0.5 * (a2[1] + b2[1]))
                rho = 0.5 * math.hypot(b2[0] - a2[0], b2[1] - a2[1])
                start = math.atan2(a2[1] - c[1], a2[0] - c[0])
                n = max(2, int(math.ceil(math.pi / PIVOT_STEP)))
                sweep = math.copysign(math.pi, t1)
                out += [(c[0] + rho * math.cos(start + sweep * k / n), c[1] + rho * math.sin(start + sweep * k / n))
                        for k in range(n + 1)]
                i += 2
                continue
        out.append(tuple(pts[i]))
        i += 1
    out.append(tuple(pts[-1]))
    return np.asarray(out, dtype=float)


class FollowPath(_Motion):
    """Follow a path (room-frame points) continuously from wherever the estimate says the robot is, as a regulated
    pure-pursuit controller does (nav2's): the top speed where the path runs straight, lower through its gentle
    bends (both wheels within their limit at the path's curvature), and ramped down within the motors' deceleration
    before each sharp corner (more than STRAIGHT_ON, turned on the spot) and the end; the steering holds the path's
    heading and pulls the robot back onto it. How hard it drives the motors is its ``pace`` (:class:`Pace`: the
    wheels' limit, the turns' braking, the dead ends turned about in a half circle, :func:`pivoted`).

    A bump against the map's obstacles (``known(x, y, heading)``, the estimate's pose) is the map's wall met a
    little early or grazed: within CORNER_BUMP_M of a corner the corner is reached (the robot reverses
    KNOWN_BACK_OFF_M and turns), elsewhere it steers GRAZE_RAD away from the wall (``known_side``: +1 on its left, -1
    on its right) for GRAZE_S and drives on. Any other bump ends it: the robot backs off ``BACK_OFF_M``; within
    ``end_bump_m`` of the end that is the end reached, anywhere else the result says where (``bumped_at``, the pose
    estimate then) and what of the path is left (``rest``). A bumper still pressed when it begins (by what the last
    motion backed off from) counts only after GRACE_M. No progress along the path for STALL_S: a time-out.

    Points the robot has seen that its map lacks (``sense.seen``, the env's obstacle belief; None: it keeps none)
    in its way (:meth:`_in_way`), less those ``mapped(points)`` (a bool per point) says are the map's own surfaces
    seen through the estimate's error, stop it: it stands watching (``watching``, so the loop reads the scans) until
    they are out of the way at full speed (then drives on) or SEEN_WAIT_S pass: then, if the points in its way moved
    while it watched (their mean by more than SEEN_MOVED_M: someone who keeps coming back), it ends there (reason
    "seen", ``seen_at`` the point nearest it, ``rest`` what of the path is left); if they stood still, it drives on
    past them, not looking again until SEEN_PASS_M beyond (what stays is found by the bumper, as above).
    ``seen_waits`` counts the stops.

    Corners turned at on the spot are moved clear of the walls (``stand_off(x, y)``, from every obstacle; or
    ``swept_clear(x, y, heading in, heading out)``, from what the bumper sweeps turning there, the runs either side
    kept on their line up to RETURN_M). Driving by the walls (the edge pass): ``fix()`` is the shift from the estimate
    to where the walls beside the robot put it (or None), steered on and judged bumps at; ``hold(a, b)`` how far left
    of each straight run the robot is held (:meth:`_holds`)."""

    def __init__(self, points, room, spec, sense, config=None, end_bump_m: float = 0.0, known=None, known_side=None,
                 stand_off=None, mapped=None, pace: Pace = CAUTIOUS, fix=None, hold=None, swept_clear=None,
                 clear=None, pressed_again=None):
        super().__init__(room, spec, sense, config)
        self.clear = clear if pace.clear_wheel_limit is not None else None
        self.known, self.known_side, self.stand_off, self.mapped = known, known_side, stand_off, mapped
        self.pressed_again = pressed_again
        self.fix, self.hold, self.swept_clear = fix, hold, swept_clear
        self.known_bumps = 0
        self.pace = pace
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-4])
        self.pts = pivoted(pts[keep], pace.pivot_max_m)
        self.end_bump_m = end_bump_m
        self.vmax = spec.max_wheel_speed * pace.wheel_limit
        self._limits = (self.vmax, spec.max_wheel_speed * (pace.clear_wheel_limit or pace.wheel_limit))
        self.top = spec.max_wheel_speed * FOLLOW_SPEED_FRACTION
        self.spin_accel = spec.max_wheel_accel / self.half_base
        self.bumped_at: tuple[float, float, float] | None = None
        """The pose estimate when the bumper fired."""
        self.seen_waits = 0
        """Times it stopped for something seen in its way."""
        self.seen_at: tuple[float, float] | None = None
        """When it ended for what moved and stayed in its way: where (the point seen nearest the robot)."""
        self.rest: tuple = ()
        """When it ends early: the path's points after the segment it was on."""
        self._profile()
        self.held = self._holds()
        self._begin(sense)

    def _profile(self) -> None:
        """Per point: the arc length, whether the robot stops and turns there, the speed it may pass it at."""
        p = self.pts
        n = len(p)
        d = np.diff(p, axis=0)
        self.seg_len = np.hypot(d[:, 0], d[:, 1])
        self.seg_heading = np.arctan2(d[:, 1], d[:, 0])
        self.s = np.concatenate([[0.0], np.cumsum(self.seg_len)])
        turn = np.zeros(n)
        if n > 2:
            turn[1:-1] = wrap_angle(self.seg_heading[1:] - self.seg_heading[:-1])
        self.stop = np.abs(turn) > STRAIGHT_ON
        self.stop[-1] = True
        if n > 2 and not getattr(self, "_stood_off", False):
            # Where the robot turns on the spot its bumper (proud of the body) sweeps round: keep it off the walls.
            self._stood_off = True
            if self.swept_clear is not None:
                self.pts = self._swept_corners(p, self.stop, self.seg_heading, self.seg_len)
                return self._profile()
            if self.stand_off is not None:
                for i in np.flatnonzero(self.stop[1:-1]) + 1:
                    self.pts[i] = self.stand_off(*self.pts[i])
                return self._profile()
        kappa = np.zeros(n)
        if n > 2:
            kappa[1:-1] = turn[1:-1] / np.maximum(0.5 * (self.seg_len[1:] + self.seg_len[:-1]), 1e-3)
        kappa[self.stop] = 0.0
        v = self.top / (1.0 + np.abs(kappa) * self.half_base)
        v = np.minimum(v, np.sqrt(CURVE_ACCEL / np.maximum(np.abs(kappa), 1e-6)))
        v[self.stop] = 0.0
        for i in range(n - 2, -1, -1):  # brake in time for what comes
            v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * BRAKE * self.seg_len[i]))
        self.v = v
        self.kappa = kappa

    def _swept_corners(self, p: np.ndarray, stop: np.ndarray, heading: np.ndarray, seg_len: np.ndarray
                       ) -> np.ndarray:
        """The path ``p`` with each corner turned at on the spot moved by ``swept_clear`` (clear of what the bumper
        sweeps turning from the heading the robot comes in on to the one it leaves on), and where that moves it off
        the straight runs either side, the runs kept on their line up to RETURN_M of the corner."""
        out = [tuple(p[0])]
        for i in range(1, len(p) - 1):
            if not stop[i]:
                out.append(tuple(p[i]))
                continue
            c = p[i]
            q = np.asarray(self.swept_clear(c[0], c[1], float(heading[i - 1]), float(heading[i])), dtype=float)
            d = q - c
            if math.hypot(*d) > 1e-3:
                u_in = np.array([math.cos(heading[i - 1]), math.sin(heading[i - 1])])
                u_out = np.array([math.cos(heading[i]), math.sin(heading[i])])
                if abs(u_in[0] * d[1] - u_in[1] * d[0]) > 1e-3 and seg_len[i - 1] > 2 * RETURN_M:
                    out.append(tuple(c - RETURN_M * u_in))
                out.append(tuple(q))
                if abs(u_out[0] * d[1] - u_out[1] * d[0]) > 1e-3 and seg_len[i] > 2 * RETURN_M:
                    out.append(tuple(c + RETURN_M * u_out))
            else:
                out.append(tuple(q))
        out.append(tuple(p[-1]))
        return np.asarray(out, dtype=float)

    def _holds(self) -> np.ndarray:
        """Per segment, how far left of it (m) the robot is steered: where a straight run goes along a wall of the map
        (``hold(a, b)``), as far as puts the body WALL_HOLD_M from it; elsewhere 0."""
        out = np.zeros(max(0, len(self.pts) - 1))
        if self.hold is not None:
            for i in range(len(out)):
                out[i] = self.hold(self.pts[i], self.pts[i + 1])
        return out

    def _project(self, x: float, y: float, j: int, last: int) -> tuple[int, float, float]:
        """The segment (from ``j`` up to ``last``) nearest (x, y), the arc length there and the signed distance
        (left of the path positive)."""
        a = self.pts[j:last + 1]
        d = self.pts[j + 1:last + 2] - a
        L2 = np.maximum((d * d).sum(1), 1e-12)
        t = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / L2, 0.0, 1.0)
        dist = np.hypot(x - (a[:, 0] + t * d[:, 0]), y - (a[:, 1] + t * d[:, 1]))
        k = int(np.argmin(dist))
        cross = d[k, 0] * (y - a[k, 1]) - d[k, 1] * (x - a[k, 0])
        return j + k, float(self.s[j + k] + t[k] * math.sqrt(L2[k])), float(math.copysign(dist[k], cross))

    def _in_way(self, s, heading: float, to_go: float, v: float):
        """The points seen that the map lacks in the way of a robot at the estimate driving along ``heading`` at
        ``v`` with ``to_go`` metres left (within its stopping distance and SEEN_AHEAD_M of the body's front, no
        farther out than the body and SEEN_SIDE_M, and not the map's by ``mapped``); None if there are none."""
        pts = s.seen
        if pts is None or len(pts) == 0:
            return None
        hx, hy = math.cos(heading), math.sin(heading)
        rx, ry = pts[:, 0] - s.pose[0], pts[:, 1] - s.pose[1]
        ahead = rx * hx + ry * hy
        reach = min(self.radius + SEEN_AHEAD_M + v * v / (2 * self.amax), self.radius + max(0.0, to_go))
        hit = (ahead > 0.0) & (ahead < reach) & (np.abs(ry * hx - rx * hy) < self.radius + SEEN_SIDE_M)
        if hit.sum() >= SEEN_MIN_PX and self.mapped is not None:
            at = np.flatnonzero(hit)
            hit[at[self.mapped(pts[at])]] = False  # the map's own surfaces, seen through the estimate's error
        return pts[hit] if hit.sum() >= SEEN_MIN_PX else None

    def _nudge_back(self, s, th: float):
        """Reverse KNOWN_BACK_OFF_M along ``th`` without waiting for the localiser (a wall met where it was due)."""
        x, y, _ = s.pose
        _, s = yield from self._drive(s, x - KNOWN_BACK_OFF_M * math.cos(th), y - KNOWN_BACK_OFF_M * math.sin(th), th,
                                      stop_on_bump=False)
        return s

    def _spin(self, s, heading: float):
        """Turn on the spot to ``heading`` as fast as the motors allow, braking in time; whether it got there."""
        deadline = s.time + self.cfg.turn_timeout_s
        while s.time < deadline:
            err = wrap_angle(heading - s.pose[2])
            if abs(err) < SPIN_TOL_RAD:
                return True, s
            self.vmax = self._limits[0]
            rate = min(self.top / self.half_base, math.sqrt(2 * self.pace.spin_brake * self.spin_accel * abs(err)),
                       (self.cfg.k_heading if self.pace.spin_gain is None else self.pace.spin_gain) * abs(err))
            s = yield self._wheels(0.0, math.copysign(max(rate, 0.2), err))
        return False, s

    def _run(self, sense):
        s = yield None
        n = len(self.pts)
        goal = tuple(self.pts[-1])
        if n < 2:
            return self._finish(s, True, False, "moved", goal)
        cfg = self.cfg
        x, y, _ = s.pose
        # Points the robot already stands at are not driven to (a turn on the spot for a centimetre).
        near = np.hypot(self.pts[:, 0] - x, self.pts[:, 1] - y) < NEAR_M
        if near.all():
            return self._finish(s, True, False, "moved", goal)
        if near[0]:
            k = int(np.argmin(near)) - 1
            self.pts = np.concatenate([[(x, y)], self.pts[k + 1:]])
            n = len(self.pts)
            self._profile()
        j, begin_s, lateral = self._project(x, y, 0, min(n - 2, max(0, int(np.searchsorted(self.s, LOOKAHEAD_M)) - 1)))
        heading = self.seg_heading[j]
        best_s, best_t = 0.0, s.time
        armed, start_s, respin = not s.bumped, 0.0, False
        graze_side, graze_until = 0.0, -1.0
        v, seen_skip_to = 0.0, -1.0
        while True:
            if abs(wrap_angle(heading - s.pose[2])) > START_TURN_RAD:
                turned, s = yield from self._spin(s, heading)
                if not turned:
                    return self._finish(s, False, False, "timeout", goal)
                best_t = s.time
            while True:
                x, y, th = s.pose
                nxt = j + 1 + int(np.argmax(self.stop[j + 1:]))  # the next stop: a sharp corner or the end
                window = min(nxt - 1, max(j + 1, int(np.searchsorted(self.s, self.s[j + 1] + LOOKAHEAD_M)) - 1))
                shift = self.fix() if self.fix is not None else None
                if shift is None:
                    j, along, lateral = self._project(x, y, j, window)
                else:  # steered where the walls beside it put the robot
                    j, along, lateral = self._project(x + shift[0], y + shift[1], j, window)
                lateral -= self.held[j]
                left_to_stop = self.s[nxt] - along
                if left_to_stop < STOP_TOL_M or (j == nxt - 1 and along >= self.s[nxt] - 1e-6):
                    break
                if s.bumped and not armed and along - start_s < GRACE_M:
                    pass  # still touching what the last motion backed off from
                elif s.bumped:
                    at_end = nxt == n - 1 and left_to_stop <= self.end_bump_m
                    known = self.known is not None and (self.known(x, y, th) or (
                        shift is not None and self.known(x + shift[0], y + shift[1], th)))
                    if at_end or (not known):
                        s = yield from self._back_off(s, x - BACK_OFF_M * math.cos(th), y - BACK_OFF_M * math.sin(th),
                                                      th)
                        if at_end:
                            return self._finish(s, True, False, "moved", goal)
                        self.bumped_at = (x, y, th)
                        self.rest = tuple(map(tuple, self.pts[j + 1:]))
                        return self._finish(s, False, True, "bumped", goal)
                    self.known_bumps += 1
                    if left_to_stop < CORNER_BUMP_M:  # the wall of the corner (or the end) ahead: reached
                        s = yield from self._nudge_back(s, th)
                        armed, start_s = False, along
                        break
                    # A wall grazed beside the path: steer away from it a little, driving on.
                    graze_side, graze_until = self.known_side(x, y, th), s.time + GRAZE_S
                    armed, start_s = False, along
                else:
                    armed = True
                if along > best_s + 0.01:
                    best_s, best_t = along, s.time
                elif s.time - best_t > STALL_S:
                    if STALL_PUSH and s.bumped:
                        # Pressed against something all along (the wheels turning, the body not moving): back off, and
                        # unless the map has it there, take it out of the free space as a bump (else the rest, driven
                        # next from the same place, pushes on against it).
                        known = self.known is not None and self.known(x, y, th) and not (
                            self.pressed_again is not None and self.pressed_again(x, y, th))
                        s = yield from self._back_off(s, x - BACK_OFF_M * math.cos(th), y - BACK_OFF_M * math.sin(th),
                                                      th)
                        if not known:
                            self.bumped_at = (x, y, th)
                            self.rest = tuple(map(tuple, self.pts[j + 1:]))
                            return self._finish(s, False, True, "bumped", goal)
                    if not STALL_PUSH or best_s - begin_s >= STALL_MIN_M:
                        self.rest = tuple(map(tuple, self.pts[j + 1:]))
                    return self._finish(s, False, False, "timeout", goal)
                way = (self._in_way(s, self.seg_heading[j], left_to_stop, v)
                       if s.seen is not None and along >= seen_skip_to else None)
                if way is not None:
                    # Something the map lacks ahead (a person, the cat): stop short of it and watch it go.
                    self.seen_waits += 1
                    self.watching = True
                    deadline = s.time + SEEN_WAIT_S
                    first, moved = way.mean(axis=0), False
                    while way is not None and s.time < deadline:
                        s = yield (0.0, 0.0)
                        to_go = left_to_stop - ((s.pose[0] - x) * math.cos(self.seg_heading[j])
                                                + (s.pose[1] - y) * math.sin(self.seg_heading[j]))
                        way = self._in_way(s, self.seg_heading[j], to_go, self.top)  # clear for full speed
                        if way is not None and not moved:
                            c = way.mean(axis=0)
                            moved = math.hypot(c[0] - first[0], c[1] - first[1]) > SEEN_MOVED_M
                    self.watching = False
                    best_t, v = s.time, 0.0
                    if way is None:
                        continue
                    if moved:
                        # Someone who keeps coming back into the way (a person turning back each time the robot
                        # stands in their walk): the place is taken out, the rest driven round it, no bump.
                        near = way[int(np.argmin(np.hypot(way[:, 0] - s.pose[0], way[:, 1] - s.pose[1])))]
                        self.seen_at = (float(near[0]), float(near[1]))
                        self.rest = tuple(map(tuple, self.pts[j + 1:]))
                        return self._finish(s, False, True, "seen", goal)
                    # Still there (something that stays, or an estimate off by more than the map's tolerance): driven
                    # on past it, the bumper the judge, as without a lidar.
                    hx, hy = math.cos(self.seg_heading[j]), math.sin(self.seg_heading[j])
                    seen_skip_to = along + float(np.max((way[:, 0] - x) * hx + (way[:, 1] - y) * hy)) + SEEN_PASS_M
                    continue
                v = min(self.top, math.sqrt(self.v[j + 1] ** 2 + 2 * BRAKE * max(0.0, self.s[j + 1] - along)),
                        math.sqrt(2 * BRAKE * max(0.0, left_to_stop - 0.5 * STOP_TOL_M)))
                v = max(v, MIN_SPEED)
                frac = (along - self.s[j]) / max(self.seg_len[j], 1e-9)
                kappa = (1 - frac) * self.kappa[j] + frac * self.kappa[j + 1]
                err = wrap_angle(self.seg_heading[j] - th) - max(-MAX_PULL_RAD, min(MAX_PULL_RAD,
                                                                                  math.atan2(lateral, STEER_M)))
                if s.time < graze_until:
                    err -= graze_side * GRAZE_RAD
                # The pace's wheel limit; once nothing the map lacks has been in sight for CLEAR_S, its clear one.
                self.vmax = self._limits[1 if self.clear is not None and self.clear() else 0]
                s = yield self._wheels(v, v * kappa + cfg.k_heading * err)
            if respin:
                respin = False
                continue
            if nxt >= n - 1:
                break
            j = nxt
            heading = self.seg_heading[j]
        s = yield from self._stop(s, 1)
        return self._finish(s, True, False, "moved", goal)


def plan_for(room, spec, start_xy, u_turns: bool = True) -> CoveragePlanner:
    """The coverage planner of ``room`` for a robot of ``spec`` (a ``HardwareSpec``) starting at ``start_xy``
    (``u_turns``: lanes joined by U-turns where one fits, :meth:`CoveragePlanner.u_turn`)."""
    return CoveragePlanner(room, spec.radius, spec.brush_radius, start_xy, Motion.of(spec), u_turns=u_turns)


def split_plan(planner: CoveragePlanner, legs: list[Leg], n: int) -> list[list[Leg]]:
    """``legs`` cut, between legs, into ``n`` runs of about equal estimated time (transits into a run dropped: each
    robot plans its own way to its run's first lane)."""
    if n <= 1:
        return [list(legs)]
    times = np.cumsum([planner.leg_time(leg, None) for leg in legs])
    total = times[-1] if len(times) else 0.0
    runs, k = [], 0
    for i in range(n):
        end = len(legs) if i == n - 1 else int(np.searchsorted(times, total * (i + 1) / n)) + 1
        run = [leg for leg in legs[k:end]]
        while run and run[0].kind == "transit":
            run.pop(0)
        runs.append(run)
        k = max(k, end)
    return runs


class PlannedCoverage:
    """One robot following a coverage plan on ``env`` (a reset ``PhysicsCoverageEnv``): :meth:`ticks` is its tick
    programme (the wheels commanded, the ticks to let pass yielded), for ever: when the plan is done it stands by.

    ``legs``: the plan to drive (default: the whole room's, from where the estimate puts the robot);
    ``zone``: the floor it answers for (default: the plan's target); ``pace``: how hard it drives the motors
    (:class:`Pace`).
    """

    def __init__(self, env, planner: CoveragePlanner | None = None, legs: list[Leg] | None = None,
                 zone: np.ndarray | None = None, pace: Pace = CAUTIOUS):
        self.env = env
        self.pace = pace
        x, y, _ = env.est.pose()
        self.planner = planner if planner is not None else plan_for(env.room, env.hardware_spec, (x, y))
        p = self.planner
        self.legs = list(legs) if legs is not None else p.plan(x, y)
        self.zone = zone if zone is not None else (p.target if legs is None else p.covered_by(self.legs) & p.target)
        self.centres = np.zeros(p.free.shape, dtype=np.uint8)
        """Where the estimate says the brush centre has been (the floor it believes swept is the brush around)."""
        self.bumps = self.replans = self.legs_done = self.legs_failed = self.seen_waits = 0
        self.done_at: float | None = None
        self._blocked: list[tuple[float, float, float]] = []  # (x, y, until)
        self._last = (x, y)
        self._resume: Leg | None = None
        self._pressed: list[tuple[float, float]] = []  # where follows stalled pressed (:meth:`_pressed_again`)
        self._per_scan_memo: dict = {}  # per question asked of the newest scan (:meth:`_per_scan`): (its key, answer)
        self.walls = map_walls(p.room) if EDGE_FOLLOW else None
        """The map's straight walls the edge pass is driven by (:meth:`_wall_fix`, :meth:`_hold`)."""
        self._caster = None  # the map's ray caster, for where the robot turns on the spot (:meth:`_swept_clear`)
        self._unclear_at = env.driver.time  # the last control period something the map lacks was in sight (_clear)

    def believed_swept(self) -> np.ndarray:
        return self.planner.sweep(self.centres)

    def _trace(self) -> None:
        x, y, _ = self.env.est.pose()
        self.planner.swept_by([self._last, (x, y)], self.centres)
        self._last = (x, y)

    def _sense(self):
        """The env's observation, without the points seen off the map when most of the last scan is off it (then
        the estimate is wrong, not the room: what it would stop for is the map's walls put elsewhere)."""
        obs = self.env.sense()
        seen = self.env.seen
        if seen is None or seen.unexplained > CLEAR_UNEXPLAINED or len(seen.points(self.env.driver.time)):
            self._unclear_at = self.env.driver.time
        if seen is not None and seen.unexplained > LOST_UNEXPLAINED:
            obs.seen = None
        return obs

    def _seen_near(self, x: float, y: float) -> bool:
        """Whether the robot's obstacle belief holds a point within SEEN_NEAR_M of (x, y) now."""
        return len(self._seen_at(x, y)) > 0

    def _seen_at(self, x: float, y: float) -> np.ndarray:
        """The points of the robot's obstacle belief within SEEN_NEAR_M of (x, y) now ((0, 2) without a belief)."""
        seen = self.env.seen
        if seen is None:
            return np.empty((0, 2))
        pts = seen.points(self.env.driver.time)
        return pts[np.hypot(pts[:, 0] - x, pts[:, 1] - y) < SEEN_NEAR_M]

    def _scan_fit(self) -> ScanFit | None:
        """The fit of the newest scan to the map (:func:`discretizer.localisation.scan_fit.fit_scan`), None without a
        scan newer than FIT_SCAN_AGE_S or when it leaves more than FIT_UNEXPLAINED of the echoes off the map
        (something the map lacks is in sight, or the robot is lost beyond the fit's reach)."""
        env = self.env
        if env.seen is None:
            return None

        def fit(scan, pose):
            f = fit_scan(env.seen.field, pose, scan.angles, scan.ranges, env.seen.tolerance)
            return f if f is not None and 1.0 - f.explained <= FIT_UNEXPLAINED else None

        return self._per_scan("fit", getattr(env.est, "last_scans", None), FIT_SCAN_AGE_S, fit)

    def _per_scan(self, name: str, scans: dict | None, max_age: float, answer):
        """``answer(scan, pose)`` for the newest of ``scans`` (per range sensor) if at most ``max_age`` old, ``pose``
        the filter's estimate now carried back to when it was taken (``pose_at``); asked once per scan and estimate
        (remembered under ``name``). None without such a scan, or with an estimator that keeps no poses."""
        pose_at = getattr(self.env.est, "pose_at", None)
        if not scans or pose_at is None:
            return None
        scan = max(scans.values(), key=lambda sc: sc.stamp)
        if self.env.driver.time - scan.stamp > max_age:
            return None
        pose = pose_at(scan.stamp)
        key = (scan.sensor, scan.stamp, pose)
        held = self._per_scan_memo.get(name)
        if held is None or held[0] != key:
            held = self._per_scan_memo[name] = (key, answer(scan, pose))
        return held[1]

    def _wall_fix(self) -> tuple[float, float] | None:
        """The shift from the estimate to where the newest scan's echoes off the map's straight walls beside the robot
        put it (:func:`discretizer.localisation.wall_gauge.wall_fix`), None without a scan newer than WALL_FIX_AGE_S
        or a wall within reach. Computed once per scan and filter state (the estimate carried back to the scan's
        stamp: the shift holds for the estimate now while the filter only carries it on by the odometry)."""
        newest = getattr(self.env.est, "newest", None)
        return self._per_scan("walls", newest() if newest is not None else None, WALL_FIX_AGE_S,
                              lambda scan, pose: wall_fix(self.walls, pose, scan.angles, scan.ranges))

    def _hold(self, a, b) -> float:
        """How far left of the straight run from ``a`` to ``b`` the body is WALL_HOLD_M from the map's wall the run
        goes along (within WALL_HOLD_WITHIN_M of that; :func:`discretizer.localisation.wall_gauge.beside`); 0
        elsewhere."""
        along = beside(self.walls, a, b, WALL_HOLD_M, WALL_HOLD_WITHIN_M)
        if along is None:
            return 0.0
        dist, side = along
        return side * (dist - WALL_HOLD_M)

    def _mapped(self, points) -> np.ndarray:
        """Per room-frame point seen (placed through the estimate): whether it lies on the map's surfaces once the
        newest scan's fit moves it (the map's wall seen with the estimate a little off, not something the map
        lacks)."""
        fit = self._scan_fit()
        if fit is None:
            return np.zeros(len(points), dtype=bool)
        q = fit.apply(points)
        return self.env.seen.field.at(q[:, 0], q[:, 1]) <= self.env.seen.tolerance

    def _drive(self, motion):
        env, k = self.env, 0
        while True:
            left, right = motion.act(self._sense())
            if motion.done:
                self._trace()
                return motion.result
            env.driver.command(left, right)
            yield from env._tick(motion.resting, motion.watching)
            k += 1
            if k % TRACE_EVERY == 0:
                self._trace()

    def _expire_blocks(self) -> bool:
        """Put the places whose time is up back into the free space; whether there were any."""
        now = self.env.driver.time
        if self._blocked and any(until <= now for _, _, until in self._blocked):
            self._blocked = [b for b in self._blocked if b[2] > now]
            self.planner.unblock()
            for bx, by, _ in self._blocked:
                self.planner.block(bx, by, self.planner.radius + BLOCK_M)
            return True
        return False

    def _cut_at_block(self, points: list) -> tuple[list, tuple]:
        """``points`` (a sweep's path, its first point in the free space) cut where it enters a place taken out: (the
        path up to there, the path from where it leaves the last place taken out it crosses on, empty when it never
        leaves them or enters none); (None, ()) when it enters one at once and never leaves."""
        p = self.planner
        if not p.blocked.any():
            return points, ()
        def along(i):  # the points a pixel apart along segment i, and whether each is in a place taken out
            (ax, ay), (bx, by) = points[i], points[i + 1]
            t = np.linspace(0.0, 1.0, max(2, int(math.ceil(math.hypot(bx - ax, by - ay) / p.res)) + 1))
            xs, ys = ax + t * (bx - ax), ay + t * (by - ay)
            return xs, ys, np.array([p.blocked[p.pixel(x, y)] for x, y in zip(xs, ys)])

        for i in range(len(points) - 1):
            xs, ys, hit = along(i)
            if not hit.any():
                continue
            k = int(np.argmax(hit))
            before = list(points[:i + 1]) + ([(float(xs[k - 1]), float(ys[k - 1]))] if k > 1 else [])
            # Where the path leaves the places taken out, on this segment or a later one.
            for j in range(i, len(points) - 1):
                xs, ys, hit = along(j)
                free = ~hit
                if j == i:
                    free[:k + 1] = False
                if free.any():
                    m = int(np.argmax(free))
                    out = ((float(xs[m]), float(ys[m])),) + tuple(tuple(q) for q in points[j + 1:])
                    beyond = out if len(out) >= 2 else ()
                    break
            else:
                beyond = ()
            if len(before) < 2:  # the robot stands at the place's edge: the part beyond is all there is to drive
                return (list(beyond) if beyond else None), ()
            return before, beyond
        return points, ()

    def _leg_ticks(self, leg: Leg):
        """Drive one leg (a transit is routed again from here on the free space as it stands, a lane begun from
        elsewhere is reached by a route first); its result, None when no route leads there now."""
        env, p = self.env, self.planner
        points, beyond = list(leg.points), ()
        x, y, _ = env.est.pose()
        if leg.kind in ("transit", "patch"):
            way = p.route_to(x, y, *points[-1])
            if way is None:
                return None
            points = way or [points[-1]]
        else:
            # A sweep resumed beyond a bump begins where it leaves the place taken out (no route leads into it).
            while len(points) > 2 and not p.space[p.pixel(*points[0])]:
                points.pop(0)
            # A sweep whose path runs through a place taken out is driven up to it; its part beyond is the rest,
            # reached next by a route round it (driven into it, the robot meets what it bumped there again).
            points, beyond = self._cut_at_block(points)
            if points is None:
                return None
        if leg.kind not in ("transit", "patch") and math.hypot(points[0][0] - x, points[0][1] - y) > OFF_PATH_M:
            way = p.route_to(x, y, *points[0])
            if way is None:
                return None
            points = way[:-1] + points
        end_bump = END_BUMP_M if leg.kind == "lane" else 0.0
        edge = self.walls is not None and leg.kind == "loop"  # the edge pass, driven by the walls (EDGE_FOLLOW)
        motion = FollowPath(points, env.room, env.hardware_spec, self._sense(), env.primitive_config, end_bump,
                            self._known_bump, self._wall_side, self._stand_off, self._mapped, self.pace,
                            self._wall_fix if edge else None, self._hold if edge else None,
                            self._swept_clear if edge else None, self._clear, self._pressed_again)
        result: PrimitiveResult = yield from self._drive(motion)
        self.seen_waits += motion.seen_waits
        rest = getattr(motion, "rest", ())
        if not result.success and leg.kind in RESUMED and len(rest) >= 2:
            self._resume = Leg(tuple(rest) + beyond, leg.kind)
        elif beyond:
            self._resume = Leg(beyond, leg.kind)
        self._take_out(motion)
        return result

    def _take_out(self, motion) -> None:
        """Take out of the free space where a follower (a :class:`FollowPath` that has ended) met something the map
        lacks: where the bumper fired (``bumped_at``, the follower judged it not the map's, ``_known_bump``; held
        SEEN_BLOCK_S where the lidar saw something there too, else BLOCK_S), or what moved and stayed in its way
        (``seen_at``; held SEEN_BLOCK_S)."""
        p, now = self.planner, self.env.driver.time
        if motion.seen_at is not None:
            bx, by = motion.seen_at
            self._blocked.append((bx, by, now + SEEN_BLOCK_S))
            p.block(bx, by, p.radius + BLOCK_M)
        if motion.bumped_at is not None:
            self.bumps += 1
            bx, by, bth = motion.bumped_at
            bx, by = bx + p.radius * math.cos(bth), by + p.radius * math.sin(bth)
            hold = SEEN_BLOCK_S if self._seen_near(bx, by) else BLOCK_S
            self._blocked.append((bx, by, now + hold))
            p.block(bx, by, p.radius + BLOCK_M)

    def _pressed_again(self, x: float, y: float, th: float) -> bool:
        """Whether a follow stalled pressed against what the map has at (x, y) (the estimate) is within PRESSED_AGAIN_M
        of where one stalled so before; the place remembered for the next."""
        again = any(math.hypot(x - px, y - py) < PRESSED_AGAIN_M for px, py in self._pressed)
        self._pressed.append((x, y))
        return again

    def _known(self, x: float, y: float, near: float = KNOWN_BUMP_M) -> bool:
        """Whether (x, y) is within ``near`` of the map's obstacles (or outside the map's floor)."""
        p = self.planner
        iy, ix = p.pixel(x, y)
        return not p.free[iy, ix] or p.clearance[iy, ix] < near

    def _known_bump(self, x: float, y: float, th: float) -> bool:
        """Whether a bump of a robot at (x, y) facing ``th`` (the estimate) is the map's: its front is within
        KNOWN_BUMP_M of the map's obstacles, or any point of its bumper's arc within KNOWN_SIDE_M (driving along a
        wall, or round an obstacle's corner, with the estimate a little off fires the bumper there: the map's
        obstacle, not something in the corridor). Either at the estimate or where the newest scan's fit to the map
        puts the robot (:meth:`_scan_fit`: the estimate 5-15 cm off along a corridor puts the map's wall that far
        from the bumper), unless the robot's obstacle belief holds a point within SEEN_NEAR_M of where the bumper
        fired that the fit leaves off the map."""
        if self._known_at(x, y, th):
            return True
        fit = self._scan_fit()
        if fit is None or not self._known_at(*fit.pose(x, y, th)):
            return False
        # Unless the lidar sees something the map lacks (the fit leaves it off the map) where the bumper fired: a
        # chair moved is a few echoes, too few to spoil the fit.
        r = self.planner.radius
        near = self._seen_at(x + r * math.cos(th), y + r * math.sin(th))
        return not len(near) or bool(self._mapped(near).all())

    def _known_at(self, x: float, y: float, th: float) -> bool:
        r = self.planner.radius
        if self._known(x + r * math.cos(th), y + r * math.sin(th)):
            return True
        half = 0.5 * self.env.hardware_spec.bumper_arc
        return any(self._known(x + r * math.cos(th + a), y + r * math.sin(th + a), KNOWN_SIDE_M)
                   for a in np.linspace(-half, half, BUMPER_PROBES))

    def _swept_clear(self, x: float, y: float, h_in: float, h_out: float) -> tuple[float, float]:
        """(x, y), where the robot turns on the spot from heading ``h_in`` to ``h_out``, moved to SPIN_CLEARANCE_M
        beyond the body from the map's obstacles its bumper sweeps turning there (the bumper's arc, turned from one
        heading to the other: turning away from the wall beside it, only the wall ahead), straight away from the
        nearest of them (a few steps), where the free space has room (:meth:`_stand_off` moves it from every
        obstacle, the wall beside it too, so the run along that wall ended 7 mm off it)."""
        p = self.planner
        turn = wrap_angle(h_out - h_in)
        half = 0.5 * self.env.hardware_spec.bumper_arc
        angles = h_in + np.arange(min(0.0, turn) - half, max(0.0, turn) + half + 1e-9, SWEEP_STEP_RAD)
        if self._caster is None:
            from robotsim.raycast import RayCaster

            self._caster = RayCaster(p.room)
        need = p.radius + SPIN_CLEARANCE_M
        for _ in range(3):
            r = self._caster.cast(x, y, 0.0, angles, 2 * need)
            k = int(np.argmin(r))
            short = need - float(r[k])
            if short <= 1e-4:
                break
            nx, ny = x - short * math.cos(angles[k]), y - short * math.sin(angles[k])
            if not p.space_map[p.pixel(nx, ny)]:
                break
            x, y = nx, ny
        return (float(x), float(y))

    def _clear(self) -> bool:
        """Whether nothing the map lacks has been in sight for CLEAR_S: since then every scan has left at most
        CLEAR_UNEXPLAINED of its echoes off the map and the obstacle belief has held no point (:meth:`_sense` notes
        the last control period when either was not so)."""
        return self.env.driver.time - self._unclear_at >= CLEAR_S

    def _stand_off(self, x: float, y: float) -> tuple[float, float]:
        """(x, y) moved out along the map's clearance gradient to SPIN_CLEARANCE_M beyond the body (a few steps: the
        gradient bends in corners), where the free space has room."""
        p = self.planner
        for _ in range(3):
            iy, ix = p.pixel(x, y)
            short = p.radius + SPIN_CLEARANCE_M - p.clearance[iy, ix]
            if short <= 1e-4:
                break
            nx, ny = x + short * p._out[0][iy, ix], y + short * p._out[1][iy, ix]
            if not p.space_map[p.pixel(nx, ny)]:
                break
            x, y = nx, ny
        return (float(x), float(y))

    def _wall_side(self, x: float, y: float, th: float) -> float:
        """+1 when the map's obstacles nearest the bumper are on the robot's left, -1 on its right (where the newest
        scan's fit puts the robot, when the bump is the map's only there)."""
        fit = self._scan_fit() if not self._known_at(x, y, th) else None
        if fit is not None:
            x, y, th = fit.pose(x, y, th)
        p, r = self.planner, self.planner.radius
        half = 0.5 * self.env.hardware_spec.bumper_arc

        def near(sign):
            return min(p.clearance[p.pixel(x + r * math.cos(th + a), y + r * math.sin(th + a))]
                       for a in sign * np.linspace(0.0, half, BUMPER_PROBES))
        return 1.0 if near(1.0) <= near(-1.0) else -1.0

    def ticks(self):
        env = self.env
        queue = list(self.legs)
        passes = 0
        waiting: list[Leg] = []  # sweeps no route leads to while a place stays blocked, in the plan's order
        while True:
            while queue or waiting:
                expired = self._expire_blocks()
                if waiting and (expired or not queue):
                    # A block has expired, or nothing else is left to drive: the sweeps it cut off come first now. With
                    # nothing else left, what is still blocked is forgotten (in a room the map shows, a block that
                    # cuts the plan off for longer than the rest of it takes is the estimate's mistake, not a wall).
                    if not queue and self._blocked:
                        self._blocked = []
                        self.planner.unblock()
                    queue[:0], waiting = waiting, []
                leg = queue.pop(0)
                self._resume = None
                result = yield from self._leg_ticks(leg)
                if result is None and leg.kind != "transit" and self._blocked:
                    waiting.append(leg)  # driven once the block that cuts it off expires
                    continue
                if result is not None and result.success:
                    self.legs_done += 1
                else:
                    self.legs_failed += 1
                if self._resume is not None:  # the rest of a sweep the bumper stopped, routed to round the block
                    queue.insert(0, self._resume)
            if passes >= FINAL_PASSES:
                break
            passes += 1
            # Once more over the floor believed unswept, what was found blocked forgotten.
            self._blocked = []
            self.planner.unblock()
            x, y, _ = env.est.pose()
            uncovered_target = self.zone & ~self.believed_swept()
            queue = self.planner.plan(x, y, covered=~uncovered_target, min_gain=FINAL_MIN_GAIN_PX,
                                      edge_lanes=True)
            self.replans += 1
            if not queue:
                break
        self.done_at = env.driver.time
        yield from env.idle_ticks()

    def stats(self) -> dict:
        return {"legs": len(self.legs), "legs_done": self.legs_done, "legs_failed": self.legs_failed,
                "bumps_replanned": self.bumps, "replans": self.replans, "done_at_s": self.done_at,
                "seen_waits": self.seen_waits,
                "estimated_s": self.planner.duration(self.legs)}


def planner_mcl(config=None):
    """The localiser the planner's robot runs: ``config`` (an ``MCLConfig``; None: its defaults) with the bumper as
    evidence once per press, the scans' gate left alone (``MCLConfig.bump_onset``, when BUMP_ONSET)."""
    from discretizer.localisation.config import MCLConfig

    config = config or MCLConfig()
    if BUMP_ONSET and not config.bump_onset:
        config = replace(config, bump_onset=True)
    if CLUSTER_BY_MASS and not config.cluster_by_mass:
        config = replace(config, cluster_by_mass=True)
    return config


def run_planner(room, seconds: float, seed: int, noise="none", sensing: str = "lidar", estimator: str = "mcl",
                start=None, options: dict | None = None, robot_factory=None, mcl_config=None,
                pace=DEFAULT_PACE) -> dict:
    """The planner on one robot for ``seconds`` of simulated time: a ``PhysicsCoverageEnv`` seeded with ``seed``
    (so its robot is the agent's of the same seed), from ``start`` (a cell; default the room's start cell),
    localising with ``mcl_config`` (a ``discretizer.localisation.MCLConfig``; None: its defaults), following at
    ``pace`` (a :class:`Pace` or its name in PACES: "cautious", the default ``DEFAULT_PACE``, or "motors").

    Returns the classic controllers' figures (``cell_coverage``: cells dirty at the start cleaned; ``floor_coverage``,
    ``time_to_90_s``, ``path_length_m``, ``bumps``, ``floor_curve``), the coverage ``record`` and the plan's ``plan``
    figures, beside the localisation error along the run (``localisation_error_mean_m``, ``_max_m``).
    """
    pace = pace_of(pace)
    env = PhysicsCoverageEnv(room, noise=noise, sensing=sensing, estimator=estimator, max_steps=1,
                             robot_factory=robot_factory, mcl_config=planner_mcl(mcl_config),
                             live_obstacles=LIVE_OBSTACLES)
    opts = dict(options or {})
    if start is not None:
        opts["start"] = start
    errors = []
    inner = opts.get("on_tick")

    def on_tick(e):
        if e.truth is not None and e._ticks % 60 == 0:
            p, q = e.truth.pose(), e.est.pose()
            errors.append(math.hypot(p[0] - q[0], p[1] - q[1]))
        if inner is not None:
            inner(e)

    opts["on_tick"] = on_tick
    env.reset(seed=seed, options=opts)
    follower = PlannedCoverage(env, pace=pace)
    program = follower.ticks()
    dt = env.hardware_spec.dt
    ticks = int(round(seconds / dt))
    while (left := ticks - int(round(env.driver.time / dt))) > 0:
        env.driver.wait(min(next(program), left))
    return planner_result(env, follower, errors)


def planner_result(env, follower: PlannedCoverage, errors) -> dict:
    """The figures of a planner run (see :func:`run_planner`)."""
    out = {"plan": follower.stats(), "localisation_error_mean_m": float(np.mean(errors)) if errors else None,
           "localisation_error_max_m": float(np.max(errors)) if errors else None}
    record = env.coverage_record()
    if record is not None:
        r = record.summary()
        out.update({"cell_coverage": r["cells"], "floor_coverage": r["floor"], "time_to_90_s": r["time_to_90_s"],
                    "path_length_m": r["distance_m"], "bumps": r["bumps"],
                    "floor_curve": [(float(t), float(c)) for t, c in zip(record.t, record.floor)],
                    "record": record.to_dict()})
    return out


class PlannerController:
    """The ``planner`` as the bridge's registry (``discretizer.controller_registry``) makes it: it localises as
    the agent does, so it runs on its own env (:func:`run_planner`) instead of ``reset``/``act`` on a bare driver."""

    localises = True

    def __init__(self, setting):
        self.setting = setting

    def run(self, room, seconds: float, seed: int, noise="none", start=None) -> dict:
        """One robot planning and following for ``seconds`` (:func:`run_planner`), sensing, localising and at the
        pace the setting says (its ``mcl_config`` and ``pace`` too)."""
        s = self.setting
        return run_planner(room, seconds, seed, noise=noise, sensing=s.sensing or s.hardware, estimator=s.estimator,
                           start=start, mcl_config=s.mcl_config, pace=s.pace)


def planner_controller(setting) -> PlannerController:
    """The maker ``discretizer.controller_registry.BRIDGE_CONTROLLERS`` names: the planner for a ControllerSetting."""
    return PlannerController(setting)
