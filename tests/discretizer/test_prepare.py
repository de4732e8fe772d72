"""One transfer config and one prepare step: flags from the config, each agent trained once, identical results."""

import json
import pickle
from dataclasses import replace

import numpy as np
import pytest

from basekit.assets import genome_path, map_path
from discretizer.app.cli import build_parser, main
from discretizer.transfer_config import TransferConfig, preset
from discretizer.prepare import AgentSpec, PrepareCache, agent_key, prepare
from discretizer.app.transfer import transfer

ROOM = str(map_path("room30_b.yaml"))
SMALL = TransferConfig(map=ROOM, alpha=1.0, gamma=0.1, lam=1.0, episodes=3, steps=8, seed=2, noise="mild",
                       controllers=())
RESULT_KEYS = ("grid", "physics", "states", "actions", "train_score", "primitive_success_rate",
               "localisation_error_mean_m", "controllers")


def _same(a: dict, b: dict) -> None:
    for key in RESULT_KEYS:
        assert a[key] == b[key], key


def test_the_transfer_flags_are_the_config_fields():
    args = build_parser().parse_args(["transfer", "--map", ROOM, "--alpha", "0.5", "--gamma", "0.4", "--lam", "0.3",
                                      "--noise", "mild", "--learn-online", "--controllers", "wall,bounce",
                                      "--robots", "agent,bounce", "--starts", "1,1;2,2", "--out", "x"])
    from basekit.flags import config_from_args

    config = config_from_args(TransferConfig, args)
    assert config == TransferConfig(map=ROOM, alpha=0.5, gamma=0.4, lam=0.3, noise="mild", learn_online=True,
                                    controllers=("wall", "bounce"), robots=("agent", "bounce"),
                                    starts=((1, 1), (2, 2)))
    assert config.params == (0.5, 0.4, 0.3) and config.fleet and config.validate() is config


def test_demo_is_the_preset_and_its_flags_override_it():
    args = build_parser().parse_args(["demo", "--steps", "7"])
    demo = preset("demo")
    assert demo.noise == "realistic" and demo.sensing == "lidar" and demo.video == "videos/demo.mp4"
    assert demo.controllers[-1] == "planner" and "wall" in demo.controllers  # every controller, the planner last
    from basekit.flags import config_from_args

    assert config_from_args(TransferConfig, args, base=args.preset) == replace(demo, steps=7)
    assert not hasattr(args, "kidnap_at")  # the one-robot extras stay the preset's


def test_the_record_holds_the_resolved_config():
    from robotsim.controllers import CONTROLLERS

    record = replace(SMALL, controllers=None).to_record()
    assert record["controllers"] == list(CONTROLLERS) and record["map"] == ROOM
    assert json.loads(json.dumps(record)) == record


def test_an_agent_is_trained_once_for_every_run_in_its_room():
    cache = PrepareCache()
    runs = [prepare(replace(SMALL, noise=n, sensing=s, learn_online=o), cache=cache)
            for n in ("none", "mild") for s in ("oracle", "lidar") for o in (False, True)]
    assert cache.trainings == 1 and cache.settings_made == 1
    assert all(r.agent is runs[0].agent and r.setting is runs[0].setting for r in runs)
    prepare(replace(SMALL, seed=3), cache=cache)  # another seed is another agent
    prepare(replace(SMALL, map=str(map_path("room30_a.yaml"))), cache=cache)
    assert cache.trainings == 3 and cache.settings_made == 2


def test_reuse_gives_the_results_a_fresh_agent_gives():
    cache = PrepareCache()
    learning = replace(SMALL, learn_online=True)
    transfer(learning, prepare(learning, cache=cache))  # learns on its own copy of the shared table
    reused = transfer(SMALL, prepare(SMALL, cache=cache))
    _same(reused, transfer(SMALL))
    assert cache.trainings == 1


def test_the_disk_cache_hands_the_same_agent_to_another_process(tmp_path):
    first = PrepareCache(tmp_path)
    a = prepare(SMALL, cache=first)
    (saved,) = tmp_path.glob("*.npz")
    assert saved.stem == a.agent.key
    with np.load(saved, allow_pickle=False) as z:
        assert set(z.files) == {"Q", "train_score"}
    second = PrepareCache(tmp_path)
    b = prepare(SMALL, cache=second)
    assert second.trainings == 0 and np.array_equal(a.Q, b.Q) and a.train_score == b.train_score
    _same(transfer(SMALL, b), transfer(SMALL, a))
    # A prepared run pickles, for a worker process or a Dask worker.
    _same(transfer(SMALL, pickle.loads(pickle.dumps(a))), transfer(SMALL, a))


def test_the_key_names_everything_training_reads():
    run = prepare(SMALL)
    grid, spec = run.grid_map, AgentSpec(params=(1.0, 0.1, 1.0))
    key = agent_key(grid, spec, 3, 8, 2)
    assert key == run.agent.key
    others = {agent_key(grid, spec, 4, 8, 2), agent_key(grid, spec, 3, 9, 2), agent_key(grid, spec, 3, 8, 3),
              agent_key(grid, AgentSpec(params=(1.0, 0.1, 0.9)), 3, 8, 2),
              agent_key(replace(grid, obstacles=~grid.obstacles), spec, 3, 8, 2)}
    assert key not in others and len(others) == 5
    from neuromod.grn import Genome

    grn = AgentSpec(genome=Genome.from_json(genome_path("best_obstacles30.json")))
    assert agent_key(grid, grn, 3, 8, 2) not in others | {key}


def test_a_prepared_run_belongs_to_its_config():
    run = prepare(SMALL)
    with pytest.raises(ValueError, match="prepared for"):
        transfer(replace(SMALL, seed=5), run)


@pytest.mark.slow
def test_transfer_table_rows_are_identical_for_any_worker_count(tmp_path):
    def table(workers):
        out = tmp_path / f"w{workers}"
        assert main(["transfer-table", "--maps", ROOM, "--noises", "mild", "--sensings", "oracle,lidar",
                     "--episodes", "2", "--steps", "6", "--robots", "1,2", "--workers", str(workers), "--quiet",
                     "--out", str(out)]) == 0
        record = json.loads((out / "table.json").read_text())
        for row in record["rows"]:
            row.pop("wall_s")
        return record["rows"], record["fleet_rows"], (out / "table.md").read_text()

    one, two = table(1), table(2)
    assert one[0] == two[0] and one[1] == two[1]
    assert len(one[0]) == 4 and len(one[1]) == 6  # the oracle rows have fleet rows too


def test_the_standing_line_names_who_the_agent_beats_the_best_controller_and_the_limit():
    from discretizer.app.report import standing_text

    record = {"physics": {"floor_coverage": 0.5, "time_s": 300.0, "record": {"t_min_s": 100.0}},
              "controllers": {"bounce": {"floor_coverage": 0.4}, "wall": {"floor_coverage": 0.7},
                              "planner": {"floor_coverage": 0.9}}}
    text = standing_text(record)
    assert "beats bounce of the 3 controllers" in text and "the best, planner, covered 0.900 (-0.400" in text
    assert "T_min = 100 s (the run lasted 3.0 T_min)" in text and "\n" not in text
    record["physics"]["floor_coverage"] = 0.95
    assert "beats bounce, wall, planner" in standing_text(record) and "(+0.050" in standing_text(record)


def test_the_standing_line_says_how_much_the_grid_lets_an_agent_sweep():
    from discretizer.app.report import standing_text
    from discretizer.raster import room_grid_ceiling
    from robotsim import load_room

    ceiling = room_grid_ceiling(load_room(map_path("furnished.yaml")))
    record = {"physics": {"floor_coverage": 0.2, "time_s": 300.0, "record": {}, "grid_ceiling": ceiling},
              "controllers": {}}
    text = standing_text(record)
    assert (f"every N/E/S/W move between the {ceiling['component_cells']} free cells of the grid an agent can reach "
            f"here (of {ceiling['free_cells']}) sweeps {ceiling['floor']:.3f} of this floor") in text
