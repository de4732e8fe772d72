"""Evolve checkpoints prove they are the ones the run wrote; an edited one is refused in one line."""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from basekit.errors import InputError
from neuromod.evolution import StrategyParams
from neuromod.evolve_run import CHECKPOINT, EvolveSpec, content_digest, run_evolution
from neuromod.parallel import InlineExecutor
from neuromod.sweep import World
from neuromod.training import TrainConfig


def _spec(generations=3):
    return EvolveSpec(World(30), seed=5, runs=2, cfg=TrainConfig(episodes=3, steps=40),
                      strategy=StrategyParams(population=4, generations=generations))


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """A run stopped after two generations, as a kill would leave it: (folder, checkpoint text)."""
    out = tmp_path_factory.mktemp("evo") / "run"
    assert run_evolution(_spec(), out, InlineExecutor(), progress=False, stop_after=2) is None
    return out, (out / CHECKPOINT).read_text()


def _files(folder):
    return {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _resume(folder):
    return run_evolution(_spec(), folder, InlineExecutor(), progress=False, resume=True)


def test_the_checkpoint_carries_the_digest_of_its_content_and_spec(stopped):
    state = json.loads(stopped[1])
    assert state["digest"] == content_digest({k: v for k, v in state.items() if k != "digest"})
    assert state["config"] == _spec().to_dict()


def _edited(tmp_path, text, edit, redigest):
    state = json.loads(text)
    edit(state)
    if redigest:
        state["digest"] = content_digest({k: v for k, v in state.items() if k != "digest"})
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / CHECKPOINT).write_text(json.dumps(state))
    return folder


EDITS = {
    "empty runs": lambda s: s.update(runs=[]),
    "negative generation": lambda s: s["runs"][0].update(generation=-7),
    "huge generation": lambda s: s["runs"][1].update(generation=10**9),
    "changed population": lambda s: s["runs"][0]["population"].pop(),
    "better fitness": lambda s: s["runs"][0]["fitness"].__setitem__(0, 0.0),
    "changed config": lambda s: s["config"].update(seed=6),
    "changed start": lambda s: s.update(started="yesterday"),
}


@pytest.mark.parametrize("name", list(EDITS))
def test_an_edited_checkpoint_is_refused_by_its_digest(tmp_path, stopped, name):
    folder = _edited(tmp_path, stopped[1], EDITS[name], redigest=False)
    before = _files(folder)
    with pytest.raises(InputError) as err:
        _resume(folder)
    assert "digest" in str(err.value) and "\n" not in str(err.value) and str(folder) in str(err.value)
    assert _files(folder) == before


@pytest.mark.parametrize("name, words", [("empty runs", "must hold 2 runs"), ("negative generation", "[-1, 3]"),
                                         ("huge generation", "[-1, 3]"), ("changed population", "4 genomes"),
                                         ("changed config", "another configuration")])
def test_a_consistent_but_wrong_checkpoint_is_still_refused(tmp_path, stopped, name, words):
    """A digest recomputed by hand proves nothing about fitting the spec: the shape is checked too."""
    folder = _edited(tmp_path, stopped[1], EDITS[name], redigest=True)
    with pytest.raises(InputError) as err:
        _resume(folder)
    assert words in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("text, words", [("NaN", "finite"), ("", "malformed"), ("[]", "not a checkpoint")])
def test_nan_fitness_and_other_shapes_are_refused(tmp_path, stopped, text, words):
    folder = tmp_path / "run"
    folder.mkdir()
    if text == "NaN":
        text = stopped[1].replace('"fitness": [', '"fitness": [NaN, ', 1)
    (folder / CHECKPOINT).write_text(text)
    with pytest.raises(InputError, match=words):
        _resume(folder)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0, 1), flip=st.integers(0, 255))
def test_a_truncated_or_damaged_checkpoint_is_refused(tmp_path, stopped, cut, flip):
    good = stopped[1].encode()
    n = int(cut * (len(good) - 1))
    folder = tmp_path / f"run{n}_{flip}"
    folder.mkdir(exist_ok=True)
    data = good[:n] if flip % 2 else good[:n] + bytes([flip]) + good[n + 1:]
    try:
        if json.loads(data) == json.loads(good):
            return  # only the layout changed (a space for a tab): still the run's own content
    except ValueError:
        pass
    (folder / CHECKPOINT).write_bytes(data)
    with pytest.raises(InputError):
        _resume(folder)


def test_the_untouched_checkpoint_resumes(tmp_path, stopped):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / CHECKPOINT).write_text(stopped[1])
    record = _resume(folder)
    assert record is not None and len(record["runs"]) == 2
