"""Beyond the paper: the nearest-dirt state digit (issue 17), by hand, against its plain definition, in training."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from basekit.cells import CLEAN, DIRTY, OBSTRUCTED
from neuromod.env_grid import GridCoverageEnv
from neuromod.evolution import modulation_of
from neuromod.grid import N_ACTIONS, N_STATES, state_index
from neuromod.grn import random_genome
from neuromod.maps import GridMap, random_map
from neuromod.nearest_dirt import N_STATES_NEAREST, digit_of, split_state
from neuromod.nearest_dirt import state_index as nearest_index
from neuromod.scenarios import scenarios_for, test_score
from neuromod.training import TrainConfig, draw_episodes, train_agent
from neuromod.training_reference import nearest_dirt, train_reference
from tests.support import genome_path

NONE, N, E, S, W = range(5)


def _cells(dirty=(), blocked=()):
    cells = np.full((10, 10), CLEAN, dtype=np.int64)
    for rc in dirty:
        cells[rc] = DIRTY
    for rc in blocked:
        cells[rc] = OBSTRUCTED
    return cells


@pytest.mark.parametrize("cells, robot, wrap, digit", [
    (_cells(), (5, 5), False, NONE),  # nothing dirty
    (_cells(dirty=[(0, 5)]), (5, 5), False, N),  # straight north, 5 moves
    (_cells(dirty=[(3, 5), (5, 7), (4, 5)]), (5, 5), False, NONE),  # only the view is dirty
    (_cells(dirty=[(5, 5)]), (5, 5), False, NONE),  # the robot's own cell is never a target
    (_cells(dirty=[(5, 8), (8, 5)]), (5, 5), False, E),  # two at 3 moves: E before S
    (_cells(dirty=[(8, 8)]), (5, 5), False, E),  # 6 moves, E and S both start a shortest path: E first
    (_cells(dirty=[(5, 9)], blocked=[(r, 6) for r in range(2, 10)]), (5, 5), False, N),  # round the wall's north end
    (_cells(dirty=[(5, 9)], blocked=[(r, 6) for r in range(0, 9)]), (5, 5), False, S),  # ... or its south end
    (_cells(dirty=[(5, 9)], blocked=[(r, 6) for r in range(10)]), (5, 5), False, NONE),  # walled off: unreachable
    (_cells(dirty=[(5, 9)], blocked=[(r, 6) for r in range(10)]), (5, 5), True, W),  # ... but the torus wraps west
    (_cells(dirty=[(7, 0)]), (0, 0), True, N),  # 3 moves north over the edge, 7 south
    (_cells(dirty=[(7, 0)]), (0, 0), False, S),  # a walled room does not wrap
    (_cells(dirty=[(0, 3), (9, 9)]), (0, 0), False, E),  # (0, 3) is 3 moves east
])
def test_digit_by_hand(cells, robot, wrap, digit):
    assert digit_of(cells, *robot, wrap) == digit
    assert nearest_dirt(cells.tolist(), *robot, wrap) == digit


def test_nearer_dirt_wins_over_the_order_of_moves():
    # West at 3 moves beats north at 4: distance first, then N, E, S, W.
    assert digit_of(_cells(dirty=[(1, 5), (5, 2)]), 5, 5, False) == W


cell_values = st.sampled_from([CLEAN, CLEAN, DIRTY, OBSTRUCTED])


@settings(max_examples=400, deadline=None)
@given(st.lists(cell_values, min_size=100, max_size=100), st.integers(0, 9), st.integers(0, 9), st.booleans(),
       st.sampled_from([0.0, 0.7, 0.95]))
def test_kernel_digit_is_the_definition(values, row, col, wrap, thin):
    cells = np.array(values, dtype=np.int64).reshape(10, 10)
    # Thin the dirt now and then, so that far and missing targets are common too.
    rng = np.random.default_rng(row * 10 + col)
    cells[(cells == DIRTY) & (rng.random((10, 10)) < thin)] = CLEAN
    cells[row, col] = CLEAN
    assert digit_of(cells, row, col, wrap) == nearest_dirt(cells.tolist(), row, col, wrap)


def test_the_index_extends_the_papers():
    rng = np.random.default_rng(0)
    for _ in range(200):
        cells = rng.choice([CLEAN, DIRTY, OBSTRUCTED], size=(10, 10), p=[0.5, 0.3, 0.2]).astype(np.int64)
        r, c = rng.integers(10, size=2)
        wrap = bool(rng.integers(2))
        index = nearest_index(cells, r, c, wrap)
        assert split_state(index) == (state_index(cells, r, c, wrap), digit_of(cells, r, c, wrap))
        assert 0 <= index < N_STATES_NEAREST


CASES = [
    (GridMap(np.zeros((10, 10), bool), True), (0.1, 0.9, 0.7)),
    (random_map(30, 4, wrap=True), (0.7, 0.5, 0.5)),
    (random_map(30, 5, wrap=False), (0.3, 0.2, 1.0)),
    (random_map(15, 6, wrap=False), (1.0, 0.0, 0.0)),
]


@pytest.mark.parametrize("grid_map, params", CASES)
def test_nearest_dirt_training_matches_the_reference_exactly(grid_map, params):
    cfg = TrainConfig(episodes=3, steps=120, dirt_density=0.6, state="nearest-dirt")
    eps = draw_episodes(grid_map, cfg, seed=11)
    fast = train_agent(grid_map, cfg, 11, params, episodes=eps)
    assert fast.Q.shape == (N_STATES_NEAREST, N_ACTIONS)
    Q = np.zeros((N_STATES_NEAREST, N_ACTIONS))
    cleaned = train_reference(grid_map.obstacles, grid_map.wrap, eps.dirt, eps.starts, eps.rand, cfg.epsilon, Q,
                              params, nearest=True)
    assert cleaned == fast.cleaned.tolist()
    np.testing.assert_array_equal(Q, fast.Q)
    # The digit is used: states beyond the paper's block were visited and learned.
    assert np.any(fast.Q[N_STATES:] != 0)


def test_nearest_dirt_under_a_grn_matches_the_reference():
    from neuromod.agent import GRNParams

    grid_map = random_map(30, 8, wrap=False)
    cfg = TrainConfig(episodes=3, steps=100, state="nearest-dirt")
    eps = draw_episodes(grid_map, cfg, seed=2)
    for seed in range(2):
        g = random_genome(np.random.default_rng(seed + 10), 5)
        fast = train_agent(grid_map, cfg, 2, modulation=modulation_of(g), episodes=eps, record_params=True)
        Q = np.zeros_like(fast.Q)
        log = np.zeros_like(fast.params_log)
        cleaned = train_reference(grid_map.obstacles, grid_map.wrap, eps.dirt, eps.starts, eps.rand, cfg.epsilon,
                                  Q, (0.5, 0.5, 0.5), grn_step=GRNParams(g), params_log=log, nearest=True)
        np.testing.assert_array_equal(Q, fast.Q)
        np.testing.assert_array_equal(log, fast.params_log)
        assert cleaned == fast.cleaned.tolist()


def test_paper_state_is_untouched_and_the_test_score_averages_the_digit():
    grid_map = random_map(30, 3)
    paper = train_agent(grid_map, TrainConfig(episodes=5), 3, (0.5, 0.9, 0.7))
    assert paper.Q.shape == (N_STATES, N_ACTIONS)
    assert "state" not in TrainConfig().to_dict()  # the paper's records are as they were
    assert TrainConfig(state="nearest-dirt").to_dict()["state_label"] == "beyond the paper"
    sc = scenarios_for(30)
    Q5 = np.concatenate([paper.Q * k for k in (1.0, 0.0, -1.0, 2.0, 1.0)])
    want = np.mean([test_score(paper.Q * k, sc) for k in (1.0, 0.0, -1.0, 2.0, 1.0)])
    assert test_score(Q5, sc) == pytest.approx(want, abs=1e-15)


def test_env_observes_the_nearest_dirt_state():
    grid_map = random_map(20, 1, wrap=False)
    env = GridCoverageEnv(grid_map, state="nearest-dirt", max_steps=60)
    assert env.observation_space.n == N_STATES_NEAREST
    obs, info = env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(60):
        r, c = info["position"]
        assert obs == nearest_index(info["cells"], r, c, False)
        obs, _, _, truncated, info = env.step(int(rng.integers(4)))
    assert truncated
    with pytest.raises(ValueError, match="state"):
        GridCoverageEnv(grid_map, state="nearest")


@pytest.mark.parametrize("extra", [dict(regrowth=0.02, movers=2, displace=3), dict(change_every=1, movers=1)])
def test_nearest_dirt_in_a_changing_room_matches_the_reference(extra):
    # Regrown dirt is a target; movers are seen in the view only, not searched around.
    grid_map = random_map(25, 3, wrap=False)
    cfg = TrainConfig(episodes=3, steps=90, dirt_density=0.5, state="nearest-dirt", **extra).validate()
    eps = draw_episodes(grid_map, cfg, 4)
    fast = train_agent(grid_map, cfg, 4, (0.5, 0.8, 0.6), episodes=eps)
    Q = np.zeros((N_STATES_NEAREST, N_ACTIONS))
    cleaned = train_reference(eps.episode_obstacles(grid_map), grid_map.wrap, eps.dirt, eps.starts, eps.rand,
                              cfg.epsilon, Q, (0.5, 0.8, 0.6), regrowth=eps.regrowth, movers=eps.movers,
                              nearest=True)
    assert cleaned == fast.cleaned.tolist()
    np.testing.assert_array_equal(Q, fast.Q)


@pytest.mark.slow
def test_the_comparison_command_end_to_end_and_for_any_number_of_workers(tmp_path, capsys):
    import json

    from neuromod.cli import main

    args = ["nearest-dirt", "--genome", genome_path("best_obstacles30"), "--obstacles", "30", "--walled",
            "--seeds", "4", "--selection-seeds", "1", "--episodes", "4", "--steps", "40", "--bootstrap", "200",
            "--quiet"]
    assert main(args + ["--workers", "1", "--out", str(tmp_path / "one")]) == 0
    assert main(args + ["--workers", "2", "--out", str(tmp_path / "two")]) == 0
    one, two = (tmp_path / "one" / "nearest_dirt.csv").read_text(), (tmp_path / "two" / "nearest_dirt.csv").read_text()
    assert one.split("\n", 1)[1] == two.split("\n", 1)[1]
    data = json.loads((tmp_path / "one" / "nearest_dirt.json").read_text())
    assert data["label"] == "beyond the paper" and "state" not in data["config"]
    # 3 sources + own_best, 1 setting, 2 columns; every source trains both agents on the same 4 seeds.
    assert {s["source"] for s in data["stats"]} == {"best_obstacles30", "paper_state_best", "nearest_state_best",
                                                   "own_best"}
    assert len(data["stats"]) == 4 * 2
    lines = one.split("\n")[2:-1]
    assert len(lines) == 3 * 4 * 2 and {ln.split(",")[6] for ln in lines} == {"paper", "nearest-dirt"}
    md = (tmp_path / "one" / "nearest_dirt.md").read_text()
    assert "beyond the paper" in md and "each its own best triple" in md
    capsys.readouterr()


@pytest.mark.parametrize("extra, field", [
    (["--genome", "{four}"], "proteins"),
    (["--first-seed", "0"], "--first-seed"),
    (["--state", "nearest-dirt"], "--state"),
])
def test_the_comparison_command_refuses_bad_input(tmp_path, capsys, extra, field):
    from neuromod.cli import main

    four = tmp_path / "four.json"
    four.write_text(random_genome(np.random.default_rng(0), 3, epsilon=True).to_json())
    out = tmp_path / "out"
    code = None
    try:
        code = main(["nearest-dirt", *[x.format(four=four) for x in extra], "--out", str(out), "--quiet"])
    except SystemExit as err:  # argparse: an unknown flag
        code = err.code
    assert code == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
    assert not out.exists()


def test_train_records_the_state_as_beyond_the_paper(tmp_path, capsys):
    import json

    from neuromod.cli import main

    assert main(["train", "--obstacles", "30", "--alpha", "1", "--gamma", "0", "--lam", "0", "--episodes", "5",
                 "--state", "nearest-dirt", "--out", str(tmp_path / "t")]) == 0
    rec = json.loads((tmp_path / "t" / "result.json").read_text())
    assert rec["config"]["state"] == "nearest-dirt" and rec["config"]["state_label"] == "beyond the paper"
    assert np.load(tmp_path / "t" / "q_table.npz")["Q"].shape == (N_STATES_NEAREST, N_ACTIONS)
    assert "beyond the paper" in capsys.readouterr().out
