"""Slow, obvious plain-Python SARSA(lambda): the yardstick for the numba kernel.

It takes the same pre-drawn random numbers as ``neuromod.sarsa._train`` and
must produce the identical Q-table. Traces live in a dict over every pair
visited this episode; nothing is ever pruned. Modulation by a GRN goes
through ``grn_step(inputs) -> (alpha, gamma, lam)``, a plain callable.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from neuromod.grid import CLEAN, DIRTY, OBSTRUCTED, VIEW_OFFSETS

MOVES = [(-1, 0), (0, 1), (1, 0), (0, -1)]


def cell(cells, r, c, wrap):
    n = len(cells)
    if wrap:
        return cells[r % n][c % n]
    if 0 <= r < n and 0 <= c < n:
        return cells[r][c]
    return OBSTRUCTED


def view_of(cells, r, c, wrap):
    return [cell(cells, r + int(dr), c + int(dc), wrap) for dr, dc in VIEW_OFFSETS]


def encode(view):
    return sum(v * 3**i for i, v in enumerate(view))


def choose(Q, s, u_explore, u_pick, epsilon):
    if u_explore < epsilon:
        return min(int(u_pick * 4), 3)
    best = max(Q[s])
    ties = [a for a in range(4) if Q[s][a] == best]
    return ties[min(int(u_pick * len(ties)), len(ties) - 1)]


def train_reference(obstacles, wrap, dirt, starts, rand, epsilon, Q, params,
                    grn_step: Callable | None = None, params_log=None) -> list[int]:
    """Same contract as the kernel; Q (a numpy array) is updated in place. Returns cleaned per episode."""
    n = len(obstacles)
    q = [list(map(float, row)) for row in Q]
    alpha, gamma, lam = params
    cleaned_per_episode = []
    for ep in range(len(dirt)):
        cells = [[OBSTRUCTED if obstacles[r][c] else (DIRTY if dirt[ep][r][c] else CLEAN)
                  for c in range(n)] for r in range(n)]
        r, c = int(starts[ep][0]), int(starts[ep][1])
        cells[r][c] = CLEAN
        view = view_of(cells, r, c, wrap)
        s = encode(view)
        if grn_step is not None:
            grn_step((0.0, view.count(DIRTY) / 8, view.count(OBSTRUCTED) / 8))
        a = choose(q, s, rand[ep][0][0], rand[ep][0][1], epsilon)
        traces: dict[tuple[int, int], float] = {}
        cleaned = 0
        for t in range(len(rand[ep]) - 1):
            nr, nc = r + MOVES[a][0], c + MOVES[a][1]
            if wrap:
                nr, nc = nr % n, nc % n
            reward = 0.0
            if cell(cells, nr, nc, wrap) != OBSTRUCTED:
                r, c = nr, nc
                if cells[r][c] == DIRTY:
                    cells[r][c] = CLEAN
                    reward = 1.0
                    cleaned += 1
            view = view_of(cells, r, c, wrap)
            s2 = encode(view)
            if grn_step is not None:
                alpha, gamma, lam = grn_step((reward, view.count(DIRTY) / 8, view.count(OBSTRUCTED) / 8))
            a2 = choose(q, s2, rand[ep][t + 1][0], rand[ep][t + 1][1], epsilon)
            if params_log is not None:
                params_log[ep][t] = (alpha, gamma, lam)
            td = reward + gamma * q[s2][a2] - q[s][a]
            traces[(s, a)] = traces.get((s, a), 0.0) + 1.0
            for (ts, ta), e in traces.items():
                q[ts][ta] += alpha * td * e
                traces[(ts, ta)] = e * (gamma * lam)
            s, a = s2, a2
        cleaned_per_episode.append(cleaned)
    Q[:] = np.array(q)
    return cleaned_per_episode
