"""The world apart from its robots: :class:`World`, one room that 1 to ``MAX_ROBOTS`` robots share.

It holds the room (the map's, and as arranged this episode), the pymunk space, the clock, the dirt field,
the moving obstacles, the ray caster of the static geometry and the tick loop; every robot's drive, sensors
and brush are its :class:`robotsim.body.Robot`'s. One tick: every robot drives (its drive's ``drive()``), the
movers step, the space steps ``substeps`` times, the clock advances, every robot senses
(:meth:`Robot.sense`), robot contacts are counted, dirt regrows at the control rate and the robots' due tick
hooks fire.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from robotsim.body import Robot
from robotsim.bumpers import debounce_ticks
from robotsim.config import SimConfig
from robotsim.dirt import DirtField
from robotsim.living import MovingObstacles
from robotsim.metrics import reachable_floor
from robotsim.movers import displace
from robotsim.pmfast import space_stepper
from robotsim.room import COLLISION_OBSTACLE, COLLISION_ROBOT, START_CLEARANCE, Room

_NO_SEGMENTS = np.zeros((0, 4))


class World:
    """One room that 1 to ``MAX_ROBOTS`` robots share: the pymunk space, the clock, the dirt field, the movers.

    :meth:`step` steps the space once per tick with every robot in it; each
    robot is a :class:`robotsim.body.Robot` in :attr:`robots`, driven and read
    as a lone one is. Robots are dynamic bodies that collide with each other; a
    bumper fires on another robot as on a wall, and each robot's contacts are
    reported to it only. Every robot's range readings see the others, as
    discs, through ``Robot.rays.add_moving_geometry``, and the movers likewise.

    ``starts``: one pose per robot; ``None`` places one by the rule of
    :func:`robotsim.starts.fleet_starts` (robot 0: the map's start).
    ``robots``: the objects that stand as the robots, one per start, not yet
    joined to a world (a :class:`robotsim.sim.Simulation` passes itself);
    None makes a :class:`robotsim.body.Robot` per start.
    Seeds: robot 0 draws exactly the streams a lone Simulation draws from
    ``seed``, so a room of one is that simulation bit for bit; robot i > 0
    draws the same layout from child i - 1 of a further spawn.
    """

    def __init__(self, room: Room, config: SimConfig | None = None, starts=(None,), seed=None, robots=None):
        from robotsim.starts import check_robot_count, check_starts, fleet_starts

        self.room = room
        self.config = config = config if config is not None else SimConfig()
        config.validate()
        config.check_movers(room)
        rc = config.robot
        n = check_robot_count(len(starts), room.source)
        starts = list(starts)
        if any(s is None for s in starts):
            rule = fleet_starts(room, rc.radius, n, starts[0])
            starts = [rule[i] if s is None else s for i, s in enumerate(starts)]
        self.starts = starts
        check_starts(room, rc.radius, self.starts)
        res = room.cell_size / config.dirt.pixels_per_cell
        free = ~room.occupancy(res)
        reach = reachable_floor(free, res, self.starts[0], rc.radius, rc.brush_radius)
        for s in self.starts[1:]:
            reach |= reachable_floor(free, res, s, rc.radius, rc.brush_radius)
        self.reachable = reach
        """Boolean raster of the floor a brush can reach from the starts (the coverage denominator)."""
        self.n_reachable = max(1, int(reach.sum()))
        self.dirt = DirtField(free, res, room.n_cells, config.dirt)
        self.dirt.reach = np.ascontiguousarray(reach)
        self.range_max = rc.range_max if rc.range_max is not None else 2 * room.cell_size
        self.fan_angles = [math.radians(a) for a in rc.fan_angles_deg]
        self._caster = None
        if robots is not None and len(robots) != n:
            raise ValueError(f"{len(robots)} robots for {n} starts")
        self.robots: list[Robot] = list(robots) if robots is not None else [Robot() for _ in range(n)]
        """The robots, in order; robot i's streams and colour follow its place."""
        self._debounce = debounce_ticks(config.dt)
        for i, robot in enumerate(self.robots):
            robot.join(self, i)
        self.reset(seed)

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    @property
    def time(self) -> float:
        """Simulated seconds since reset."""
        return self.tick * self.config.dt

    @property
    def ray_caster(self):
        """The numba :class:`robotsim.raycast.RayCaster` of the room's static geometry as it stands (built on first
        use per episode arrangement)."""
        if self._caster is None:
            from robotsim.raycast import RayCaster

            self._caster = RayCaster(self.arranged)
        return self._caster

    def reset(self, seed=None) -> None:
        """Start a new episode: fresh space, every robot at its start, dirt repopulated."""
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self._runner = None  # the tick loop is made for this episode's space on the first step
        self.seed_sequence = ss
        """The SeedSequence this episode draws from (its entropy is the seed actually used)."""
        robots = self.robots
        self._rng_dirt = robots[0].reset_streams(ss)
        for robot, child in zip(robots[1:], ss.spawn(len(robots) - 1) if len(robots) > 1 else ()):
            robot.reset_streams(child)
        displace_ss, movers_ss = ss.spawn(1)[0].spawn(2)  # the living room's (robotsim.movers) own stream
        cfg = self.config
        arranged = self._arrange(displace_ss)
        if arranged is not getattr(self, "arranged", None):
            self._caster = None
        self.arranged = arranged
        """The room as it stands this episode: the map's (``room``) with its displaced furniture moved."""
        self.space = space = arranged.build_space()
        for robot in robots:
            robot.place(space)
        self.dirt.reset(self._rng_dirt)
        self.tick = 0
        self.collisions = 0
        """Contact onsets between two robots' bodies (ground truth)."""
        for robot in robots:
            body = robot.chassis
            space.on_collision(body.bumper.collision_type, COLLISION_OBSTACLE, pre_solve=body.on_bumper)
            if len(robots) > 1:
                space.on_collision(body.bumper.collision_type, COLLISION_ROBOT, pre_solve=body.on_bumper)
        if len(robots) > 1:
            index = {robot.chassis.body: robot.index for robot in robots}
            touching = self._touching = set()

            def robots_touch(arbiter, space_, data):
                a, b = (index[s.body] for s in arbiter.shapes)
                touching.add((min(a, b), max(a, b)))

            space.on_collision(COLLISION_ROBOT, COLLISION_ROBOT, pre_solve=robots_touch)
            self._touched: set = set()
            self._last_touch: dict = {}
        for robot in robots:
            robot.reset_state()
        for robot in robots:
            if len(robots) > 1:
                robot.rays.add_moving_geometry(self._others_of(robot.index))
        self.movers = None
        """The episode's moving obstacles (``robotsim.living.MovingObstacles``), None in a room without."""
        if self.room.movers:
            self.movers = MovingObstacles(space, self.room.movers, movers_ss, [(s.x, s.y) for s in self.starts],
                                          cfg.robot.radius, self.room.source)
            for robot in robots:
                robot.rays.add_moving_geometry(self.movers.geometry)

    def _arrange(self, seed: np.random.SeedSequence) -> Room:
        """The map's room with its displaced furniture moved by a draw from ``seed`` (the room itself if none)."""
        if not self.room.displaced:
            return self.room
        clear = [(s.x, s.y, self.config.robot.radius + START_CLEARANCE) for s in self.starts]
        return replace(self.room, shapes=displace(self.room, np.random.default_rng(seed), clear))

    def _others_of(self, index: int):
        """A moving-geometry provider: every robot's body but robot ``index``'s, as discs (x, y, r)."""
        r = self.config.robot.radius
        others = [robot.chassis.body for robot in self.robots if robot.index != index]

        def geometry():
            return _NO_SEGMENTS, np.array([(b.position.x, b.position.y, r) for b in others])

        return geometry

    def step(self, n_ticks: int | None = None, duration: float | None = None) -> None:
        """Advance by ``n_ticks`` ticks, or by ``duration`` seconds rounded to whole ticks (default 1 tick)."""
        if duration is not None:
            n_ticks = int(round(duration / self.config.dt))
        elif n_ticks is None:
            n_ticks = 1
        elif type(n_ticks) is not int:
            n_ticks = int(n_ticks)
        run = self._runner
        if run is None:
            run = self._runner = self._make_runner()
        run(n_ticks)

    def _make_runner(self):
        """The tick loop of this episode's space and robots (made once per reset, not per step)."""
        cfg = self.config
        substeps = cfg.substeps
        space_step = space_stepper(self.space, cfg.dt / substeps, substeps)
        robots = self.robots
        several = len(robots) > 1
        ce = cfg.control_every
        accumulate = cfg.dirt.accumulate_per_s > 0
        drives = [robot.drive.drive for robot in robots]
        senses = [robot.sense for robot in robots]
        positions = [robot.position for robot in robots]
        movers, dt = self.movers, cfg.dt
        if not several and movers is None and not accumulate:
            # One robot in a still room (the common case): the same steps as below, fewer tests.
            robot = robots[0]
            drive, sense = drives[0], senses[0]

            def run_one(n: int) -> None:
                for _ in range(n):
                    drive()
                    space_step()
                    tick = self.tick = self.tick + 1
                    sense(tick)
                    if tick >= robot.next_hook_tick:
                        robot.fire_hooks()

            return run_one

        def run(n: int) -> None:
            for _ in range(n):
                for drive in drives:
                    drive()
                if movers is not None:
                    movers.advance(dt, [position() for position in positions])
                if several:
                    self._touching.clear()
                space_step()
                self.tick += 1
                tick = self.tick
                for sense in senses:
                    sense(tick)
                if several:
                    self._count_collisions(tick)
                if accumulate and tick % ce == 0:
                    self.dirt.accumulate(ce * cfg.dt, self._rng_dirt)
                for robot in robots:
                    if tick >= robot.next_hook_tick:
                        robot.fire_hooks()

        return run

    def _count_collisions(self, tick: int) -> None:
        # As with bumps: contacts that flicker while two robots slide past each other are one
        # collision; a new one counts only after DEBOUNCE_S without contact.
        now, last = self._touching, self._last_touch
        debounce = self._debounce
        for pair in now:
            if pair not in self._touched and tick - last.get(pair, -(10**9)) > debounce:
                self.collisions += 1
                for i in pair:
                    self.robots[i].robot_collisions += 1
            last[pair] = tick
        self._touched = set(now)

    def flush(self) -> None:
        """Stamp every robot's brush up to the present (reading the dirt does this first)."""
        for robot in self.robots:
            robot.flush_stamp()

    def coverage(self) -> float:
        """Fraction of the reachable floor any robot's brush has passed over."""
        self.flush()
        return self.dirt.reach_visited / self.n_reachable

    def robot_overlap(self) -> float:
        """How deep (m) the two most overlapping robot bodies overlap now (0 if none touch)."""
        r = self.config.robot.radius
        ps = [robot.chassis.body.position for robot in self.robots]
        return max([0.0] + [2 * r - math.hypot(a.x - b.x, a.y - b.y)
                            for i, a in enumerate(ps) for b in ps[i + 1:]])
