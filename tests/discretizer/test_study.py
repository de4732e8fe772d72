"""discretizer study: the same CSV for any number of workers, on Dask and after an interrupt; train once; bad input.

The studies are tiny (one or two rooms, two controllers, two seeds, seconds
of simulated time): what is tested is the machinery, not the figures.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from discretizer.app.cli import main
from tests.support import ROOT, map_path

TINY = ["study", "--rooms", "empty_room,room30_a", "--controllers", "fixed,bounce", "--seeds", "2", "--seconds", "12",
        "--no-videos", "--bootstrap", "200", "--quiet"]


def _body(folder) -> str:
    """The CSV below its header line (the header names the command, which says where it wrote)."""
    return (folder / "study.csv").read_text().split("\n", 1)[1]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "one"
    assert main(TINY + ["--workers", "1", "--out", str(out)]) == 0
    return out


def test_csv_has_a_header_a_row_per_run_and_curves(reference):
    text = (reference / "study.csv").read_text()
    header = json.loads(text.split("\n", 1)[0][2:])
    assert header["version"] and header["seeds"] == [0, 1] and header["command"][:2] == ["discretizer", "study"]
    import csv
    import io

    rows = list(csv.DictReader(io.StringIO(_body(reference))))
    assert len(rows) == 2 * 2 * 2
    assert [(r["room"], r["controller"], r["seed"]) for r in rows[:3]] == [
        ("empty_room", "fixed", "0"), ("empty_room", "fixed", "1"), ("empty_room", "bounce", "0")]
    for r in rows:
        curve = json.loads(r["curve"])
        assert len(curve) == 13  # a sample every simulated second, 0..12 s
        assert all(0 <= a <= b <= 1 for a, b in zip(curve, curve[1:]))  # covered floor never shrinks
        assert float(r["floor"]) == pytest.approx(curve[-1], abs=1e-5) and float(r["seconds"]) == 12
        assert float(r["auc"]) <= float(r["floor"])
    summary = json.loads((reference / "summary.json").read_text())
    assert {s["controller"] for s in summary["summary"]} == {"fixed", "bounce"}
    assert {(c["agent"], c["other"]) for c in summary["comparisons"]} == {("fixed", "bounce")}
    for name in ("coverage_empty_room.png", "coverage_room30_a.png"):
        assert (reference / name).read_bytes()[:4] == b"\x89PNG"


def test_the_summary_says_how_much_a_grid_agent_could_cover_at_most(reference):
    from discretizer.app.study_runs import room_limit

    summary = json.loads((reference / "summary.json").read_text())
    md = (reference / "summary.md").read_text()
    for room in ("empty_room", "room30_a"):
        ceiling = summary["rooms"][room]["grid_floor_ceiling"]
        assert ceiling == room_limit(map_path(room))["grid_floor_ceiling"]
        assert 0.8 < ceiling < 0.95  # the grid's moves leave strips a 0.30 m brush cannot reach in 0.40 m cells
        assert (f"- {room}: every N/E/S/W move between the free cells of the grid an agent can reach here sweeps "
                f"{ceiling:.2f} of the floor") in md


@pytest.mark.slow
def test_same_csv_for_two_workers_and_a_dask_cluster(reference, tmp_path):
    assert main(TINY + ["--workers", "2", "--out", str(tmp_path / "two")]) == 0
    assert _body(tmp_path / "two") == _body(reference)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
                                  processes=True) as cluster:
        assert main(TINY + ["--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "dask")]) == 0
    assert _body(tmp_path / "dask") == _body(reference)


def _start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "discretizer", *args], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
                            start_new_session=True)


@pytest.mark.slow
def test_ctrl_c_then_resume_gives_the_same_csv_without_redoing_runs(reference, tmp_path):
    out = tmp_path / "study"
    proc = _start(TINY[:-1] + ["--workers", "2", "--out", str(out)], tmp_path)
    t0 = time.monotonic()
    while not (out / "runs").is_dir() or len(list((out / "runs").glob("*.json"))) < 2:
        assert proc.poll() is None and time.monotonic() - t0 < 120, "the study ended before it could be interrupted"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C at the terminal: the whole group
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    last = err.strip().splitlines()[-1]
    assert "Traceback" not in err and "--resume" in last and str(out) in last
    kept = {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}
    assert 2 <= len(kept) < 8 and not (out / "study.csv").exists()
    assert not [n for _, _, names in os.walk(out) for n in names if n.endswith(".tmp")]
    assert main(["study", "--resume", str(out), "--workers", "1", "--quiet"]) == 0
    assert _body(out) == _body(reference)
    for name, data in kept.items():  # finished runs were kept, not redone
        assert (out / "runs" / name).read_bytes() == data
    summary = json.loads((out / "summary.json").read_text())
    assert summary["timing"]["ran"] == 8 - len(kept)


@pytest.mark.slow
def test_each_grid_agent_is_trained_once_per_room_policy_and_seed(tmp_path, monkeypatch):
    import discretizer.app.study as study

    calls = []
    real = study.train_policy

    def counting(job):
        calls.append((job.room, job.policy, job.seed))
        return real(job)

    monkeypatch.setattr(study, "train_policy", counting)
    out = tmp_path / "study"
    args = ["study", "--rooms", "empty_room", "--controllers", "fixed,fixed+online,bounce", "--sensing", "lidar,oracle",
            "--robots", "1,2", "--seeds", "2", "--seconds", "4", "--no-videos", "--bootstrap", "50", "--quiet",
            "--workers", "1", "--out", str(out)]
    assert main(args) == 0
    assert sorted(calls) == [("empty_room", "fixed", 0), ("empty_room", "fixed", 1)]
    runs = [json.loads(p.read_text()) for p in sorted((out / "runs").glob("*.json"))]
    assert len(runs) == 3 * 2 * 2 * 2
    used = {r["agent"] for r in runs if r["agent"]}
    assert len(used) == 2 and sorted(p.stem for p in (out / "agents").glob("*.npz")) == sorted(used)
    # frozen and learning online, lidar and oracle, one robot and two: 8 runs per trained agent
    assert sorted(sum(r["agent"] == k for r in runs) for k in used) == [8, 8]
    import csv
    import io

    rows = list(csv.DictReader(io.StringIO(_body(out))))
    score = {(r["controller"], r["sensing"], r["robots"], r["seed"]): r["train_score"] for r in rows}
    frozen = {k[1:]: v for k, v in score.items() if k[0] == "fixed"}
    online = {k[1:]: v for k, v in score.items() if k[0] == "fixed+online"}
    assert frozen == online and len(set(frozen.values())) == 2


def _write_study_json(folder, **changes):
    path = folder / "study.json"
    data = json.loads(path.read_text())
    data.update(changes)
    path.write_text(json.dumps(data))


@pytest.mark.parametrize("extra, field", [
    (["--rooms", "nowhere"], "--rooms"),
    (["--rooms", "empty_room,empty_room"], "--rooms"),
    (["--controllers", "fixed,zigzag"], "--controllers"),
    (["--sensing", "sonar"], "--sensing"),
    (["--robots", "3"], "--robots"),
    (["--seeds", "0"], "--seeds"),
    (["--seeds", "99999999"], "--seeds"),
    (["--seconds", "0"], "--seconds"),
    (["--seconds", "1e12"], "--seconds"),
    (["--time-factor", "0"], "--time-factor"),
    (["--time-factor", "nan"], "--time-factor"),
    (["--noise", "storm"], "--noise"),
    (["--episodes", "0"], "--episodes"),
    (["--compare", "fixed:planet"], "--compare"),
    (["--metrics", "speed"], "--metrics"),
])
def test_bad_flags_are_one_line_and_write_nothing(tmp_path, capsys, extra, field):
    out = tmp_path / "out"
    assert main(["study", *extra, "--out", str(out), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and "Traceback" not in err, err
    assert not out.exists()


def test_a_resume_folder_of_another_study_or_version_is_refused_in_one_line(reference, tmp_path, capsys):
    import shutil

    cases = []
    not_a_study = tmp_path / "ablation"
    not_a_study.mkdir()
    (not_a_study / "ablation.csv").write_text("a,b\n")
    cases.append((not_a_study, [], "study.json"))
    other_kind = tmp_path / "other_kind"
    shutil.copytree(reference, other_kind)
    _write_study_json(other_kind, format="neuromod-ablation/1")
    cases.append((other_kind, [], "format"))
    old = tmp_path / "old"
    shutil.copytree(reference, old)
    _write_study_json(old, version="0.0.1")
    cases.append((old, [], "version"))
    other = tmp_path / "other"
    shutil.copytree(reference, other)
    cases.append((other, ["--seeds", "3"], "seeds"))
    for folder, flags, field in cases:
        before = sorted((p.relative_to(folder), p.stat().st_mtime_ns) for p in folder.rglob("*"))
        assert main(["study", "--resume", str(folder), *flags, "--workers", "1", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and field in err and str(folder) in err and "Traceback" not in err, err
        assert sorted((p.relative_to(folder), p.stat().st_mtime_ns) for p in folder.rglob("*")) == before


@pytest.mark.parametrize("target, edit, field", [
    ("study.json", lambda d: d["config"].update(seeds="x"), "config.seeds"),
    ("study.json", lambda d: d["config"].update(rooms=5), "config.rooms"),
    ("study.json", lambda d: d["config"].update(noise="loud"), "config.noise"),
    ("study.json", lambda d: d.pop("config"), "config"),
    ("study.json", lambda d: d.update(digest="0" * 16), "digest"),
    ("study.json", lambda d: d.update(runs=3), "runs"),
    ("study.json", lambda d: d.update(extra=1), "extra"),
    ("runs/00000.json", lambda d: d["record"].update(floor=["x"]), "record.floor"),
    ("runs/00000.json", lambda d: d["record"]["curve"]["bumps"].pop(), "record.curve.bumps"),
    ("runs/00000.json", lambda d: d["record"].update(time_to_90_s="soon"), "record.time_to_90_s"),
    ("runs/00000.json", lambda d: d.update(cpu_s="x"), "cpu_s"),
    ("runs/00000.json", lambda d: d.update(cells=5), "cells"),
    ("runs/00000.json", lambda d: d.pop("wall_s"), "wall_s"),
    ("runs/00000.json", lambda d: d.update(agent="x"), "agent"),
    ("runs/00000.json", lambda d: d.update(index="0"), "index"),
])
def test_a_resumed_study_checks_every_field_it_reads(reference, tmp_path, capsys, target, edit, field):
    import shutil

    folder = tmp_path / "edited"
    shutil.copytree(reference, folder)
    path = folder / target
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))
    before = sorted((p.relative_to(folder), p.stat().st_mtime_ns) for p in folder.rglob("*"))
    assert main(["study", "--resume", str(folder), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path}: {field}" in err and "Traceback" not in err, err
    assert sorted((p.relative_to(folder), p.stat().st_mtime_ns) for p in folder.rglob("*")) == before


def test_a_new_study_refuses_a_folder_that_holds_one(reference, capsys):
    before = (reference / "study.csv").read_bytes()
    assert main(TINY + ["--workers", "1", "--out", str(reference)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--resume" in err and "--out" in err
    assert (reference / "study.csv").read_bytes() == before


@pytest.mark.slow
def test_the_planner_is_one_of_the_study_controllers(tmp_path):
    """'planner' (the bridge registry's) is a study controller of its own kind, in the default list; two planner
    robots split one plan of the room, so at the same time they cover more floor than one."""
    import csv
    import io

    from discretizer.app.study import catalogue, default_controllers

    assert catalogue()["planner"].kind == "planner" and "planner" in default_controllers()
    out = tmp_path / "study"
    assert main(["study", "--rooms", "empty_room", "--controllers", "fixed,planner", "--robots", "1,2", "--seeds", "1",
                 "--seconds", "40", "--no-videos", "--bootstrap", "50", "--quiet", "--workers", "1",
                 "--out", str(out)]) == 0
    rows = [r for r in csv.DictReader(io.StringIO(_body(out))) if r["controller"] == "planner"]
    assert [(r["kind"], r["robots"]) for r in rows] == [("planner", "1"), ("planner", "2")]
    for r in rows:
        curve = json.loads(r["curve"])
        assert len(curve) == 41 and all(0 <= a <= b <= 1 for a, b in zip(curve, curve[1:]))
    one, two = (float(r["floor"]) for r in rows)
    assert 0.1 < one < two
    summary = json.loads((out / "summary.json").read_text())
    assert ("fixed", "planner") in {(c["agent"], c["other"]) for c in summary["comparisons"]}


def test_the_beyond_paper_agent_is_a_study_controller_on_its_own_state(tmp_path):
    """'nearest-dirt' trains on the grid with the nearest-dirt state (beyond the paper) and drives the physical robot
    on the same state, built from its own belief; it is in the default list and compared like every agent."""
    import numpy as np

    from discretizer.app.study import NEAREST_DIRT_POLICY, agent_spec, catalogue, default_controllers
    from neuromod.nearest_dirt import NEAREST_DIRT, n_states

    assert catalogue()[NEAREST_DIRT_POLICY].kind == "agent" and NEAREST_DIRT_POLICY in default_controllers()
    assert agent_spec(NEAREST_DIRT_POLICY).state == NEAREST_DIRT and agent_spec("fixed").state == "paper"
    assert agent_spec(NEAREST_DIRT_POLICY).describe() != agent_spec("fixed").describe()  # trained apart
    out = tmp_path / "study"
    assert main(["study", "--rooms", "empty_room", "--controllers", "nearest-dirt,fixed,bounce", "--seeds", "1",
                 "--seconds", "15", "--episodes", "2", "--steps", "20", "--no-videos", "--bootstrap", "50",
                 "--quiet", "--workers", "1", "--out", str(out)]) == 0
    (nd,) = list((out / "agents").glob("*__nearest-dirt__*.npz"))
    (paper,) = list((out / "agents").glob("*__fixed__*.npz"))
    assert np.load(nd)["Q"].shape == (n_states(NEAREST_DIRT), 4) and np.load(paper)["Q"].shape == (6561, 4)
    assert "nearest-dirt" in _body(out)
    summary = json.loads((out / "summary.json").read_text())
    assert ("nearest-dirt", "bounce") in {(c["agent"], c["other"]) for c in summary["comparisons"]}
