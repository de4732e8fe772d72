"""The ``planner`` controller: what a lidar vacuum runs, for the honest robot.

It plans a complete coverage path on the KNOWN MAP (:mod:`discretizer.coverage_plan`:
Choset's boustrophedon cellular decomposition, then the floor the lanes left)
and follows it on the LOCALISER'S ESTIMATE through the ``RobotDriver`` seam,
with the bridge's motion code (:mod:`discretizer.primitives`: turn on the
spot, drive under feedback to a point, back off after a bump), exactly as the
grid agent's moves run: a :class:`discretizer.env_physics.PhysicsCoverageEnv`
gives it the driver, the estimator (MCL on the lidar by default; the oracle
as its labelled upper bound) and the control loop.

What the map does not show (people, pets, furniture moved since the map was
drawn) it meets with the bumper: the place where the bumper fired is taken
out of the free space for ``BLOCK_S`` seconds (unless the map has an obstacle
within ``KNOWN_BUMP_M`` of it: that is the map's wall, met a little early by an
estimate a few centimetres off, and blocking it would close a corridor only a
little wider than the robot), the rest of that lane is left
for later, and every route to the next lane is planned again on the free
space as it now stands. When the plan is done it plans once more, over the
floor its own estimate says it has not swept, with what it found blocked
forgotten (people move on), and drives that too.

It never reads ground truth: the plan is made from the map, followed on the
estimate, and the floor it believes swept is the brush laid along the
estimate. The simulator's truth only scores it (the coverage record).

Several robots split one plan (:func:`split_plan`): the legs of the whole
room's plan, in order, are cut into as many runs of equal estimated time as
there are robots, each robot drives its own run (its first route planned from
where it stands) and then the floor of its run it has missed; the room of
several planners is :func:`discretizer.fleet.run_planner_fleet`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from discretizer.coverage_plan import CoveragePlanner, Leg, Motion
from discretizer.env_physics import PhysicsCoverageEnv
from discretizer.primitives import PrimitiveResult, _Motion
from robotsim.noise import wrap_angle

PLANNER = "planner"
"""The controller's name wherever controllers are chosen."""
BLOCK_S = 60.0
"""How long a place where the bumper fired stays out of the free space (s)."""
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
SIDE_RAD = math.radians(40)
"""The bumper's sides: this far off the heading and more ..."""
KNOWN_SIDE_M = 0.02
"""... this close to the map's obstacles, a bump is a wall grazed beside the path: nothing is taken out either."""
BUMPER_PROBES = 6
"""Points along each side of the bumper's arc that test a bump against the map."""
OFF_PATH_M = 0.04
"""A lane begun farther than this from where the estimate puts the robot is reached by a route first."""
TRACE_EVERY = 3
"""Ticks between the estimated positions the believed-swept floor is laid along (20 Hz at 60 Hz ticks)."""


class FollowLeg(_Motion):
    """Drive through a leg's points from wherever the estimate says the robot is: at each point that turns
    the path, turn on the spot; drive to it under feedback. A bump ends it: the robot backs off ``BACK_OFF_M``
    and the result says where (``bumped_at``, the pose estimate then) and after which point."""

    def __init__(self, points, room, spec, sense, config=None, end_bump_m: float = 0.0):
        super().__init__(room, spec, sense, config)
        self.points = [(float(x), float(y)) for x, y in points]
        self.end_bump_m = end_bump_m
        self.bumped_at: tuple[float, float, float] | None = None
        """The pose estimate when the bumper fired."""
        self.reached = 0
        """Points reached so far."""
        self._begin(sense)

    def _run(self, sense):
        s = yield None
        goal = self.points[-1]
        pause = self.pause_steps
        base = self.cfg
        for wx, wy in self.points:
            x0, y0, th = s.pose
            if math.hypot(wx - x0, wy - y0) < self.cfg.position_tol:
                self.reached += 1
                continue
            heading = math.atan2(wy - y0, wx - x0)
            if abs(wrap_angle(heading - th)) > math.radians(8):
                turned, s = yield from self._turn(s, heading)
                s = yield from self._stop(s, pause)
                if not turned:
                    return self._finish(s, False, False, "timeout", goal)
            # The primitives' time-out is for a 0.4 m drive; a lane runs the room's length.
            self.cfg = replace(base, drive_timeout_s=max(base.drive_timeout_s,
                                                         3.0 + 2.0 * math.hypot(wx - x0, wy - y0) / self.vmax))
            outcome, s = yield from self._drive(s, wx, wy, heading, stop_on_bump=True)
            self.cfg = base
            if outcome == "bumped":
                bx, by, bth = s.pose
                if math.hypot(goal[0] - bx, goal[1] - by) <= self.end_bump_m and (wx, wy) == goal:
                    s = yield from self._back_off(s, bx - BACK_OFF_M * math.cos(heading),
                                                  by - BACK_OFF_M * math.sin(heading), heading)
                    return self._finish(s, True, False, "moved", goal)
                self.bumped_at = (bx, by, bth)
                s = yield from self._back_off(s, bx - BACK_OFF_M * math.cos(heading),
                                              by - BACK_OFF_M * math.sin(heading), heading)
                return self._finish(s, False, True, "bumped", goal)
            if outcome == "timeout":
                return self._finish(s, False, False, "timeout", goal)
            self.reached += 1
        s = yield from self._stop(s, self.settle_steps)
        return self._finish(s, True, False, "moved", goal)


def plan_for(room, spec, start_xy) -> CoveragePlanner:
    """The coverage planner of ``room`` for a robot of ``spec`` (a ``HardwareSpec``) starting at ``start_xy``."""
    return CoveragePlanner(room, spec.radius, spec.brush_radius, start_xy, Motion.of(spec))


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
    ``zone``: the floor it answers for (default: the plan's target).
    """

    def __init__(self, env, planner: CoveragePlanner | None = None, legs: list[Leg] | None = None,
                 zone: np.ndarray | None = None):
        self.env = env
        x, y, _ = env.est.pose()
        self.planner = planner if planner is not None else plan_for(env.room, env.hardware_spec, (x, y))
        p = self.planner
        self.legs = list(legs) if legs is not None else p.plan(x, y)
        self.zone = zone if zone is not None else (p.target if legs is None else p.covered_by(self.legs) & p.target)
        self.centres = np.zeros(p.free.shape, dtype=np.uint8)
        """Where the estimate says the brush centre has been (the floor it believes swept is the brush around)."""
        self.bumps = self.replans = self.legs_done = self.legs_failed = 0
        self.done_at: float | None = None
        self._blocked: list[tuple[float, float, float]] = []  # (x, y, until)
        self._last = (x, y)

    def believed_swept(self) -> np.ndarray:
        return self.planner.sweep(self.centres)

    def _trace(self) -> None:
        x, y, _ = self.env.est.pose()
        self.planner.swept_by([self._last, (x, y)], self.centres)
        self._last = (x, y)

    def _drive(self, motion):
        env, k = self.env, 0
        while True:
            left, right = motion.act(env.est.sense())
            if motion.done:
                self._trace()
                return motion.result
            env.driver.command(left, right)
            yield from env._tick(motion.resting)
            k += 1
            if k % TRACE_EVERY == 0:
                self._trace()

    def _expire_blocks(self) -> None:
        now = self.env.driver.time
        if self._blocked and any(until <= now for _, _, until in self._blocked):
            self._blocked = [b for b in self._blocked if b[2] > now]
            self.planner.unblock()
            for bx, by, _ in self._blocked:
                self.planner.block(bx, by, self.planner.radius + BLOCK_M)

    def _leg_ticks(self, leg: Leg):
        """Drive one leg (a transit is routed again from here on the free space as it stands, a lane begun from
        elsewhere is reached by a route first); its result, None when no route leads there now."""
        env, p = self.env, self.planner
        points = list(leg.points)
        x, y, _ = env.est.pose()
        if leg.kind in ("transit", "patch"):
            way = p.route_to(x, y, *points[-1])
            if way is None:
                return None
            points = way or [points[-1]]
        elif math.hypot(points[0][0] - x, points[0][1] - y) > OFF_PATH_M:
            way = p.route_to(x, y, *points[0])
            if way is None:
                return None
            points = way[:-1] + points
        end_bump = END_BUMP_M if leg.kind == "lane" else 0.0
        motion = FollowLeg(points, env.room, env.hardware_spec, env.est.sense(), env.primitive_config, end_bump)
        result: PrimitiveResult = yield from self._drive(motion)
        if motion.bumped_at is not None and not self._known_bump(*motion.bumped_at):
            self.bumps += 1
            bx, by, bth = motion.bumped_at
            bx, by = bx + p.radius * math.cos(bth), by + p.radius * math.sin(bth)
            self._blocked.append((bx, by, env.driver.time + BLOCK_S))
            p.block(bx, by, p.radius + BLOCK_M)
        return result

    def _known(self, x: float, y: float, near: float = KNOWN_BUMP_M) -> bool:
        """Whether (x, y) is within ``near`` of the map's obstacles (or outside the map's floor)."""
        p = self.planner
        iy, ix = p.pixel(x, y)
        return not p.free[iy, ix] or p.clearance[iy, ix] < near

    def _known_bump(self, x: float, y: float, th: float) -> bool:
        """Whether a bump of a robot at (x, y) facing ``th`` (the estimate) is the map's: its front is within
        KNOWN_BUMP_M of the map's obstacles, or its bumper's side (SIDE_RAD off the heading and more) within
        KNOWN_SIDE_M (driving along a wall with the estimate a little off fires the side: the wall, not something
        in the corridor)."""
        r = self.planner.radius
        if self._known(x + r * math.cos(th), y + r * math.sin(th)):
            return True
        half = 0.5 * self.env.hardware_spec.bumper_arc
        sides = np.linspace(SIDE_RAD, max(SIDE_RAD, half), BUMPER_PROBES)
        return any(self._known(x + r * math.cos(th + a), y + r * math.sin(th + a), KNOWN_SIDE_M)
                   for a in np.concatenate([sides, -sides]))

    def ticks(self):
        env = self.env
        queue = list(self.legs)
        passes = 0
        while True:
            while queue:
                self._expire_blocks()
                leg = queue.pop(0)
                result = yield from self._leg_ticks(leg)
                if result is not None and result.success:
                    self.legs_done += 1
                else:
                    self.legs_failed += 1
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
                "estimated_s": self.planner.duration(self.legs)}


def run_planner(room, seconds: float, seed: int, noise="none", sensing: str = "lidar", estimator: str = "mcl",
                start=None, options: dict | None = None, robot_factory=None) -> dict:
    """The planner on one robot for ``seconds`` of simulated time: a ``PhysicsCoverageEnv`` seeded with ``seed``
    (so its robot is the agent's of the same seed), from ``start`` (a cell; default the room's start cell).

    Returns the classic controllers' figures (``coverage``: cells dirty at the start cleaned; ``floor_coverage``,
    ``time_to_90_s``, ``path_length_m``, ``bumps``, ``curve``), the coverage ``record`` and the plan's ``plan``
    figures, beside the localisation error along the run (``localisation_error_mean_m``, ``_max_m``).
    """
    env = PhysicsCoverageEnv(room, noise=noise, sensing=sensing, estimator=estimator, max_steps=1,
                             robot_factory=robot_factory)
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
    follower = PlannedCoverage(env)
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
        out.update({"coverage": r["cells"], "floor_coverage": r["floor"], "time_to_90_s": r["time_to_90_s"],
                    "path_length_m": r["distance_m"], "bumps": r["bumps"],
                    "curve": [(float(t), float(c)) for t, c in zip(record.t, record.floor)],
                    "record": record.to_dict()})
    return out


class PlannerController:
    """The ``planner`` as the bridge's controller registry makes it (``discretizer.controllers``): it localises as
    the agent does, so it runs on its own env (:func:`run_planner`) instead of ``reset``/``act`` on a bare driver."""

    localises = True

    def __init__(self, setting):
        self.setting = setting

    def run(self, room, seconds: float, seed: int, noise="none", start=None) -> dict:
        """One robot planning and following for ``seconds`` (:func:`run_planner`), sensing and localising as the
        setting says."""
        s = self.setting
        return run_planner(room, seconds, seed, noise=noise, sensing=s.sensing or s.hardware, estimator=s.estimator,
                           start=start)


def planner_controller(setting) -> PlannerController:
    """The registry's maker (``discretizer.controllers.BRIDGE_CONTROLLERS``): the planner for a ControllerSetting."""
    return PlannerController(setting)
