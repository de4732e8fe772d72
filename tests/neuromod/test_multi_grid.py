"""Several robots on one grid: move resolution, views, the PettingZoo environment and joint training."""

import json

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from basekit.cells import CLEAN, DIRTY, OBSTRUCTED
from neuromod.env_grid import GridCoverageEnv
from neuromod.env_multi import MultiGridCoverageEnv
from neuromod.grid import N_ACTIONS, N_STATES, decode_state
from neuromod.maps import GridMap
from neuromod.multi_grid import MultiGrid
from neuromod.multi_train import MultiConfig, train_multi
from tests.support import map_path

N, E, S, W = 0, 1, 2, 3


def _world(positions, wrap=False, cells=None):
    cells = np.full((10, 10), DIRTY, dtype=np.int64) if cells is None else cells
    return MultiGrid(cells, np.array(positions), wrap)


def test_head_on_swap_is_refused_and_both_bump():
    world = _world([(5, 3), (5, 4)])
    world.step([E, W])
    assert world.positions.tolist() == [[5, 3], [5, 4]]
    assert world.stats.collisions.tolist() == [1, 1]


def test_two_robots_aiming_at_one_cell_both_stay():
    world = _world([(5, 3), (5, 5)])
    rewards = world.step([E, W])
    assert world.positions.tolist() == [[5, 3], [5, 5]]
    assert rewards.tolist() == [0.0, 0.0]
    assert world.stats.collisions.tolist() == [1, 1]


def test_a_robot_may_follow_into_a_cell_being_vacated():
    world = _world([(5, 3), (5, 4)])
    world.step([E, E])
    assert world.positions.tolist() == [[5, 4], [5, 5]]
    assert world.stats.collisions.tolist() == [0, 0]


def test_a_robot_stopped_by_a_wall_stops_the_one_behind_it():
    world = _world([(5, 8), (5, 9)])
    world.step([E, E])  # robot 1 faces the wall, so robot 0 cannot take its cell
    assert world.positions.tolist() == [[5, 8], [5, 9]]
    assert world.stats.collisions.tolist() == [1, 1]


def test_other_robots_are_seen_as_obstructed_and_dirt_is_shared():
    world = _world([(5, 5), (4, 5)])
    assert decode_state(world.observation(0))[0] == OBSTRUCTED  # N1 of robot 0 is robot 1
    assert decode_state(world.observation(1))[4] == OBSTRUCTED  # S1 of robot 1 is robot 0
    world.step([E, E])
    world.step([E, S])  # robot 1 follows into (5, 6), which robot 0 cleaned a step earlier
    assert world.positions.tolist() == [[5, 7], [5, 6]]
    assert world.cells[5, 6] == CLEAN
    assert world.stats.cleaned.tolist() == [2, 1]
    assert world.stats.redundancy == pytest.approx(1 / 5)


def test_wrapped_moves_cross_the_edge():
    world = _world([(0, 0), (5, 5)], wrap=True)
    world.step([N, W])
    assert world.positions.tolist() == [[9, 0], [5, 4]]


def test_one_robot_moves_exactly_as_the_single_robot_environment():
    single = GridCoverageEnv(grid_map=map_path("room30_a"))
    _, info = single.reset(seed=3)
    world = MultiGrid(single.cells, np.array([info["position"]]), False)
    actions = np.random.default_rng(0).integers(4, size=150)
    for a in actions:
        obs, reward, *_ = single.step(int(a))
        rewards = world.step([int(a)])
        assert world.observation(0) == obs
        assert rewards[0] == reward
        assert tuple(world.positions[0]) == tuple(single.position)
    assert world.stats.cleaned[0] == single.cleaned and world.stats.present == single.present


@pytest.mark.parametrize("n", [1, 2, 4])
def test_pettingzoo_parallel_api(n):
    grid = GridMap(np.zeros((10, 10), dtype=bool), n == 2, "torus" if n == 2 else "room")
    parallel_api_test(MultiGridCoverageEnv(n_robots=n, grid_map=grid, max_steps=60), num_cycles=80)


def test_environment_rolls_out_identically_from_one_seed_and_refuses_bad_input():
    def rollout():
        env = MultiGridCoverageEnv(n_robots=3, grid_map=map_path("room30_b"), max_steps=40)
        obs, _ = env.reset(seed=11)
        trace, rng = [obs], np.random.default_rng(5)
        while env.agents:
            obs, rew, _, _, infos = env.step({a: int(rng.integers(4)) for a in env.agents})
            trace.append((obs, rew, infos["robot_0"]["room_cell_coverage"]))
        return trace
    assert rollout() == rollout()
    with pytest.raises(ValueError, match="1 to 4"):
        MultiGridCoverageEnv(n_robots=5)
    with pytest.raises(ValueError, match="distinct"):
        _world([(1, 1), (1, 1)])
    env = MultiGridCoverageEnv(n_robots=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="robot_1"):
        env.step({"robot_0": 0})
    assert env.render() is None
    frame = MultiGridCoverageEnv(n_robots=2, render_mode="rgb_array")
    frame.reset(seed=0)
    assert frame.render().shape == (320, 320, 3)


def test_joint_training_is_seeded_and_more_robots_clean_more():
    room = GridMap(np.zeros((10, 10), dtype=bool), False, "room")
    one = train_multi(room, MultiConfig(n_robots=1, episodes=12, steps=60), seed=4)
    two = train_multi(room, MultiConfig(n_robots=2, episodes=12, steps=60), seed=4)
    assert two == train_multi(room, MultiConfig(n_robots=2, episodes=12, steps=60), seed=4)
    assert np.mean([e["coverage"] for e in two]) > np.mean([e["coverage"] for e in one])
    shared = train_multi(room, MultiConfig(n_robots=2, episodes=12, steps=60, share_q=True), seed=4)
    assert shared != two  # pooling the table changes what the robots learn
    assert all(e["redundancy"] == 0 for e in one)


def test_multi_command_writes_a_seeded_record_and_refuses_bad_input(tmp_path, capsys):
    import json

    from neuromod.cli import main

    argv = ["multi", "--obstacles", "10", "--walled", "--robots", "3", "--episodes", "4", "--steps", "30",
            "--seed", "2"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    assert main([*argv, "--out", str(tmp_path / "b")]) == 0
    a, b = (json.loads((tmp_path / d / "result.json").read_text()) for d in "ab")
    assert a["per_episode"] == b["per_episode"] and len(a["per_episode"]) == 4
    assert a["config"]["n_robots"] == 3 and a["seed"] == 2 and {"version", "command", "wall_s"} <= set(a)
    assert all(len(e["cleaned"]) == 3 for e in a["per_episode"])
    capsys.readouterr()
    for bad in (["--robots", "5"], ["--robots", "0"], ["--episodes", "100000", "--steps", "100"]):
        assert main(["multi", "--obstacles", "10", *bad, "--out", str(tmp_path / "c")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("share", [False, True])
def test_multi_writes_the_tables_the_team_learned_and_they_load_back(tmp_path, share):
    from neuromod.cli import main
    from neuromod.io import load_team_q_tables
    from neuromod.maps import load_map
    from neuromod.multi_train import train_multi_tables
    from neuromod.training_reference import train_multi_reference

    argv = ["multi", "--map", str(map_path("room30_a")), "--robots", "2", "--episodes", "3", "--steps", "40",
            "--seed", "6", "--out", str(tmp_path / "a")] + (["--share-q"] if share else [])
    assert main(argv) == 0
    q, header = load_team_q_tables(tmp_path / "a" / "q_tables.npz")
    cfg = MultiConfig(n_robots=2, episodes=3, steps=40, share_q=share)
    room = load_map(map_path("room30_a"))
    history, kernel_q = train_multi_tables(room, cfg, 6)
    assert q.shape == (1 if share else 2, N_STATES, N_ACTIONS) and np.array_equal(q, kernel_q)
    assert not np.all(q == cfg.q_init)  # they learned
    ref_history, ref_q = train_multi_reference(room, cfg, 6, tables=True)
    assert ref_history == history and np.allclose(ref_q, q, rtol=0, atol=1e-12)
    assert header["seed"] == 6 and header["robots"] == 2 and header["shared"] is share
    assert header["config"]["n_robots"] == 2 and header["config"]["alpha"] == 0.1 and "version" in header
    assert json.loads((tmp_path / "a" / "result.json").read_text())["per_episode"] == history
