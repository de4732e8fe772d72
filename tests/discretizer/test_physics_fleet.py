"""Several vacuums with minds of their own: lockstep agents, shared dirt maps, the PettingZoo physics environment."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from discretizer.transfer_config import TransferConfig
from discretizer.env_multi_physics import MultiPhysicsCoverageEnv
from discretizer.physics_fleet import FleetSpec, PhysicsFleet
from discretizer.prepare import AgentSpec, prepare
from discretizer.app.transfer import transfer
from neuromod.agent import SarsaAgent
from neuromod.grid import ADJACENT_DIGIT
from tests.support import map_path, refused, unnamed_coverage_keys

FURNISHED = map_path("furnished")
SPEC = AgentSpec(params=(0.1, 0.9, 0.7))
LONE = TransferConfig(map=FURNISHED, alpha=0.1, gamma=0.9, lam=0.7, episodes=2, steps=6, seed=3, noise="realistic",
                      controllers=())
# A regression pin of the lone transfer: the states and actions as measured on commit 298474c (before the fleet
# code), the floor coverage as the localiser gives it (CHANGELOG.md: when and why it moved).
PINNED_STATES = [3526, 3603, 2902, 3594, 3594, 2902, 697]
PINNED_ACTIONS = [2, 1, 3, 2, 1, 1, 3]
PINNED_FLOOR_COVERAGE = 0.040516009424124214  # of the reachable floor (robotsim.metrics.reachable_floor)


@pytest.fixture(scope="module")
def trained():
    return prepare(LONE)


def _run(trained, kinds, share=False, steps=6, seconds=None, targets=False):
    fleet = PhysicsFleet(trained.room, FleetSpec(kinds, share, targets), noise="realistic", max_steps=steps)
    first = fleet.reset(3, trained.start)
    agents = {i: SarsaAgent(trained.Q, params=SPEC.params_source(), learn=False) for i in fleet.envs}
    uniforms = {i: trained.uniforms if i == 0 else np.random.default_rng(i).random((steps + 1, 2)) for i in agents}
    return fleet, fleet.run_agents(agents, steps, uniforms, first, seconds=seconds)


def test_a_fleet_of_one_is_the_lone_transfer_run_as_before(trained):
    r = transfer(LONE)
    assert r["states"] == PINNED_STATES and r["actions"] == PINNED_ACTIONS
    assert r["physics"]["floor_coverage"] == PINNED_FLOOR_COVERAGE
    fleet, runs = _run(trained, ("agent",))
    assert runs[0]["states"] == PINNED_STATES and runs[0]["actions"] == PINNED_ACTIONS
    assert fleet.metrics()["floor_coverage"] == PINNED_FLOOR_COVERAGE


def test_two_agents_and_a_controller_share_the_room_on_one_clock(trained):
    fleet, runs = _run(trained, ("agent", "agent", "bounce"))
    assert set(runs) == {0, 1}
    for run in runs.values():
        assert len(run["primitives"]) == 6 and len(run["states"]) == 7
    m = fleet.metrics()
    assert len(m["robots"]) == 3 and [r["kind"] for r in m["robots"]] == ["agent", "agent", "bounce"]
    assert m["robots"][2]["path_length_m"] > 0.5  # the controller drove while the agents did
    assert m["floor_coverage"] > max(r["floor_coverage"] for r in m["robots"])
    # Each agent's primitives took their own time; the room's clock is the slowest agent's.
    ends = [sum(p.time_s for p, _, _ in run["primitives"]) for run in runs.values()]
    assert fleet.world.time >= max(ends) - 0.1
    # Same seed, same room.
    fleet2, runs2 = _run(trained, ("agent", "agent", "bounce"))
    assert runs2[1]["states"] == runs[1]["states"] and fleet2.metrics() == m


def test_a_shared_dirt_map_tells_each_robot_what_the_other_cleaned(trained):
    fleet, _ = _run(trained, ("agent", "agent"), share=True, steps=4)
    a, b = fleet.envs[0].belief, fleet.envs[1].belief
    assert a.field is b.field
    alone, _ = _run(trained, ("agent", "agent"), share=False, steps=4)
    own = [alone.envs[i].belief.cell_dirt() for i in (0, 1)]
    # Each robot alone believes dirty what only the other cleaned; the shared map knows both.
    assert (a.cell_dirt() <= np.minimum(own[0], own[1]) + 1e-12).all()
    assert (a.cell_dirt() < own[0] - 0.05).any() and (a.cell_dirt() < own[1] - 0.05).any()


def test_a_teammates_target_cell_shows_obstructed_to_the_other_robot(trained):
    from basekit.cells import DIRTY, MOVES, OBSTRUCTED

    fleet = PhysicsFleet(trained.room, FleetSpec(("agent", "agent"), True, True), noise="realistic", max_steps=4)
    fleet.reset(3, trained.start)
    first, second = fleet.envs[0], fleet.envs[1]
    row, col = second.percept.cell
    # A dirty cell next to robot 1, and robot 0 heading for it as well.
    action = next(a for a, (dr, dc) in enumerate(MOVES) if second.percept.cells[row + dr, col + dc] == DIRTY)
    target = (row + MOVES[action][0], col + MOVES[action][1])
    fleet.heading[0] = (first.percept.cell, target)
    assert fleet.claims(1) == [first.percept.cell, target] and fleet.claims(0) == []
    seen = second._perceive()
    assert seen.cells[target] == OBSTRUCTED and seen.view[ADJACENT_DIGIT[action]] == OBSTRUCTED
    assert seen.cells[row, col] != OBSTRUCTED and seen.cells[first.percept.cell] == OBSTRUCTED
    assert first._perceive().cells[target] == DIRTY  # its own target stays dirty to robot 0
    second.claimed = None
    assert second._perceive().cells[target] == DIRTY


def test_shared_targets_run_the_same_for_a_seed(trained):
    fleet, runs = _run(trained, ("agent", "agent"), share=True, steps=4, targets=True)
    again, runs2 = _run(trained, ("agent", "agent"), share=True, steps=4, targets=True)
    assert runs2[1]["states"] == runs[1]["states"] and runs2[0]["actions"] == runs[0]["actions"]
    assert again.metrics() == fleet.metrics() and set(fleet.heading) == {0, 1}


@pytest.mark.parametrize("extra", [[], ["--robots", "2"]])
def test_transfer_refuses_shared_targets_without_a_shared_dirt_map(tmp_path, capsys, extra):
    from discretizer.app.cli import main

    refused(main, ["transfer", "--map", map_path("empty_room"), "--alpha", "0.1", "--gamma", "0.9", "--lam", "0.7",
                   *extra, "--share-targets", "--out", tmp_path / "bad"], capsys, "--share-targets",
            out=tmp_path / "bad")


def test_a_time_budget_stops_the_room_mid_primitive(trained):
    fleet, runs = _run(trained, ("agent", "agent"), steps=50, seconds=4.0)
    assert fleet.world.time == pytest.approx(4.0, abs=0.05)
    assert all(len(run["primitives"]) < 50 for run in runs.values())


@pytest.mark.parametrize("n", [1, 2])
def test_pettingzoo_parallel_api_on_the_physics_environment(n):
    parallel_api_test(MultiPhysicsCoverageEnv(n_robots=n, noise="mild", max_steps=3), num_cycles=3)


def test_the_physics_environment_rolls_out_identically_from_one_seed():
    def rollout():
        env = MultiPhysicsCoverageEnv(n_robots=2, room=FURNISHED, max_steps=3)
        obs, _ = env.reset(seed=4)
        trace = [obs]
        while env.agents:
            obs, rew, _, _, infos = env.step({a: k % 4 for k, a in enumerate(env.agents)})
            trace.append((obs, rew, infos["robot_1"]["room_cell_coverage"]))
        return trace

    assert rollout() == rollout()


def test_the_physics_environment_refuses_five_robots_and_bad_actions():
    from basekit.errors import InputError

    with pytest.raises(InputError, match="1 to 4 robots"):
        MultiPhysicsCoverageEnv(n_robots=5)
    env = MultiPhysicsCoverageEnv(n_robots=2, max_steps=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="no action for robot_1"):
        env.step({"robot_0": 0})
    with pytest.raises(ValueError, match="action must be"):
        env.step({"robot_0": 0, "robot_1": 7})


def test_same_time_rows_compare_two_robots_with_one_in_the_lone_robots_time():
    from discretizer.app.fleet_transfer import same_time_rows
    from discretizer.app.report import same_time_markdown

    config = TransferConfig(map=map_path("room30_b"), alpha=0.1, gamma=0.9, lam=0.7, episodes=2, steps=4,
                            seed=1, noise="mild", controllers=())
    lone = transfer(config)
    rows = same_time_rows(lone, config, [1, 2])
    assert [(r["robots"], r["share_dirt_map"]) for r in rows] == [(1, False), (2, False), (2, True)]
    for r in rows[1:]:  # the same time as the lone robot, more floor
        assert r["time_s"] == pytest.approx(rows[0]["time_s"], abs=0.05) and r["floor_coverage"] > rows[0]["floor_coverage"]
    assert same_time_markdown(rows).count("| room30_b | mild | lidar (mcl) |") == 3


def test_the_table_fleet_rows_with_shared_targets_add_a_row_whose_robots_share_them(tmp_path, capsys, monkeypatch):
    from discretizer.app import fleet_transfer as fleet_module
    from discretizer.app.cli import main
    from discretizer.app.report import same_time_markdown

    runs, real = [], fleet_module.fleet_transfer

    def spy(config, *args, **kwargs):
        runs.append((config.share_dirt_map, config.share_targets))
        return real(config, *args, **kwargs)

    monkeypatch.setattr(fleet_module, "fleet_transfer", spy)
    config = TransferConfig(map=map_path("room30_b"), alpha=0.1, gamma=0.9, lam=0.7, episodes=2, steps=4,
                            seed=1, noise="mild", controllers=())
    rows = fleet_module.same_time_rows(transfer(config), config, [2], share_targets=True)
    assert [(r["robots"], r["share_dirt_map"], r["share_targets"]) for r in rows] == [
        (1, False, False), (2, False, False), (2, True, False), (2, True, True)]
    assert runs == [(False, False), (True, False), (True, True)]
    assert same_time_markdown(rows).count("| 2 | shared, targets too |") == 1
    refused(main, ["transfer-table", "--maps", map_path("room30_b"), "--share-targets", "--out", tmp_path / "bad"],
            capsys, "--share-targets", out=tmp_path / "bad")


@pytest.mark.parametrize("bad", ["5", "1,x", "0", ""])
def test_transfer_table_refuses_bad_robot_counts_in_one_line(tmp_path, capsys, bad):
    from discretizer.app.cli import main

    refused(main, ["transfer-table", "--maps", map_path("room30_b"), "--robots", bad, "--out", tmp_path / "bad"],
            capsys, "--robots", out=tmp_path / "bad")


def test_transfer_with_several_robots_writes_their_figures_and_a_video_of_all(tmp_path, capsys):
    import json

    from discretizer.app.cli import main

    out, video = tmp_path / "run", tmp_path / "fleet.mp4"
    assert main(["transfer", "--map", map_path("room30_b"), "--alpha", "0.1", "--gamma", "0.9", "--lam", "0.7",
                 "--episodes", "2", "--steps", "3", "--robots", "agent,agent,bounce", "--starts", "9,2;0,9;5,0",
                 "--share-dirt-map",
                 "--video", str(video), "--speedup", "30", "--out", str(out)]) == 0
    r = json.loads((out / "result.json").read_text())
    assert [x["kind"] for x in r["robots"]] == ["agent", "agent", "bounce"] and r["share_dirt_map"]
    assert 0 < r["grid_cell_coverage"] <= 1 and not unnamed_coverage_keys(r)
    assert [x["start_cell"] for x in r["robots"]] == [[9, 2], [0, 9], [5, 0]]
    assert all(len(x["states"]) == 4 for x in r["robots"][:2])
    assert b"avc1" in video.read_bytes()
    assert "3 robots" in capsys.readouterr().out
    for flag, bad in (("--robots", ["agent,vacuum"]), ("--robots", ["bounce"]), ("--robots", ["5"]),
                      ("--robots", ["agent,agent,agent,agent,agent"]), ("--starts", ["2", "--starts", "8,4;8,4"]),
                      ("--starts", ["2", "--starts", "8,4"])):
        refused(main, ["transfer", "--map", map_path("room30_b"), "--alpha", "0.1", "--gamma", "0.9",
                       "--lam", "0.7", "--robots", *bad, "--out", tmp_path / "bad"], capsys, flag, out=tmp_path / "bad")


def _map_with_starts(tmp_path, starts, name="starts.yaml"):
    import yaml

    spec = yaml.safe_load(open(FURNISHED))
    spec["starts"] = starts
    path = tmp_path / name
    path.write_text(yaml.safe_dump(spec))
    return path


def test_a_fleet_starts_where_the_map_file_says_and_bad_starts_are_one_line_exit_2(tmp_path, capsys):
    import json

    from discretizer.app.cli import main

    good = _map_with_starts(tmp_path, [{"x": 2.2, "y": 0.6, "theta": 90}, {"x": 3.8, "y": 2.2}])
    args = ["--alpha", "0.1", "--gamma", "0.9", "--lam", "0.7", "--episodes", "1", "--steps", "2",
            "--controllers", "none", "--robots", "2"]
    assert main(["transfer", "--map", str(good), *args, "--out", str(tmp_path / "run")]) == 0
    r = json.loads((tmp_path / "run" / "result.json").read_text())
    assert [x["start_cell"] for x in r["robots"]] == [[8, 5], [4, 9]]
    capsys.readouterr()
    for starts, field in (([{"x": 2.2, "y": 0.6}, {"x": 2.4, "y": 0.7}], "starts[1]"),  # bodies overlap
                          ([{"x": 2.2, "y": 0.6}, {"x": 1.2, "y": 2.0}], "starts[1]"),  # on the sofa
                          ([{"x": 2.2, "y": 0.6}, {"x": 2.2}], "starts[1].y"),
                          ([{"x": 0.4 + 0.8 * i, "y": 0.6} for i in range(5)], "starts")):
        bad = _map_with_starts(tmp_path, starts, "bad.yaml")
        refused(main, ["transfer", "--map", bad, *args, "--out", tmp_path / "bad"], capsys, f"{bad}: {field}:",
                out=tmp_path / "bad")
    # More robots than the map gives starts for.
    refused(main, ["transfer", "--map", good, *args[:-1], "3", "--out", tmp_path / "bad"], capsys, f"{good}: starts:",
            out=tmp_path / "bad")
