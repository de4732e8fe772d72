"""``MultiPhysicsCoverageEnv``: 1 to 4 robot vacuums in one physical room, in PettingZoo's parallel API."""

from __future__ import annotations

from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from basekit.cells import CELL_COVERAGE
from basekit.team import agent_names, check_actions
from discretizer.controller_registry import AGENT
from discretizer.env_physics import DEFAULT_ROOM
from discretizer.physics_fleet import FleetSpec, PhysicsFleet
from neuromod.grid import N_ACTIONS, N_STATES


class MultiPhysicsCoverageEnv(ParallelEnv):
    """Several robot vacuums share one simulated room; every robot acts at every step.

    Agents: ``robot_0`` ... ``robot_{n-1}``, each a ``PhysicsCoverageEnv`` robot
    (its own localiser on the known map and its own dirt belief; with
    ``share_dirt_map`` one belief raster all of them sweep). Action space per
    agent: ``Discrete(4)`` (0 N, 1 E, 2 S, 3 W) as motion primitives.
    Observation per agent: ``Discrete(6561)``, the paper's state index of the
    robot's own percept (its scans see the other robots as obstacles). A step
    runs every robot's primitive at once on the room's one clock; a robot whose
    primitive ends first stands still, still sensing, until the last one's ends.
    Reward: as ``PhysicsCoverageEnv``, to each robot for its own move. Termination:
    never. Truncation: every agent after ``max_steps``. ``infos[agent]`` is that
    robot's ``PhysicsCoverageEnv`` info with the room's ``room_cell_coverage``
    (the cells dirty at reset that any robot cleaned), ``redundancy`` and ``collisions`` added.

    Arguments: ``n_robots`` (1-4), ``room`` (map path or Room), ``noise``,
    ``sensing``, ``estimator``, ``share_dirt_map``, ``max_steps``, ``render_mode``.
    ``reset(options={"start": (row, col)})`` puts robot 0 there (default: a
    seeded free cell); the others follow robotsim's start rule.
    """

    metadata = {"name": "discretizer_multi_physics_coverage_v0", "render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, n_robots: int = 2, room=DEFAULT_ROOM, noise="none", sensing="lidar",
                 estimator: str = "mcl", share_dirt_map: bool = False, max_steps: int = 200,
                 render_mode: str | None = None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.fleet = PhysicsFleet(room, FleetSpec((AGENT,) * int(n_robots), share_dirt_map), noise=noise,
                                  sensing=sensing, estimator=estimator, max_steps=max_steps)
        self.max_cycles = int(max_steps)
        self.render_mode = render_mode
        self.possible_agents = agent_names(int(n_robots))
        self.observation_spaces = {a: spaces.Discrete(N_STATES) for a in self.possible_agents}
        self.action_spaces = {a: spaces.Discrete(N_ACTIONS) for a in self.possible_agents}
        self.agents = []
        self._np_random, _ = seeding.np_random(None)
        self._renderer = None
        self.steps = 0

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    def _infos(self, infos: dict) -> dict:
        m = self.fleet.metrics()
        joint = {"room_cell_coverage": m[CELL_COVERAGE], "redundancy": m["redundancy"], "collisions": m["collisions"]}
        return {a: {**infos[i], **joint} for i, a in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._np_random, _ = seeding.np_random(seed)
        rng = self._np_random
        start = (options or {}).get("start")
        if start is None:
            free = (~self.fleet.obstacles).nonzero()
            k = int(rng.integers(len(free[0])))
            start = (int(free[0][k]), int(free[1][k]))
        first = self.fleet.reset(int(rng.integers(2**31)), start)
        self.agents = list(self.possible_agents)
        self.steps = 0
        obs = {a: int(first[i][0]) for i, a in enumerate(self.possible_agents)}
        return obs, self._infos({i: first[i][1] for i in first})

    def step(self, actions: dict):
        check_actions(self, actions)
        out = self.fleet.step({i: int(actions[a]) for i, a in enumerate(self.possible_agents)})
        self.steps += 1
        done = self.steps >= self.max_cycles
        agents = self.possible_agents
        obs = {a: int(out[i][0]) for i, a in enumerate(agents)}
        rewards = {a: float(out[i][1]) for i, a in enumerate(agents)}
        infos = self._infos({i: out[i][4] for i in out})
        result = (obs, rewards, dict.fromkeys(agents, False), dict.fromkeys(agents, done), infos)
        if done:
            self.agents = []
        return result

    def render(self):
        if self.render_mode != "rgb_array" or self.fleet.world is None:
            return None
        if self._renderer is None:
            from robotsim import Renderer

            self._renderer = Renderer(self.fleet.room)
        return self._renderer.frame(self.fleet.truths[0].sim_view())  # pictures: through the truth's one door

    def close(self):
        pass
