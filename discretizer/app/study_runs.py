"""One physics run of the coverage study: a controller in a room for a fixed simulated time, and its record.

The study (:mod:`discretizer.app.study`) plans runs; this module is the one place
that drives them, so it is the one place that knows how each kind of
controller runs in physics:

- ``agent``: the grid-trained SARSA(lambda) agent (a Q-table trained once per
  room, policy and seed, handed in), one :class:`discretizer.env_physics.
  PhysicsCoverageEnv` per robot in one shared room (``discretizer.physics_fleet``),
  each taking N/E/S/W primitives until the room's clock reaches the run's
  time (a lone robot is seeded exactly as ``transfer``'s);
- ``classic``: a controller of the bridge's registry (``discretizer.controller_registry``:
  robotsim's classic ones and the bridge's own) on each robot's driver
  (``robotsim.loop.DriverLoop``), a lone one seeded exactly as ``transfer``'s
  controllers are;
- ``planner``: the coverage planner (``discretizer.planner``), each robot on its
  own :class:`discretizer.env_physics.PhysicsCoverageEnv` (localising as the agent
  does) in one shared room, the robots splitting one plan of the room
  (``discretizer.physics_fleet.PhysicsFleet``; a fleet of one is the lone planner).

Every run is scored from ground truth only (never fed back to control) by
``robotsim.metrics.CoverageRecorder``, the one coverage-over-time record of
every physics run: the reachable floor covered, distance driven, bumper
onsets and overlap at a fixed cadence of simulated time, the first time each
level was reached, the area under the curve; and at the end the fraction of
the cells dirty at the start that are clean.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from basekit import streams
from discretizer.pace import DEFAULT_PACE

CADENCE_S = 1.0  # simulated seconds between samples of the record
AGENT, CLASSIC, PLANNED = "agent", "classic", "planner"
VIDEO_SIZE = 320  # pixels: small enough that a page can play a dozen side by side
VIDEO_FPS = 15.0


@dataclass(frozen=True)
class PhysicsRun:
    """What one run is: room, controller, seed, sensing, robots, the simulated time, and where its video goes."""

    room: str
    """The room's map file."""
    kind: str
    """``agent``, ``classic`` or ``planner``."""
    controller: str
    """The controller's name: robotsim's for a classic controller, the study's for an agent."""
    seed: int
    sensing: str
    robots: int
    noise: str
    estimator: str
    seconds: float
    """The run's simulated time."""
    policy: object | None = None
    """An agent's parameter source (``discretizer.prepare.AgentSpec``)."""
    learn_online: bool = False
    video: str | None = None
    """Render the run to this H.264 file."""
    video_speedup: float = 16.0
    pace: str = DEFAULT_PACE
    """How hard a planner drives the motors (``discretizer.pace.PACES``)."""


def room_limit(room_path: str) -> dict:
    """The room's reachable floor (m^2), its physical limit T_min = area / (brush width x top speed), in s, and
    the grid agents' ceiling (``discretizer.raster.grid_ceiling``: the most of the floor and of the cells an
    agent on the room's grid version can ever cover)."""
    from discretizer.raster import grid_ceiling
    from robotsim import load_room
    from robotsim.metrics import t_min
    from robotsim.sim import Simulation

    room = load_room(room_path)
    sim = Simulation(room, seed=0)
    world, rc = sim.world, sim.world.config.robot
    area = sim.n_reachable * sim.world.dirt.pixel_area
    ceiling = grid_ceiling(room, world.reachable, room.cell_size / world.config.dirt.pixels_per_cell, world.starts[0],
                           rc.radius, rc.brush_radius)
    return {"reachable_area_m2": float(area), "t_min_s": t_min(area, rc.brush_radius, rc.max_wheel_speed),
            "grid_floor_ceiling": ceiling["floor"], "grid_cell_ceiling": ceiling["cells"]}


def run_physics(run: PhysicsRun, Q: np.ndarray | None = None) -> dict:
    """Drive ``run`` and return its record (``t``, ``floor``, ``distance_m``, ``bumps`` per sample) and end figures."""
    from robotsim import load_room

    room = load_room(run.room)
    if run.kind == AGENT:
        return _agent_run(run, room, Q)
    if run.kind == CLASSIC:
        return _classic_run(run, room)
    if run.kind == PLANNED:
        return _planner_run(run, room)
    raise ValueError(f"unknown kind of controller {run.kind!r}")


def _video(run: PhysicsRun, room):
    """(on_frame(sim), close) rendering frames to ``run.video`` every ``speedup / fps`` simulated seconds."""
    from contextlib import ExitStack

    from robotsim import RenderConfig, Renderer
    from robotsim.video import VideoWriter

    renderer = Renderer(room, RenderConfig(size=VIDEO_SIZE, show_hud=False))
    stack = ExitStack()
    writer = stack.enter_context(VideoWriter(run.video, (VIDEO_SIZE, VIDEO_SIZE), VIDEO_FPS))
    frame_dt = run.video_speedup / VIDEO_FPS
    state = {"next": 0.0}

    def on_frame(sim):
        if sim.time + 1e-9 >= state["next"]:
            writer.write(renderer.frame(sim))
            state["next"] += frame_dt

    return on_frame, stack


def _recorded(run: PhysicsRun, room, world, drive) -> dict:
    """Run ``drive(on_tick)`` with the room's coverage record sampled (and the run on video) after every control
    step; the record (``robotsim.metrics.CoverageRecord.to_dict``)."""
    from robotsim.metrics import CoverageRecorder

    recorder = CoverageRecorder(list(world.robots))
    on_frame, stack = (None, None)
    if run.video:
        on_frame, stack = _video(run, room)
        on_frame(world.robots[0])

    def on_tick():
        recorder.update()
        if on_frame is not None:
            on_frame(world.robots[0])

    try:
        drive(on_tick)
    except BaseException:
        if stack is not None:
            stack.__exit__(*sys.exc_info())
        raise
    if stack is not None:
        stack.close()
    return recorder.finish().to_dict()


def _agent_run(run: PhysicsRun, room, Q) -> dict:
    from discretizer.env_physics import start_cell
    from discretizer.physics_fleet import AGENT as FLEET_AGENT
    from discretizer.physics_fleet import FleetSpec, PhysicsFleet
    from discretizer.prepare import exploration_uniforms
    from discretizer.sensing import SensingConfig
    from neuromod.agent import SarsaAgent

    fleet = PhysicsFleet(room, FleetSpec((FLEET_AGENT,) * run.robots), noise=run.noise,
                         sensing=SensingConfig(mode=run.sensing).validate(), estimator=run.estimator,
                         state=run.policy.state)
    first_env = fleet.envs[0]
    start = start_cell(room, first_env.obstacles, first_env.radius)
    first = fleet.reset(run.seed, start)
    # A primitive takes a second or more; the budget only has to outlast the clock.
    budget = int(math.ceil(run.seconds)) + 1
    agents, uniforms = {}, {}
    for i in fleet.envs:
        agents[i] = SarsaAgent(Q, params=run.policy.params_source(), learn=run.learn_online)
        # Robot 0 draws the lone transfer's exploration uniforms (their first rows are transfer's).
        uniforms[i] = exploration_uniforms(run.seed, budget) if i == 0 else np.random.default_rng(
            np.random.SeedSequence([run.seed, streams.UNIFORMS, i])).random((budget + 1, 2))
    runs = {}
    record = _recorded(run, room, fleet.world, lambda on_tick: runs.update(
        fleet.run_agents(agents, budget, uniforms, first, seconds=run.seconds, on_tick=on_tick)))
    m = fleet.metrics()
    primitives = sum(len(r["primitives"]) for r in runs.values())
    return {"record": record, "cells": float(m["cell_coverage"]), "primitives": int(primitives),
            "reward": float(sum(r["rewards"] for r in runs.values()))}


def _classic_run(run: PhysicsRun, room) -> dict:
    from discretizer.controller_registry import ControllerSetting, make_bridge_controller
    from discretizer.env_physics import start_pose
    from discretizer.scoring import CellCoverage
    from discretizer.sensing import SensingConfig
    from robotsim import RobotConfig
    from robotsim.episode import seed_sequences
    from robotsim.fleet import lockstep, make_fleet
    from robotsim.loop import DriverLoop
    from robotsim.starts import fleet_starts

    rc = RobotConfig()
    hardware = "lidar" if run.sensing == "oracle" else run.sensing
    obstacles = room.obstructed_cells(rc.radius)
    first = start_pose(room, obstacles, rc.radius)  # the start cell (start_cell) at its centre
    sim_ss, ctrl_ss = seed_sequences(run.seed)
    starts = fleet_starts(room, rc.radius, run.robots, first, clear=lambda x, y: not obstacles[room.cell_of(x, y)])
    # A lone robot's room is seeded as transfer's controllers' are, so its run is theirs.
    world, robots = make_fleet(room, preset=hardware, noise=run.noise, seed=sim_ss, starts=starts)
    threshold = SensingConfig().dirty_threshold
    cells = CellCoverage(robots[0][1], obstacles, threshold, [room.cell_of(p.x, p.y) for p in starts])
    programs = []
    for i, (driver, _) in enumerate(robots):
        loop = DriverLoop(driver, rc.fan_angles_deg, rc.fan_range_max,
                          fan_sensor="ir_fan" if hardware == "ir" else None)  # the driver's control period
        controller = make_bridge_controller(run.controller, ControllerSetting(rc, room, obstacles, hardware))
        controller.reset(np.random.default_rng(ctrl_ss if i == 0 else np.random.SeedSequence([run.seed, streams.CONTROLLER, i])))
        programs.append(loop.ticks(controller))
    record = _recorded(run, room, world, lambda on_tick: lockstep(
        world, programs, lambda i, r: None, lambda i: programs[i], [True] * len(programs), seconds=run.seconds,
        on_tick=on_tick))
    return {"record": record, "cells": cells(),
            "primitives": None, "reward": None}


def _planner_run(run: PhysicsRun, room) -> dict:
    from discretizer.env_physics import start_cell
    from discretizer.physics_fleet import FleetSpec, PhysicsFleet
    from discretizer.planner import PLANNER
    from discretizer.sensing import SensingConfig

    fleet = PhysicsFleet(room, FleetSpec((PLANNER,) * run.robots), noise=run.noise,
                         sensing=SensingConfig(mode=run.sensing).validate(), estimator=run.estimator, pace=run.pace)
    first_env = fleet.planner_envs[0]
    fleet.reset(run.seed, start_cell(room, first_env.obstacles, first_env.radius))
    record = _recorded(run, room, fleet.world, lambda on_tick: fleet.run_for(run.seconds, on_tick=on_tick))
    m = fleet.metrics()
    return {"record": record, "cells": float(m["cell_coverage"]), "primitives": None, "reward": None}
