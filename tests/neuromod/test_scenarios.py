"""Eq. (7) on hand-built Q-tables, and the fixed scenario set."""

import numpy as np
import pytest

from neuromod.grid import N_ACTIONS, N_STATES
from neuromod.scenarios import scenario_scores, scenario_set
from neuromod.scenarios import test_score as score_of

EPS = 0.1


def test_set_shape_classes_and_version_are_fixed():
    s = scenario_set(30)
    assert s.views.shape == (600, 8) and np.bincount(s.classes).tolist() == [100] * 6
    for k in range(5):
        assert (s.rewards[s.classes == k].sum(axis=1) == k).all()
    again = scenario_set.__wrapped__(30)
    np.testing.assert_array_equal(s.views, again.views)
    assert not np.array_equal(scenario_set(0).views, s.views)
    assert (scenario_set(0).views != 2).all()  # no obstacles in the 0-obstacle set


def test_eq7_preferred_action_and_ties_by_hand():
    s = scenario_set(0)
    i = int(np.flatnonzero(s.classes == 2)[0])  # two adjacent dirty cells
    dirty = np.flatnonzero(s.rewards[i])
    clean = np.flatnonzero(s.rewards[i] == 0)
    Q = np.zeros((N_STATES, N_ACTIONS))
    Q[s.states[i], dirty[0]] = 1.0  # prefers a dirty cell
    good = (1 - 0.75 * EPS) * 1 + EPS / 4 * 1
    assert scenario_scores(Q, s, EPS)[i] == pytest.approx(good)
    Q[s.states[i]] = 0.0
    Q[s.states[i], clean[0]] = 1.0  # prefers a clean cell
    assert scenario_scores(Q, s, EPS)[i] == pytest.approx(EPS / 4 * 2)
    Q[s.states[i], dirty[0]] = 1.0  # tie between one clean and one dirty: the average
    assert scenario_scores(Q, s, EPS)[i] == pytest.approx((good + EPS / 4 * 2) / 2)


def test_uniform_q_scores_a_quarter_of_the_dirty_neighbours():
    s = scenario_set(0)
    scores = scenario_scores(np.zeros((N_STATES, N_ACTIONS)), s, EPS)
    np.testing.assert_allclose(scores, s.rewards.sum(axis=1) / 4)
    assert score_of(np.zeros((N_STATES, N_ACTIONS)), s) == pytest.approx(s.rewards.sum() / 2400)


def test_wrong_q_shape_is_refused():
    with pytest.raises(ValueError, match="shape"):
        score_of(np.zeros((10, 4)), scenario_set(0))


def test_diverged_q_values_never_win_and_all_nan_states_tie():
    s = scenario_set(0)
    Q = np.zeros((N_STATES, N_ACTIONS))
    Q[s.states] = np.nan
    np.testing.assert_allclose(scenario_scores(Q, s, EPS), s.rewards.sum(axis=1) / 4)
    i = int(np.flatnonzero(s.classes == 1)[0])
    Q[s.states[i], np.flatnonzero(s.rewards[i])[0]] = 0.0  # the only finite value, on the dirty cell
    assert scenario_scores(Q, s, EPS)[i] == pytest.approx(1 - 0.75 * EPS)
