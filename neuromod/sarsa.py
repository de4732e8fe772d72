"""SARSA(lambda) on the coverage grid: the numba kernel that runs whole training sessions.

Public callers go through ``neuromod.training``; this kernel takes
preallocated arrays and pre-drawn random numbers, so that the plain-Python
reference (``neuromod.training_reference``) can be driven by the very same stream.

Algorithm (Sutton & Barto, SARSA(lambda) with accumulating traces per
(state, action), traces reset at every episode start): take A, observe R and
S', choose A' epsilon-greedily, delta = R + gamma Q(S', A') - Q(S, A),
e(S, A) += 1, then Q += alpha delta e and e *= gamma lambda for every pair.
Episodes are cut at the step limit without a terminal state, so the last
update still bootstraps from Q(S', A'). Greedy ties are broken uniformly.

Where alpha, gamma, lambda come from (``mode``): fixed; a GRN stepped before
every action; a given per-step sequence (the ablations' shuffled GRN trace);
or a table indexed by the GRN's input state (reward, dirty and obstructed
counts of the 8 view cells), which keeps the dependence on perception and
drops the network's own dynamics.

The room may change (``neuromod.changes`` draws how): the obstacles of each
episode, dirt that comes back during an episode (pre-drawn events: at step t
a clean cell becomes dirty again), and movers that hold a cell at every step
(seen as obstructed, and blocking the move into their cell). With none of
these the kernel is the paper's static grid, bit for bit.

Two more options beyond the paper, both off by default (then the kernel does
exactly what it does without them): the source may give a fourth parameter,
epsilon, that the choice of every action then uses instead of the fixed one
(``eps_index`` >= 0; a four-output GRN), and the state may add the direction
of the nearest dirty cell outside the view (``nearest``; neuromod.nearest_dirt).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from basekit.cells import CLEAN, DIRTY, OBSTRUCTED
from neuromod.grid import MOVES, N_ACTIONS, N_STATES, VIEW_LEN, VIEW_OFFSETS, cell_at, encode_view, read_view
from neuromod.grn import N_INPUTS, _grn_outputs, _grn_steps
from neuromod.nearest_dirt import nearest_dirt_digit, neighbour_table, view_cells

MODE_FIXED, MODE_GRN, MODE_SEQUENCE, MODE_TABLE = 0, 1, 2, 3
# The GRN's input state: reward (0 or 1) x dirty cells (0-8) x obstructed cells (0-8) of the view.
N_INPUT_STATES = 2 * (VIEW_LEN + 1) * (VIEW_LEN + 1)


def input_state_of(inputs) -> int:
    """Index in [0, N_INPUT_STATES) of the GRN inputs (reward, dirty fraction, obstructed fraction)."""
    reward, dirty, blocked = inputs
    return (int(round(reward)) * (VIEW_LEN + 1) + int(round(dirty * VIEW_LEN))) * (VIEW_LEN + 1) \
        + int(round(blocked * VIEW_LEN))


@njit(cache=True)
def _choose(Qf, s, u_explore, u_pick, epsilon):
    """Epsilon-greedy action from two uniforms; u_pick also breaks greedy ties."""
    if u_explore < epsilon:
        a = int(u_pick * N_ACTIONS)
        return a if a < N_ACTIONS else N_ACTIONS - 1
    base = s * N_ACTIONS
    best = Qf[base]
    n_best = 1
    for a in range(1, N_ACTIONS):
        q = Qf[base + a]
        if q > best:
            best = q
            n_best = 1
        elif q == best:
            n_best += 1
    k = int(u_pick * n_best)
    if k >= n_best:
        k = n_best - 1
    for a in range(N_ACTIONS):
        if Qf[base + a] == best:
            if k == 0:
                return a
            k -= 1
    return N_ACTIONS - 1


@njit(cache=True)
def _view_counts(view):
    """(dirty, obstructed) cells among the 8 of the view."""
    dirty = 0
    blocked = 0
    for i in range(VIEW_LEN):
        if view[i] == DIRTY:
            dirty += 1
        elif view[i] == OBSTRUCTED:
            blocked += 1
    return dirty, blocked


@njit(cache=True)
def _view_fractions(view, inputs):
    dirty, blocked = _view_counts(view)
    inputs[1] = dirty / VIEW_LEN
    inputs[2] = blocked / VIEW_LEN


@njit(cache=True)
def _input_state(view, reward):
    dirty, blocked = _view_counts(view)
    r = 1 if reward > 0.0 else 0
    return (r * (VIEW_LEN + 1) + dirty) * (VIEW_LEN + 1) + blocked


@njit(cache=True)
def _fill(cells, obstacles, dirt):
    """An episode's cells from its obstacles and its starting dirt."""
    for r in range(cells.shape[0]):
        for c in range(cells.shape[1]):
            if obstacles[r, c]:
                cells[r, c] = OBSTRUCTED
            elif dirt[r, c]:
                cells[r, c] = DIRTY
            else:
                cells[r, c] = CLEAN


@njit(cache=True)
def _regrow(cells, ev_t, ev_cell, n_events, k, t, counted, robots):
    """Apply the regrowth events of step t from index k; returns (next index, counted cells regrown).

    An event makes dirt on a clean cell that no robot stands on (robots (R, 2)):
    the floor under a robot is under its brush.
    """
    n_cols = cells.shape[1]
    regrown = 0
    while k < n_events and ev_t[k] == t:
        r = ev_cell[k] // n_cols
        c = ev_cell[k] % n_cols
        under = False
        for i in range(robots.shape[0]):
            if robots[i, 0] == r and robots[i, 1] == c:
                under = True
        if cells[r, c] == CLEAN and not under:
            cells[r, c] = DIRTY
            if counted[r, c]:
                regrown += 1
        k += 1
    return k, regrown


@njit(cache=True)
def _held(movers_now, r, c, n_cols):
    """Whether a mover (or whatever else the flat cells of movers_now stand for; -1: none) holds cell (r, c)."""
    flat = r * n_cols + c
    for m in range(movers_now.shape[0]):
        if movers_now[m] == flat:
            return True
    return False


@njit(cache=True)
def _see_movers(view, row, col, wrap, movers_now, n_rows, n_cols):
    """Mark the view cells a mover holds as obstructed (what the robot's sensors report)."""
    for i in range(VIEW_LEN):
        if view[i] == OBSTRUCTED:
            continue
        r = row + VIEW_OFFSETS[i, 0]
        c = col + VIEW_OFFSETS[i, 1]
        if wrap:
            r %= n_rows
            c %= n_cols
        if _held(movers_now, r, c, n_cols):
            view[i] = OBSTRUCTED


@njit(cache=True, inline="always")
def _update(Qf, trace_pos, act_idx, act_e, n_active, k, td, alpha, decay, trace_floor):
    """e(k) += 1, then Q += alpha td e and e *= decay over the active traces; returns the new count."""
    p = trace_pos[k]
    if p < 0:
        p = n_active
        act_idx[p] = k
        act_e[p] = 0.0
        trace_pos[k] = p
        n_active += 1
    act_e[p] += 1.0
    step = alpha * td
    i = 0
    while i < n_active:
        j = act_idx[i]
        Qf[j] += step * act_e[i]
        e = act_e[i] * decay
        if e < trace_floor:
            # Swap-remove: the order of independent entries does not matter.
            n_active -= 1
            trace_pos[j] = -1
            if i < n_active:
                act_idx[i] = act_idx[n_active]
                act_e[i] = act_e[n_active]
                trace_pos[act_idx[i]] = i
            continue
        act_e[i] = e
        i += 1
    return n_active


@njit(cache=True)
def _state(cells, row, col, wrap, view, nearest, nbr, seen, dist, mask, queue):
    """The state index of the view just read: the paper's, or with the nearest-dirt digit (searched on the
    cells through the episode's neighbour table: movers, seen only in the view, are not in its search)."""
    s = encode_view(view)
    if nearest:
        n_rows, n_cols = cells.shape
        view_cells(row, col, wrap, n_rows, n_cols, seen)
        s += N_STATES * nearest_dirt_digit(cells.reshape(n_rows * n_cols), row * n_cols + col, nbr, seen,
                                           dist, mask, queue)
    return s


@njit(cache=True)
def _train(obstacles, wrap, dirt, starts, rand, epsilon, Q, mode, fixed, W, conc, delta, n_inputs,
           grn_steps, param_seq, param_table, trace_floor, cleaned, params_log, inputs_log, log_params,
           ev_t, ev_cell, n_events, counted, regrown, movers, eps_index, nearest):
    """Run len(dirt) episodes of len(rand[0]) - 1 steps each, updating Q in place.

    obstacles (E, 10, 10) bool, each episode's; dirt (E, 10, 10) bool, the
    dirt at each episode start; starts (E, 2) start cells; rand (E, T + 1, 2) uniforms, row t for
    the choice of the t-th action. The update of step t uses alpha, gamma,
    lambda from ``mode``: MODE_FIXED fixed (P,); MODE_GRN the GRN W, conc,
    delta (conc advanced in place, so it carries across episodes), stepped on
    the reward and view that step t produced, with P = len(fixed) modulated
    outputs before its threshold; MODE_SEQUENCE param_seq[ep, t];
    MODE_TABLE param_table[input state of that reward and view]. P is 3, or
    4 with epsilon as the fourth.
    trace_floor > 0 drops traces below it (0: exact). Writes cleaned (E,)
    and, when log_params, params_log (E, T, P) and inputs_log (E, T), the
    input state each step's parameters were set from.
    The changing room: regrowth events ev_t, ev_cell (E, K) (step and flat
    cell, sorted by step; n_events (E,) of them valid) turn a clean cell the
    robot is not on dirty after the move of step t, counting into regrown (E,) where counted (E, 10,
    10) says the cell is in the score's denominator; movers (E, T + 1, M) the
    flat cell each mover holds at step t (-1: none), obstructed in the view
    and for the move of step t (the robot's own cell is never held).

    eps_index < 0: every action is chosen with ``epsilon``. eps_index >= 0:
    with params[eps_index] of the source at that moment: the next action
    after step t with step t's parameters, an episode's first action with the
    source's answer to the episode's first view (the GRN's outputs after its
    steps on it; the table's row of it with reward 0; the sequence's row
    [ep, 0]; the fixed value).
    ``nearest``: states carry the nearest-dirt digit (Q has 5 * 3**8 rows).
    """
    use_grn = mode == MODE_GRN
    n_params = fixed.shape[0]
    has_movers = movers.shape[2] > 0
    n_rows = obstacles.shape[1]
    n_cols = obstacles.shape[2]
    n_episodes = rand.shape[0]
    n_steps = rand.shape[1] - 1
    Qf = Q.reshape(-1)
    cells = np.empty((n_rows, n_cols), dtype=np.int64)
    view = np.empty(VIEW_LEN, dtype=np.int64)
    trace_pos = np.full(Qf.shape[0], -1, dtype=np.int64)
    act_idx = np.empty(n_steps + 1, dtype=np.int64)
    act_e = np.empty(n_steps + 1, dtype=np.float64)
    inputs = np.zeros(N_INPUTS, dtype=np.float64)
    params = fixed.copy()
    scratch = np.empty(conc.shape[0], dtype=np.float64)
    here = np.empty((1, 2), dtype=np.int64)
    first_output = n_inputs
    n_outputs = n_params + 1  # a GRN's modulated outputs, then its threshold
    n_cells = n_rows * n_cols
    nbr = np.empty((n_cells, N_ACTIONS), dtype=np.int64)
    seen = np.empty(VIEW_LEN, dtype=np.int64)
    dist = np.full(n_cells, -1, dtype=np.int64)
    mask = np.empty(n_cells, dtype=np.int64)
    queue = np.empty(n_cells, dtype=np.int64)
    eps_now = epsilon
    for ep in range(n_episodes):
        _fill(cells, obstacles[ep], dirt[ep])
        row = starts[ep, 0]
        col = starts[ep, 1]
        cells[row, col] = CLEAN
        if nearest:
            neighbour_table(cells, wrap, nbr)
        read_view(cells, row, col, wrap, view)
        if has_movers:
            _see_movers(view, row, col, wrap, movers[ep, 0], n_rows, n_cols)
        s = _state(cells, row, col, wrap, view, nearest, nbr, seen, dist, mask, queue)
        if use_grn:
            inputs[0] = 0.0
            _view_fractions(view, inputs)
            _grn_steps(W, conc, n_inputs, n_outputs, inputs, delta, grn_steps, scratch)
        if eps_index >= 0:
            if use_grn:
                _grn_outputs(conc, first_output, params)
                eps_now = params[eps_index]
            elif mode == MODE_SEQUENCE:
                eps_now = param_seq[ep, 0, eps_index]
            elif mode == MODE_TABLE:
                eps_now = param_table[_input_state(view, 0.0), eps_index]
            else:
                eps_now = fixed[eps_index]
        a = _choose(Qf, s, rand[ep, 0, 0], rand[ep, 0, 1], eps_now)
        n_active = 0
        n_cleaned = 0
        k_event = 0
        n_regrown = 0
        for t in range(n_steps):
            nr = row + MOVES[a, 0]
            nc = col + MOVES[a, 1]
            if wrap:
                nr %= n_rows
                nc %= n_cols
            reward = 0.0
            if cell_at(cells, nr, nc, wrap) != OBSTRUCTED and not (
                    has_movers and _held(movers[ep, t], nr, nc, n_cols)):
                row = nr
                col = nc
                if cells[row, col] == DIRTY:
                    cells[row, col] = CLEAN
                    reward = 1.0
                    n_cleaned += 1
            if n_events[ep] > 0:
                here[0, 0] = row
                here[0, 1] = col
                k_event, back = _regrow(cells, ev_t[ep], ev_cell[ep], n_events[ep], k_event, t, counted[ep], here)
                n_regrown += back
            read_view(cells, row, col, wrap, view)
            if has_movers:
                _see_movers(view, row, col, wrap, movers[ep, t + 1], n_rows, n_cols)
            s2 = _state(cells, row, col, wrap, view, nearest, nbr, seen, dist, mask, queue)
            if use_grn:
                inputs[0] = reward
                _view_fractions(view, inputs)
                _grn_steps(W, conc, n_inputs, n_outputs, inputs, delta, grn_steps, scratch)
                _grn_outputs(conc, first_output, params)
            elif mode == MODE_SEQUENCE:
                for i in range(n_params):
                    params[i] = param_seq[ep, t, i]
            elif mode == MODE_TABLE:
                row_p = _input_state(view, reward)
                for i in range(n_params):
                    params[i] = param_table[row_p, i]
            if eps_index >= 0:
                eps_now = params[eps_index]
            a2 = _choose(Qf, s2, rand[ep, t + 1, 0], rand[ep, t + 1, 1], eps_now)
            alpha = params[0]
            gamma = params[1]
            decay = gamma * params[2]
            if log_params:
                for i in range(n_params):
                    params_log[ep, t, i] = params[i]
                inputs_log[ep, t] = _input_state(view, reward)
            k = s * N_ACTIONS + a
            td = reward + gamma * Qf[s2 * N_ACTIONS + a2] - Qf[k]
            n_active = _update(Qf, trace_pos, act_idx, act_e, n_active, k, td, alpha, decay, trace_floor)
            s = s2
            a = a2
        for i in range(n_active):
            trace_pos[act_idx[i]] = -1
        cleaned[ep] = n_cleaned
        regrown[ep] = n_regrown
