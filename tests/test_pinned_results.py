"""Scores pinned before the one-owner refactor (issue 10): nothing in it may change a result.

PINNED REGRESSION VALUES, measured on the pre-refactor commit 27ceed0 by
running these very calls there (a detached checkout, ``PYTHONPATH`` pointing
at it) on the project's 2-core container. Same seed, same result: if one of
them moves, a change altered training, the GRN, the scenarios, the
rasteriser, the sensing, the primitives or the physics.

One value was re-pinned since, on purpose: the lidar transfer's floor coverage
(0.07753300927362361 at 27ceed0), when the localiser's field gained its raster
outside the room and each scan's range noise its own jump of one stream (the
speed work of issue 8); its states, actions and every other figure held.
"""

import json
from pathlib import Path

import pytest

from discretizer.transfer import AgentSpec, transfer
from neuromod.evolution import modulation_of
from neuromod.grn import genome_from_dict
from neuromod.maps import random_map
from neuromod.sweep import Job, World, evaluate
from neuromod.training import TrainConfig, train_agent

EXACT = 1e-12
SMALL = TrainConfig(episodes=20, steps=100)


def _genome():
    return genome_from_dict(json.loads(Path("assets/genomes/best_obstacles30.json").read_text()))


def test_training_scores_on_a_random_30_obstacle_torus():
    grid_map = random_map(30, 3, wrap=True)
    fixed = train_agent(grid_map, SMALL, 3, (0.5, 0.9, 0.7)).train_score
    grn = train_agent(grid_map, SMALL, 3, modulation=modulation_of(_genome())).train_score
    assert fixed == pytest.approx(0.20652173913043478, rel=EXACT)
    assert grn == pytest.approx(0.3710144927536232, rel=EXACT)


@pytest.mark.parametrize("world, seed, triple, train, test", [
    (World(n_obstacles=0, wrap=False), 1, (0.2, 0.9, 0.9), 0.40555555555555556, 0.4807916666666666),
    (World(n_obstacles=30, wrap=True), 2, (0.1, 0.5, 1.0), 0.23043478260869565, 0.48866666666666675),
])
def test_sweep_cells(world, seed, triple, train, test):
    row = evaluate(Job(world, SMALL, seed, triple))
    assert row["train_score"] == pytest.approx(train, rel=EXACT)
    assert row["test_score"] == pytest.approx(test, rel=EXACT)


@pytest.mark.parametrize("room, agent, sensing, pinned", [
    ("room30_a", "fixed", "oracle",
     {"train_score": 0.1289855072463768, "grid": 0.057971014492753624, "physics": 0.057971014492753624,
      "floor": 0.05404348506178633, "time_s": 34.2, "bounce": 0.07246376811594203, "blocked": 18,
      "actions": "EWWWNEWNWSEWWWEWWNEWWNNNWSSNENE"}),
    ("furnished", "grn", "lidar",
     {"train_score": 0.1619047619047619, "grid": 0.16666666666666666, "physics": 0.16666666666666666,
      "floor": 0.0865551736124522, "time_s": 56.199999999999996, "bounce": 0.2857142857142857, "blocked": 12,
      "actions": "NWWWWESEWSEWWWEWWNEWWNNNWSSNENE"}),
])
def test_short_transfers(room, agent, sensing, pinned):
    spec = AgentSpec(params=(1.0, 0.1, 1.0)) if agent == "fixed" else AgentSpec(genome=_genome())
    r = transfer(f"assets/maps/{room}.yaml", spec, episodes=20, steps=30, seed=4, controllers=("bounce",),
                 sensing=sensing, noise="mild")
    got = {"train_score": r["train_score"], "grid": r["grid"]["coverage"], "physics": r["physics"]["coverage"],
           "floor": r["physics"]["floor_coverage"], "time_s": r["physics"]["time_s"],
           "bounce": r["controllers"]["bounce"]["coverage"], "blocked": r["blocked"],
           "actions": "".join("NESW"[a] for a in r["actions"])}
    assert got["actions"] == pinned["actions"] and got["blocked"] == pinned["blocked"]
    for key in ("train_score", "grid", "physics", "floor", "time_s", "bounce"):
        assert got[key] == pytest.approx(pinned[key], rel=EXACT), key
    assert r["primitive_success_rate"] == 1.0
