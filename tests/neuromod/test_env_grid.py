"""The Gymnasium grid environment: the checker, determinism, and agreement with the kernel's world."""

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import neuromod  # noqa: F401  (registers the environments)
from basekit.cells import DIRTY
from tests.support import map_path


def test_grid_env_passes_the_checker():
    env = gym.make("neuromod/GridCoverage-v0", render_mode="rgb_array")
    check_env(env.unwrapped)
    frame = env.reset(seed=0) and env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3


def test_same_seed_same_rollout_and_truncation_at_step_limit():
    def rollout(seed):
        env = gym.make("neuromod/GridCoverage-v0", grid_map=map_path("room30_b"), max_steps=50)
        obs, info = env.reset(seed=seed)
        env.action_space.seed(seed)
        trace = [obs]
        for t in range(50):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            trace.append((obs, reward))
            assert not terminated and truncated == (t == 49)
        return trace, info
    a, info = rollout(3)
    b, _ = rollout(3)
    assert a == b
    assert info["cleaned"] == sum(r for _, r in a[1:])
    assert 0 <= info["cell_coverage"] <= 1 and info["cells"].shape == (10, 10)


def test_reward_is_one_exactly_when_arriving_on_dirt():
    env = gym.make("neuromod/GridCoverage-v0").unwrapped
    obs, info = env.reset(seed=1, options={"start": (5, 5)})
    was_dirty = info["cells"][5, 6] == DIRTY
    _, reward, *_ = env.step(1)
    assert reward == (1.0 if was_dirty else 0.0)
    _, reward, *_ = env.step(3)  # back onto the start cell, clean
    assert reward == 0.0
