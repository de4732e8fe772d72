"""``MultiGridCoverageEnv``: 1 to 4 robot vacuums on one coverage grid, in PettingZoo's parallel API."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from basekit.team import MAX_ROBOTS, ROBOT_COLOURS, agent_names, check_actions
from neuromod.env_grid import episode_cells, grid_frame
from neuromod.grid import N_ACTIONS, N_STATES
from neuromod.maps import GridMap, as_grid_map
from neuromod.multi_grid import MultiGrid, distinct_starts


class MultiGridCoverageEnv(ParallelEnv):
    """Several robots clean one 10x10 grid; every robot acts at every step.

    Agents: ``robot_0`` ... ``robot_{n-1}``. Action space per agent:
    ``Discrete(4)`` (0 N, 1 E, 2 S, 3 W). Observation per agent:
    ``Discrete(6561)``, the paper's state index of its 8-cell view, the other
    robots seen as obstructed cells (``neuromod.multi_grid`` gives the rules
    for who may move where). Reward: 1 to the robot that moves onto a dirty
    cell. Termination: never. Truncation: every agent after ``max_steps``.
    ``infos[agent]`` holds its ``position``, ``collisions`` and ``cleaned``; the joint
    ``room_cell_coverage`` (fraction of the episode's dirt cleaned by any robot, the key
    ``MultiPhysicsCoverageEnv`` uses) and ``redundancy`` are in every agent's info as well.

    Arguments: ``n_robots`` (1-4), ``grid_map`` (GridMap or map path; default
    the empty walled room), ``dirt_density``, ``max_steps``, ``render_mode``.
    """

    metadata = {"name": "neuromod_multi_grid_coverage_v0", "render_modes": ["rgb_array"], "render_fps": 8}

    def __init__(self, n_robots: int = 2, grid_map: GridMap | str | None = None, dirt_density: float = 1.0,
                 max_steps: int = 200, render_mode: str | None = None, cell_pixels: int = 32):
        if not 1 <= int(n_robots) <= MAX_ROBOTS:
            raise ValueError(f"n_robots must be 1 to {MAX_ROBOTS}, got {n_robots}")
        grid_map = as_grid_map(grid_map)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.grid_map = grid_map
        self.dirt_density = float(dirt_density)
        self.max_cycles = int(max_steps)
        self.render_mode = render_mode
        self.cell_pixels = int(cell_pixels)
        self.possible_agents = agent_names(int(n_robots))
        self.observation_spaces = {a: spaces.Discrete(N_STATES) for a in self.possible_agents}
        self.action_spaces = {a: spaces.Discrete(N_ACTIONS) for a in self.possible_agents}
        self.agents = []
        self._free = np.argwhere(~grid_map.obstacles)
        self._np_random, _ = seeding.np_random(None)
        self.world: MultiGrid | None = None

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    def _observations(self) -> dict:
        return {a: self.world.observation(i) for i, a in enumerate(self.possible_agents)}

    def _infos(self) -> dict:
        stats = self.world.stats
        joint = {"room_cell_coverage": stats.coverage, "redundancy": stats.redundancy}
        return {a: {"position": tuple(int(v) for v in self.world.positions[i]),
                    "collisions": int(stats.collisions[i]), "cleaned": int(stats.cleaned[i]), **joint}
                for i, a in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._np_random, _ = seeding.np_random(seed)
        rng = self._np_random
        cells = episode_cells(self.grid_map.obstacles, self.dirt_density, rng)
        starts = (options or {}).get("starts")
        if starts is None:
            starts = distinct_starts(self._free, len(self.possible_agents), rng)
        self.world = MultiGrid(cells, starts, self.grid_map.wrap)
        self.agents = list(self.possible_agents)
        return self._observations(), self._infos()

    def step(self, actions: dict):
        check_actions(self, actions)
        rewards = self.world.step([int(actions[a]) for a in self.possible_agents])
        done = self.world.stats.steps >= self.max_cycles
        obs, infos = self._observations(), self._infos()
        agents = self.possible_agents
        out = (obs, {a: float(rewards[i]) for i, a in enumerate(agents)}, dict.fromkeys(agents, False),
               dict.fromkeys(agents, done), infos)
        if done:
            self.agents = []
        return out

    def render(self):
        if self.render_mode != "rgb_array" or self.world is None:
            return None
        return grid_frame(self.world.cells, self.world.positions, ROBOT_COLOURS, self.cell_pixels)

    def close(self):
        pass
