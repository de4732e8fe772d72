"""The genomes shipped beyond the paper: each says how it was made, and no default command takes them by surprise."""

import json
import re

import pytest

from basekit.assets import CHANGING_GENOMES, EPSILON_GENOMES, GENOMES, LONG_GENOMES
from neuromod.ablation import default_genomes
from neuromod.grn import GRN, Genome

FOUR_OUTPUTS = {CHANGING_GENOMES: False, EPSILON_GENOMES: True, LONG_GENOMES: False}
CHANGING_OPTIONS = {"regrowth", "movers", "change_every"}


def _files(folder):
    return sorted(folder.glob("*.json"))


@pytest.mark.parametrize("folder", list(FOUR_OUTPUTS), ids=lambda f: f.name)
def test_a_genome_beyond_the_paper_loads_as_its_kind_and_records_command_seed_and_commit(folder):
    files = _files(folder)
    assert files
    for f in files:
        genome = Genome.from_json(f, epsilon=FOUR_OUTPUTS[folder])
        GRN(genome).warm_up()
        meta = json.loads(f.read_text())["meta"]
        assert "evolve" in meta["command"][:2]
        assert ("--modulate-epsilon" in meta["command"]) == FOUR_OUTPUTS[folder]
        assert meta["evolution_seed"] == meta["config"]["seed"] == int(meta["command"][meta["command"].index("--seed") + 1])
        assert re.fullmatch(r"[0-9a-f]{7,40}", meta["commit"])


def test_a_changing_world_genome_was_evolved_in_a_changing_world_and_the_long_one_in_the_papers_room():
    for f in _files(CHANGING_GENOMES):
        assert set(json.loads(f.read_text())["meta"]["config"]["train"]) & CHANGING_OPTIONS, f.name
    for f in _files(LONG_GENOMES):
        config = json.loads(f.read_text())["meta"]["config"]
        assert not set(config["train"]) & CHANGING_OPTIONS
        assert config["world"]["n_obstacles"] == 30 and config["strategy"]["generations"] == 200


def test_the_defaults_take_the_top_level_genomes_and_the_four_output_folder_only():
    from discretizer.app.study import AGENT, catalogue

    top = _files(GENOMES)
    assert default_genomes() == top
    assert default_genomes(epsilon=True) == _files(EPSILON_GENOMES)
    agents = {c.policy for c in catalogue().values() if c.kind == AGENT}
    assert {p.stem for p in top} <= agents
    assert not agents & {p.stem for folder in FOUR_OUTPUTS for p in _files(folder)}
