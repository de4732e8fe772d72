"""A fleet's agents on Q-tables learned together on the grid: `neuromod multi`'s file, or a team trained by prepare."""

import json
from dataclasses import replace

import numpy as np
import pytest

from discretizer.app.cli import main
from discretizer.app.fleet_transfer import fleet_transfer
from discretizer.physics_fleet import FleetSpec, PhysicsFleet
from discretizer.prepare import PrepareCache, prepare
from discretizer.transfer_config import TransferConfig
from neuromod.grid import N_ACTIONS, N_STATES
from neuromod.io import load_team_q_tables, save_npz, save_team_q_tables
from neuromod.training import TrainConfig, train_agent
from tests.support import map_path, refused

ROOM = str(map_path("empty_room"))
GREEDY = 0.99  # an exploration uniform above every epsilon: the agent takes its table's argmax


def _team_file(path, tables, shared=False, robots=None):
    header = {"version": "test", "seed": 0, "robots": robots or len(tables), "shared": shared,
              "config": {"alpha": 0.2, "gamma": 0.8, "lam": 0.5}}
    save_team_q_tables(path, np.asarray(tables), header)
    return path


def _opposed_tables():
    """Robot 0's table prefers N (0) in every state, robot 1's S (2), with small random values elsewhere."""
    rng = np.random.default_rng(5)
    tables = rng.random((2, N_STATES, N_ACTIONS)) * 0.1
    tables[0, :, 0] += 1.0
    tables[1, :, 2] += 1.0
    return tables


def test_each_agent_of_the_fleet_runs_its_own_team_table(tmp_path):
    path = _team_file(tmp_path / "team.npz", _opposed_tables())
    config = TransferConfig(map=ROOM, team_q_tables=str(path), robots=("agent", "agent"), steps=3, seed=1,
                            controllers=())
    run = prepare(config.validate())
    assert run.agent.spec.params == (0.2, 0.8, 0.5)  # the params the header says they learned with
    fleet = PhysicsFleet(run.room, FleetSpec(config.robots), max_steps=3, obstacles=run.setting.obstacles)
    first = fleet.reset(1, run.start)
    agents = {i: run.new_agent(False, k) for k, i in enumerate(sorted(fleet.envs))}
    runs = fleet.run_agents(agents, 3, {i: np.full((4, 2), GREEDY) for i in agents}, first)
    tables = load_team_q_tables(path)[0]
    for k, i in enumerate(sorted(fleet.envs)):
        assert runs[i]["actions"][0] == int(np.argmax(tables[k][runs[i]["states"][0]]))
        assert all(a == (0 if k == 0 else 2) for a in runs[i]["actions"])


def test_a_fleet_on_team_tables_runs_the_same_for_a_seed_and_differs_from_one_table_for_all(tmp_path):
    path = _team_file(tmp_path / "team.npz", _opposed_tables())
    one = _team_file(tmp_path / "one.npz", _opposed_tables()[:1], robots=1)
    config = TransferConfig(map=ROOM, team_q_tables=str(path), robots=("agent", "agent"), steps=4, seed=2,
                            controllers=())
    a, b = fleet_transfer(config), fleet_transfer(config)
    assert [r["actions"] for r in a["robots"]] == [r["actions"] for r in b["robots"]]
    assert a["floor_coverage"] == b["floor_coverage"] and a["record"] == b["record"]
    alone = fleet_transfer(TransferConfig(map=ROOM, team_q_tables=str(one), robots=("agent", "agent"), steps=4,
                                          seed=2, controllers=()))
    assert alone["robots"][0]["actions"] == a["robots"][0]["actions"]  # robot 0 runs table 0 in both
    assert alone["robots"][1]["actions"] != a["robots"][1]["actions"]  # robot 1 runs table 0 here, table 1 there


def test_a_team_trained_together_through_prepare_is_the_team_kernels_and_is_cached(tmp_path):
    config = TransferConfig(map=ROOM, alpha=0.1, gamma=0.9, lam=0.7, episodes=3, steps=20, seed=4,
                            robots=("agent", "agent"), train_together=True, controllers=())
    cache = PrepareCache(tmp_path / "cache")
    run = prepare(config.validate(), cache=cache)
    team = train_agent(run.grid_map, TrainConfig(episodes=3, steps=20, robots=2), 4, (0.1, 0.9, 0.7))
    assert run.agent.tables.shape == (2, N_STATES, N_ACTIONS)
    assert np.array_equal(run.agent.tables, team.Qs) and np.array_equal(run.Q, team.Qs[0])
    lone = prepare(TransferConfig(map=ROOM, alpha=0.1, gamma=0.9, lam=0.7, episodes=3, steps=20, seed=4),
                   cache=cache)
    assert lone.agent.key != run.agent.key and lone.agent.tables is None
    assert not np.array_equal(lone.Q, run.Q)  # teammates change what robot 0 learns
    again = PrepareCache(tmp_path / "cache")
    reloaded = prepare(config, cache=again)
    assert again.trainings == 0 and np.array_equal(reloaded.agent.tables, run.agent.tables)
    short = replace(config, steps=3)
    r = fleet_transfer(short, prepare(short, cache=again))
    assert r["agent"]["team"] == 2


def test_transfer_writes_a_fleet_run_on_team_tables(tmp_path, capsys):
    path = _team_file(tmp_path / "team.npz", _opposed_tables())
    out = tmp_path / "run"
    assert main(["transfer", "--map", ROOM, "--team-q-tables", str(path), "--robots", "2", "--steps", "2",
                 "--controllers", "none", "--out", str(out)]) == 0
    r = json.loads((out / "result.json").read_text())
    assert r["config"]["team_q_tables"] == str(path) and r["agent"] == {"type": "q_table"}
    assert len(r["robots"]) == 2 and "2 robots" in capsys.readouterr().out


def _bad_files(tmp_path):
    tables = _opposed_tables()
    plain = tmp_path / "plain.npz"
    save_npz(plain, Q=tables[0])
    text = tmp_path / "text.npz"
    text.write_text("not an archive")
    three = _team_file(tmp_path / "three.npz", np.concatenate([tables, tables[:1]]))
    short = tmp_path / "short.npz"
    save_team_q_tables(short, tables[:, :100], {"version": "t", "seed": 0, "robots": 2, "shared": False})
    lying = tmp_path / "lying.npz"
    save_team_q_tables(lying, tables, {"version": "t", "seed": 0, "robots": 2, "shared": True})
    nan = tables.copy()
    nan[1, 7, 2] = np.nan
    return {"plain": (plain, "header"), "text": (text, "not a .npz"), "three": (three, "Q"), "short": (short, "Q"),
            "lying": (lying, "Q"), "nan": (_team_file(tmp_path / "nan.npz", nan), "Q")}


@pytest.mark.parametrize("which", ["plain", "text", "three", "short", "lying", "nan"])
def test_bad_team_tables_are_one_line_naming_the_file_and_field_exit_2(tmp_path, capsys, which):
    path, word = _bad_files(tmp_path)[which]
    line = refused(main, ["transfer", "--map", ROOM, "--team-q-tables", path, "--robots", "2", "--controllers",
                          "none", "--out", tmp_path / "out"], capsys, str(path), word, out=tmp_path / "out")
    assert line.startswith("error: ")


@pytest.mark.parametrize("extra, flag", [
    (["--alpha", "0.1", "--gamma", "0.9", "--lam", "0.7", "--train-together"], "--train-together"),
    (["--alpha", "0.1", "--gamma", "0.9", "--lam", "0.7", "--robots", "2", "--share-q", "--train-together"],
     "--train-together"),
    (["--robots", "agent,bounce", "--alpha", "0.1", "--gamma", "0.9", "--lam", "0.7", "--train-together"],
     "--train-together"),
])
def test_train_together_needs_several_agents_that_it_trains(tmp_path, capsys, extra, flag):
    refused(main, ["transfer", "--map", ROOM, *extra, "--out", tmp_path / "out"], capsys, flag, out=tmp_path / "out")


def test_team_tables_must_match_the_agents_and_not_be_shared_by_share_q(tmp_path, capsys):
    path = _team_file(tmp_path / "team.npz", _opposed_tables())
    for extra in (["--robots", "3"], ["--robots", "agent,agent,bounce", "--share-q"], []):
        refused(main, ["transfer", "--map", ROOM, "--team-q-tables", path, *extra, "--controllers", "none",
                       "--out", tmp_path / "out"], capsys, str(path), "Q", out=tmp_path / "out")
