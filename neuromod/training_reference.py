"""Slow, obvious plain-Python training loop: the yardstick for the numba kernel.

It takes the same pre-drawn random numbers as ``neuromod.sarsa._train``,
plays the grid with plain lists, and steps ``neuromod.agent.SarsaAgent``
(traces in a dict over every pair visited this episode; nothing is ever
pruned). It must produce the identical Q-table, in a changing room too
(each episode's obstacles, regrowth events, movers overlaid on a copy of the
cells as ``neuromod.env_dynamic`` does). Modulation by a GRN goes
through ``grn_step(inputs) -> (alpha, gamma, lam[, epsilon])``, a plain callable;
``SequenceParams`` and ``TableParams`` are such callables for the kernel's
per-step and per-input-state modes. ``nearest=True`` is the nearest-dirt
state (beyond the paper), its digit computed here the obvious way.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from basekit.cells import CLEAN, DIRTY, MOVES, OBSTRUCTED
from neuromod.agent import FixedParams, SarsaAgent
from neuromod.grid import N_STATES, VIEW_LEN, VIEW_OFFSETS
from neuromod.sarsa import input_state_of


class SequenceParams:
    """alpha, gamma, lambda (and epsilon) read in order from seq[episode][step].

    The agent also asks at every episode start (its answer then sets no
    update, but a fourth value is the first choice's epsilon), so each
    episode makes steps + 1 calls, the first answered with the episode's row 0.
    """

    def __init__(self, seq):
        self.seq = [[tuple(map(float, p)) for p in episode] for episode in seq]
        self.calls = 0

    def __call__(self, inputs):
        per_episode = len(self.seq[0]) + 1
        ep, t = divmod(self.calls, per_episode)
        self.calls += 1
        return self.seq[ep][t - 1] if t > 0 else self.seq[ep][0]


class TableParams:
    """alpha, gamma, lambda looked up by the GRN's input state (reward, dirty count, obstructed count)."""

    def __init__(self, table):
        self.table = {}
        for reward in (0, 1):
            for dirty in range(VIEW_LEN + 1):
                for blocked in range(VIEW_LEN + 1 - dirty):
                    key = (reward, dirty, blocked)
                    self.table[key] = tuple(map(float, table[input_state_of((reward, dirty / 8, blocked / 8))]))

    def __call__(self, inputs):
        reward, dirty, blocked = inputs
        return self.table[(int(reward), round(dirty * VIEW_LEN), round(blocked * VIEW_LEN))]


def cell(cells, r, c, wrap):
    n = len(cells)
    if wrap:
        return cells[r % n][c % n]
    if 0 <= r < n and 0 <= c < n:
        return cells[r][c]
    return OBSTRUCTED


def encode(cells, r, c, wrap):
    view = [cell(cells, r + int(dr), c + int(dc), wrap) for dr, dc in VIEW_OFFSETS]
    return sum(v * 3**i for i, v in enumerate(view))


def _moved(cells, pos, move, wrap):
    """The cell one move from pos, or None outside a walled grid."""
    n = len(cells)
    r, c = pos[0] + int(move[0]), pos[1] + int(move[1])
    if wrap:
        return r % n, c % n
    return (r, c) if 0 <= r < n and 0 <= c < n else None


def _distances(cells, source, wrap):
    """Moves from ``source`` to every cell reachable through unobstructed cells."""
    dist = {source: 0}
    todo = deque([source])
    while todo:
        pos = todo.popleft()
        for move in MOVES:
            nxt = _moved(cells, pos, move, wrap)
            if nxt is not None and nxt not in dist and cells[nxt[0]][nxt[1]] != OBSTRUCTED:
                dist[nxt] = dist[pos] + 1
                todo.append(nxt)
    return dist


def nearest_dirt(cells, r, c, wrap) -> int:
    """The nearest-dirt digit by its definition (neuromod.nearest_dirt): one search from the robot for the
    nearest targets, then one from each free neighbour; the first of N, E, S, W one move closer wins."""
    n = len(cells)
    view = {((r + int(dr)) % n, (c + int(dc)) % n) if wrap else (r + int(dr), c + int(dc)) for dr, dc in VIEW_OFFSETS}
    dist = _distances(cells, (r, c), wrap)
    targets = [p for p in dist if cells[p[0]][p[1]] == DIRTY and p != (r, c) and p not in view]
    if not targets:
        return 0
    nearest = min(dist[p] for p in targets)
    targets = [p for p in targets if dist[p] == nearest]
    for a, move in enumerate(MOVES):
        nxt = _moved(cells, (r, c), move, wrap)
        if nxt is None or cells[nxt[0]][nxt[1]] == OBSTRUCTED:
            continue
        from_next = _distances(cells, nxt, wrap)
        if any(from_next.get(p) == nearest - 1 for p in targets):
            return a + 1
    raise AssertionError("a reachable target has a first move")


def _seen(cells, held, r, c):
    """The cells as the robot at (r, c) senses them: every cell a mover holds obstructed, its own excepted."""
    seen = [row[:] for row in cells]
    for hr, hc in held:
        if (hr, hc) != (r, c):
            seen[hr][hc] = OBSTRUCTED
    return seen


def _events(regrowth, ep: int, n: int) -> dict[int, list[tuple[int, int]]]:
    """Episode ep's regrowth events as {step: [(row, col), ...]}."""
    events: dict[int, list[tuple[int, int]]] = {}
    if regrowth is not None:
        ev_t, ev_cell, n_events = regrowth
        for k in range(int(n_events[ep])):
            events.setdefault(int(ev_t[ep][k]), []).append(divmod(int(ev_cell[ep][k]), n))
    return events


def _held_cells(movers, ep: int, t: int, n: int) -> list[tuple[int, int]]:
    """The (row, col) each mover holds at step t of episode ep."""
    return [divmod(int(m), n) for m in movers[ep][t] if m >= 0] if movers is not None else []


def train_reference(obstacles, wrap, dirt, starts, rand, epsilon, Q, params,
                    grn_step: Callable | None = None, params_log=None, regrowth=None, movers=None,
                    regrown: list | None = None, nearest: bool = False) -> list[int]:
    """Same contract as the kernel; Q (a numpy array) is updated in place. Returns cleaned per episode.

    ``params`` may hold a fourth value, epsilon; ``grn_step`` may answer one.
    ``nearest``: the nearest-dirt state, its digit searched on the cells (movers are only seen in the view).

    ``obstacles`` is the map's (10, 10) or each episode's (E, 10, 10);
    ``regrowth`` (ev_t, ev_cell, n_events) and ``movers`` (E, T + 1, M) as
    ``neuromod.changes`` draws them; ``regrown`` collects the cells that came
    back per episode.
    """
    obstacles = np.asarray(obstacles, dtype=bool)
    per_episode = obstacles.ndim == 3
    n = obstacles.shape[-1]
    source = grn_step if grn_step is not None else FixedParams(*params)
    agent = SarsaAgent(Q, epsilon, source)
    cleaned_per_episode = []
    for ep in range(len(dirt)):
        layout = (obstacles[ep] if per_episode else obstacles).tolist()
        cells = [[OBSTRUCTED if layout[r][c] else (DIRTY if dirt[ep][r][c] else CLEAN)
                  for c in range(n)] for r in range(n)]
        events = _events(regrowth, ep, n)

        def held(t, ep=ep):
            return _held_cells(movers, ep, t, n)

        def state(t, r, c, cells=cells):
            index = encode(_seen(cells, held(t), r, c), r, c, wrap)
            return index + N_STATES * nearest_dirt(cells, r, c, wrap) if nearest else index

        r, c = int(starts[ep][0]), int(starts[ep][1])
        cells[r][c] = CLEAN
        a = agent.begin(state(0, r, c), rand[ep][0])
        cleaned = came_back = 0
        for t in range(len(rand[ep]) - 1):
            nr, nc = r + MOVES[a][0], c + MOVES[a][1]
            if wrap:
                nr, nc = nr % n, nc % n
            reward = 0.0
            if cell(_seen(cells, held(t), r, c), nr, nc, wrap) != OBSTRUCTED:
                r, c = nr, nc
                if cells[r][c] == DIRTY:
                    cells[r][c] = CLEAN
                    reward = 1.0
                    cleaned += 1
            for er, ec in events.get(t, []):
                if cells[er][ec] == CLEAN and (er, ec) != (r, c):  # not under the robot
                    cells[er][ec] = DIRTY
                    came_back += 1
            a = agent.step(reward, state(t + 1, r, c), rand[ep][t + 1])
            if params_log is not None:
                params_log[ep][t] = agent.values
        cleaned_per_episode.append(cleaned)
        if regrown is not None:
            regrown.append(came_back)
    Q[:] = agent.Q
    return cleaned_per_episode


def train_team_reference(obstacles, wrap, dirt, starts, rand, epsilon, Q, sources, regrowth=None, movers=None,
                         share: bool = False) -> dict:
    """The team kernel's contract played by ``MultiGrid`` (the rules' owner) and one ``SarsaAgent`` per robot.

    starts (E, R, 2), rand (E, T + 1, R, 2), Q the initial (6561, 4) table,
    sources one parameter source per robot; movers' cells are obstructed for
    the moves of their step and in every view (the robots' own cells
    excepted). Returns per episode cleaned and collisions (lists per robot),
    redundancy, the dirt that came back, and the final tables.
    """
    from neuromod.multi_grid import MultiGrid

    obstacles = np.asarray(obstacles, dtype=bool)
    n = obstacles.shape[-1]
    agents = [SarsaAgent(Q, epsilon, source) for source in sources]
    if share:
        for agent in agents[1:]:
            agent.q = agents[0].q
    out = {"cleaned": [], "collisions": [], "redundancy": [], "regrown": []}
    for ep in range(len(dirt)):
        layout = obstacles[ep] if obstacles.ndim == 3 else obstacles
        cells = np.where(layout, OBSTRUCTED, np.where(dirt[ep], DIRTY, CLEAN))
        world = MultiGrid(cells, starts[ep], wrap)
        events = _events(regrowth, ep, n)

        def held(t, ep=ep):
            return _held_cells(movers, ep, t, n)

        def observe(i, t, world=world):
            # The movers drawn into a copy of the world's cells, as neuromod.env_dynamic draws them.
            mine = tuple(int(v) for v in world.positions[i])
            saved = world.cells
            world.cells = np.array(_seen(saved.tolist(), held(t), *mine))
            state = world.observation(i)
            world.cells = saved
            return state

        actions = [agent.begin(observe(i, 0), rand[ep][0][i]) for i, agent in enumerate(agents)]
        came_back = 0
        for t in range(len(rand[ep]) - 1):
            # A mover's cell is an obstacle for this step's moves, also where it passes over a robot.
            saved = world.cells.copy()
            for cell_ in held(t):
                world.cells[cell_] = OBSTRUCTED
            rewards = world.step(actions)
            for cell_ in held(t):
                world.cells[cell_] = saved[cell_]  # never entered, so as it was (a robot under it stood still)
            robots = {tuple(int(v) for v in p) for p in world.positions}
            for er, ec in events.get(t, []):
                if world.cells[er, ec] == CLEAN and (er, ec) not in robots:
                    world.cells[er, ec] = DIRTY
                    came_back += 1
            actions = [agent.step(rewards[i], observe(i, t + 1), rand[ep][t + 1][i]) for i, agent in enumerate(agents)]
        out["cleaned"].append([int(v) for v in world.stats.cleaned])
        out["collisions"].append([int(v) for v in world.stats.collisions])
        out["redundancy"].append(world.stats.redundancy)
        out["regrown"].append(came_back)
    out["Q"] = [agent.Q for agent in agents]
    return out


def train_multi_reference(grid_map, cfg, seed: int, params=(0.1, 0.9, 0.7), genome=None, tables: bool = False):
    """``neuromod.multi_train.train_multi`` step by step: ``MultiGrid`` and one ``SarsaAgent`` per robot; with
    ``tables``, (history, Q) as ``train_multi_tables`` returns them."""
    from basekit.team import MAX_ROBOTS
    from neuromod.agent import GRNParams
    from neuromod.env_grid import episode_cells
    from neuromod.grid import N_ACTIONS, N_STATES
    from neuromod.multi_grid import MultiGrid, distinct_starts

    cfg.validate()
    streams = np.random.SeedSequence(seed).spawn(1 + MAX_ROBOTS)
    room_rng = np.random.default_rng(streams[0])
    choice_rngs = [np.random.default_rng(s) for s in streams[1:1 + cfg.n_robots]]
    q = np.full((N_STATES, N_ACTIONS), cfg.q_init)
    agents = [SarsaAgent(q, epsilon=cfg.epsilon, params=GRNParams(genome) if genome is not None
                         else FixedParams(*params)) for _ in range(cfg.n_robots)]
    if cfg.share_q:
        for agent in agents[1:]:
            agent.q = agents[0].q
    free = np.argwhere(~grid_map.obstacles)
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
    if tables:
        return history, np.array([agent.Q for agent in agents[:1 if cfg.share_q else len(agents)]])
    return history
