"""The planner's pace from the command line (``--pace``): it reaches ``run_planner`` and the fleet's planners, the
default is the results the planner had before, the study records it when not the default and a resumed study keeps
it; a bad value is one line."""

from __future__ import annotations

import csv
import io
import json
import shutil

import pytest

from discretizer.app.cli import main
from discretizer.transfer_config import TransferConfig
from tests.support import map_path, refused

ROOM = map_path("empty_room")
TRANSFER = ["transfer", "--map", ROOM, "--alpha", "1", "--gamma", "0", "--lam", "0", "--episodes", "1", "--steps",
            "12", "--noise", "mild", "--seed", "3", "--controllers", "planner"]
STUDY = ["study", "--rooms", "empty_room", "--controllers", "planner,bounce", "--seeds", "1", "--seconds", "15",
         "--no-videos", "--bootstrap", "50", "--quiet", "--workers", "1"]


def _planner_of(out) -> tuple[dict, dict]:
    record = json.loads((out / "result.json").read_text())
    return record, record["controllers"]["planner"]


@pytest.mark.slow
def test_transfer_pace_reaches_run_planner_and_the_default_is_run_planners_own(tmp_path):
    from discretizer.planner import run_planner
    from discretizer.prepare import room_setting

    runs = {}
    for name, extra in (("default", []), ("motors", ["--pace", "motors"])):
        assert main(TRANSFER + extra + ["--out", str(tmp_path / name)]) == 0
        runs[name] = _planner_of(tmp_path / name)
    (record, default), (motors_record, motors) = runs["default"], runs["motors"]
    assert record["config"]["pace"] == "cautious" and motors_record["config"]["pace"] == "motors"
    seconds = record["physics"]["time_s"]
    assert motors_record["physics"] == record["physics"]  # the agent's run is the same: only the planner's pace moved
    assert motors["path_length_m"] != default["path_length_m"] and motors["floor_curve"] != default["floor_curve"]

    # The planner beside the agent is run_planner on the agent's robot: at run_planner's own default pace without the
    # flag, and at the pace the flag names with it.
    start = room_setting(ROOM).start
    for pace, got in ((None, default), ("motors", motors)):
        kwargs = {} if pace is None else {"pace": pace}
        want = json.loads(json.dumps(run_planner(ROOM, seconds, 3, noise="mild", sensing="lidar", start=start,
                                                 **kwargs)))
        keys = ("cell_coverage", "floor_coverage", "path_length_m", "bumps", "floor_curve", "plan")
        assert {k: got[k] for k in keys} == {k: want[k] for k in keys}


@pytest.mark.slow
def test_a_room_of_planners_drives_at_the_fleets_pace():
    from discretizer.physics_fleet import run_planner_fleet

    default, cautious, motors = (run_planner_fleet(ROOM, 2, 15.0, 1, **kw) for kw in
                                 ({}, {"pace": "cautious"}, {"pace": "motors"}))
    strip = lambda m: json.dumps(m["record"], sort_keys=True)  # noqa: E731
    assert strip(default) == strip(cautious) != strip(motors)


@pytest.mark.slow
def test_a_planner_robot_beside_the_agent_drives_at_the_transfers_pace(tmp_path):
    robots = {}
    for name, extra in (("default", []), ("motors", ["--pace", "motors"])):
        argv = [*TRANSFER[:TRANSFER.index("--controllers")], "--controllers", "none", "--robots", "agent,planner"]
        assert main(argv + extra + ["--out", str(tmp_path / name)]) == 0
        robots[name] = json.loads((tmp_path / name / "result.json").read_text())["robots"]
    assert [r["kind"] for r in robots["motors"]] == ["agent", "planner"]
    assert robots["motors"][1]["path_length_m"] != robots["default"][1]["path_length_m"]


def test_a_bad_pace_is_one_line_naming_the_flag(tmp_path, capsys):
    refused(main, TRANSFER + ["--pace", "reckless", "--out", tmp_path / "t"], capsys, "--pace", "reckless",
            out=tmp_path / "t")
    refused(main, ["demo", "--pace", "reckless", "--out", tmp_path / "d"], capsys, "--pace", out=tmp_path / "d")
    refused(main, STUDY + ["--pace", "reckless", "--out", tmp_path / "s"], capsys, "--pace", out=tmp_path / "s")
    from basekit.errors import InputError

    with pytest.raises(InputError, match="--pace"):  # a config built in code is held to the flag's choices
        TransferConfig(map=ROOM, alpha=1.0, gamma=0.0, lam=0.0, pace="reckless").validate()


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    root = tmp_path_factory.mktemp("pace")
    for name, extra in (("default", []), ("motors", ["--pace", "motors"])):
        assert main(STUDY + extra + ["--out", str(root / name)]) == 0
    return root


def _csv(folder) -> tuple[dict, list[dict]]:
    head, body = (folder / "study.csv").read_text().split("\n", 1)
    return json.loads(head[2:]), list(csv.DictReader(io.StringIO(body)))


@pytest.mark.slow
def test_the_study_records_a_pace_that_is_not_the_default(studies):
    header, rows = _csv(studies / "default")
    assert "pace" not in header and "pace" not in rows[0]  # the default study's files are as they were
    assert "pace" not in json.loads((studies / "default" / "study.json").read_text())["config"]
    m_header, m_rows = _csv(studies / "motors")
    assert m_header["pace"] == "motors"
    assert {r["controller"]: r["pace"] for r in m_rows} == {"planner": "motors", "bounce": ""}
    assert json.loads((studies / "motors" / "study.json").read_text())["config"]["pace"] == "motors"
    assert "planner pace motors" in (studies / "motors" / "summary.md").read_text()
    floor = {name: {r["controller"]: r["floor"] for r in rs} for name, rs in (("default", rows), ("motors", m_rows))}
    assert floor["motors"]["bounce"] == floor["default"]["bounce"]  # the pace is the planner's alone
    assert floor["motors"]["planner"] != floor["default"]["planner"]


@pytest.mark.slow
def test_a_resumed_study_keeps_its_pace_and_refuses_another(studies, tmp_path, capsys):
    for name, other in (("motors", "cautious"), ("default", "motors")):
        folder = tmp_path / name
        shutil.copytree(studies / name, folder)
        before = sorted((p.relative_to(folder), p.stat().st_mtime_ns) for p in folder.rglob("*"))
        assert main(["study", "--resume", str(folder), "--pace", other, "--workers", "1", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "pace" in err and str(folder) in err and "Traceback" not in err, err
        assert sorted((p.relative_to(folder), p.stat().st_mtime_ns) for p in folder.rglob("*")) == before
    same = tmp_path / "motors_again"
    shutil.copytree(studies / "motors", same)
    assert main(["study", "--resume", str(same), "--pace", "motors", "--workers", "1", "--quiet"]) == 0
    assert _csv(same)[1] == _csv(studies / "motors")[1]


@pytest.mark.slow
def test_a_resumed_study_json_with_an_unknown_pace_is_refused(studies, tmp_path, capsys):
    folder = tmp_path / "edited"
    shutil.copytree(studies / "motors", folder)
    path = folder / "study.json"
    data = json.loads(path.read_text())
    data["config"]["pace"] = "reckless"
    path.write_text(json.dumps(data))
    assert main(["study", "--resume", str(folder), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{path}: config.pace" in err and "Traceback" not in err, err
