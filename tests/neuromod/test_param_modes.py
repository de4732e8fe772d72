"""The kernel's per-step and per-input-state parameter modes against the plain-Python reference."""

import numpy as np
import pytest

from neuromod.agent import view_inputs
from neuromod.grid import N_ACTIONS, N_STATES, VIEW_LEN
from neuromod.maps import GridMap, random_map
from neuromod.sarsa import N_INPUT_STATES, input_state_of
from neuromod.training import TrainConfig, draw_episodes, train_agent
from neuromod.training_reference import SequenceParams, TableParams, train_reference

CASES = [
    (random_map(30, 4, wrap=True), 0.0),
    (random_map(15, 6, wrap=False), 0.5),
    (GridMap(np.zeros((10, 10), bool), True), 0.0),
]


@pytest.mark.parametrize("grid_map, q_init", CASES)
def test_sequence_mode_matches_reference(grid_map, q_init):
    cfg = TrainConfig(episodes=3, steps=90, q_init=q_init)
    eps = draw_episodes(grid_map, cfg, seed=3)
    seq = np.random.default_rng(1).random((3, 90, 3))
    seq[0, :10] = 0.0  # include the corner the paper's grid leaves out
    fast = train_agent(grid_map, cfg, 3, param_seq=seq, episodes=eps, record_params=True)
    Q = np.full((N_STATES, N_ACTIONS), q_init)
    cleaned = train_reference(grid_map.obstacles, grid_map.wrap, eps.dirt, eps.starts, eps.rand, cfg.epsilon, Q,
                              (0.5, 0.5, 0.5), grn_step=SequenceParams(seq))
    np.testing.assert_array_equal(Q, fast.Q)
    assert cleaned == fast.cleaned.tolist()
    np.testing.assert_array_equal(fast.params_log, seq)


@pytest.mark.parametrize("grid_map, q_init", CASES)
def test_table_mode_matches_reference(grid_map, q_init):
    cfg = TrainConfig(episodes=3, steps=90, q_init=q_init)
    eps = draw_episodes(grid_map, cfg, seed=8)
    table = np.random.default_rng(2).random((N_INPUT_STATES, 3))
    fast = train_agent(grid_map, cfg, 8, param_table=table, episodes=eps, record_params=True)
    Q = np.full((N_STATES, N_ACTIONS), q_init)
    log = np.zeros((3, 90, 3))
    cleaned = train_reference(grid_map.obstacles, grid_map.wrap, eps.dirt, eps.starts, eps.rand, cfg.epsilon, Q,
                              (0.5, 0.5, 0.5), grn_step=TableParams(table), params_log=log)
    np.testing.assert_array_equal(Q, fast.Q)
    assert cleaned == fast.cleaned.tolist()
    np.testing.assert_array_equal(log, fast.params_log)
    # Every step's parameters are the table row of the input state the kernel logged.
    np.testing.assert_array_equal(fast.params_log, table[fast.inputs_log])


def test_input_state_index_is_a_bijection_on_possible_views():
    seen = set()
    for reward in (0.0, 1.0):
        for dirty in range(VIEW_LEN + 1):
            for blocked in range(VIEW_LEN + 1 - dirty):
                view = [1] * dirty + [2] * blocked + [0] * (VIEW_LEN - dirty - blocked)
                seen.add(input_state_of(view_inputs(reward, view)))
    assert len(seen) == 2 * 45 and max(seen) < N_INPUT_STATES


def test_fixed_mode_logs_its_parameters_and_modes_are_exclusive():
    grid_map = random_map(30, 1)
    cfg = TrainConfig(episodes=2, steps=30)
    r = train_agent(grid_map, cfg, 0, (0.3, 0.2, 0.1), record_params=True)
    assert np.all(r.params_log == np.array([0.3, 0.2, 0.1]))
    with pytest.raises(ValueError, match="at most one"):
        train_agent(grid_map, cfg, 0, param_seq=np.zeros((2, 30, 3)), param_table=np.zeros((N_INPUT_STATES, 3)))
    with pytest.raises(ValueError, match="shape"):
        train_agent(grid_map, cfg, 0, param_seq=np.zeros((2, 29, 3)))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        train_agent(grid_map, cfg, 0, param_table=np.full((N_INPUT_STATES, 3), 1.5))
