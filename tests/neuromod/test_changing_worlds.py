"""The changing rooms of issue 19 on the grid: the kernel against the plain reference, the laws of the draws."""

import math

import numpy as np
import pytest

from neuromod import changes
from neuromod.agent import GRNParams
from neuromod.evolution import modulation_of
from neuromod.grid import N_ACTIONS, N_STATES
from neuromod.grn import random_genome
from neuromod.maps import GridMap, random_map
from neuromod.sarsa import N_INPUT_STATES
from neuromod.training import TrainConfig, draw_episodes, train_agent
from neuromod.training_reference import SequenceParams, TableParams, train_reference

WORLDS = {
    "regrowth": dict(regrowth=0.02),
    "movers": dict(movers=3, mover_speed=0.7),
    "displaced": dict(displace=6),
    "changing map": dict(change_every=2),
    "displaced every 2": dict(displace=4, change_every=2),
    "all at once": dict(regrowth=0.01, movers=2, displace=3),
}


def _reference(grid_map, cfg, eps, q_init, **kw):
    Q = np.full((N_STATES, N_ACTIONS), q_init)
    regrown = []
    cleaned = train_reference(eps.episode_obstacles(grid_map), grid_map.wrap, eps.dirt, eps.starts, eps.rand,
                              cfg.epsilon, Q, kw.pop("params", (0.5, 0.5, 0.5)), regrowth=eps.regrowth,
                              movers=eps.movers, regrown=regrown, **kw)
    return Q, cleaned, regrown


@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("wrap", [True, False])
def test_kernel_matches_reference_in_every_changing_room(world, wrap):
    grid_map = random_map(25, 3, wrap=wrap)
    cfg = TrainConfig(episodes=5, steps=90, dirt_density=0.7, q_init=0.3, **WORLDS[world]).validate()
    eps = draw_episodes(grid_map, cfg, 21)
    result = train_agent(grid_map, cfg, 21, (0.6, 0.8, 0.7), episodes=eps)
    Q, cleaned, regrown = _reference(grid_map, cfg, eps, 0.3, params=(0.6, 0.8, 0.7))
    assert cleaned == result.cleaned.tolist()
    assert (result.present - eps.present).tolist() == regrown
    np.testing.assert_array_equal(Q, result.Q)


@pytest.mark.parametrize("mode", ["grn", "sequence", "table"])
def test_every_parameter_mode_matches_the_reference_with_regrowth_and_movers(mode):
    grid_map = random_map(20, 8, wrap=True)
    cfg = TrainConfig(episodes=3, steps=70, regrowth=0.02, movers=2, displace=2).validate()
    eps = draw_episodes(grid_map, cfg, 4)
    rng = np.random.default_rng(5)
    genome = random_genome(rng, 5)
    if mode == "grn":
        result = train_agent(grid_map, cfg, 4, modulation=modulation_of(genome), episodes=eps, record_params=True)
        source = GRNParams(genome)
    elif mode == "sequence":
        seq = rng.random((cfg.episodes, cfg.steps, 3))
        result = train_agent(grid_map, cfg, 4, param_seq=seq, episodes=eps)
        source = SequenceParams(seq)
    else:
        table = rng.random((N_INPUT_STATES, 3))
        result = train_agent(grid_map, cfg, 4, param_table=table, episodes=eps)
        source = TableParams(table)
    Q, cleaned, _ = _reference(grid_map, cfg, eps, 0.0, grn_step=source)
    assert cleaned == result.cleaned.tolist()
    np.testing.assert_array_equal(Q, result.Q)


def test_a_changing_room_run_is_the_same_for_its_seed_and_differs_for_another():
    grid_map = random_map(30, 2)
    cfg = TrainConfig(regrowth=changes.REGROWTH_WORLD, movers=2, displace=3, change_every=10).validate()
    a, b = (train_agent(grid_map, cfg, 7, (1.0, 0.0, 0.0)) for _ in range(2))
    c = train_agent(grid_map, cfg, 8, (1.0, 0.0, 0.0))
    np.testing.assert_array_equal(a.Q, b.Q)
    assert a.cleaned.tolist() == b.cleaned.tolist() and a.present.tolist() == b.present.tolist()
    assert not np.array_equal(a.Q, c.Q)


def test_each_change_draws_from_its_own_stream():
    # Switching a change on leaves the dirt, starts and choices of the static task as they were.
    grid_map = random_map(30, 1)
    static = draw_episodes(grid_map, TrainConfig(), 3)
    for extra in (dict(regrowth=0.01), dict(movers=2)):
        eps = draw_episodes(grid_map, TrainConfig(**extra), 3)
        for name in ("dirt", "starts", "rand", "present"):
            np.testing.assert_array_equal(getattr(eps, name), getattr(static, name))
    moved = draw_episodes(grid_map, TrainConfig(displace=3), 3)
    np.testing.assert_array_equal(moved.rand, static.rand)


def test_displaced_and_changing_rooms_keep_their_obstacle_count():
    grid_map = random_map(30, 6)
    every = draw_episodes(grid_map, TrainConfig(displace=5), 1)
    assert np.all(every.obstacles.sum(axis=(1, 2)) == 30)
    moved = (every.obstacles != grid_map.obstacles).sum(axis=(1, 2))
    assert np.all(moved <= 10) and np.all(moved >= 2)  # five cells moved, none more (a move may be undone)
    assert len({o.tobytes() for o in every.obstacles}) > 40  # a new arrangement each episode
    blocks = draw_episodes(grid_map, TrainConfig(change_every=10), 1).obstacles
    np.testing.assert_array_equal(blocks[:10], np.repeat(grid_map.obstacles[None], 10, axis=0))
    for first in range(10, 50, 10):
        assert all(np.array_equal(blocks[first], blocks[e]) for e in range(first, first + 10))
        assert not np.array_equal(blocks[first], blocks[first - 1]) and blocks[first].sum() == 30
    for eps in (every, draw_episodes(grid_map, TrainConfig(change_every=10), 1)):
        # The robot starts on a free cell of its episode's room, which is clean.
        assert not eps.obstacles[np.arange(50), eps.starts[:, 0], eps.starts[:, 1]].any()
        assert not (eps.dirt & eps.obstacles).any()


def test_movers_wander_on_the_grid_one_cell_per_step_at_most():
    tracks = changes.mover_tracks(3, 0.5, episodes=4, steps=200, shape=(10, 10), seed=0)
    assert tracks.shape == (4, 201, 3) and tracks.min() >= 0 and tracks.max() < 100
    r, c = np.divmod(tracks, 10)
    assert np.abs(np.diff(r, axis=1)).max() <= 1 and np.abs(np.diff(c, axis=1)).max() <= 1
    assert len(np.unique(tracks[0, :, 0])) > 10  # it gets about
    again = changes.mover_tracks(3, 0.5, episodes=4, steps=200, shape=(10, 10), seed=0)
    np.testing.assert_array_equal(tracks, again)
    assert not np.array_equal(tracks[0], tracks[1])  # a new wander each episode


def test_a_mover_is_never_entered_and_is_seen_as_an_obstacle():
    # One mover parked next to the start of the empty torus: the robot can never take its cell.
    grid_map = GridMap(np.zeros((10, 10), bool), True)
    cfg = TrainConfig(episodes=1, steps=300, dirt_density=1.0)
    eps = draw_episodes(grid_map, cfg, 0)
    eps.starts[:] = (5, 5)
    eps.dirt[0, 5, 5] = False
    eps.present[:] = 99
    eps.movers = np.full((1, 301, 1), 5 * 10 + 6, dtype=np.int64)  # (5, 6): east of the start, for ever
    result = train_agent(grid_map, cfg, 0, (0.5, 0.5, 0.5), episodes=eps)
    no_mover = train_agent(grid_map, cfg, 0, (0.5, 0.5, 0.5), episodes=draw_episodes(grid_map, cfg, 0))
    assert result.cleaned[0] <= 98  # the cell under the mover keeps its dirt
    assert not np.array_equal(result.Q, no_mover.Q)
    Q, cleaned, _ = _reference(grid_map, cfg, eps, 0.0)
    assert cleaned == result.cleaned.tolist()
    np.testing.assert_array_equal(Q, result.Q)


def _binomial_bound(n: int, q: float, z: float = 5.0) -> tuple[float, float]:
    mean, sd = n * q, math.sqrt(n * q * (1 - q))
    return mean - z * sd, mean + z * sd


@pytest.mark.parametrize("rate, episodes", [(changes.AUTHORS_REGROWTH, 2000), (0.005, 200), (0.3, 20)])
def test_the_cells_that_come_back_follow_the_rate(rate, episodes):
    # A robot walled into the corner of a clean room never cleans: each of the 97 clean cells it does not
    # stand on is dirty by the end of T steps with probability 1 - (1 - rate)^T, independently.
    obstacles = np.zeros((10, 10), bool)
    obstacles[0, 1] = obstacles[1, 0] = True
    grid_map = GridMap(obstacles, False)
    cfg = TrainConfig(episodes=episodes, steps=200, dirt_density=0.0, start="random", regrowth=rate).validate()
    eps = draw_episodes(grid_map, cfg, 12)
    eps.starts[:] = (0, 0)
    result = train_agent(grid_map, cfg, 12, (0.5, 0.5, 0.5), episodes=eps)
    assert result.cleaned.sum() == 0 and eps.present.sum() == 0
    came_back = int(result.present.sum())
    q = 1 - (1 - rate) ** cfg.steps
    lo, hi = _binomial_bound(97 * episodes, q)  # 5 standard deviations: a false alarm about once in 10^6
    assert lo <= came_back <= hi, (came_back, lo, hi)


def test_regrowth_events_are_bernoulli_per_cell_and_step():
    rate, steps, cells, episodes = 0.01, 200, 100, 300
    ev_t, ev_cell, n = changes.regrowth_events(rate, episodes, steps, cells, seed=3)
    lo, hi = _binomial_bound(episodes * steps * cells, rate)
    assert lo <= n.sum() <= hi
    for ep in range(episodes):
        t, c = ev_t[ep, :n[ep]], ev_cell[ep, :n[ep]]
        assert np.all(np.diff(t) >= 0) and t.max() < steps and c.max() < cells
        assert len(set(zip(t.tolist(), c.tolist()))) == n[ep]  # at most one event per slot
    # Every step and every cell alike: the events per step-decile and per cell-row are uniform.
    t_all = np.concatenate([ev_t[ep, :n[ep]] for ep in range(episodes)])
    counts = np.bincount(t_all * 10 // steps, minlength=10)
    lo, hi = _binomial_bound(int(n.sum()), 0.1)
    assert counts.min() >= lo and counts.max() <= hi


def test_the_scores_count_the_dirt_that_came_back():
    grid_map = random_map(30, 4)
    cfg = TrainConfig(regrowth=changes.REGROWTH_WORLD).validate()
    r = train_agent(grid_map, cfg, 2, (1.0, 0.0, 0.0))
    base = draw_episodes(grid_map, cfg, 2).present
    assert np.all(r.present >= base) and r.present.sum() > base.sum() + 1000  # ~1.09 per clean cell and episode
    assert r.train_score == pytest.approx(r.cleaned.sum() / r.present.sum())
    assert np.all(r.cleaned <= r.present)


def test_a_static_room_draws_nothing_new_and_records_nothing_new():
    cfg = TrainConfig()
    eps = draw_episodes(random_map(30, 0), cfg, 0)
    assert eps.obstacles is None and eps.regrowth is None and eps.movers is None
    assert set(cfg.to_dict()) == {"episodes", "steps", "epsilon", "q_init", "dirt_density", "start",
                                  "denominator", "trace_floor", "scenarios"}
    assert TrainConfig(regrowth=0.01).to_dict()["regrowth"] == 0.01


@pytest.mark.parametrize("fields, name", [
    (dict(regrowth=1.5), "regrowth"), (dict(regrowth=-0.1), "regrowth"), (dict(change_every=0), "change_every"),
    (dict(change_every=50), "change_every"), (dict(change_every=80), "change_every"),
    (dict(movers=11), "movers"), (dict(mover_speed=1.5), "mover_speed"),
    (dict(displace=2, start="fixed"), "start"),
    (dict(episodes=10_000, steps=1000, regrowth=1.0), "regrowth"),
])
def test_bad_changes_are_refused_naming_the_field(fields, name):
    from basekit.errors import InputError

    with pytest.raises(InputError) as err:
        TrainConfig(**fields).validate("command line")
    assert err.value.field == name


@pytest.mark.parametrize("command", [
    ["train", "--obstacles", "30", "--alpha", "1", "--gamma", "0", "--lam", "0"],
    ["evolve", "--obstacles", "30", "--runs", "1", "--population", "2", "--generations", "1", "--workers", "1"],
    ["ablation", "--obstacles", "30", "--torus", "--seeds", "2", "--workers", "1", "--quiet"],
])
@pytest.mark.parametrize("flags, field", [
    (["--regrowth", "1.5"], "--regrowth"), (["--regrowth", "-0.01"], "--regrowth"),
    (["--change-every", "0"], "--change-every"), (["--change-every", "50"], "change_every"),
    (["--episodes", "10", "--change-every", "12"], "change_every"),
])
def test_bad_change_flags_are_one_line_exit_2_and_write_nothing(tmp_path, capsys, command, flags, field):
    from neuromod.cli import main

    out = tmp_path / "out"
    assert main([*command, *flags, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and "Traceback" not in err
    assert not out.exists()


# ---------------------------------------------------------------- teammates

TEAMS = {
    "two robots": dict(robots=2),
    "four robots, walled off by movers": dict(robots=4, movers=2, mover_speed=0.9),
    "three robots in a regrowing, displaced room": dict(robots=3, regrowth=0.02, displace=4),
}


def _team_reference(grid_map, cfg, eps, sources, q_init=0.0, share=False):
    from neuromod.training_reference import train_team_reference

    return train_team_reference(eps.episode_obstacles(grid_map), grid_map.wrap, eps.dirt, eps.team_starts,
                                eps.team_rand, cfg.epsilon, np.full((N_STATES, N_ACTIONS), q_init), sources,
                                regrowth=eps.regrowth, movers=eps.movers, share=share)


@pytest.mark.parametrize("team", TEAMS)
@pytest.mark.parametrize("wrap", [True, False])
def test_team_kernel_matches_multigrid_and_sarsa_agents(team, wrap):
    from neuromod.agent import FixedParams

    grid_map = random_map(20, 5, wrap=wrap)
    cfg = TrainConfig(episodes=4, steps=80, q_init=0.2, **TEAMS[team]).validate()
    eps = draw_episodes(grid_map, cfg, 9)
    result = train_agent(grid_map, cfg, 9, (0.7, 0.6, 0.8), episodes=eps)
    ref = _team_reference(grid_map, cfg, eps, [FixedParams(0.7, 0.6, 0.8) for _ in range(cfg.robots)], 0.2)
    assert result.team["cleaned"].tolist() == ref["cleaned"]
    assert result.team["collisions"].tolist() == ref["collisions"]
    assert result.team["redundancy"].tolist() == ref["redundancy"]
    assert (result.present - eps.present).tolist() == ref["regrown"]
    for i in range(cfg.robots):
        np.testing.assert_array_equal(result.Qs[i], ref["Q"][i])
    assert result.team["collisions"].sum() > 0  # the robots did meet
    np.testing.assert_array_equal(result.Q, result.Qs[0])
    assert result.cleaned.tolist() == result.team["cleaned"].sum(axis=1).tolist()


@pytest.mark.parametrize("mode", ["grn", "sequence", "table"])
def test_team_kernel_parameter_modes_match_the_reference(mode):
    grid_map = random_map(15, 2, wrap=True)
    cfg = TrainConfig(episodes=3, steps=60, robots=3, regrowth=0.01, movers=1).validate()
    eps = draw_episodes(grid_map, cfg, 6)
    rng = np.random.default_rng(8)
    genome = random_genome(rng, 4)
    if mode == "grn":
        result = train_agent(grid_map, cfg, 6, modulation=modulation_of(genome), episodes=eps, record_params=True)
        sources = [GRNParams(genome) for _ in range(3)]
        assert result.params_log.shape == (3, 60, 3, 3) and result.inputs_log.shape == (3, 60, 3)
    elif mode == "sequence":
        seq = rng.random((cfg.episodes, cfg.steps, 3, 3))
        result = train_agent(grid_map, cfg, 6, param_seq=seq, episodes=eps)
        sources = [SequenceParams(seq[:, :, i]) for i in range(3)]
    else:
        table = rng.random((N_INPUT_STATES, 3))
        result = train_agent(grid_map, cfg, 6, param_table=table, episodes=eps)
        sources = [TableParams(table) for _ in range(3)]
    ref = _team_reference(grid_map, cfg, eps, sources)
    assert result.team["cleaned"].tolist() == ref["cleaned"]
    for i in range(3):
        np.testing.assert_array_equal(result.Qs[i], ref["Q"][i])


def test_a_team_of_one_is_the_single_robot_and_teammates_change_robot_zero_only_by_meeting_it():
    grid_map = random_map(30, 3)
    solo = draw_episodes(grid_map, TrainConfig(), 5)
    duo = draw_episodes(grid_map, TrainConfig(robots=2), 5)
    np.testing.assert_array_equal(duo.rand, solo.rand)
    np.testing.assert_array_equal(duo.starts, solo.starts)
    np.testing.assert_array_equal(duo.team_starts[:, 0], solo.starts)
    assert not (duo.team_starts[:, 0] == duo.team_starts[:, 1]).all(axis=1).any()  # distinct cells
    assert np.all(duo.present == solo.present - 1)  # the teammate's start cell is clean too
    two = train_agent(grid_map, TrainConfig(robots=2), 5, (1.0, 0.0, 0.0))
    one = train_agent(grid_map, TrainConfig(), 5, (1.0, 0.0, 0.0))
    assert two.train_score > one.train_score  # two robots clean more of the room in the same 200 steps


@pytest.mark.parametrize("n_robots, share_q, genome", [(1, False, False), (3, False, False), (2, True, False),
                                                       (2, False, True)])
def test_neuromod_multi_on_the_team_kernel_is_the_step_by_step_session(n_robots, share_q, genome):
    from neuromod.multi_train import MultiConfig, train_multi
    from neuromod.training_reference import train_multi_reference

    room = random_map(12, 3, wrap=False)
    cfg = MultiConfig(n_robots=n_robots, episodes=5, steps=70, share_q=share_q)
    g = random_genome(np.random.default_rng(2), 4) if genome else None
    fast = train_multi(room, cfg, 7, (0.3, 0.8, 0.6), genome=g)
    assert fast == train_multi_reference(room, cfg, 7, (0.3, 0.8, 0.6), genome=g)
    assert sum(sum(e["collisions"]) for e in fast) > 0 or n_robots == 1


# ---------------------------------------------------------------- the ablation in a changing room

def _ablate(tmp_path, name, pool, cfg):
    from neuromod.ablation import Setting, run_ablation
    from neuromod.sweep import World

    genomes = [(f"g{i}", random_genome(np.random.default_rng(10 + i), 3), {"file": f"g{i}"}) for i in range(2)]
    return run_ablation(genomes, [Setting(World(30)), Setting(World(15, wrap=False))], cfg, [5000, 5001, 5002],
                        [6000], tmp_path / name, pool, seed=2, n_boot=100, progress=False)


@pytest.mark.slow
@pytest.mark.parametrize("world", [dict(regrowth=0.05, movers=1, displace=2), dict(robots=2, change_every=1)])
def test_the_ablation_in_a_changing_room_is_the_same_on_one_or_two_workers(tmp_path, world):
    from neuromod.ablation import ABLATIONS
    from neuromod.parallel import InlineExecutor, executor

    cfg = TrainConfig(episodes=3, steps=30, **world).validate()
    one = _ablate(tmp_path, "one", InlineExecutor(), cfg)
    with executor(2) as pool:
        two = _ablate(tmp_path, "two", pool, cfg)
    assert one["rows"] == two["rows"] and one["stats"] == two["stats"]
    assert len(one["rows"]) == 2 * 3 * (2 + 4 * 2) and len(one["stats"]) == 2 * 2 * 2 * len(ABLATIONS)
    static = _ablate(tmp_path, "static", InlineExecutor(), TrainConfig(episodes=3, steps=30))
    assert [r["train_score"] for r in static["rows"]] != [r["train_score"] for r in one["rows"]]
    md = (tmp_path / "one" / "ablation.md").read_text()
    assert "The room changes" in md and "The room changes" not in (tmp_path / "static" / "ablation.md").read_text()
    import json

    assert {k: v for k, v in json.loads((tmp_path / "one" / "ablation.json").read_text())["config"].items()
            if k in world} == world


@pytest.mark.slow
def test_the_changing_room_ablation_on_dask_is_the_local_one(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    from neuromod.cli import main

    genome = tmp_path / "gen.json"
    genome.write_text(random_genome(np.random.default_rng(0), 4).to_json())
    args = ["ablation", "--genome", str(genome), "--obstacles", "30", "--torus", "--seeds", "3",
            "--selection-seeds", "1", "--episodes", "3", "--steps", "30", "--bootstrap", "100", "--quiet",
            "--regrowth", "0.05", "--movers", "1", "--robots", "2", "--change-every", "1"]
    assert main(args + ["--workers", "2", "--out", str(tmp_path / "a")]) == 0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None, processes=True) as cluster:
        assert main(args + ["--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "d")]) == 0
    a = (tmp_path / "a" / "ablation.csv").read_text().split("\n", 1)[1]
    assert a == (tmp_path / "d" / "ablation.csv").read_text().split("\n", 1)[1]
    capsys.readouterr()


@pytest.mark.parametrize("source", ["grn", "sequence"])
def test_a_team_explores_with_each_robots_own_epsilon_output(source):
    grid_map = random_map(20, 4, wrap=True)
    cfg = TrainConfig(episodes=3, steps=60, robots=2, regrowth=0.01).validate()
    eps = draw_episodes(grid_map, cfg, 3)
    rng = np.random.default_rng(1)
    if source == "grn":
        genome = random_genome(rng, 5, epsilon=True)
        result = train_agent(grid_map, cfg, 3, modulation=modulation_of(genome), episodes=eps, record_params=True)
        sources = [GRNParams(genome) for _ in range(2)]
        assert result.params_log.shape == (3, 60, 2, 4)
    else:
        seq = rng.random((cfg.episodes, cfg.steps, 2, 4))
        result = train_agent(grid_map, cfg, 3, param_seq=seq, episodes=eps)
        sources = [SequenceParams(seq[:, :, i]) for i in range(2)]
    ref = _team_reference(grid_map, cfg, eps, sources)
    assert result.team["cleaned"].tolist() == ref["cleaned"]
    for i in range(2):
        np.testing.assert_array_equal(result.Qs[i], ref["Q"][i])
    three = train_agent(grid_map, cfg, 3, (0.5, 0.5, 0.5), episodes=eps)
    assert not np.array_equal(three.Qs, result.Qs)
