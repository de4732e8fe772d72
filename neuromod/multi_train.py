"""Independent SARSA(lambda) learners sharing one grid, with or without one shared Q-table.

Each robot is a SARSA(lambda) learner with its own traces and its own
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
from basekit.cells import DIRTY
from basekit.errors import InputError
from basekit.flags import config_flag
from basekit.team import MAX_ROBOTS
from neuromod.env_grid import episode_cells
from neuromod.grid import N_ACTIONS, N_STATES
from neuromod.maps import GridMap
from neuromod.multi_grid import _train_team, distinct_starts
from neuromod.sarsa import MODE_FIXED, MODE_GRN
from neuromod.training import MAX_EPISODES, MAX_STEPS

# The session's uniforms are drawn up front, 16 bytes a robot-step (160 MB at the limit), as training's.
MAX_MULTI_STEPS = 10_000_000  # episodes x steps x robots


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


def _draws(grid_map: GridMap, cfg: MultiConfig, seed: int):
    """Dirt (E, 10, 10), starts (E, R, 2), uniforms (E, T + 1, R, 2) and dirt present (E,), as the session draws them.

    Per episode the room stream draws the dirt (``episode_cells``) then the
    distinct starts; robot i's stream its two uniforms per action, in order.
    """
    streams = np.random.SeedSequence(seed).spawn(1 + MAX_ROBOTS)
    room_rng = np.random.default_rng(streams[0])
    free = np.argwhere(~grid_map.obstacles)
    dirt = np.zeros((cfg.episodes,) + grid_map.obstacles.shape, dtype=bool)
    starts = np.zeros((cfg.episodes, cfg.n_robots, 2), dtype=np.int64)
    for ep in range(cfg.episodes):
        dirt[ep] = episode_cells(grid_map.obstacles, cfg.dirt_density, room_rng) == DIRTY
        starts[ep] = distinct_starts(free, cfg.n_robots, room_rng)
        dirt[ep, starts[ep, :, 0], starts[ep, :, 1]] = False
    rand = np.stack([np.random.default_rng(s).random((cfg.episodes, cfg.steps + 1, 2))
                     for s in streams[1:1 + cfg.n_robots]], axis=2)
    return dirt, starts, np.ascontiguousarray(rand), dirt.sum(axis=(1, 2))


def train_multi(grid_map: GridMap, cfg: MultiConfig, seed: int, params=(0.1, 0.9, 0.7), genome=None) -> list[dict]:
    """Train ``cfg.n_robots`` learners together; one summary per episode (``MultiGridStats.summary``)."""
    return train_multi_tables(grid_map, cfg, seed, params, genome)[0]


def train_multi_tables(grid_map: GridMap, cfg: MultiConfig, seed: int, params=(0.1, 0.9, 0.7),
                       genome=None) -> tuple[list[dict], np.ndarray]:
    """:func:`train_multi`'s summaries and the tables the team learned: Q (R, S, A), robot i's table i, or
    (1, S, A) with ``cfg.share_q``.

    The team kernel (``neuromod.multi_grid._train_team``) plays the session;
    ``neuromod.training_reference.train_multi_reference`` is the same session with
    ``MultiGrid`` and one ``SarsaAgent`` per robot, step by step.
    """
    from neuromod.evolution import modulation_of
    from neuromod.training import NO_COUNTED, NO_REGROWTH, check_params

    cfg.validate()
    n_free = int((~grid_map.obstacles).sum())
    if cfg.n_robots > n_free:  # before anything is drawn or compiled
        raise InputError(f"{cfg.n_robots} robots do not fit on the map's {n_free} free cells", None, "--robots")
    dirt, starts, rand, present = _draws(grid_map, cfg, seed)
    n, episodes = cfg.n_robots, cfg.episodes
    Q = np.full((1 if cfg.share_q else n, N_STATES, N_ACTIONS), float(cfg.q_init))
    fixed = check_params(*params)
    if genome is None:
        W, conc, delta, n_inputs, grn_steps, mode = np.zeros((1, 1)), np.zeros((n, 1)), 0.0, 0, 0, MODE_FIXED
    else:
        m = modulation_of(genome)
        W, conc, delta, n_inputs, grn_steps, mode = (m.W, np.array(np.broadcast_to(m.conc, (n,) + m.conc.shape)),
                                                     m.delta, m.n_inputs, m.steps_per_action, MODE_GRN)
    cleaned = np.zeros((episodes, n), dtype=np.int64)
    collisions = np.zeros_like(cleaned)
    redundancy = np.zeros(episodes)
    ev_t, ev_cell, n_events = NO_REGROWTH(episodes)
    obstacles = np.ascontiguousarray(np.broadcast_to(grid_map.obstacles, dirt.shape))
    _train_team(obstacles, grid_map.wrap, dirt, starts, rand, float(cfg.epsilon), Q, mode, fixed, W, conc,
                float(delta), int(n_inputs), int(grn_steps), np.zeros((1, 1, 1, 3)), np.zeros((1, 3)), 0.0,
                cleaned, collisions, redundancy, np.zeros((1, 1, 1, 3)), np.zeros((1, 1, 1), dtype=np.int64), False,
                ev_t, ev_cell, n_events, NO_COUNTED, np.zeros(episodes, dtype=np.int64),
                np.zeros((episodes, cfg.steps + 1, 0), dtype=np.int64), -1)
    # MultiGridStats.summary's record, its redundancy counted by the kernel.
    history = [{"coverage": float(cleaned[ep].sum() / present[ep]) if present[ep] else 1.0,
                "redundancy": float(redundancy[ep]), "cleaned": [int(v) for v in cleaned[ep]],
                "collisions": [int(v) for v in collisions[ep]], "present": int(present[ep]), "steps": cfg.steps}
               for ep in range(episodes)]
    return history, Q
