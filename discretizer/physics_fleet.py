"""Several vacuums in one room, each with its own mind: learner or classic controller, localiser, dirt belief.

A robot that runs an agent, or the coverage ``planner`` (:mod:`discretizer.planner`: the robots
that run it split one plan of the room between them), is a :class:`discretizer.env_physics.PhysicsCoverageEnv`
on its own driver of one ``robotsim.world.World``: its own Monte Carlo
localiser on the known map (the other robots are obstacles the map does not
have) and its own dirt belief, or, with ``share_dirt_map``, one belief raster
that every robot sweeps (as if they exchanged maps over Wi-Fi). With
``share_targets`` as well they exchange where each is going: an agent's
percept shows the cells its teammates' current primitives start from and
head for as obstructed (:meth:`PhysicsFleet.claims`), so an agent neither
chases the dirt a teammate is already going for nor drives into it. A classic
controller fills a robot through ``robotsim.loop.DriverLoop``.

Every robot's moves are tick programmes (they command the wheels and yield
the ticks to let pass); the world's scheduler (:func:`robotsim.fleet.lockstep`)
lets them pass on the room's one clock, so a robot whose primitive ends starts
its next while the others go on, and a slow primitive holds nobody up; the
bridge only chooses each robot's next programme. Seeds: robot 0 is seeded exactly as
a lone robot of ``discretizer.app.transfer`` is, so a fleet of one is that run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from basekit import streams
from basekit.cells import CELL_COVERAGE, MOVES
from basekit.errors import InputError
from discretizer.controller_registry import AGENT
from discretizer.env_physics import PhysicsCoverageEnv, start_pose
from discretizer.pace import DEFAULT_PACE, pace_of
from discretizer.planner import LIVE_OBSTACLES, PLANNER, PlannedCoverage, plan_for, planner_mcl, split_plan
from discretizer.scoring import CellCoverage


@dataclass(frozen=True)
class FleetSpec:
    """Who is in the room: one entry per robot, ``"agent"``, ``"planner"`` or a classic controller's name."""

    robots: tuple[str, ...] = (AGENT, AGENT)
    share_dirt_map: bool = False
    """Agents sweep one dirt-belief raster (they exchange maps) instead of one each."""
    share_targets: bool = False
    """Agents also exchange the cells their current primitives start from and head for; each agent's percept
    shows its teammates' as obstructed (with ``share_dirt_map``)."""

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    @property
    def agents(self) -> list[int]:
        return [i for i, kind in enumerate(self.robots) if kind == AGENT]

    @property
    def planners(self) -> list[int]:
        return [i for i, kind in enumerate(self.robots) if kind == PLANNER]


class PhysicsFleet:
    """The robots of a :class:`FleetSpec` in one room; :meth:`reset` sets them down, :meth:`step` moves the
    agents one primitive each (the room waits for the slowest), :meth:`run_agents` lets each go at its own pace."""

    def __init__(self, room, spec: FleetSpec, noise="none", sensing=None, estimator: str = "mcl",
                 primitives=None, max_steps: int = 200, mcl_config=None, obstacles=None, state: str = "paper",
                 radio=None, live_obstacles: bool = False, recentre: bool = False, wall_relocalise: bool = False,
                 pace=DEFAULT_PACE):
        from robotsim.starts import check_robot_count

        check_robot_count(spec.n_robots, getattr(room, "source", None))
        self.spec = spec
        self.pace = pace_of(pace)
        """How hard the planner robots drive the motors (a ``discretizer.pace.Pace``)."""
        self.radio = None if radio is None else radio.validate()
        """The teammates' radio (a ``robotsim.interface.RadioSpec``), None for none."""
        self.channel = None
        self.envs = {i: PhysicsCoverageEnv(room, noise=noise, sensing=sensing, estimator=estimator,
                                           primitives=primitives, max_steps=max_steps, robot_factory=self._robot,
                                           mcl_config=mcl_config, obstacles=obstacles, state=state,
                                           live_obstacles=live_obstacles, recentre=recentre,
                                           wall_relocalise=wall_relocalise)
                     for i in spec.agents}
        self.planner_envs = {i: PhysicsCoverageEnv(room, noise=noise, sensing=sensing, estimator=estimator,
                                                   primitives=primitives, max_steps=max_steps,
                                                   robot_factory=self._robot, mcl_config=planner_mcl(mcl_config),
                                                   obstacles=obstacles, live_obstacles=LIVE_OBSTACLES)
                             for i in spec.planners}
        first = (next(iter(self.envs.values()), None) or next(iter(self.planner_envs.values()), None)
                 or PhysicsCoverageEnv(room, noise=noise, sensing=sensing, obstacles=obstacles))
        self.room, self.noise, self.obstacles = first.room, noise, first.obstacles
        self.hardware, self.radius, self.threshold = first.hardware, first.radius, first.sensing.dirty_threshold
        self.world = None
        self.heading: dict[int, tuple[tuple[int, int], tuple[int, int]]] = {}
        """Each agent's current primitive's (from, to) cells, as the agent itself believes them (``share_targets``)."""
        if spec.share_targets:
            for i, env in self.envs.items():
                env.claimed = lambda i=i: self.claims(i)

    def claims(self, i: int) -> list[tuple[int, int]]:
        """The cells robot i's teammates claim: where each one's current primitive starts and where it heads,
        from the teammate's own belief (what it would send over the radio), never the simulator's truth."""
        return [cell for j, pair in sorted(self.heading.items()) if j != i for cell in pair]

    def _head(self, i: int, action) -> None:
        """Robot i has chosen ``action`` from its believed cell: record the primitive's (from, to) cells."""
        if not self.spec.share_targets:
            return
        row, col = self.envs[i].percept.cell
        drow, dcol = MOVES[int(action)]
        rows, cols = self.obstacles.shape
        to = (min(max(row + drow, 0), rows - 1), min(max(col + dcol, 0), cols - 1))
        self.heading[i] = ((row, col), to)

    def _robot(self, room, hardware, noise, seed, start):
        """The robot factory of every agent's environment: the room is made at the first call, with its seed."""
        if self.world is None:
            self._make_world(seed)
        return self._robots.pop(0)

    def _make_world(self, seed) -> None:
        from robotsim.fleet import make_fleet

        self.world, robots = make_fleet(self.room, preset=self.hardware, noise=self.noise, seed=seed,
                                        starts=self.starts)
        self.drivers = [d for d, _ in robots]
        self.truths = [t for _, t in robots]
        if self.radio is not None:
            from robotsim.radio import RadioChannel

            # Its own stream, from the room's seed: what is lost does not move any robot's numbers.
            ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
            radio_ss = np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, streams.RADIO_KEY))
            self.channel = RadioChannel(self.radio, len(self.drivers), radio_ss)
            for i, d in enumerate(self.drivers):
                d.radio = self.channel.endpoint(i, lambda d=d: d.time)  # on its robot's clock
        self._robots = [robots[i] for i in sorted(self.spec.agents + self.spec.planners)]

    def start_cells(self, first) -> list[tuple[int, int]]:
        """``first`` and, for the others, robotsim's start rule on the grid version's free cells."""
        return fleet_start_cells(self.room, self.obstacles, self.radius, self.spec.n_robots, first)

    def reset(self, seed: int, first_cell, cells=None) -> dict:
        """Every robot set down heading east: on ``cells`` (one (row, col) per robot), or robot 0 on ``first_cell``
        and the others by the start rule; each agent's first observation and info by robot index."""
        from discretizer.controller_registry import ControllerSetting, make_bridge_controller
        from robotsim import RobotConfig
        from robotsim.loop import DriverLoop

        if cells is None:
            cells = self.start_cells(first_cell)
        elif len(cells) != self.spec.n_robots:
            raise InputError(f"{len(cells)} start cells for {self.spec.n_robots} robots", field="starts")
        cells = [tuple(int(v) for v in c) for c in cells]
        self.cells = cells
        self.heading = {}
        self.starts = [start_pose(self.room, self.obstacles, self.radius, c) for c in cells]
        self.world = None
        if 0 not in self.envs and 0 not in self.planner_envs:
            self._make_world(np.random.SeedSequence([seed, streams.FLEET_WORLD]))
        out, shared = {}, None
        minds = sorted({**self.envs, **self.planner_envs}.items())
        for i, env in minds:
            if i in self.planner_envs:
                env.reset(seed=robot_seed(seed, i), options={"start": cells[i]})
                continue
            options = {"start": cells[i]} | ({"dirt_map": shared} if shared is not None else {})
            out[i] = env.reset(seed=robot_seed(seed, i), options=options)
            if self.spec.share_dirt_map and shared is None:
                shared = env.belief
        rc = RobotConfig()
        self._controller_programs = {}
        for i, kind in enumerate(self.spec.robots):
            if kind != AGENT and i not in self.planner_envs:
                loop = DriverLoop(self.drivers[i], rc.fan_angles_deg, rc.fan_range_max,
                                  fan_sensor="ir_fan" if self.hardware == "ir" else None)  # the driver's period
                controller = make_bridge_controller(kind, ControllerSetting(rc, self.room, self.obstacles,
                                                                            self.hardware))
                controller.reset(np.random.default_rng(np.random.SeedSequence([seed, streams.CONTROLLER, i])))
                self._controller_programs[i] = loop.ticks(controller)
        self._planner_programs = self._plan_programs()
        self._cells = CellCoverage(self.truths[0], self.obstacles, self.threshold, cells)
        from robotsim.metrics import CoverageRecorder

        # The room's record (scoring only): any brush, every robot's distance and bumps.
        self.recorder = CoverageRecorder([t.sim_view() for t in self.truths], cells=self.cell_coverage)
        return out

    def _plan_programs(self) -> dict:
        """The planner robots' tick programmes: one plan of the room, from the first planner's start, split in
        runs of equal estimated time, each robot given the run whose first lane is nearest (fewest metres in all)."""
        import itertools

        if not self.planner_envs:
            return {}
        ids = sorted(self.planner_envs)
        env0 = self.planner_envs[ids[0]]
        x, y, _ = env0.est.pose()
        # Several robots split a plan without U-turns: split_plan cuts between legs, and the lanes U-turns join are
        # one leg (cut between them instead, two robots in an empty room reached 90 % later: docs/COVERAGE.md).
        u_turns = len(ids) == 1
        planner = plan_for(self.room, env0.hardware_spec, (x, y), u_turns)
        runs = split_plan(planner, planner.plan(x, y), len(ids))
        starts = [self.planner_envs[i].est.pose()[:2] for i in ids]
        heads = [run[0].points[0] if run else start for run, start in zip(runs, starts)]
        best = min(itertools.permutations(range(len(ids))),
                   key=lambda perm: sum(np.hypot(*np.subtract(starts[k], heads[perm[k]])) for k in range(len(ids))))
        programs = {}
        self.followers = {}
        for k, i in enumerate(ids):
            run = runs[best[k]]
            env = self.planner_envs[i]
            follower = PlannedCoverage(env, plan_for(self.room, env.hardware_spec, env.est.pose()[:2], u_turns), run,
                                       pace=self.pace)
            self.followers[i] = follower
            programs[i] = follower.ticks()
        return programs

    def cell_coverage(self) -> float:
        """Ground truth (scoring): the fraction of the cells dirty at reset that are truly clean now."""
        return self._cells()

    def _programs(self, first: dict) -> list:
        return [first[i] if i in first else self._other_program(i) for i in range(self.spec.n_robots)]

    def _other_program(self, i):
        return self._planner_programs[i] if i in self._planner_programs else self._controller_programs[i]

    def _idle(self, i):
        if i in self.envs:
            return self.envs[i].idle_ticks()
        return self._other_program(i)

    def _recording(self, on_tick):
        def tick():
            self.recorder.update()
            if on_tick is not None:
                on_tick()

        return tick

    def step(self, actions: dict, on_tick=None) -> dict:
        """Every agent runs its primitive; one whose primitive ends stands by until the last one's ends. Each
        agent's ``env.step`` return value, by robot index."""
        from robotsim.fleet import lockstep

        results = {}

        def finished(i, value):
            results[i] = value

        for i in self.envs:
            self._head(i, actions[i])
        programs = self._programs({i: env.step_ticks(actions[i]) for i, env in self.envs.items()})
        lockstep(self.world, programs, finished, self._idle, [i in self.envs for i in range(len(programs))],
                 on_tick=self._recording(on_tick))
        return results

    def run_agents(self, agents: dict, steps: int, uniforms: dict, first: dict, seconds: float | None = None,
                   on_tick=None) -> dict:
        """Each agent (``neuromod.agent.SarsaAgent`` by robot index) takes ``steps`` primitives at its own pace
        from its first observation ``first[i]``, with its own exploration uniforms (``steps + 1`` rows); the room
        stops when the last is done, or after ``seconds``. Each agent's per-step records, by robot index."""
        from robotsim.fleet import lockstep

        runs = {i: {"rewards": 0.0, "primitives": [], "states": [int(first[i][0])], "infos": [first[i][1]]}
                for i in agents}
        actions = {i: agents[i].begin(first[i][0], uniforms[i][0]) for i in agents}
        for i in agents:
            runs[i]["actions"] = [int(actions[i])]
            self._head(i, actions[i])

        def next_program(i, out):
            obs, reward, _, _, info = out
            run = runs[i]
            t = len(run["states"]) - 1
            run["rewards"] += reward
            run["primitives"].append((info["primitive"], run["infos"][-1], info))
            run["infos"].append(info)
            action = agents[i].step(reward, obs, uniforms[i][t + 1])
            run["states"].append(int(obs))
            run["actions"].append(int(action))
            if t + 1 >= steps:
                if self.spec.share_targets:
                    cell = self.envs[i].percept.cell
                    self.heading[i] = (cell, cell)  # done, it stands there
                return None
            self._head(i, action)
            return self.envs[i].step_ticks(action)

        programs = self._programs({i: self.envs[i].step_ticks(actions[i]) for i in agents})
        lockstep(self.world, programs, next_program, self._idle, [i in self.envs for i in range(len(programs))],
                 seconds=seconds, on_tick=self._recording(on_tick))
        return runs

    def run_for(self, seconds: float, on_tick=None) -> None:
        """Let every robot's programme run for ``seconds`` of the room's clock (a room of planners and classic
        controllers, whose programmes never end)."""
        from robotsim.fleet import lockstep

        n = self.spec.n_robots
        lockstep(self.world, self._programs({}), lambda i, out: None, self._idle, [True] * n, seconds=seconds,
                 on_tick=self._recording(on_tick))

    def metrics(self) -> dict:
        """The room's figures (``robotsim.fleet.fleet_metrics``: ``floor_coverage``, the room's and each robot's) and
        the fraction of the cells dirty at reset that are truly clean now (``cell_coverage``)."""
        from robotsim.fleet import fleet_metrics

        m = fleet_metrics(self.world)
        m[CELL_COVERAGE] = self.cell_coverage()
        m["record"] = self.recorder.finish().to_dict()
        for i, r in enumerate(m["robots"]):
            r["kind"] = self.spec.robots[i]
            r["start_cell"] = list(self.cells[i])
            if i in getattr(self, "followers", {}):
                r["plan"] = self.followers[i].stats()
        return m


def robot_seed(seed: int, i: int) -> int:
    """Robot i's environment seed: robot 0's is the run's (so a fleet of one is a lone run), the others' derived."""
    return int(seed) if i == 0 else int(np.random.SeedSequence([int(seed), i]).generate_state(1)[0])


def fleet_start_cells(room, obstacles, radius: float, n: int, first) -> list[tuple[int, int]]:
    """The cells ``n`` robots start on: the map's ``starts`` when it gives them (checked when the room was set up,
    ``discretizer.prepare.check_map_starts``), else ``first`` and, for the others, robotsim's start rule on the
    free cells of the grid version ``obstacles`` (an InputError when they do not fit, found before anything runs)."""
    from robotsim.starts import fleet_starts

    if room.starts:
        from discretizer.prepare import map_start_cells

        if n > len(room.starts):
            raise InputError(f"gives {len(room.starts)} start poses for {n} robots", room.source, "starts")
        return map_start_cells(room)[:n]

    first_pose = start_pose(room, obstacles, radius, first)
    poses = fleet_starts(room, radius, n, first_pose, clear=lambda x, y: not obstacles[room.cell_of(x, y)])
    return [room.cell_of(p.x, p.y) for p in poses]


def run_planner_fleet(room, n_robots: int, seconds: float, seed: int, noise="none", sensing: str = "lidar",
                      estimator: str = "mcl", start_cells=None, video=None, mcl_config=None,
                      pace=DEFAULT_PACE) -> dict:
    """``n_robots`` planner robots sharing ``room`` (a path or Room) for ``seconds``, splitting one plan: the room's
    figures (``discretizer.physics_fleet.PhysicsFleet.metrics``: coverage, cells, redundancy, collisions, the room's
    coverage ``record``, each robot's figures and plan). Robot 0 starts on the room's start cell, the others by
    robotsim's start rule, unless ``start_cells`` gives one (row, col) per robot. ``video``: a
    ``discretizer.app.agent_video.FleetVideo``; ``mcl_config``: the robots' localiser (``MCLConfig``, None: its
    defaults); ``pace``: how hard they drive the motors (``discretizer.pace``: a Pace or its name)."""
    from discretizer.prepare import room_setting
    from discretizer.sensing import SensingConfig

    obstacles = first = None
    if isinstance(room, str):
        setting = room_setting(room)
        room, obstacles, first = setting.room, setting.grid_map.obstacles, setting.start
    fleet = PhysicsFleet(room, FleetSpec((PLANNER,) * int(n_robots)), noise=noise,
                         sensing=SensingConfig(mode=sensing).validate(), estimator=estimator, obstacles=obstacles,
                         mcl_config=mcl_config, pace=pace)
    fleet.reset(seed, first, start_cells)
    if video is None:
        fleet.run_for(seconds)
    else:
        with video.recording(fleet) as on_tick:
            fleet.run_for(seconds, on_tick=on_tick)
    return fleet.metrics()
