"""Hostile state files: sensor-log meta, evolution checkpoints, the table2 cache, a map's movers.

Each reader checks every field (type, range, unknown keys) before anything
runs. The promise, tried by Hypothesis on random mutations of a valid file
as well as on the examples of issue 22: the command either runs or refuses
with one line naming the file and the field, exit code 2, and writes nothing.
"""

from __future__ import annotations

import copy
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from basekit.errors import InputError
from discretizer.app.cli import main as discretizer_main
from neuromod.cli import main as neuromod_main
from neuromod.evolution import StrategyParams
from neuromod.evolve_run import CHECKPOINT, EvolveSpec, check_resumable, content_digest, run_evolution
from neuromod.parallel import InlineExecutor
from neuromod.sweep import World
from neuromod.training import TrainConfig
from robotsim.cli import main as robotsim_main
from tests.support import MAPS, refusal_line

SOME = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

# Values a mutation puts anywhere: every JSON/YAML type, the edges of every range, absurd sizes.
HOSTILE = st.one_of(
    st.none(), st.booleans(), st.sampled_from([0, -1, 1, 2**31, 2**64, 10**30, -(10**30)]),
    st.integers(-10, 10**6), st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([0.5, -0.5, 1e-300, 1e300, 1e12]), st.text(max_size=8), st.sampled_from(["", "x", "grn"]),
    st.lists(st.integers(-2, 2), max_size=3), st.dictionaries(st.sampled_from(["a", "type", "x"]), st.integers(),
                                                              max_size=2),
)


def _paths(doc, prefix=()):
    """Every (path, value) in a JSON-like document, containers included."""
    yield prefix, doc
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for key, value in items:
        yield from _paths(value, prefix + (key,))


def mutate(doc, data):
    """A copy of ``doc`` with one place replaced by a hostile value, deleted, or given an unknown key."""
    doc = copy.deepcopy(doc)
    places = [p for p, _ in _paths(doc) if p]
    path = data.draw(st.sampled_from(places), label="where")
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    how = data.draw(st.sampled_from(["replace", "replace", "replace", "delete", "add"]), label="how")
    if how == "delete" and isinstance(parent, dict):
        del parent[path[-1]]
    elif how == "add" and isinstance(parent, dict):
        parent[data.draw(st.sampled_from(["extra", "sede", "mapp", "paramz"]))] = 1
    else:
        parent[path[-1]] = data.draw(HOSTILE, label="value")
    return doc


def _tree(folder: Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


# ---------------------------------------------------------------- sensor-log meta


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A log a tiny transfer recorded in a folder of its own, with its room copied there: (log path, arrays, meta)."""
    from discretizer.transfer_config import TransferConfig
    from discretizer.app.transfer import transfer

    folder = tmp_path_factory.mktemp("recorded")
    room = folder / "room30_a.yaml"
    shutil.copy(MAPS / "room30_a.yaml", room)
    log = folder / "log.npz"
    transfer(TransferConfig(map=str(room), alpha=1.0, gamma=0.1, lam=1.0, episodes=2, steps=4, seed=3, controllers=(),
                            record=str(log)))
    with np.load(log) as z:
        arrays = {k: z[k] for k in z.files}
    return log, arrays, json.loads(arrays["meta"].tobytes())


def _write_log(path: Path, arrays: dict, meta) -> Path:
    members = dict(arrays)
    members["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez_compressed(path, **members)
    return path


def test_a_log_replays_from_another_folder_after_its_room_is_gone(recorded, tmp_path, monkeypatch, capsys):
    log, arrays, meta = recorded
    assert meta["map"].endswith("room30_a.yaml") and len(meta["map_sha256"]) == 64 and "grid" in meta["map_text"]
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.copy(log, moved / "log.npz")
    monkeypatch.chdir(tmp_path)
    assert discretizer_main(["replay", "--log", str(moved / "log.npz"), "--out", "replayed"]) == 0
    assert discretizer_main(["replay", "--log", str(moved / "log.npz"), "--localiser-only", "--out", "loc"]) == 0


def test_a_log_without_the_map_text_finds_its_room_beside_it_by_digest(recorded, tmp_path, monkeypatch, capsys):
    from robotsim.sensorlog import load_log, log_map

    _, arrays, meta = recorded
    bare = {k: v for k, v in meta.items() if k != "map_text"}
    bare["map"] = "some/where/else/room30_a.yaml"  # recorded elsewhere: only its name is beside the log
    monkeypatch.chdir(tmp_path)
    log = load_log(_write_log(tmp_path / "log.npz", arrays, bare))
    with pytest.raises(InputError, match="no room file"):
        with log_map(log):
            pass
    shutil.copy(MAPS / "room30_a.yaml", tmp_path / "room30_a.yaml")
    with log_map(log) as found:
        assert Path(found) == tmp_path / "room30_a.yaml"
    (tmp_path / "room30_a.yaml").write_text((MAPS / "room30_b.yaml").read_text())  # another room, same name
    with pytest.raises(InputError, match="sha256"):
        with log_map(log):
            pass


@pytest.mark.parametrize("change, field", [
    ({"seed": "x"}, "meta.seed"), ({"seed": [1]}, "meta.seed"), ({"seed": -1}, "meta.seed"),
    ({"steps": 1e12}, "meta.steps"), ({"steps": -5}, "meta.steps"), ({"map": 5}, "meta.map"),
    ({"map": ""}, "meta.map"), ({"sensing": "sonar"}, "meta.sensing"), ({"estimator": "kalman"}, "meta.estimator"),
    ({"sensing": "ir"}, "meta.sensing"), ({"noise": "loud"}, "meta.noise"),
    ({"learn_online": "yes"}, "meta.learn_online"),
    ({"map_text": "cell_size: 0.4\n"}, "meta.map_text"), ({"sede": 3}, "meta.sede"), ({"created": 5}, "meta.created"),
])
def test_a_log_whose_meta_is_wrong_is_refused_before_the_replay(recorded, tmp_path, capsys, change, field):
    _, arrays, meta = recorded
    path = _write_log(tmp_path / "bad.npz", arrays, {**meta, **change})
    for extra in ([], ["--localiser-only"]):
        if extra and field not in ("meta.map", "meta.map_text", "meta.created"):
            continue  # a localiser alone reads only the room from the meta
        assert discretizer_main(["replay", "--log", str(path), *extra, "--out", str(tmp_path / "out")]) == 2
        line = refusal_line(capsys)
        assert f"{path}: {field}" in line, line
        assert not (tmp_path / "out").exists()


def test_a_spec_of_absurd_size_is_refused(recorded, tmp_path, capsys):
    _, arrays, meta = recorded
    spec = {**meta["spec"], "radius": 1e6}
    path = _write_log(tmp_path / "big.npz", arrays, {**meta, "spec": spec})
    assert discretizer_main(["replay", "--log", str(path), "--localiser-only", "--out", str(tmp_path / "o")]) == 2
    assert "meta.spec" in refusal_line(capsys) and not (tmp_path / "o").exists()


@pytest.mark.parametrize("field", ["noise", "sensing", "estimator", "agent.type"])
def test_a_name_that_is_a_list_is_refused_in_one_line(recorded, tmp_path, capsys, field):
    _, arrays, meta = recorded
    bad = {**meta, "agent": {**meta["agent"], "type": ["fixed"]}} if field == "agent.type" else {**meta, field: ["x"]}
    path = _write_log(tmp_path / "named.npz", arrays, bad)
    assert discretizer_main(["replay", "--log", str(path), "--out", str(tmp_path / "o")]) == 2
    assert f"meta.{field}" in refusal_line(capsys) and not (tmp_path / "o").exists()


@SOME
@given(data=st.data())
def test_any_mutation_of_a_logs_meta_loads_or_is_refused_in_one_line(recorded, capsys, data):
    from discretizer.app.replay import _agent_spec, check_meta
    from robotsim.sensorlog import load_log, log_map

    _, arrays, meta = recorded
    with tempfile.TemporaryDirectory() as folder:
        path = _write_log(Path(folder) / "m.npz", arrays, mutate(meta, data))
        try:
            log = load_log(path)
            checked = check_meta(log)
            _agent_spec(checked["agent"], str(path))
            with log_map(log) as room:
                assert os.path.isfile(room)
        except InputError as err:
            assert str(err).startswith(f"{path}: ") and "\n" not in str(err)
            assert discretizer_main(["replay", "--log", str(path), "--out", str(Path(folder) / "out")]) == 2
            refusal_line(capsys)
            assert sorted(os.listdir(folder)) == ["m.npz"]


# ---------------------------------------------------------------- evolution checkpoints


def _spec() -> EvolveSpec:
    return EvolveSpec(World(30), seed=5, runs=2, cfg=TrainConfig(episodes=3, steps=40),
                      strategy=StrategyParams(population=4, generations=3))


RESUME = ["evolve", "--obstacles", "30", "--seed", "5", "--runs", "2", "--episodes", "3", "--steps", "40",
          "--population", "4", "--generations", "3", "--workers", "1", "--quiet", "--resume"]


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """A checkpoint after two of three generations, as a kill leaves it."""
    out = tmp_path_factory.mktemp("evo") / "run"
    assert run_evolution(_spec(), out, InlineExecutor(), progress=False, stop_after=2) is None
    return json.loads((out / CHECKPOINT).read_text())


def _checkpoint(folder: Path, state: dict) -> Path:
    state = {k: v for k, v in state.items() if k != "digest"}
    try:
        state["digest"] = content_digest(state)  # recomputed by hand: only the field checks stand in the way
    except (TypeError, ValueError):
        state["digest"] = "0" * 64
    folder.mkdir(parents=True, exist_ok=True)
    (folder / CHECKPOINT).write_text(json.dumps(state))
    return folder


def _protein_flood(state):
    genome = state["runs"][0]["population"][0]
    genome["proteins"] = (genome["proteins"] * 1000)[:1000]  # GRN steps cost N^2: five times the 200 allowed


@pytest.mark.parametrize("edit, field", [
    (lambda s: s["runs"][0]["rng"]["state"].update(state=-5), "runs[0].rng.state.state"),
    (lambda s: s["runs"][0]["rng"]["state"].update(state=2**200), "runs[0].rng.state.state"),
    (lambda s: s["runs"][0].update(history=["a", "b"]), "runs[0].history[0]"),
    (lambda s: s.update(config="x"), "config"),
    (lambda s: s.update(started=5), "started"),
    (lambda s: s["runs"][1]["params"].update(max_proteins=10**6), "runs[1].params"),
    (lambda s: s["runs"][0].update(params="x"), "runs[0].params"),
    (lambda s: s["runs"][0].update(filter_passed=10**9), "runs[0].filter_passed"),
    (lambda s: s["runs"][0]["history"][0].update(best="x"), "runs[0].history[0].best"),
    (lambda s: s["runs"][0].update(sede=1), "runs[0].sede"),
])
def test_a_checkpoint_with_a_wrong_field_is_refused_even_with_its_digest_recomputed(tmp_path, capsys, stopped, edit,
                                                                                    field):
    state = copy.deepcopy(stopped)
    edit(state)
    folder = _checkpoint(tmp_path / "run", state)
    before = _tree(folder)
    assert neuromod_main([*RESUME, str(folder)]) == 2
    line = refusal_line(capsys)
    assert f"{folder / CHECKPOINT}: {field}" in line, line
    assert _tree(folder) == before  # result.json was not rewritten


def test_a_genome_of_a_million_proteins_in_a_checkpoint_is_refused(tmp_path, stopped):
    state = copy.deepcopy(stopped)
    _protein_flood(state)
    with pytest.raises(InputError, match="proteins"):
        check_resumable(_spec(), _checkpoint(tmp_path / "run", state))


@SOME
@given(data=st.data())
def test_any_mutation_of_a_checkpoint_resumes_or_is_refused_in_one_line(stopped, capsys, data):
    with tempfile.TemporaryDirectory() as tmp:
        folder = _checkpoint(Path(tmp) / "run", mutate(stopped, data))
        before = _tree(folder)
        code = neuromod_main([*RESUME, str(folder)])
        if code == 2:
            refusal_line(capsys)
            assert _tree(folder) == before
        else:
            assert code == 0 and (folder / "result.json").exists()
            capsys.readouterr()


def test_a_table2_cache_with_damaged_rows_is_recomputed_not_trusted(tmp_path):
    from neuromod.table2 import Budget, _rl_rows

    world, cfg = World(0), TrainConfig(episodes=2, steps=20)
    budget = Budget(runs=1, population=2, generations=0, values=(0.5, 1.0), quick=True)
    cache = tmp_path / "sweep.json"
    fresh = _rl_rows(world, [0, 1], budget, cfg, InlineExecutor(), False, cache)
    assert len(fresh) == 2 * 2**3
    good = json.loads(cache.read_text())
    for damage in (lambda rows: rows.pop(), lambda rows: rows[3].pop("train_score"),
                   lambda rows: rows[0].update(train_score="x"), lambda rows: rows[1].update(alpha=0.7),
                   lambda rows: rows.reverse(), lambda rows: rows.__setitem__(2, "x")):
        data = copy.deepcopy(good)
        damage(data["rows"])
        cache.write_text(json.dumps(data))
        assert _rl_rows(world, [0, 1], budget, cfg, InlineExecutor(), False, cache) == fresh
        assert json.loads(cache.read_text()) == good


# ---------------------------------------------------------------- a map's movers and displaced furniture


def _living() -> dict:
    return yaml.safe_load((MAPS / "furnished_living.yaml").read_text())


@SOME
@given(data=st.data())
def test_any_mutation_of_the_movers_runs_or_is_refused_in_one_line(capsys, data):
    room = _living()
    section = {k: room[k] for k in ("movers", "displaced")}
    room.update(mutate(section, data))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "living.yaml"
        path.write_text(yaml.safe_dump(room))
        out = Path(tmp) / "out"
        code = robotsim_main(["run", "--map", str(path), "--controller", "bounce", "--seconds", "0.5", "--out",
                              str(out)])
        if code == 2:
            assert str(path) in refusal_line(capsys)
            assert sorted(os.listdir(tmp)) == ["living.yaml"]
        else:
            assert code == 0 and (out / "result.json").exists()
            capsys.readouterr()


@pytest.mark.parametrize("change, field", [
    ({"movers": [{"name": "cat", "shape": "disc", "r": 0.1,
                  "wander": {"region": [1, 1, 1.000000000001, 1.000000000001], "speed": 0.3}}]},
     "movers[0].wander.region"),
    ({"movers": [{"name": "cat", "shape": "disc", "r": 0.1, "wander": {"region": [1, 1, 2, 2], "speed": 1e9}}]},
     "movers[0].wander.speed"),
    ({"displaced": [{"name": ["chair_south"], "max_shift": 0.1}]}, "displaced[0].name"),
])
def test_the_issues_living_rooms_are_refused_before_the_run(tmp_path, capsys, change, field):
    room = {**_living(), **change}
    path = tmp_path / "living.yaml"
    path.write_text(yaml.safe_dump(room))
    argv = ["--map", str(path), "--controller", "bounce", "--seconds", "5"]
    assert robotsim_main(["run", *argv, "--out", str(tmp_path / "out")]) == 2
    assert f"{path}: {field}" in refusal_line(capsys)
    assert robotsim_main(["render", *argv, "--out", str(tmp_path / "v.mp4")]) == 2
    assert f"{path}: {field}" in refusal_line(capsys)
    assert sorted(os.listdir(tmp_path)) == ["living.yaml"]


def test_a_scripted_mover_parked_on_the_start_is_refused_before_any_training(tmp_path):
    """Found by the room's start check (robotsim.starts.check_starts), not when a worker builds the world."""
    from discretizer.prepare import room_setting

    room = {**_living(), "movers": [{"name": "x", "shape": "disc", "r": 0.3,
                                     "path": {"waypoints": [[2.0, 0.6], [2.0, 0.61]], "speed": 0.01}}]}
    path = tmp_path / "parked.yaml"
    path.write_text(yaml.safe_dump(room))
    with pytest.raises(InputError, match="'x' stays on the robot's start") as err:
        room_setting(str(path))
    assert err.value.source == str(path) and err.value.field == "movers"
    room_setting(str(MAPS / "furnished_movers.yaml"))  # the shipped movers clear the start


def test_a_wander_that_can_never_leave_the_start_is_refused_before_anything_runs(tmp_path, capsys):
    """Whatever the episode's seed, every point of its region keeps the mover on the robot: refused by the start
    checks (robotsim.living.check_movers_clear), for the room's start and a teammate's."""
    from discretizer.app.cli import main as discretizer_main
    from discretizer.prepare import room_setting

    wander = {"name": "x", "shape": "disc", "r": 0.3, "wander": {"region": [1.95, 0.55, 2.1, 0.7], "speed": 0.3}}
    path = tmp_path / "parked.yaml"
    path.write_text(yaml.safe_dump({**_living(), "movers": [wander]}))
    with pytest.raises(InputError, match="'x' can never leave the robot's start") as err:
        room_setting(str(path))
    assert err.value.field == "movers[0].wander.region"
    assert robotsim_main(["run", "--map", str(path), "--controller", "bounce", "--out", str(tmp_path / "o")]) == 2
    assert f"{path}: movers[0].wander.region" in refusal_line(capsys)
    # Beside the region, it clears the start: the room runs.
    wander["wander"]["region"] = [1.6, 0.55, 2.4, 1.2]
    path.write_text(yaml.safe_dump({**_living(), "movers": [wander]}))
    room_setting(str(path))
    # On robot 1's start cell (4, 5), centre (2.2, 2.2): refused before any training.
    wander["wander"]["region"] = [2.15, 2.15, 2.3, 2.3]
    path.write_text(yaml.safe_dump({**_living(), "movers": [wander]}))
    room_setting(str(path))  # robot 0's start is clear
    assert discretizer_main(["transfer", "--map", str(path), "--alpha", "1", "--gamma", "0.1", "--lam", "1",
                             "--robots", "2", "--starts", "8,4;4,5", "--controllers", "none",
                             "--out", str(tmp_path / "o")]) == 2
    assert f"{path}: movers[0].wander.region" in refusal_line(capsys)
    assert sorted(os.listdir(tmp_path)) == ["parked.yaml"]


@pytest.mark.parametrize("change, flag", [
    ({"map": 5}, "--map"), ({"steps": 0}, "--steps"), ({"seed": -1}, "--seed"), ({"episodes": True}, "--episodes"),
    ({"robots": 3}, "--robots"), ({"speedup": float("nan")}, "--speedup"), ({"controllers": ("nope",)},
                                                                             "--controllers"),
    ({"robots": ("agent", "agent"), "starts": ((10, 10), (0, 0))}, "--starts"), ({"learn_online": 1},
                                                                                   "--learn-online"),
])
def test_a_preset_changed_in_code_is_held_to_its_flags(change, flag):
    from dataclasses import replace

    from discretizer.transfer_config import preset

    with pytest.raises(InputError) as err:
        replace(preset("demo"), **change).resolved().validate()
    assert err.value.field == flag and "\n" not in str(err.value)
    preset("demo").resolved().validate()  # the preset itself passes
