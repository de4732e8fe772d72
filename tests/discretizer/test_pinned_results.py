"""Pinned scores of training, Table II, the ablation and the physics transfers: nothing may change a result.

PINNED REGRESSION VALUES, measured by running these very calls on commit 27ceed0
(a detached checkout, ``PYTHONPATH`` pointing at it) on the project's 2-core
container; the lidar transfer's floor coverage is the value of the localiser
as it is (CHANGELOG.md says when and why it moved). Same seed, same result: if
one of them moves, a change altered training, the GRN, the scenarios, the
rasteriser, the sensing, the primitives or the physics.
"""

import json

import pytest

from basekit.assets import genome_path, map_path
from discretizer.transfer_config import TransferConfig
from discretizer.app.transfer import transfer
from neuromod.evolution import modulation_of
from neuromod.grn import genome_from_dict
from neuromod.maps import random_map
from neuromod.sweep import Job, World, evaluate
from neuromod.training import TrainConfig, train_agent
from tests.support import unnamed_coverage_keys

EXACT = 1e-12
SMALL = TrainConfig(episodes=20, steps=100)


GENOME = genome_path("best_obstacles30.json")


def _genome():
    return genome_from_dict(json.loads(GENOME.read_text()))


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
    spec = dict(alpha=1.0, gamma=0.1, lam=1.0) if agent == "fixed" else dict(genome=str(GENOME))
    r = transfer(TransferConfig(map=str(map_path(f"{room}.yaml")), **spec, episodes=20, steps=30, seed=4,
                                controllers=("bounce",), sensing=sensing, noise="mild"))
    got = {"train_score": r["train_score"], "grid": r["grid"]["cell_coverage"], "physics": r["physics"]["cell_coverage"],
           "floor": r["physics"]["floor_coverage"], "time_s": r["physics"]["time_s"],
           "bounce": r["controllers"]["bounce"]["cell_coverage"], "blocked": r["blocked"],
           "actions": "".join("NESW"[a] for a in r["actions"])}
    assert got["actions"] == pinned["actions"] and got["blocked"] == pinned["blocked"]
    for key in ("train_score", "grid", "physics", "floor", "time_s", "bounce"):
        assert got[key] == pytest.approx(pinned[key], rel=EXACT), key
    assert r["primitive_success_rate"] == 1.0


# Pinned on commit 33e11eb, before the one transfer config and the prepare step (issue 18): the demo preset
# (its oracle run on the same agent), a small transfer table with fleet rows, and kidnap trials, run through the
# command line as users run them. The reuse of one prepared agent across runs must not move any of them.
# Floor fractions are over the reachable floor (robotsim.metrics.reachable_floor); provenance: CHANGELOG.md.
DEMO_PIN = {"train_score": 0.11857142857142858, "physics": 0.14285714285714285, "floor": 0.07577922830327141,
            "time_s": 33.0, "grid": 0.14285714285714285, "actions": "SWWEWWWNESEEN", "bounce": 0.21428571428571427,
            "wall": 0.11764705882352941, "oracle_physics": 0.14285714285714285,
            "oracle_floor": 0.07620408636205632, "oracle_actions": "SWWEWWWNESEEN"}
TABLE_PIN = [(0.043478260869565216, 0.0021166359435279046, 16.2), (0.043478260869565216, 0.0021166359435279046, 16.2),
             (0.043478260869565216, 0.0024374861848701756, 16.0), (0.043478260869565216, 0.0024374861848701756, 16.0)]
TABLE_CONTROLLERS_PIN = [{"bounce": 0.028985507246376812, "spiral": 0.0, "wall": 0.08695652173913043,
                          "boustrophedon": 0.028985507246376812}, {},
                         {"bounce": 0.028985507246376812, "spiral": 0.0, "wall": 0.028985507246376812,
                          "boustrophedon": 0.0}, {}]
FLEET_PIN = [(1, False, 0.043478260869565216, 0.0412568306010929, 10),
             (2, False, 0.11764705882352941, 0.10417642466822795, 17),
             (2, True, 0.11764705882352941, 0.10417642466822795, 17),
             (1, False, 0.043478260869565216, 0.04172521467603435, 10),
             (2, False, 0.11764705882352941, 0.10441061670569868, 17),
             (2, True, 0.11764705882352941, 0.10441061670569868, 17)]


def _actions(record) -> str:
    return "".join("NESW"[a] for a in record["actions"])


def _close(got, pinned):
    assert len(got) == len(pinned)
    for g, p in zip(got, pinned):
        assert g == pytest.approx(p, rel=EXACT)


@pytest.mark.slow
def test_the_demo_preset_and_its_oracle_upper_bound(tmp_path):
    from discretizer.app.cli import main

    out = tmp_path / "demo"
    assert main(["demo", "--steps", "12", "--out", str(out), "--video", str(tmp_path / "demo.mp4")]) == 0
    r, o = (json.loads((out / name).read_text()) for name in ("result.json", "oracle.json"))
    assert _actions(r) == DEMO_PIN["actions"] and _actions(o) == DEMO_PIN["oracle_actions"]
    got = {"train_score": r["train_score"], "physics": r["physics"]["cell_coverage"],
           "floor": r["physics"]["floor_coverage"], "time_s": r["physics"]["time_s"], "grid": r["grid"]["cell_coverage"],
           "bounce": r["controllers"]["bounce"]["cell_coverage"], "wall": r["controllers"]["wall"]["floor_coverage"],
           "oracle_physics": o["physics"]["cell_coverage"], "oracle_floor": o["physics"]["floor_coverage"]}
    for key, value in got.items():
        assert value == pytest.approx(DEMO_PIN[key], rel=EXACT), key
    assert o["train_score"] == r["train_score"] and o["config"]["sensing"] == "oracle"
    assert not unnamed_coverage_keys(r) and not unnamed_coverage_keys(o)
    assert r["config"]["noise"] == "realistic" and r["config"]["genome"].endswith("best_obstacles30.json")


@pytest.mark.slow
def test_a_small_transfer_table_with_fleet_rows(tmp_path):
    from discretizer.app.cli import main

    out = tmp_path / "table"
    assert main(["transfer-table", "--maps", str(map_path("room30_b.yaml")), "--noises", "none,mild", "--sensings",
                 "lidar", "--episodes", "2", "--steps", "10", "--robots", "1,2", "--workers", "1", "--quiet",
                 "--out", str(out)]) == 0
    t = json.loads((out / "table.json").read_text())
    assert not unnamed_coverage_keys(t)
    _close([(row["physics_cell_coverage"], row["localisation_error_mean_m"], row["time_s"]) for row in t["rows"]],
           TABLE_PIN)
    assert [row["grid_cell_coverage"] for row in t["rows"]] == [row["physics_cell_coverage"] for row in t["rows"]]
    assert [row["controllers_cell_coverage"] for row in t["rows"]] == TABLE_CONTROLLERS_PIN
    fleet = [(f["robots"], f["share_dirt_map"], f["cell_coverage"], f["floor_coverage"], f["primitives"])
             for f in t["fleet_rows"]]
    assert [f[:2] + f[4:] for f in fleet] == [f[:2] + f[4:] for f in FLEET_PIN]
    _close([f[2:4] for f in fleet], [f[2:4] for f in FLEET_PIN])


@pytest.mark.slow
def test_kidnap_trials(tmp_path):
    from discretizer.app.cli import main

    out = tmp_path / "kidnap"
    assert main(["kidnap-table", "--maps", str(map_path("room30_a.yaml")), "--trials", "2", "--steps", "14",
                 "--kidnap-at", "4", "--quiet", "--out", str(out)]) == 0
    kidnap = json.loads((out / "kidnap.json").read_text())
    row = kidnap["rows"][0]
    assert not unnamed_coverage_keys(kidnap)
    assert row["recovered"] == 2 and row["primitives_to_recover"] == [1, 6]
    assert [t["recoveries"] for t in row["trials"]] == [3, 6]
    _close(row["trials"][0]["to"], [0.9338133317053797, 2.7125559119010543, -1.0303789974655029])


# Pinned on commit 33e11eb (before the changing worlds of issue 19), by running these calls there:
# with every new option off, Table II and the static ablation must not move by a bit.
TABLE2_QUICK = {
    (0, "RL"): (0.9443771043771044, 0.49479166666666674), (0, "GRN"): (0.973939393939394, 0.49891666666666673),
    (30, "RL"): (0.499903381642512, 0.5080416666666666), (30, "GRN"): (0.7237681159420291, 0.5292916666666666),
}
TABLE2_QUICK_HELD_OUT = {
    (0, "RL"): (0.9265993265993266, 0.49091666666666667), (0, "GRN"): (0.9655218855218856, 0.4972916666666667),
    (30, "RL"): (0.4764251207729469, 0.5014166666666667), (30, "GRN"): (0.7323671497584541, 0.5240416666666667),
}


def _digest(value) -> str:
    import hashlib

    return hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()


def test_table2_quick(tmp_path, capsys):
    from neuromod.cli import main

    assert main(["table2", "--out", str(tmp_path), "--quick", "--workers", "1", "--quiet"]) == 0
    capsys.readouterr()
    data = json.loads((tmp_path / "table2.json").read_text())
    assert {(r["obstacles"], r["type"]): (r["train_mean"], r["test_mean"]) for r in data["rows"]} == TABLE2_QUICK
    assert {(r["obstacles"], r["type"]): (r["train_mean"], r["test_mean"])
            for r in data["held_out"]["rows"]} == TABLE2_QUICK_HELD_OUT
    assert _digest(data["per_seed"]) == "ff9bf95a610f9b03c66250836d786f7cc335567b70804022aed116e1935f17db"
    assert _digest(data["held_out"]["per_seed"]) == "4ee6b7483256e6e3989822b773eb37fa5f3dcd40ac7e4806a5c8f51990eccab0"


def test_static_ablation_on_a_tiny_budget(tmp_path):
    from neuromod.ablation import Setting, load_genomes, run_ablation
    from neuromod.parallel import InlineExecutor

    genomes = load_genomes([str(GENOME)])
    res = run_ablation(genomes, [Setting(World(30)), Setting(World(15, wrap=False))],
                       TrainConfig(episodes=10, steps=100), [5000, 5001, 5002], [6000], tmp_path,
                       InlineExecutor(), seed=0, n_boot=200, progress=False)
    by = {(r["setting"], r["seed"], r["agent"]): (r["train_score"], r["test_score"]) for r in res["rows"]}
    assert by[("obstacles30_torus", 5000, "dynamic")] == (0.40869565217391307, 0.49654166666666666)
    assert by[("obstacles30_torus", 5000, "frozen_mean")] == (0.19420289855072465, 0.48791666666666667)
    assert by[("obstacles15_walled", 5002, "shuffled")] == (0.3273809523809524, 0.4950416666666667)
    assert by[("obstacles15_walled", 5001, "extended_grid_best")] == (0.3619047619047619, 0.49241666666666667)
    assert _digest(res["rows"]) == "a9f176520531faf7db96a7be39402614ea2ce70f6013b03dd8914736ba40ee84"
