"""The room changing under the agent: what each changing world draws, once per training run.

Four ways the grid can stop standing still, each drawn up front from its own
child stream of the run's seed, so that switching one on never changes the
dirt, start cells or choices another run saw (and with all of them off
nothing is drawn at all: the paper's task, bit for bit):

- **regrowth**: during an episode every clean cell no robot stands on becomes
  dirty again with probability ``rate`` per step (events after the moves of
  each step);
- **movers**: obstacles that wander the room during an episode
  (``basekit.paths.Wander`` in cell units, replayed by
  ``neuromod.moving_cells``), seen as obstructed and never entered;
- **displaced furniture**: in each arrangement of the room, ``displace`` of
  the map's obstacle cells move one cell in a random free direction;
- **a room that changes every K episodes** (non-stationary training): a new
  displaced arrangement every K episodes, or, without displacement, a new
  random map with as many obstacle cells (the first K episodes keep the
  task's own map).

A fifth changing world, teammates, is ``neuromod.multi_grid`` (robots that
learn at once, each seeing the others as obstacles); the teammates' start
cells and choices are drawn here too.
"""

from __future__ import annotations

import numpy as np

from basekit.cells import MOVES
from basekit.paths import Wander
from basekit.streams import ARRANGEMENT_KEY, MOVERS_KEY, REGROWTH_KEY, TEAM_KEY
from neuromod.moving_cells import MovingCells

AUTHORS_REGROWTH = 1.089e-4
"""Per cell and step in the authors' multi-robot coverage code (10,000-step episodes)."""
REGROWTH_WORLD = 1.089e-4 * 10_000 / 200
"""The authors' rate rescaled to the paper's 200-step episode: the same 1.089 expected regrowths of a
clean cell per episode (5.4e-3 per step); the rate of the regrowth world of docs/REPRODUCTION.md."""


def _stream(seed: int, key: int, *more: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(key, *more)))


def regrowth_events(rate: float, episodes: int, steps: int, n_cells: int, seed: int):
    """(step, flat cell) of every regrowth event, sorted by step, padded; and the count per episode.

    Each (step, cell) slot holds an event with probability ``rate``
    independently: the number of events of an episode is Binomial(steps x
    cells, rate) and their slots uniform without replacement, which is the
    same law. Whether an event makes dirt depends on the cell being clean then
    (the kernel decides), so a clean cell comes back with probability ``rate``
    per step.
    """
    rng = _stream(seed, REGROWTH_KEY)
    slots = steps * n_cells
    counts = rng.binomial(slots, rate, size=episodes).astype(np.int64)
    width = max(1, int(counts.max()))
    ev_t = np.zeros((episodes, width), dtype=np.int64)
    ev_cell = np.zeros((episodes, width), dtype=np.int64)
    for ep, n in enumerate(counts):
        pos = np.sort(rng.choice(slots, size=int(n), replace=False))
        ev_t[ep, :n] = pos // n_cells
        ev_cell[ep, :n] = pos % n_cells
    return ev_t, ev_cell, counts


def mover_tracks(n_movers: int, speed: float, episodes: int, steps: int, shape: tuple[int, int],
                 seed: int) -> np.ndarray:
    """(E, T + 1, M): the flat cell mover m holds at step t of episode e (-1 off the grid).

    Mover m of episode e is a ``Wander`` over the whole room at ``speed``
    cells per step, seeded by ``SeedSequence(seed, spawn_key=(MOVERS_KEY, e, m))``.
    """
    rows, cols = shape
    out = np.full((episodes, steps + 1, n_movers), -1, dtype=np.int64)
    for ep in range(episodes):
        for m in range(n_movers):
            walk = Wander((0.0, 0.0, float(cols), float(rows)), speed,
                          np.random.SeedSequence(seed, spawn_key=(MOVERS_KEY, ep, m)))
            track = MovingCells([walk], cell_size=1.0, step_seconds=1.0, shape=shape)
            for t in range(steps + 1):
                held = track.cells(t)
                if held:
                    out[ep, t, m] = held[0][0] * cols + held[0][1]
    return out


def displaced(obstacles: np.ndarray, n: int, wrap: bool, rng: np.random.Generator) -> np.ndarray:
    """The map with ``n`` of its obstacle cells (all, if it has fewer) each moved one cell.

    Each chosen cell tries the four directions in a random order and moves to
    the first neighbour that is free in the arrangement so far (inside the
    room when walled); with none free it stays. The count of obstacle cells,
    so of free cells, never changes.
    """
    out = obstacles.copy()
    rows, cols = obstacles.shape
    cells = np.argwhere(obstacles)
    for i in rng.choice(len(cells), size=min(n, len(cells)), replace=False):
        r, c = (int(v) for v in cells[i])
        for d in rng.permutation(len(MOVES)):
            nr, nc = r + MOVES[d][0], c + MOVES[d][1]
            if wrap:
                nr, nc = nr % rows, nc % cols
            elif not (0 <= nr < rows and 0 <= nc < cols):
                continue
            if not out[nr, nc]:
                out[r, c], out[nr, nc] = False, True
                break
    return out


def random_layout(n_obstacles: int, shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """``n_obstacles`` obstacle cells uniformly at random (any layout, as the paper's maps)."""
    mask = np.zeros(shape[0] * shape[1], dtype=bool)
    mask[rng.choice(mask.size, size=n_obstacles, replace=False)] = True
    return mask.reshape(shape)


def arrangements(obstacles: np.ndarray, wrap: bool, episodes: int, displace: int, change_every: int | None,
                 seed: int) -> np.ndarray:
    """(E, rows, cols): each episode's obstacle cells.

    With ``displace`` > 0 every block of ``change_every`` episodes (1 when not
    set) gets a new displaced arrangement of the map; otherwise, with
    ``change_every`` set, block 0 keeps the map and every later block gets a
    new random layout with as many obstacle cells; otherwise the map throughout.
    """
    out = np.repeat(obstacles[None], episodes, axis=0)
    if displace == 0 and change_every is None:
        return out
    rng = _stream(seed, ARRANGEMENT_KEY)
    period = change_every or 1
    for block, first in enumerate(range(0, episodes, period)):
        if displace > 0:
            layout = displaced(obstacles, displace, wrap, rng)
        elif block == 0:
            continue
        else:
            layout = random_layout(int(obstacles.sum()), obstacles.shape, rng)
        out[first:first + period] = layout
    return out


def teammates(obstacles: np.ndarray, starts: np.ndarray, n_robots: int, steps: int, seed: int):
    """Start cells (E, R, 2) and choice uniforms (E, T + 1, R - 1, 2) of robots 1..R-1.

    Robot 0 keeps the single robot's start and stream; each teammate starts
    on a distinct free cell of the episode's room other than robot 0's.
    """
    rng = _stream(seed, TEAM_KEY)
    episodes = len(starts)
    all_starts = np.empty((episodes, n_robots, 2), dtype=np.int64)
    all_starts[:, 0] = starts
    for ep in range(episodes):
        free = np.argwhere(~obstacles[ep])
        free = free[(free[:, 0] != starts[ep, 0]) | (free[:, 1] != starts[ep, 1])]
        if len(free) < n_robots - 1:
            raise ValueError(f"{n_robots} robots do not fit on {len(free) + 1} free cells")
        all_starts[ep, 1:] = free[rng.choice(len(free), size=n_robots - 1, replace=False)]
    rand = rng.random((episodes, steps + 1, n_robots - 1, 2))
    return all_starts, rand
