"""Several robots on one coverage grid: simultaneous moves, who blocks whom, and the joint metrics.

Every robot sees the paper's 8-cell view of the shared cells with the other
robots drawn as obstructed cells (a vacuum's sensors see another vacuum as an
obstacle). All robots choose at once; a move is refused when its target is
obstructed, when two robots aim at the same cell, when two robots would swap
cells (head-on), or when the target is held by a robot that itself stays.
A refusal caused by another robot counts as a collision for every robot
involved. Dirt is physical: whoever reaches a dirty cell first cleans it.

``MultiGrid`` plays these rules one step at a time (the PettingZoo
environment, the plain reference); ``_train_team`` is the same rules in the
numba kernel that trains the whole team for a session, with the SARSA
kernel's parameter modes and changing room (``neuromod.sarsa``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from basekit.cells import CLEAN, DIRTY, OBSTRUCTED
from basekit.team import MAX_ROBOTS
from neuromod.grid import MOVES, N_ACTIONS, VIEW_LEN, cell_at, encode_view, read_view, state_index
from neuromod.grn import N_INPUTS, _grn_outputs, _grn_steps
from neuromod.sarsa import (
    MODE_GRN,
    MODE_SEQUENCE,
    MODE_TABLE,
    _choose,
    _fill,
    _held,
    _input_state,
    _regrow,
    _see_movers,
    _update,
    _view_fractions,
)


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


# ---------------------------------------------------------------- the team kernel

@njit(cache=True)
def _resolve(positions, actions, cells, wrap, movers_now, target, moving, blocked):
    """MultiGrid.resolve in numba: fills target (R, 2), moving and blocked (R,) bool; ends are target[moving].

    Movers' cells are obstacles too. The plain ``MultiGrid.resolve`` stays as it is: it is this one's yardstick.
    """
    n = positions.shape[0]
    n_rows, n_cols = cells.shape
    for i in range(n):
        r = positions[i, 0] + MOVES[actions[i], 0]
        c = positions[i, 1] + MOVES[actions[i], 1]
        blocked[i] = False
        if cell_at(cells, r, c, wrap) == OBSTRUCTED or (movers_now.shape[0] > 0 and _held(
                movers_now, r % n_rows, c % n_cols, n_cols)):
            moving[i] = False
            target[i, 0] = positions[i, 0]
            target[i, 1] = positions[i, 1]
        else:
            moving[i] = True
            target[i, 0] = r % n_rows if wrap else r
            target[i, 1] = c % n_cols if wrap else c
    changed = True
    while changed:
        changed = False
        for i in range(n):
            if not moving[i]:
                continue
            for j in range(n):
                if j == i:
                    continue
                same = moving[j] and target[j, 0] == target[i, 0] and target[j, 1] == target[i, 1]
                swap = (moving[j] and target[j, 0] == positions[i, 0] and target[j, 1] == positions[i, 1]
                        and target[i, 0] == positions[j, 0] and target[i, 1] == positions[j, 1])
                into = (not moving[j]) and positions[j, 0] == target[i, 0] and positions[j, 1] == target[i, 1]
                if same or swap or into:
                    moving[i] = False
                    blocked[i] = True
                    blocked[j] = True
                    if same or swap:
                        moving[j] = False
                    changed = True
                    break


@njit(cache=True)
def _team_view(cells, positions, i, wrap, movers_now, held, view):
    """Robot i's view: the cells, every other robot and every mover seen as obstructed (held: a scratch row)."""
    n_rows, n_cols = cells.shape
    n = 0
    for j in range(positions.shape[0]):
        if j != i:
            held[n] = positions[j, 0] * n_cols + positions[j, 1]
            n += 1
    for m in range(movers_now.shape[0]):
        held[n] = movers_now[m]
        n += 1
    read_view(cells, positions[i, 0], positions[i, 1], wrap, view)
    _see_movers(view, positions[i, 0], positions[i, 1], wrap, held[:n], n_rows, n_cols)


@njit(cache=True)
def _team_params(mode, i, ep, t, W, conc, n_inputs, delta, grn_steps, reward, view, inputs, scratch, fixed,
                 param_seq, param_table, params):
    """Robot i's parameters for the update of step t (the modes of neuromod.sarsa._train; P = len(params))."""
    n_params = params.shape[0]
    if mode == MODE_GRN:
        inputs[0] = reward
        _view_fractions(view, inputs)
        _grn_steps(W, conc[i], n_inputs, n_params + 1, inputs, delta, grn_steps, scratch)
        _grn_outputs(conc[i], n_inputs, params)
    elif mode == MODE_SEQUENCE:
        for k in range(n_params):
            params[k] = param_seq[ep, t, i, k]
    elif mode == MODE_TABLE:
        row_p = _input_state(view, reward)
        for k in range(n_params):
            params[k] = param_table[row_p, k]
    else:
        for k in range(n_params):
            params[k] = fixed[k]


@njit(cache=True)
def _train_team(obstacles, wrap, dirt, starts, rand, epsilon, Q, mode, fixed, W, conc, delta, n_inputs,
                grn_steps, param_seq, param_table, trace_floor, cleaned, collisions, redundancy, params_log,
                inputs_log, log_params, ev_t, ev_cell, n_events, counted, regrown, movers, eps_index):
    """``neuromod.sarsa._train`` for R robots learning at once on one grid (``MultiGrid``'s rules).

    starts (E, R, 2); rand (E, T + 1, R, 2); Q (R, S, A), or (1, S, A) for one
    table all robots read and update; conc (R, N): each robot's own GRN
    state; param_seq (E, T, R, 3). Every step all robots choose, then move at
    once (``_resolve``), clean in robot order, the dirt comes back, and each
    robot in turn sees (the others as obstructed), takes its parameters,
    chooses and updates. Writes cleaned and collisions (E, R), redundancy
    (E,) and, when log_params, params_log (E, T, R, P) and inputs_log (E, T, R).
    eps_index >= 0: each robot explores with params[eps_index] of its own
    source, as ``_train`` does (an episode's first action with the source's
    answer to the episode's first view).
    """
    n_robots = starts.shape[1]
    n_rows = obstacles.shape[1]
    n_cols = obstacles.shape[2]
    n_episodes = rand.shape[0]
    n_steps = rand.shape[1] - 1
    shared = Q.shape[0] == 1
    Qf = Q.reshape(Q.shape[0], -1)
    cells = np.empty((n_rows, n_cols), dtype=np.int64)
    visits = np.zeros((n_robots, n_rows, n_cols), dtype=np.bool_)
    view = np.empty(VIEW_LEN, dtype=np.int64)
    held = np.empty(n_robots + movers.shape[2], dtype=np.int64)
    trace_pos = np.full((n_robots, Qf.shape[1]), -1, dtype=np.int64)
    act_idx = np.empty((n_robots, n_steps + 1), dtype=np.int64)
    act_e = np.empty((n_robots, n_steps + 1), dtype=np.float64)
    n_active = np.zeros(n_robots, dtype=np.int64)
    positions = np.empty((n_robots, 2), dtype=np.int64)
    target = np.empty((n_robots, 2), dtype=np.int64)
    moving = np.empty(n_robots, dtype=np.bool_)
    blocked = np.empty(n_robots, dtype=np.bool_)
    state = np.empty(n_robots, dtype=np.int64)
    action = np.empty(n_robots, dtype=np.int64)
    rewards = np.zeros(n_robots, dtype=np.float64)
    inputs = np.zeros(N_INPUTS, dtype=np.float64)
    params = fixed.copy()
    n_params = params.shape[0]
    eps_now = np.full(n_robots, epsilon)
    scratch = np.empty(conc.shape[1], dtype=np.float64)
    for ep in range(n_episodes):
        _fill(cells, obstacles[ep], dirt[ep])
        visits[:] = False
        for i in range(n_robots):
            positions[i, 0] = starts[ep, i, 0]
            positions[i, 1] = starts[ep, i, 1]
            cells[positions[i, 0], positions[i, 1]] = CLEAN
            visits[i, positions[i, 0], positions[i, 1]] = True
            n_active[i] = 0
        for i in range(n_robots):
            _team_view(cells, positions, i, wrap, movers[ep, 0], held, view)
            state[i] = encode_view(view)
            if mode == MODE_GRN:
                inputs[0] = 0.0
                _view_fractions(view, inputs)
                _grn_steps(W, conc[i], n_inputs, n_params + 1, inputs, delta, grn_steps, scratch)
            if eps_index >= 0:
                if mode == MODE_GRN:
                    _grn_outputs(conc[i], n_inputs, params)
                    eps_now[i] = params[eps_index]
                elif mode == MODE_SEQUENCE:
                    eps_now[i] = param_seq[ep, 0, i, eps_index]
                elif mode == MODE_TABLE:
                    eps_now[i] = param_table[_input_state(view, 0.0), eps_index]
                else:
                    eps_now[i] = fixed[eps_index]
            q = 0 if shared else i
            action[i] = _choose(Qf[q], state[i], rand[ep, 0, i, 0], rand[ep, 0, i, 1], eps_now[i])
        k_event = 0
        n_regrown = 0
        for i in range(n_robots):
            cleaned[ep, i] = 0
            collisions[ep, i] = 0
        for t in range(n_steps):
            _resolve(positions, action, cells, wrap, movers[ep, t], target, moving, blocked)
            for i in range(n_robots):
                rewards[i] = 0.0
                if moving[i]:
                    positions[i, 0] = target[i, 0]
                    positions[i, 1] = target[i, 1]
                r, c = positions[i, 0], positions[i, 1]
                visits[i, r, c] = True
                if cells[r, c] == DIRTY:
                    cells[r, c] = CLEAN
                    cleaned[ep, i] += 1
                    rewards[i] = 1.0
                if blocked[i]:
                    collisions[ep, i] += 1
            if n_events[ep] > 0:
                k_event, back = _regrow(cells, ev_t[ep], ev_cell[ep], n_events[ep], k_event, t, counted[ep],
                                        positions)
                n_regrown += back
            for i in range(n_robots):
                _team_view(cells, positions, i, wrap, movers[ep, t + 1], held, view)
                s2 = encode_view(view)
                _team_params(mode, i, ep, t, W, conc, n_inputs, delta, grn_steps, rewards[i], view, inputs,
                             scratch, fixed, param_seq, param_table, params)
                if eps_index >= 0:
                    eps_now[i] = params[eps_index]
                q = 0 if shared else i
                a2 = _choose(Qf[q], s2, rand[ep, t + 1, i, 0], rand[ep, t + 1, i, 1], eps_now[i])
                if log_params:
                    for k in range(n_params):
                        params_log[ep, t, i, k] = params[k]
                    inputs_log[ep, t, i] = _input_state(view, rewards[i])
                k = state[i] * N_ACTIONS + action[i]
                td = rewards[i] + params[1] * Qf[q, s2 * N_ACTIONS + a2] - Qf[q, k]
                n_active[i] = _update(Qf[q], trace_pos[i], act_idx[i], act_e[i], n_active[i], k, td, params[0],
                                      params[1] * params[2], trace_floor)
                state[i] = s2
                action[i] = a2
        for i in range(n_robots):
            for j in range(n_active[i]):
                trace_pos[i, act_idx[i, j]] = -1
        entered = 0
        shared_cells = 0
        for r in range(n_rows):
            for c in range(n_cols):
                count = 0
                for i in range(n_robots):
                    if visits[i, r, c]:
                        count += 1
                if count > 0:
                    entered += 1
                if count > 1:
                    shared_cells += 1
        redundancy[ep] = shared_cells / entered if entered > 0 else 0.0
        regrown[ep] = n_regrown
