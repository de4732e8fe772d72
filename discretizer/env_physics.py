"""``neuromod/PhysicsCoverage-v0``: a robot vacuum seen through the discretizer."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from basekit.assets import map_path
from basekit.cells import DIRTY, OBSTRUCTED
from basekit.errors import InputError
from discretizer.belief import DirtBelief
from discretizer.localisation.estimators import ESTIMATORS, MCLEstimator, OdometryEstimator, OracleEstimator
from discretizer.primitives import Primitive, PrimitiveConfig, ReturnToGrid
from discretizer.scoring import TruthScore
from discretizer.sensing import SensingConfig, perceive_oracle, perceive_scans
from neuromod.grid import ADJACENT_DIGIT, N_ACTIONS
from robotsim.room import CELL_CLEARANCE

START_SIGMA = (0.01, 0.01, math.radians(1.0))  # the robot is set down at its start pose, give or take this
LOOK_AFTER_REFUSALS = 2  # a robot refusing moves in a row stands and takes a fresh reading (a kidnap shows)
RETURN_TRIES = 3  # ways back tried, per step, by a robot that has left the grid
DEFAULT_ROOM = str(map_path("empty_room.yaml"))  # the shipped room an environment made without one runs in
BUMP_BLOCK_M = 0.15  # the next way back keeps its path this far from where a bumper fired on the last
RECENTRE_M = 0.04  # a step ending with the estimate this far off its cell's centre drives back onto it (late_tol)


def movable_cells(obstacles: np.ndarray) -> np.ndarray:
    """(n, n) bool: the free cells with a free N/E/S/W neighbour, where a grid agent has a move to make.

    The others are obstructed cells and free cells walled in on all four sides, which the grid never
    enters (a robot can, diagonally or pushed); a robot believing it stands in one would refuse every move.
    """
    from scipy.ndimage import label

    labels, _ = label(~np.asarray(obstacles, dtype=bool))  # 4-connected, as the grid's moves
    sizes = np.bincount(labels.ravel())
    return (labels > 0) & (sizes[labels] >= 2)


def start_cell(room, obstacles: np.ndarray, radius: float) -> tuple[int, int]:
    """The cell every run in a room starts from unless told otherwise: the cell of the room's start pose
    (``robotsim.room.Room.default_start``), or, when the grid version has that cell obstructed (``obstacles``), its
    first free cell in row-major order."""
    p = room.default_start(radius)
    cell = room.cell_of(p.x, p.y)
    if obstacles[cell]:
        cell = tuple(int(v) for v in np.argwhere(~obstacles)[0])
    return cell


def start_pose(room, obstacles: np.ndarray, radius: float, cell=None):
    """Where a run starts: the centre of ``cell`` (default: :func:`start_cell`), heading east."""
    from robotsim import Pose

    if cell is None:
        cell = start_cell(room, obstacles, radius)
    cell = tuple(cell)
    if not (len(cell) == 2 and all(0 <= v < n for v, n in zip(cell, obstacles.shape))):
        raise InputError(f"start cell {cell} is outside the {obstacles.shape[0]}x{obstacles.shape[1]} grid",
                         room.source, "start")
    if obstacles[cell]:
        raise InputError(f"start cell {cell} is obstructed for the robot", room.source, "start")
    x, y = room.cell_center(*cell)
    return Pose(x, y, 0.0)


def run_alone(program, driver):
    """Run a tick programme on a robot alone in its room: let each yielded number of ticks pass; its result."""
    while True:
        try:
            ticks = next(program)
        except StopIteration as stop:
            return stop.value
        driver.wait(ticks)


def sim_robot(room, hardware: str, noise, seed, start):
    """The default robot factory: robotsim's simulated vacuum, as (driver, ground truth)."""
    from robotsim.driver import make_sim_driver

    return make_sim_driver(room, preset=hardware, noise=noise, seed=seed, start=start)


class PhysicsCoverageEnv(gym.Env):
    """A robot vacuum whose moves are the paper's N/E/S/W.

    Description: the room (a map YAML or ROS map) is rasterised into 10x10
    cells; each step runs one tick-driven motion primitive on the wheels
    (turn to the heading, drive to the neighbouring cell's centre, settle;
    back off when bumped). The brush cleans whatever floor it passes over.

    Sensing (``sensing``): ``"lidar"`` or ``"ir"`` run the robot preset of
    that name and localise it with ``estimator`` (``"mcl"``: Monte Carlo
    localisation on the known map; ``"odometry"``: dead reckoning); the dirt
    digits come from the robot's own dirt belief. ``"oracle"`` is the
    labelled upper bound: true pose, true dirt, world-axis rays.

    Action space: ``Discrete(4)``: 0 N, 1 E, 2 S, 3 W.

    Observation: ``Discrete(6561)``, the paper's state index of the percept
    (``discretizer.sensing``); with ``state="nearest-dirt"`` (beyond the
    paper) ``Discrete(32805)``, with the direction of the nearest
    believed-dirty cell outside the view, as ``GridCoverage-v0`` has it. ``info`` holds the believed ``cells`` and
    ``position``; when the robot has a ground truth (the simulator does) also
    ``true_cells``, ``true_position``, ``localisation_error_m`` (true distance
    from the estimate), ``cell_offset_m`` (true distance from the believed
    cell's centre), ``belief_accuracy``, ``cell_coverage`` (the fraction of the
    cells dirty at reset that are clean now, under the key ``GridCoverage-v0``
    uses), ``floor_coverage`` (the reachable floor swept); always the
    ``primitive`` result, ``recoveries`` and ``time_s``.

    Reward: 1 when the primitive reaches a neighbouring cell that the robot
    believed dirty before it moved, else 0, as on the grid.

    Back to the grid: when a step ends with the estimate in a cell the grid
    agent could never stand in (an obstructed one, or one walled in on all
    four sides: :func:`movable_cells`), the robot follows the map's shortest
    clear way to the nearest cell that has a move to make before the next
    state is read (:meth:`return_ticks`); ``info["returns"]`` counts such
    steps, ``info["returns_failed"]`` those whose tries all failed.

    Termination: never. Truncation: after ``max_steps`` primitives.

    ``reset(options={"start": (row, col), "on_tick": hook, "dirt_map": belief})``: the start cell,
    a callable run with the environment after every tick (video), and another robot's
    ``DirtBelief`` whose raster this robot shares (robots exchanging dirt maps).

    A living room (docs/MAPS.md: movers, displaced furniture) runs as the
    simulator arranges it each episode; the localiser, the obstacle cells
    and the dirt belief keep the map as given, so movers and displaced
    furniture are what its sensor model has to absorb.

    ``robot_factory(room, hardware, noise, seed, start) -> (driver, truth)``
    builds the robot; the driver is a ``robotsim.interface.RobotDriver``,
    ``truth`` is None for a robot without one (a real robot, a log). ``obstacles``: the room's grid
    version (``robotsim.room.Room.obstructed_cells``) when the caller has it already.

    Ground truth: the environment holds its robot's truth only inside ``score``, a
    :class:`discretizer.scoring.TruthScore` (None without a truth), which fills the truth part of ``info``
    and the coverage record; the control path never reads it, except the labelled ``oracle`` (its estimator
    and percept) and ``render``'s picture. ``truth`` gives it to pictures, logs, tests and the experimenter
    (``discretizer.app.transfer.kidnap``).

    Tick programmes: :meth:`primitive_ticks`, :meth:`return_ticks`, :meth:`idle_ticks` and
    :meth:`step_ticks` are generators yielding the ticks to let pass (built from one control period,
    ``_tick``, and ``_motion_ticks``, the per-period loop of a motion). They exist for fleets: a shared room
    (``discretizer.physics_fleet``) advances every robot's programme in lockstep, one world tick for all; a robot
    alone runs them through :func:`run_alone` (``step``, ``run_primitive``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, room=DEFAULT_ROOM, noise="none", sensing: SensingConfig | str | None = None,
                 estimator: str = "mcl", primitives: PrimitiveConfig | None = None, max_steps: int = 200,
                 render_mode: str | None = None, robot_factory=None, mcl_config=None, obstacles=None,
                 state: str = "paper", live_obstacles: bool = False, recentre: bool = False,
                 wall_relocalise: bool = False):
        from neuromod.nearest_dirt import n_states
        from robotsim import RobotConfig, load_room

        self.room = load_room(room) if not hasattr(room, "cell_center") else room
        self.noise = noise
        if isinstance(sensing, str):
            sensing = SensingConfig(mode=sensing)
        self.sensing = (sensing or SensingConfig()).validate()
        if estimator not in ESTIMATORS:
            raise ValueError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}")
        self.estimator_name = estimator
        self.primitive_config = primitives or PrimitiveConfig()
        self.max_steps = int(max_steps)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.robot_factory = robot_factory or sim_robot
        self.mcl_config = mcl_config
        self.live_obstacles = bool(live_obstacles)
        self.recentre = bool(recentre)
        self.wall_relocalise = bool(wall_relocalise)
        """An honest robot whose estimate spread too far follows a wall to a corner to relocalise
        (:mod:`discretizer.relocalise`)."""
        self.seen = None
        """The robot's :class:`~discretizer.belief.ObstacleBelief` (``live_obstacles``, an honest robot), else None."""
        self.radius = RobotConfig().radius
        # The room's grid version, unless the caller rasterised it already (discretizer.prepare.Setting).
        self.obstacles = self.room.obstructed_cells(self.radius) if obstacles is None else np.asarray(obstacles, bool)
        self.state_kind = state
        self.observation_space = spaces.Discrete(n_states(state))
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._renderer = None
        self._field = None
        self._planner = None
        self.hud: dict = {}
        self.driver = None
        self.score = None
        """The episode's :class:`~discretizer.scoring.TruthScore`, the env's one door to its robot's ground truth
        (None for a robot without one)."""
        self.claimed = None
        """A callable giving the cells teammates claim (``discretizer.physics_fleet``, ``share_targets``), else None: the
        percept shows them obstructed, so this robot leaves their dirt to them."""

    @property
    def hardware(self) -> str:
        return "lidar" if self.sensing.mode == "oracle" else self.sensing.mode

    def _start_pose(self, options):
        return start_pose(self.room, self.obstacles, self.radius, (options or {}).get("start"))

    def _likelihood_field(self):
        if self._field is None:
            from discretizer.localisation.field import LikelihoodField

            self._field = LikelihoodField.from_room(self.room)
        return self._field

    def _make_estimator(self, start, seed):
        if self.sensing.mode == "oracle":
            if self.score is None:
                raise ValueError("the oracle reads the simulator's ground truth; this robot has none")
            return OracleEstimator(self.driver, self.score.truth)  # the labelled upper bound
        if self.estimator_name == "odometry":
            return OdometryEstimator(self.driver, start)
        from discretizer.localisation import MCLConfig, MonteCarloLocaliser

        loc = MonteCarloLocaliser(self._likelihood_field(), self.driver.spec, self.mcl_config or MCLConfig(),
                                  seed=seed, initial_pose=tuple(start), initial_sigma=START_SIGMA)
        return MCLEstimator(self.driver, loc)

    # ------------------------------------------------------------------ the episode

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        root = np.random.SeedSequence(int(self.np_random.integers(2**63)))
        sim_ss, sense_ss, loc_ss = root.spawn(3)
        self._sense_rng = np.random.default_rng(sense_ss)
        start = self._start_pose(options)
        self.start_pose = start
        self.driver, truth = self.robot_factory(self.room, self.hardware, self.noise, sim_ss, start)
        self.score = None if truth is None else TruthScore(truth, self.room, self.obstacles,
                                                           self.sensing.dirty_threshold, self.radius)
        self.hardware_spec = self.driver.spec
        self.on_tick = (options or {}).get("on_tick")
        self.est = self._make_estimator(start, loc_ss)
        self.belief = DirtBelief(self.room, self.obstacles, self.hardware_spec.brush_radius,
                                 dirty_threshold=self.sensing.dirty_threshold,
                                 sensor_floor=self.hardware_spec.dirt_sensor_floor,
                                 shared_map=(options or {}).get("dirt_map"))
        self.belief.reset(start)
        self.seen = None
        if self.live_obstacles and self.sensing.honest:
            from discretizer.belief import ObstacleBelief

            self.seen = ObstacleBelief(self.room, self._likelihood_field(), self.radius + CELL_CLEARANCE)
        self._seen_stamps: dict = {}
        self._period = max(1, int(round(self.primitive_config.control_period_s / self.hardware_spec.dt)))
        # The brush is laid along the estimate at 20 Hz, as the simulator stamps the true one.
        self._sweep_every = max(1, int(round(0.05 / (self._period * self.hardware_spec.dt))))
        self._ticks = 0
        self._honest = self.sensing.honest
        self._refusals = 0
        self.movable = movable_cells(self.obstacles)
        self.returns = self.returns_failed = self.recentres = 0
        self.relocalise_stats = None
        if self.wall_relocalise and self.sensing.honest:
            from discretizer.relocalise import RelocaliseStats

            self.relocalise_stats = RelocaliseStats()
            self._relocalise_rng = np.random.default_rng(root.spawn(1)[0])  # after the three: those stay as they were
        self.est.observe(resting=True)
        if self.seen is not None:
            self._see()
        if not self.sensing.honest:
            self.est.settled = True
        self.percept = self._perceive()
        if self.score is not None:
            self.score.start(self.percept.cell)
        self.steps = 0
        self.accuracy_sum = 0.0
        return self.percept.state, self._info()

    def _unclaimed(self, obstacles: np.ndarray, cell) -> np.ndarray:
        """``obstacles`` with the cells teammates claim shown obstructed, but never the robot's own ``cell`` (no
        claims: ``obstacles`` itself)."""
        if self.claimed is None:
            return obstacles
        obstacles = obstacles.copy()
        for c in self.claimed():
            obstacles[c] = True
        obstacles[cell] = self.obstacles[cell]
        return obstacles

    def _perceive(self):
        pose = self.est.pose()
        if self.sensing.mode == "oracle":
            t = self.score.truth  # the labelled upper bound
            return perceive_oracle(self.room, self._unclaimed(self.obstacles, self.room.cell_of(pose[0], pose[1])),
                                   t.cell_dirt(), pose, t.world_ranges(),
                                   t.world_range_max, self.sensing, self._sense_rng, self.state_kind)
        obstacles = self.obstacles
        if self.seen is not None:
            # The cells a seen obstacle covers, but never the robot's own (it stands there).
            live = self.seen.cells(self.driver.time)
            live[self.room.cell_of(pose[0], pose[1])] = False
            obstacles = obstacles | live
        obstacles = self._unclaimed(obstacles, self.room.cell_of(pose[0], pose[1]))
        return perceive_scans(self.room, obstacles, self.belief.cell_dirt(), pose,
                              list(self.est.last_scans.values()), self.sensing, self.state_kind)

    def _see(self) -> None:
        """Hand the scans the estimator took since the last look to the obstacle belief."""
        for name, s in self.est.last_scans.items():
            if self._seen_stamps.get(name) != s.stamp:
                self._seen_stamps[name] = s.stamp
                self.seen.see(self.est.pose_at(s.stamp), (s,), self.driver.time)

    def sense(self):
        """What a motion is told this tick: the estimator's :class:`robotsim.loop.Observation`, with the
        obstacles seen that the map lacks."""
        return self.est.sense(None if self.seen is None else self.seen.points(self.driver.time))

    def _info(self, result=None) -> dict:
        info = {"cells": self.percept.cells.copy(), "position": self.percept.cell, "primitive": result,
                "recoveries": int(getattr(getattr(self.est, "loc", None), "recoveries", 0)),
                "localiser_updates": self.est.updates, "time_s": self.driver.time,
                "returns": self.returns, "returns_failed": self.returns_failed, "recentres": self.recentres,
                "relocalise": None if self.relocalise_stats is None else self.relocalise_stats.to_dict(),
                "belief_corrections": self.belief.corrections, "belief_surprises": self.belief.surprises}
        if self.score is not None:
            info.update(self.score.info(self.est.pose(), self.percept.cells, self.percept.cell))
        return info

    def coverage_record(self):
        """The run's coverage record so far (``robotsim.metrics.CoverageRecord``), None for a robot without a
        ground truth."""
        return None if self.score is None else self.score.coverage_record()

    @property
    def truth(self):
        """The robot's ground truth (``robotsim.truth.GroundTruth``), None without one: the score's, for
        pictures, logs, tests and the experimenter; the control path never reads it."""
        return None if self.score is None else self.score.truth

    def _tick(self, resting: bool, watching: bool = False):
        """One control period (a tick programme): wait, read the robot, lay the brush along the new estimate
        (``watching``: the robot stands waiting for a seen obstacle to go, and looks)."""
        yield self._period
        self._after_tick(resting, watching)

    def _after_tick(self, resting: bool, watching: bool) -> None:
        """What :meth:`_tick` does once its control period has passed."""
        period = self._period
        ticks = self._ticks = self._ticks + period
        score = self.score
        if score is not None:
            score.sample(ticks // period)  # scoring only: nothing on the control path reads it
        est = self.est
        est.observe(resting)
        if self.seen is not None:
            if watching:
                est.look()
            self._see()
        if self._honest and (ticks // period) % self._sweep_every == 0:
            self.belief.sweep(est.pose(), self.driver.dirt() if self.hardware_spec.has_dirt_sensor else None)
        if score is not None:
            score.record()
        if self.on_tick is not None:
            self.on_tick(self)

    def _look(self):
        """Stand still until the localiser has a reading from here (a refused move still takes a look)."""
        deadline = self.driver.time + self.primitive_config.rest_timeout_s
        self.driver.command(0.0, 0.0)
        yield from self._tick(resting=True)
        while not self.est.settled and self.driver.time < deadline:
            yield from self._tick(resting=True)
        yield from self._tick(resting=False)

    def primitive_ticks(self, action: int, view_blocked: bool = False):
        """One primitive as a tick programme: it yields the ticks to let pass (the wheels commanded) and
        returns its result. :meth:`run_primitive` lets them pass alone; a shared room lets them pass for
        every robot at once (``discretizer.physics_fleet``)."""
        prim = Primitive(action, self.room, self.hardware_spec, self.sense(), view_blocked, self.primitive_config)
        self._refusals = self._refusals + 1 if prim.refused else 0
        if self._refusals >= LOOK_AFTER_REFUSALS and self.sensing.honest:
            yield from self._look()
        return (yield from self._motion_ticks(prim))

    def _motion_ticks(self, motion):
        # The hot loop of every primitive: _tick's steps written out, not a generator made per control period.
        period, command, after = self._period, self.driver.command, self._after_tick
        sense = self.est.sense if self.seen is None else self.sense  # what self.sense() gives
        while True:
            left, right = motion.act(sense())
            if motion.result is not None:  # motion.done
                return motion.result
            command(left, right)
            yield period
            after(motion.resting, motion.watching)

    def return_ticks(self):
        """Back onto the grid, if the estimate says the robot has left it (a tick programme): along the map's
        shortest clear way to the nearest cell with a move to make (:func:`movable_cells`), planned again
        from where it stopped, around where the bumper fired, if a drive fails (RETURN_TRIES in all).
        Returns whether the robot ended on such a cell."""
        x, y, _ = self.est.pose()
        cell = self.room.cell_of(x, y)
        if self.movable[cell]:
            cx, cy = self.room.cell_center(*cell)
            if self.recentre and self.sensing.honest and math.hypot(x - cx, y - cy) > RECENTRE_M:
                yield from self._recentre(cell)
            return True
        self.returns += 1
        if self._planner is None:
            from discretizer.return_path import ReturnPlanner

            # Free cells' centres clear obstacles by the robot's radius and the rasteriser's margin.
            self._planner = ReturnPlanner(self.room, self._likelihood_field(), np.argwhere(self.movable),
                                          clearance=self.radius + CELL_CLEARANCE)
        blocked = []
        for _ in range(RETURN_TRIES):
            x, y, _ = self.est.pose()
            seen = [] if self.seen is None else self.seen.discs(self.driver.time, self.radius + CELL_CLEARANCE)
            way = self._planner.path(x, y, blocked + seen)
            if way is None and seen:
                way = self._planner.path(x, y, blocked)  # boxed in by what it saw: try the map's way
            if way is None:
                break
            motion = ReturnToGrid(*way, self.room, self.hardware_spec, self.sense(), self.primitive_config)
            result = yield from self._motion_ticks(motion)
            if result.success:
                return True
            if motion.bumped_at is not None:
                blocked.append((*motion.bumped_at, BUMP_BLOCK_M))
        self.returns_failed += 1
        return False

    def _recentre(self, cell):
        """Drive back onto ``cell``'s centre (a tick programme): a drive that ended, or an estimate that settled,
        farther than RECENTRE_M from it would leave the robot off its cell, refusing and moving from there."""
        self.recentres += 1
        motion = ReturnToGrid(cell, [self.room.cell_center(*cell)], self.room, self.hardware_spec, self.sense(),
                              self.primitive_config)
        yield from self._motion_ticks(motion)

    def idle_ticks(self):
        """Stand still and keep reading the robot, one control period at a time, for ever (a tick programme)."""
        self.driver.command(0.0, 0.0)
        while True:
            yield from self._tick(resting=True)

    def run_primitive(self, action: int, view_blocked: bool = False):
        """Drive one primitive to its end through the control loop; its result."""
        return run_alone(self.primitive_ticks(action, view_blocked), self.driver)

    def step(self, action):
        return run_alone(self.step_ticks(action), self.driver)

    def step_ticks(self, action):
        """:meth:`step` as a tick programme (see :meth:`primitive_ticks`): it returns what ``step`` returns."""
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0..3 (N, E, S, W), got {action!r}")
        action = int(action)
        before = self.percept
        target_digit = ADJACENT_DIGIT[action]
        result = yield from self.primitive_ticks(action, view_blocked=before.view[target_digit] == OBSTRUCTED)
        reward = 1.0 if result.success and before.view[target_digit] == DIRTY else 0.0
        if self.relocalise_stats is not None:
            from discretizer.relocalise import lost, relocalise_ticks

            if lost(self):
                yield from relocalise_ticks(self, self._relocalise_rng, self.relocalise_stats)
        yield from self.return_ticks()
        self.percept = self._perceive()
        self.steps += 1
        return self.percept.state, reward, False, self.steps >= self.max_steps, self._info(result)

    def render(self):
        if self.render_mode != "rgb_array" or self.score is None:
            return None
        if self._renderer is None:
            from robotsim import Renderer

            self._renderer = Renderer(self.room)
        return self._renderer.frame(self.score.truth.sim_view(), cell_states=self.percept.cells, hud=self.hud)
