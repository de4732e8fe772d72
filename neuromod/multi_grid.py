"""Several robots on one coverage grid: simultaneous moves, who blocks whom, and the joint metrics.

Every robot sees the paper's 8-cell view of the shared cells with the other
robots drawn as obstructed cells (a vacuum's sensors see another vacuum as an
obstacle). All robots choose at once; a move is refused when its target is
obstructed, when two robots aim at the same cell, when two robots would swap
cells (head-on), or when the target is held by a robot that itself stays.
A refusal caused by another robot counts as a collision for every robot
involved. Dirt is physical: whoever reaches a dirty cell first cleans it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from basekit.cells import CLEAN, DIRTY, OBSTRUCTED
from basekit.fleet import MAX_ROBOTS
from neuromod.grid import MOVES, cell_at, state_index


@dataclass
class MultiGridStats:
    """Per-robot counts for one episode; ``visits[i]`` is robot i's boolean map of the cells it entered."""

    cleaned: np.ndarray
    collisions: np.ndarray
    visits: np.ndarray
    present: int
    steps: int = 0

    @property
    def coverage(self) -> float:
        """Fraction of the episode's dirt cleaned by all robots together."""
        return float(self.cleaned.sum() / self.present) if self.present else 1.0

    @property
    def redundancy(self) -> float:
        """Fraction of the cells entered by any robot that more than one robot entered."""
        entered = self.visits.sum(axis=0)
        any_ = int((entered > 0).sum())
        return float((entered > 1).sum() / any_) if any_ else 0.0

    def summary(self) -> dict:
        return {"coverage": self.coverage, "redundancy": self.redundancy,
                "cleaned": [int(v) for v in self.cleaned], "collisions": [int(v) for v in self.collisions],
                "present": int(self.present), "steps": int(self.steps)}


class MultiGrid:
    """The shared cells and the robots' positions; ``step`` moves every robot at once."""

    def __init__(self, cells: np.ndarray, positions: np.ndarray, wrap: bool):
        cells = np.asarray(cells, dtype=np.int64)
        positions = np.asarray(positions, dtype=np.int64).reshape(-1, 2)
        n = len(positions)
        if not 1 <= n <= MAX_ROBOTS:
            raise ValueError(f"a room holds 1 to {MAX_ROBOTS} robots, got {n}")
        if len({tuple(p) for p in positions}) != n:
            raise ValueError("robots must start on distinct cells")
        for p in positions:
            if cells[tuple(p)] == OBSTRUCTED:
                raise ValueError(f"robot start {tuple(int(v) for v in p)} is an obstructed cell")
        self.cells = cells.copy()
        self.wrap = bool(wrap)
        self.positions = positions.copy()
        for p in self.positions:
            self.cells[tuple(p)] = CLEAN
        visits = np.zeros((n,) + cells.shape, dtype=bool)
        for i, p in enumerate(self.positions):
            visits[i][tuple(p)] = True
        self.stats = MultiGridStats(np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64), visits,
                                    int((self.cells == DIRTY).sum()))

    @property
    def n_robots(self) -> int:
        return len(self.positions)

    def _wrapped(self, r: int, c: int) -> tuple[int, int]:
        rows, cols = self.cells.shape
        return (r % rows, c % cols) if self.wrap else (r, c)

    def observation(self, i: int) -> int:
        """Robot i's state index, the other robots seen as obstructed cells."""
        seen = self.cells.copy()
        for j, p in enumerate(self.positions):
            if j != i:
                seen[tuple(p)] = OBSTRUCTED
        return state_index(seen, int(self.positions[i][0]), int(self.positions[i][1]), self.wrap)

    def resolve(self, actions) -> tuple[np.ndarray, np.ndarray]:
        """Where each robot ends up, and which robots were stopped by another robot."""
        n = self.n_robots
        current = [tuple(int(v) for v in p) for p in self.positions]
        target = []
        moving = np.ones(n, dtype=bool)
        for i, a in enumerate(actions):
            r, c = self.positions[i] + MOVES[int(a)]
            if cell_at(self.cells, r, c, self.wrap) == OBSTRUCTED:
                moving[i] = False
                target.append(current[i])
            else:
                target.append(self._wrapped(int(r), int(c)))
        blocked_by_robot = np.zeros(n, dtype=bool)
        changed = True
        while changed:
            changed = False
            for i in range(n):
                if not moving[i]:
                    continue
                for j in range(n):
                    if j == i:
                        continue
                    same_target = moving[j] and target[j] == target[i]
                    swap = moving[j] and target[j] == current[i] and target[i] == current[j]
                    into_stayer = not moving[j] and current[j] == target[i]
                    if same_target or swap or into_stayer:
                        moving[i] = False
                        blocked_by_robot[i] = blocked_by_robot[j] = True
                        if same_target or swap:
                            moving[j] = False
                        changed = True
                        break
        ends = np.array([target[i] if moving[i] else current[i] for i in range(n)], dtype=np.int64)
        return ends, blocked_by_robot

    def step(self, actions) -> np.ndarray:
        """Move every robot at once; returns each robot's reward (1 for cleaning a dirty cell)."""
        if len(actions) != self.n_robots:
            raise ValueError(f"need one action per robot ({self.n_robots}), got {len(actions)}")
        ends, blocked = self.resolve(actions)
        rewards = np.zeros(self.n_robots)
        self.positions = ends
        for i, p in enumerate(ends):
            p = tuple(p)
            self.stats.visits[i][p] = True
            if self.cells[p] == DIRTY:
                self.cells[p] = CLEAN
                self.stats.cleaned[i] += 1
                rewards[i] = 1.0
        self.stats.collisions += blocked
        self.stats.steps += 1
        return rewards


def distinct_starts(free: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` distinct free cells drawn without replacement."""
    if n > len(free):
        from basekit.errors import InputError

        raise InputError(f"{n} robots do not fit on the map's {len(free)} free cells", None, "--robots")
    return free[rng.choice(len(free), size=n, replace=False)]
