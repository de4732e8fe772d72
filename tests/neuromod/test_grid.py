"""The coverage world: state encoding, moves, walls and rewards."""

import numpy as np
import pytest

from basekit.cells import CLEAN, DIRTY, OBSTRUCTED
from neuromod.grid import N_STATES, decode_state, encode_view, state_index
from neuromod.maps import GridMap
from neuromod.training import Episodes, TrainConfig, train_agent


def test_encoding_digits_follow_view_offsets():
    # Digits: N1, N2, E1, E2, S1, S2, W1, W2, least significant first.
    cells = np.zeros((10, 10), dtype=np.int64)
    cells[4, 5] = DIRTY  # N1 of (5, 5)
    cells[5, 7] = OBSTRUCTED  # E2
    cells[5, 3] = DIRTY  # W2
    assert state_index(cells, 5, 5, wrap=True) == 1 * 3**0 + 2 * 3**3 + 1 * 3**7


def test_torus_wraps_and_walled_room_sees_walls():
    cells = np.zeros((10, 10), dtype=np.int64)
    cells[9, 0] = DIRTY  # N1 of (0, 0) on the torus
    cells[0, 8] = DIRTY  # W2 of (0, 0) on the torus
    assert state_index(cells, 0, 0, wrap=True) == 1 + 1 * 3**7
    # Walled: N1, N2, W1, W2 are outside, hence obstructed; E and S are clean.
    walled = 2 * (3**0 + 3**1 + 3**6 + 3**7)
    assert state_index(cells, 0, 0, wrap=False) == walled
    # One cell from the east wall: E1 inside, E2 outside.
    assert decode_state(state_index(cells, 5, 8, wrap=False))[3] == OBSTRUCTED
    assert decode_state(state_index(cells, 5, 8, wrap=False))[2] == CLEAN


def test_every_view_round_trips():
    for index in (0, 1, 3280, N_STATES - 1, 4321):
        assert encode_view(decode_state(index)) == index


def _episodes(dirt, start, actions):
    """Pre-drawn randomness that forces the given actions: explore, then pick action a."""
    rand = np.array([[[0.0, (a + 0.5) / 4] for a in actions]])
    return Episodes(dirt=dirt[None], starts=np.array([start], dtype=np.int64), rand=rand,
                    present=np.array([int(dirt.sum())]))


def test_blocked_moves_stay_and_rewards_count_only_dirty_arrivals():
    obstacles = np.zeros((10, 10), dtype=bool)
    obstacles[2, 3] = True
    dirt = np.zeros((10, 10), dtype=bool)
    dirt[3, 4] = True
    dirt[3, 5] = True
    # Start (3, 3): N into the obstacle (stay), E onto dirt, W back (clean), E (already clean), E onto dirt.
    eps = _episodes(dirt, (3, 3), [0, 1, 3, 1, 1, 0])
    cfg = TrainConfig(episodes=1, steps=5)
    result = train_agent(GridMap(obstacles, False), cfg, 0, (0.5, 0.5, 0.5), episodes=eps)
    assert result.cleaned.tolist() == [2]
    # Walls: from the north-west corner N and W are blocked, so nothing is cleaned.
    dirt = np.ones((10, 10), dtype=bool)
    eps = _episodes(dirt, (0, 0), [0, 3, 0, 3])
    result = train_agent(GridMap(np.zeros((10, 10), bool), False), TrainConfig(episodes=1, steps=3), 0,
                         (0.5, 0.5, 0.5), episodes=eps)
    assert result.cleaned.tolist() == [0]
    # The same moves on the torus wrap onto dirty cells.
    result = train_agent(GridMap(np.zeros((10, 10), bool), True), TrainConfig(episodes=1, steps=3), 0,
                         (0.5, 0.5, 0.5), episodes=eps)
    assert result.cleaned.tolist() == [3]


def test_reward_feeds_the_q_update_only_on_dirt():
    dirt = np.zeros((10, 10), dtype=bool)
    eps = _episodes(dirt, (5, 5), [1, 1])
    result = train_agent(GridMap(np.zeros((10, 10), bool), True), TrainConfig(episodes=1, steps=1), 0,
                         (1.0, 0.0, 0.0), episodes=eps)
    assert not result.Q.any()  # clean floor, alpha=1, gamma=0: Q stays 0
    dirt[5, 6] = True
    eps = _episodes(dirt, (5, 5), [1, 1])
    result = train_agent(GridMap(np.zeros((10, 10), bool), True), TrainConfig(episodes=1, steps=1), 0,
                         (1.0, 0.0, 0.0), episodes=eps)
    assert result.Q.max() == pytest.approx(1.0) and np.count_nonzero(result.Q) == 1
