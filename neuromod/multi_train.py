"""Independent SARSA(lambda) learners sharing one grid, with or without one shared Q-table.

Each robot is a ``neuromod.agent.SarsaAgent`` with its own traces and its own
uniform stream; ``share_q`` makes them read and update one table (as if the
robots pooled their experience), otherwise each learns alone. Random streams
are spawned from one ``SeedSequence``: child 0 draws the rooms (dirt and
starts), child 1 + i robot i's choices, so adding a robot never changes the
dirt another run saw.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from basekit.argtypes import number, positive, unit_float
from basekit.errors import InputError
from basekit.flags import config_flag
from basekit.fleet import MAX_ROBOTS
from neuromod.agent import FixedParams, GRNParams, SarsaAgent
from neuromod.env_grid import episode_cells
from neuromod.grid import N_ACTIONS, N_STATES
from neuromod.maps import GridMap
from neuromod.multi_grid import MultiGrid, distinct_starts
from neuromod.training import MAX_EPISODES, MAX_STEPS

# Python SARSA(lambda) learners, one step at a time: a budget a user can wait for.
MAX_MULTI_STEPS = 2_000_000  # episodes x steps x robots


@dataclass(frozen=True)
class MultiConfig:
    """One multi-robot training session on the grid; each field's metadata is its flag (basekit.flags)."""

    n_robots: int = field(default=2, metadata=config_flag(
        f"robots sharing the room (1-{MAX_ROBOTS})", number(int, low=1, high=MAX_ROBOTS), flag="--robots"))
    episodes: int = field(default=100, metadata=config_flag("training episodes", positive(int, MAX_EPISODES)))
    steps: int = field(default=200, metadata=config_flag(
        "steps per episode (every robot acts once per step)", positive(int, MAX_STEPS)))
    epsilon: float = field(default=0.1, metadata=config_flag("p(random move) of every robot", unit_float))
    q_init: float = field(default=1.0, metadata=config_flag(
        "the uniform initial Q value", number(float, low=-1e6, high=1e6)))
    dirt_density: float = field(default=1.0, metadata=config_flag(
        "probability that a free cell starts an episode dirty", unit_float, flag="--dirt"))
    share_q: bool = False
    """all robots read and update one Q-table (the --share-q flag)"""

    def validate(self, source: str = "config") -> "MultiConfig":
        if not 1 <= self.n_robots <= MAX_ROBOTS:
            raise InputError(f"must be 1 to {MAX_ROBOTS}, got {self.n_robots}", source, "robots")
        budget = self.episodes * self.steps * self.n_robots
        if budget > MAX_MULTI_STEPS:
            raise InputError(f"must be at most {MAX_MULTI_STEPS} (docs/LIMITS.md), got {budget}", source,
                             "episodes x steps x robots")
        return self

    def to_dict(self) -> dict:
        return asdict(self)


def _agents(cfg: MultiConfig, params, genome) -> list[SarsaAgent]:
    q = np.full((N_STATES, N_ACTIONS), cfg.q_init)
    agents = []
    for _ in range(cfg.n_robots):
        source = GRNParams(genome) if genome is not None else FixedParams(*params)
        agents.append(SarsaAgent(q, epsilon=cfg.epsilon, params=source))
    if cfg.share_q:
        for agent in agents[1:]:
            agent.q = agents[0].q
    return agents


def train_multi(grid_map: GridMap, cfg: MultiConfig, seed: int, params=(0.1, 0.9, 0.7), genome=None) -> list[dict]:
    """Train ``cfg.n_robots`` learners together; one summary per episode (``MultiGridStats.summary``)."""
    cfg.validate()
    free = np.argwhere(~grid_map.obstacles)
    if cfg.n_robots > len(free):  # before anything is drawn or compiled
        raise InputError(f"{cfg.n_robots} robots do not fit on the map's {len(free)} free cells", None, "--robots")
    streams = np.random.SeedSequence(seed).spawn(1 + MAX_ROBOTS)
    room_rng = np.random.default_rng(streams[0])
    choice_rngs = [np.random.default_rng(s) for s in streams[1:1 + cfg.n_robots]]
    agents = _agents(cfg, params, genome)
    history = []
    for _ in range(cfg.episodes):
        cells = episode_cells(grid_map.obstacles, cfg.dirt_density, room_rng)
        world = MultiGrid(cells, distinct_starts(free, cfg.n_robots, room_rng), grid_map.wrap)
        actions = [agent.begin(world.observation(i), choice_rngs[i].random(2)) for i, agent in enumerate(agents)]
        for _ in range(cfg.steps):
            rewards = world.step(actions)
            actions = [agent.step(rewards[i], world.observation(i), choice_rngs[i].random(2))
                       for i, agent in enumerate(agents)]
        history.append(world.stats.summary())
    return history
