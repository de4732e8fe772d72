"""SARSA(lambda): a hand-computed update, kernel against the reference, determinism."""

import numpy as np
import pytest

from neuromod.grid import N_ACTIONS, N_STATES
from neuromod.maps import GridMap, random_map
from neuromod.training import Episodes, TrainConfig, draw_episodes, train_agent
from neuromod.training_reference import train_reference

E = 1  # action East


def test_two_step_update_by_hand():
    # All-dirty torus, start (0, 0), East twice (forced by exploring uniforms), q_init 0.2.
    dirt = np.ones((10, 10), dtype=bool)
    dirt[0, 0] = False
    rand = np.array([[[0.0, 0.3], [0.0, 0.3], [0.0, 0.3]]])
    eps = Episodes(dirt=dirt[None], starts=np.array([[0, 0]]), rand=rand, present=np.array([99]))
    cfg = TrainConfig(episodes=1, steps=2, q_init=0.2)
    alpha, gamma, lam = 0.5, 0.8, 0.5
    Q = train_agent(GridMap(np.zeros((10, 10), bool), True), cfg, 0, (alpha, gamma, lam), episodes=eps).Q
    s0 = 3280  # all 8 view cells dirty: sum of 3**i
    s1 = s0 - 3**6  # after one step East, W1 (the start cell) is clean
    # Step 1: delta = 1 + 0.8 * 0.2 - 0.2 = 0.96; e(s0,E) = 1 -> Q(s0,E) = 0.2 + 0.5 * 0.96 = 0.68
    # Step 2: delta = 1 + 0.8 * 0.2 - 0.2 = 0.96; e(s1,E) = 1, e(s0,E) = 0.8 * 0.5 = 0.4
    #   Q(s1,E) = 0.2 + 0.48 = 0.68, Q(s0,E) = 0.68 + 0.5 * 0.96 * 0.4 = 0.872
    assert Q[s0, E] == pytest.approx(0.872, abs=1e-15)
    assert Q[s1, E] == pytest.approx(0.68, abs=1e-15)
    changed = np.argwhere(Q != 0.2)
    assert sorted(map(tuple, changed)) == sorted([(s0, E), (s1, E)])


CASES = [
    (GridMap(np.zeros((10, 10), bool), True), (0.1, 0.9, 0.7), 0.0),
    (GridMap(np.zeros((10, 10), bool), False), (1.0, 1.0, 1.0), 1.0),
    (random_map(30, 4, wrap=True), (0.7, 0.5, 0.5), 0.0),
    (random_map(30, 5, wrap=False), (0.3, 0.2, 1.0), 0.5),
]


@pytest.mark.parametrize("grid_map, params, q_init", CASES)
def test_kernel_matches_reference_exactly(grid_map, params, q_init):
    cfg = TrainConfig(episodes=4, steps=120, q_init=q_init, dirt_density=0.8)
    eps = draw_episodes(grid_map, cfg, seed=11)
    result = train_agent(grid_map, cfg, 11, params, episodes=eps)
    Q = np.full((N_STATES, N_ACTIONS), q_init)
    cleaned = train_reference(grid_map.obstacles, grid_map.wrap, eps.dirt, eps.starts, eps.rand,
                              cfg.epsilon, Q, params)
    assert cleaned == result.cleaned.tolist()
    np.testing.assert_array_equal(Q, result.Q)


def test_tiny_trace_floor_stays_within_1e12_of_exact():
    grid_map = random_map(30, 2)
    cfg = TrainConfig()
    exact = train_agent(grid_map, cfg, 3, (0.5, 0.5, 0.5))
    floored = train_agent(grid_map, TrainConfig(trace_floor=1e-18), 3, (0.5, 0.5, 0.5))
    assert np.abs(exact.Q - floored.Q).max() < 1e-12
    assert exact.train_score == floored.train_score


def test_same_seed_same_result_and_different_seed_differs():
    grid_map = random_map(30, 1)
    a = train_agent(grid_map, TrainConfig(), 7, (0.2, 0.8, 0.6))
    b = train_agent(grid_map, TrainConfig(), 7, (0.2, 0.8, 0.6))
    c = train_agent(grid_map, TrainConfig(), 8, (0.2, 0.8, 0.6))
    np.testing.assert_array_equal(a.Q, b.Q)
    assert a.train_score == b.train_score
    assert not np.array_equal(a.Q, c.Q)


def test_scores_follow_their_definitions():
    grid_map = GridMap(np.zeros((10, 10), bool), True)
    r = train_agent(grid_map, TrainConfig(episodes=5), 1, (0.1, 0.9, 0.7))
    assert r.train_score == pytest.approx(r.cleaned.sum() / r.present.sum())
    assert r.fitness == pytest.approx(np.sum(1 - r.cleaned / r.present))
    assert r.present.tolist() == [99] * 5  # all dirty but the start cell
    assert 0 < r.train_score < 1


def test_reachable_denominator_ignores_walled_off_dirt():
    obstacles = np.zeros((10, 10), dtype=bool)
    obstacles[:, 4] = True  # a wall splits the room into 40 and 50 free cells
    grid_map = GridMap(obstacles, False)
    cfg = TrainConfig(episodes=3, start="fixed", denominator="reachable")
    eps = draw_episodes(grid_map, cfg, 0)
    assert set(eps.present.tolist()) <= {39, 49}
    cfg_all = TrainConfig(episodes=3, start="fixed")
    assert draw_episodes(grid_map, cfg_all, 0).present.tolist() == [89] * 3
