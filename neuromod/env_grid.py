"""``neuromod/GridCoverage-v0``: the paper's coverage grid as a Gymnasium environment."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from basekit.cells import CELL_COVERAGE, CLEAN, DIRTY, GRID_SIZE, OBSTRUCTED
from neuromod import nearest_dirt
from neuromod.grid import MOVES, N_ACTIONS, cell_at, state_index
from neuromod.maps import GridMap, as_grid_map

COLOURS = {CLEAN: (235, 235, 235), DIRTY: (150, 110, 60), OBSTRUCTED: (40, 40, 40)}
ROBOT_COLOUR = (30, 90, 220)


def episode_cells(obstacles: np.ndarray, dirt_density: float, rng: np.random.Generator) -> np.ndarray:
    """An episode's cells: each free cell dirty with probability ``dirt_density`` (one uniform per cell)."""
    dirty = (rng.random(obstacles.shape) < dirt_density) & ~obstacles
    return np.where(obstacles, OBSTRUCTED, np.where(dirty, DIRTY, CLEAN)).astype(np.int64)


def grid_frame(cells: np.ndarray, robots, colours, px: int) -> np.ndarray:
    """An RGB frame of ``cells`` with a square per robot ((row, col) in ``robots``, in ``colours``)."""
    rows, cols = cells.shape
    frame = np.zeros((rows * px, cols * px, 3), dtype=np.uint8)
    for value, colour in COLOURS.items():
        frame[np.kron(cells == value, np.ones((px, px), dtype=bool))] = colour
    frame[::px, :] = 180
    frame[:, ::px] = 180
    lo, hi = px // 4, px - px // 4
    for (r, c), colour in zip(robots, colours):
        frame[r * px + lo:r * px + hi, c * px + lo:c * px + hi] = colour
    return frame


class GridCoverageEnv(gym.Env):
    """A robot vacuum on a 10x10 grid of clean, dirty and obstructed cells.

    Description: the robot moves one cell N, E, S or W per step and cleans
    the cell it arrives on. Dirt is repopulated at every reset.

    Action space: ``Discrete(4)``: 0 N, 1 E, 2 S, 3 W. A move into an
    obstacle (or, in a walled room, a wall) leaves the robot in place.

    Observation: ``Discrete(6561)``, the paper's state index of the 8 cells
    at distance 1 and 2 along the von Neumann cross (``neuromod.grid``);
    with ``state="nearest-dirt"`` (beyond the paper) ``Discrete(32805)``,
    that index plus 6561 times the direction of the nearest dirty cell
    outside the view (``neuromod.nearest_dirt``).
    ``info`` holds the raw ``cells`` (10x10, 0 clean / 1 dirty / 2 obstructed),
    ``position`` (row, col), ``cleaned``, ``present`` and ``cell_coverage``
    (``basekit.cells.CELL_COVERAGE``: fraction of the episode's dirt cleaned; the key
    ``PhysicsCoverageEnv`` reports it under too, so one reader serves both).

    Reward: 1 for moving onto a dirty cell, else 0.

    Termination: never (the task has no goal state). Truncation: after
    ``max_steps`` steps (200, as in the paper).

    Arguments: ``grid_map`` (a GridMap or a map YAML path; default the
    empty walled room), ``dirt_density`` (probability that a free cell starts
    dirty), ``max_steps``, ``render_mode`` ("rgb_array"), ``state``
    ("paper" or "nearest-dirt").
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}

    def __init__(self, grid_map: GridMap | str | None = None, dirt_density: float = 1.0,
                 max_steps: int = 200, render_mode: str | None = None, cell_pixels: int = 32,
                 state: str = nearest_dirt.PAPER):
        grid_map = as_grid_map(grid_map)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.state_kind = state
        n_states = nearest_dirt.n_states(state)
        self.grid_map = grid_map
        self.dirt_density = float(dirt_density)
        self.max_steps = int(max_steps)
        self.render_mode = render_mode
        self.cell_pixels = int(cell_pixels)
        self.observation_space = spaces.Discrete(n_states)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._free = np.argwhere(~grid_map.obstacles)

    def _info(self) -> dict:
        return {"cells": self.cells.copy(), "position": tuple(int(v) for v in self.position),
                "cleaned": self.cleaned, "present": self.present,
                CELL_COVERAGE: self.cleaned / self.present if self.present else 1.0}

    def _seen(self) -> np.ndarray:
        """The cells as the robot senses them now (a subclass may add obstacles the map lacks)."""
        return self.cells

    def _obs(self) -> int:
        r, c = int(self.position[0]), int(self.position[1])
        if self.state_kind == nearest_dirt.NEAREST_DIRT:
            return nearest_dirt.state_index(self._seen(), r, c, self.grid_map.wrap)
        return state_index(self._seen(), r, c, self.grid_map.wrap)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.cells = episode_cells(self.grid_map.obstacles, self.dirt_density, self.np_random)
        start = (options or {}).get("start")
        self.position = np.array(start if start is not None else self._free[self.np_random.integers(len(self._free))])
        self.cells[tuple(self.position)] = CLEAN
        self.present = int((self.cells == DIRTY).sum())
        self.cleaned = 0
        self.steps = 0
        return self._obs(), self._info()

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0..3 (N, E, S, W), got {action!r}")
        r, c = self.position + MOVES[int(action)]
        wrap = self.grid_map.wrap
        reward = 0.0
        if cell_at(self._seen(), r, c, wrap) != OBSTRUCTED:
            self.position = np.array([r % GRID_SIZE, c % GRID_SIZE]) if wrap else np.array([r, c])
            if self.cells[tuple(self.position)] == DIRTY:
                self.cells[tuple(self.position)] = CLEAN
                self.cleaned += 1
                reward = 1.0
        self.steps += 1
        return self._obs(), reward, False, self.steps >= self.max_steps, self._info()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return grid_frame(self.cells, [self.position], [ROBOT_COLOUR], self.cell_pixels)
