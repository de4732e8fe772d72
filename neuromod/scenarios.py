"""The generalisation scenarios of eq. (7): 600 single-state tests in 6 classes of 100.

A scenario is what the robot sees (its 8 view cells). Classes 0-4 have
exactly that many dirty cells among the 4 adjacent ones; class 5 is random.
The other cells follow densities typical of a training episode: obstacles at
the map's obstacle density, dirt at ``dirt_density`` of the remaining cells.
A set is fixed by (version, seed, n_obstacles), so every agent compared meets
the very same scenarios.

The score is exact: with probability 1 - 3/4 epsilon the agent takes its
preferred action, otherwise one of the other three, so
score = (1 - 3/4 eps) r(a_hat) + eps/4 sum_{a != a_hat} r(a). Where Q ties
between several preferred actions, the score is averaged over them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from basekit.cells import CLEAN, DIRTY, GRID_SIZE, OBSTRUCTED
from neuromod.grid import ADJACENT_DIGIT, N_ACTIONS, N_STATES, VIEW_LEN, encode_view
from neuromod.nearest_dirt import N_DIGITS, N_STATES_NEAREST

VERSION = 1
SEED = 20140701  # recorded in every result; changing it makes a new version
PER_CLASS = 100
N_CLASSES = 6
CLASS_NAMES = ("0 dirty", "1 dirty", "2 dirty", "3 dirty", "4 dirty", "random")
DIRT_DENSITY = 0.5  # an episode starts all dirty and ends mostly clean: half-way is typical
# One set for every agent compared ("shared"), with the obstacle density of the
# paper's obstacle maps (30 of 100 cells): the paper's scenarios hold "typical
# distributions of dirt and obstacles", which an obstacle-free set would not.
SHARED_OBSTACLES = 30
MODES = ("shared", "matched")
FAR_DIGITS = ADJACENT_DIGIT + 1  # the second cell along each direction
N_GRID_CELLS = GRID_SIZE * GRID_SIZE  # cells of the whole grid (100); a side has GRID_SIZE


@dataclass(frozen=True)
class ScenarioSet:
    version: int
    seed: int
    n_obstacles: int
    dirt_density: float
    views: np.ndarray  # (600, 8) ternary cells in VIEW_OFFSETS order
    classes: np.ndarray  # (600,) class index 0..5
    states: np.ndarray  # (600,) state index
    rewards: np.ndarray  # (600, 4) reward of each action N, E, S, W

    def describe(self) -> dict:
        return {"version": self.version, "seed": self.seed, "n_obstacles": self.n_obstacles,
                "dirt_density": self.dirt_density, "n": int(len(self.states))}


def _draw_cell(rng, obstacle_density, dirt_density):
    if rng.random() < obstacle_density:
        return OBSTRUCTED
    return DIRTY if rng.random() < dirt_density else CLEAN


@lru_cache(maxsize=8)
def scenario_set(n_obstacles: int = SHARED_OBSTACLES, version: int = VERSION) -> ScenarioSet:
    """The versioned scenario set for maps with ``n_obstacles`` of the grid's cells obstructed."""
    if version != VERSION:
        raise ValueError(f"scenario set version {version} is unknown (this release has {VERSION})")
    if not 0 <= n_obstacles < N_GRID_CELLS:
        raise ValueError(f"n_obstacles must be in [0, {N_GRID_CELLS}), got {n_obstacles}")
    rho_o = n_obstacles / N_GRID_CELLS
    rng = np.random.default_rng(np.random.SeedSequence([SEED, version, n_obstacles]))
    views = np.zeros((N_CLASSES * PER_CLASS, VIEW_LEN), dtype=np.int64)
    classes = np.repeat(np.arange(N_CLASSES), PER_CLASS)
    for i, cls in enumerate(classes):
        view = views[i]
        if cls < 5:
            dirty = rng.choice(4, size=cls, replace=False)
            for d in range(4):
                if d in dirty:
                    view[ADJACENT_DIGIT[d]] = DIRTY
                else:
                    view[ADJACENT_DIGIT[d]] = OBSTRUCTED if rng.random() < rho_o else CLEAN
            for digit in FAR_DIGITS:
                view[digit] = _draw_cell(rng, rho_o, DIRT_DENSITY)
        else:
            for digit in range(VIEW_LEN):
                view[digit] = _draw_cell(rng, rho_o, DIRT_DENSITY)
    states = np.array([encode_view(view) for view in views], dtype=np.int64)
    rewards = (views[:, ADJACENT_DIGIT] == DIRTY).astype(np.float64)
    for arr in (views, classes, states, rewards):
        arr.setflags(write=False)
    return ScenarioSet(VERSION, SEED, n_obstacles, DIRT_DENSITY, views, classes, states, rewards)


def scenarios_for(map_obstacles: int, mode: str = "shared") -> ScenarioSet:
    """The set an agent trained on a map with ``map_obstacles`` is scored on.

    "shared": the one set every agent meets (default); "matched": a set whose
    obstacle density is the agent's own map's.
    """
    if mode not in MODES:
        raise ValueError(f"scenario mode must be one of {MODES}, got {mode!r}")
    return scenario_set(SHARED_OBSTACLES if mode == "shared" else int(map_obstacles))


def scenario_scores(Q: np.ndarray, scenarios: ScenarioSet, epsilon: float = 0.1) -> np.ndarray:
    """Eq. (7) for every scenario, exact over greedy ties.

    A nearest-dirt agent's table (beyond the paper, 5 x 6561 rows) is scored
    on every scenario under each of the five values of its extra digit (none,
    N, E, S, W), averaged: a scenario is a view, and says nothing of the dirt
    beyond it.
    """
    Q = np.asarray(Q)
    if Q.shape == (N_STATES_NEAREST, N_ACTIONS):
        return np.mean([scenario_scores(Q[d * N_STATES:(d + 1) * N_STATES], scenarios, epsilon)
                        for d in range(N_DIGITS)], axis=0)
    if Q.shape != (N_STATES, N_ACTIONS):
        raise ValueError(f"Q-table has shape {Q.shape}, expected {(N_STATES, N_ACTIONS)}")
    # Accumulating traces with large alpha can diverge; a NaN action is never
    # preferred, and a state whose every action is NaN counts as all tied.
    q = np.where(np.isnan(Q[scenarios.states]), -np.inf, Q[scenarios.states])
    preferred = q == q.max(axis=1, keepdims=True)
    preferred[~np.isfinite(q).any(axis=1) & (q == -np.inf).all(axis=1)] = True
    r = scenarios.rewards
    total = r.sum(axis=1, keepdims=True)
    # Score if action a is the preferred one: (1 - 3/4 eps) r(a) + eps/4 (total - r(a)).
    if_preferred = (1.0 - 0.75 * epsilon) * r + 0.25 * epsilon * (total - r)
    return (if_preferred * preferred).sum(axis=1) / preferred.sum(axis=1)


def test_score(Q: np.ndarray, scenarios: ScenarioSet, epsilon: float = 0.1) -> float:
    """Mean eq. (7) score over the set (Table II's score_test)."""
    return float(scenario_scores(Q, scenarios, epsilon).mean())


test_score.__test__ = False  # not a pytest test, despite its name
