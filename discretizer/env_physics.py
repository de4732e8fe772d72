"""``neuromod/PhysicsCoverage-v0``: the pymunk vacuum seen through the discretizer."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from discretizer.localisation import pose_function
from discretizer.primitives import PrimitiveConfig, Primitives
from discretizer.raster import cell_states, obstacle_cells
from discretizer.sensing import SensingConfig, perceive
from neuromod.grid import ADJACENT_DIGIT, DIRTY, N_ACTIONS, N_STATES, OBSTRUCTED


class FrameTap:
    """Stands between the primitives and the simulation, calling ``hook(sim)`` after every tick (for video)."""

    def __init__(self, sim, hook):
        self.sim = sim
        self.hook = hook

    def step(self, n_ticks=None, duration=None):
        n = int(round(duration / self.sim.config.dt)) if duration is not None else (n_ticks or 1)
        for _ in range(n):
            self.sim.step(1)
            self.hook(self.sim)

    def __getattr__(self, name):
        return getattr(self.sim, name)


class PhysicsCoverageEnv(gym.Env):
    """A simulated robot vacuum whose moves are the paper's N/E/S/W.

    Description: the room (a map YAML or ROS map) is rasterised into 10x10
    cells; each step runs one motion primitive on the wheels (turn to the
    heading, drive to the neighbouring cell's centre, settle; back off when
    bumped). The brush cleans whatever floor it passes over.

    Action space: ``Discrete(4)``: 0 N, 1 E, 2 S, 3 W.

    Observation: ``Discrete(6561)``, the paper's state index computed from the
    robot's pose estimate, its range rays and its dirt readings
    (``discretizer.sensing``). ``info`` holds the believed ``cells``, the
    ground-truth ``true_cells``, the believed ``position`` and the
    ``true_position`` cell, ``localisation_error_m`` (true distance from the
    centre of the believed cell), the ``primitive`` result, ``coverage`` (the
    fraction of the cells dirty at reset that are clean now, by ground truth),
    ``floor_coverage`` and the simulated ``time_s``.

    Reward: 1 when the primitive reaches a neighbouring cell that the robot
    believed dirty before it moved, else 0, as on the grid.

    Termination: never. Truncation: after ``max_steps`` primitives.

    ``reset(options={"start": (row, col), "on_tick": hook})``: the start cell,
    and a callable run with the simulation after every physics tick (video).

    Arguments: ``room`` (a path or a ``robotsim.Room``), ``noise`` (a preset
    name or a ``robotsim.NoiseConfig``), ``sensing`` (SensingConfig),
    ``primitives`` (PrimitiveConfig), ``max_steps``, ``render_mode``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, room="assets/maps/empty_room.yaml", noise="none", sensing: SensingConfig | None = None,
                 primitives: PrimitiveConfig | None = None, max_steps: int = 200, render_mode: str | None = None,
                 sim_config=None):
        from robotsim import SimConfig, load_room, noise_preset

        self.room = load_room(room) if not hasattr(room, "cell_center") else room
        noise_cfg = noise_preset(noise) if isinstance(noise, str) else noise
        base = sim_config if sim_config is not None else SimConfig()
        from dataclasses import replace

        self.sensing = (sensing or SensingConfig()).validate()
        robot_cfg = base.robot
        if self.sensing.ranger_reach_m is not None:
            reach = self.sensing.ranger_reach_m
            robot_cfg = replace(robot_cfg, range_max=reach, fan_range_max=reach)
        self.sim_config = replace(base, noise=noise_cfg, robot=robot_cfg)
        self.primitive_config = primitives or PrimitiveConfig()
        self.max_steps = int(max_steps)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.radius = self.sim_config.robot.radius
        self.obstacles = obstacle_cells(self.room, self.radius)
        self.observation_space = spaces.Discrete(N_STATES)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._renderer = None
        self.hud: dict = {}
        self.sim = None

    def _start_pose(self, options):
        from robotsim import Pose

        cell = (options or {}).get("start")
        if cell is None:
            p = self.room.default_start(self.radius)
            cell = self.room.cell_of(p.x, p.y)
        if self.obstacles[tuple(cell)]:
            raise ValueError(f"start cell {tuple(cell)} is obstructed for the robot")
        x, y = self.room.cell_center(*cell)
        return Pose(x, y, 0.0)

    def _true_cells(self) -> np.ndarray:
        return cell_states(self.obstacles, self.sim.cell_dirt(), self.sensing.dirty_threshold)

    def _info(self, result=None) -> dict:
        true = self._true_cells()
        start_dirty = self._start_dirty
        cleaned = int((start_dirty & (true != DIRTY)).sum())
        present = int(start_dirty.sum())
        p = self.sim.pose()
        cx, cy = self.room.cell_center(*self.percept.cell)
        return {"cells": self.percept.cells.copy(), "true_cells": true, "position": self.percept.cell,
                "true_position": self.room.cell_of(p.x, p.y),
                "localisation_error_m": float(np.hypot(p.x - cx, p.y - cy)),
                "primitive": result, "coverage": cleaned / present if present else 1.0,
                "cleaned": cleaned, "present": present, "floor_coverage": self.sim.coverage(),
                "time_s": self.sim.time}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        from robotsim import Simulation

        super().reset(seed=seed)
        sim_seed = np.random.SeedSequence(int(self.np_random.integers(2**63)))
        self._sense_rng = np.random.default_rng(sim_seed.spawn(1)[0])
        self.sim = Simulation(self.room, self.sim_config, seed=sim_seed, start=self._start_pose(options))
        on_tick = (options or {}).get("on_tick")
        robot = self.robot = FrameTap(self.sim, on_tick) if on_tick is not None else self.sim
        self.pose_fn, self.localiser = pose_function(robot, self.room, self.sensing.pose_source)
        self.prims = Primitives(robot, self.room, self.pose_fn, self.primitive_config,
                                on_rest=self.localiser.correct if self.localiser is not None else None)
        self.percept = perceive(robot, self.room, self.obstacles, self.sensing, self._sense_rng, self.pose_fn())
        true = self._true_cells()
        self._start_dirty = true == DIRTY
        self._start_dirty[self.percept.cell] = False  # the robot stands on it, as on the grid
        self.steps = 0
        return self.percept.state, self._info()

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0..3 (N, E, S, W), got {action!r}")
        action = int(action)
        before = self.percept
        target_digit = ADJACENT_DIGIT[action]
        result = self.prims.execute(action, view_blocked=before.view[target_digit] == OBSTRUCTED)
        reward = 1.0 if result.success and before.view[target_digit] == DIRTY else 0.0
        self.percept = perceive(self.robot, self.room, self.obstacles, self.sensing, self._sense_rng, self.pose_fn())
        self.steps += 1
        return self.percept.state, reward, False, self.steps >= self.max_steps, self._info(result)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from robotsim import Renderer

            self._renderer = Renderer(self.room)
        return self._renderer.frame(self.sim, cell_states=self.percept.cells, hud=self.hud)
