"""One name per coverage score: every record beside a physics record says whether it counts cells or floor.

``cell_coverage`` (``basekit.cells.CELL_COVERAGE``): the cells dirty at the start that are clean now, the paper's
score, on the grid and in physics; ``floor_coverage`` (``robotsim.metrics.FLOOR_COVERAGE``): the reachable floor
the brush passed over. The grid's and the physics' environments report the cell score under one key, so one reader
(``discretizer.app.transfer.run_agent``) serves both; robotsim's records and the bridge's never say a bare
"coverage", and the transfer record's curves say what they sample (the agent's ``cell_curve``, a controller's
``floor_curve``). neuromod's own training records (``neuromod multi``'s per-episode history), which hold only
cells and never sit beside a physics record, keep the paper's word.
"""

import ast

from basekit.cells import CELL_COVERAGE
from robotsim.metrics import FLOOR_COVERAGE
from tests.support import ROOT, map_path, unnamed_coverage_keys

# Every module whose records may sit beside a physics record: the bridge, robotsim, the tools, the grid's
# environments (the physics environments' twins).
CHECKED = [*(ROOT / "basekit").rglob("*.py"), *(ROOT / "robotsim").rglob("*.py"),
           *(ROOT / "discretizer").rglob("*.py"), *(ROOT / "tools").rglob("*.py"),
           *(ROOT / "neuromod").glob("env_*.py")]


def test_the_grid_and_the_physics_environments_name_the_cell_score_alike():
    from discretizer.env_physics import PhysicsCoverageEnv
    from neuromod.env_dynamic import DynamicGridCoverageEnv
    from neuromod.env_grid import GridCoverageEnv
    from neuromod.moving_cells import MovingCells

    infos = {}
    for name, env in (("grid", GridCoverageEnv(map_path("room30_a"), max_steps=3)),
                      ("dynamic", DynamicGridCoverageEnv(MovingCells([], 0.4, 1.0), grid_map=map_path("room30_a"))),
                      ("physics", PhysicsCoverageEnv(map_path("room30_a"), sensing="oracle", max_steps=3))):
        env.reset(seed=0, options={"start": (9, 0)})
        infos[name] = env.step(1)[4]
    for name, info in infos.items():
        assert 0 <= info[CELL_COVERAGE] <= 1 and not unnamed_coverage_keys(info), name
    assert 0 < infos["physics"][FLOOR_COVERAGE] < 1 and FLOOR_COVERAGE not in infos["grid"]


def test_the_multi_robot_environments_name_the_rooms_cell_score_alike():
    from discretizer.env_multi_physics import MultiPhysicsCoverageEnv
    from neuromod.env_multi import MultiGridCoverageEnv

    for env in (MultiGridCoverageEnv(n_robots=2, max_steps=2), MultiPhysicsCoverageEnv(n_robots=2, max_steps=1)):
        env.reset(seed=3)
        infos = env.step({a: 1 for a in env.agents})[4]
        for info in infos.values():
            assert 0 <= info["room_cell_coverage"] <= 1 and not unnamed_coverage_keys(info)


def test_robotsims_records_name_the_floor():
    from robotsim import Pose
    from robotsim.controllers import make_controller
    from robotsim.episode import run_episode
    from robotsim.fleet import fleet_metrics, make_fleet
    from robotsim.room import load_room

    room = load_room(map_path("empty_room"))
    episode = run_episode(room, make_controller("bounce"), 5.0, seed=1).to_dict()
    assert 0 < episode[FLOOR_COVERAGE] < 1 and not unnamed_coverage_keys(episode)
    world, robots = make_fleet(room, starts=[Pose(1.0, 1.0, 0.0), Pose(2.0, 2.0, 0.0)])
    for driver, _ in robots:
        driver.command(0.2, 0.2)
    world.step(60)
    m = fleet_metrics(world)
    assert m[FLOOR_COVERAGE] > max(r[FLOOR_COVERAGE] for r in m["robots"]) > 0 and not unnamed_coverage_keys(m)


def _bare_keys(text: str, name: str) -> list[str]:
    """Where the module ``text`` (called ``name``) writes or reads a record key with "coverage" in it that names
    neither cells nor floor: a dict literal's key, a subscript, ``.get``/``.pop``/``.setdefault``'s key, a keyword
    argument."""
    def unnamed(text) -> bool:
        return (isinstance(text, str) and "coverage" in text and CELL_COVERAGE not in text
                and FLOOR_COVERAGE not in text and " " not in text and "." not in text)

    found = []
    for node in ast.walk(ast.parse(text, name)):
        keys = []
        if isinstance(node, ast.Dict):
            keys = node.keys
        elif isinstance(node, ast.Subscript):
            keys = [node.slice]
        elif isinstance(node, ast.Call):
            if isinstance(node.func, ast.Attribute) and node.func.attr in ("get", "pop", "setdefault") and node.args:
                keys = [node.args[0]]
            found += [f"{name}:{node.lineno} {k.arg}=" for k in node.keywords if unnamed(k.arg)]
        found += [f"{name}:{node.lineno} {k.value!r}" for k in keys
                  if isinstance(k, ast.Constant) and unnamed(k.value)]
    return found


def test_no_module_beside_physics_keys_a_record_with_a_bare_coverage():
    assert len(CHECKED) > 100
    assert [hit for path in CHECKED
            for hit in _bare_keys(path.read_text(encoding="utf-8"), str(path.relative_to(ROOT)))] == []


def test_the_checks_find_a_bare_coverage_key():
    probe = ('r = {"coverage": 1, "floor_coverage": 2, "room_cell_coverage": 3}\n'
             'x = r["room_coverage"] + r.get("coverage")\nf(coverage=r["cell_coverage"], name="coverage.png")\n')
    assert sorted(_bare_keys(probe, "probe")) == ["probe:1 'coverage'", "probe:2 'coverage'",
                                                  "probe:2 'room_coverage'", "probe:3 coverage="]
    assert unnamed_coverage_keys({"a": [{"coverage": 1}], "cell_coverage": 0, "b": {"grid_coverage": 2},
                                  "c": {"curve": [0.1, 0.2]}, "record": {"curve": {"floor": [0.1], "cells": [0.2]}},
                                  "cell_curve": [0.5]}) == ["a[0].coverage", "b.grid_coverage", "c.curve"]
