"""neuromod ablation: the ablated parameter sources, the paired statistics, the command end to end."""

import csv
import io
import json

import numpy as np
import pytest

from neuromod.ablation import (
    ABLATIONS,
    GRNItem,
    Setting,
    ablate,
    compare_all,
    evaluate_item,
    exact_mean,
    holm,
    paired_stats,
    run_ablation,
)
from neuromod.evolution import CoverageTask, train_with_genome
from neuromod.grn import GRN, Genome, Protein, random_genome
from neuromod.parallel import InlineExecutor
from neuromod.sarsa import N_INPUT_STATES
from neuromod.sweep import World
from neuromod.training import TrainConfig

SMALL = TrainConfig(episodes=4, steps=60)


def _constant_genome() -> Genome:
    # enh == inh for every protein: E = I, so W = E - I = 0 and no concentration ever moves.
    kinds = ["input"] * 3 + ["output"] * 4 + ["regulatory"] * 3
    return Genome(1.3, 1.1, tuple(Protein(i * 3 % 32, (7 * i) % 32, (7 * i) % 32, k) for i, k in enumerate(kinds)))


def test_frozen_mean_of_a_constant_grn_is_the_dynamic_grn_exactly():
    genome = _constant_genome()
    grn = GRN(genome)
    assert not np.any(grn.W)
    setting = Setting(World(30))
    task = CoverageTask(setting.world, SMALL, 9)
    dynamic = train_with_genome(task, genome, record_params=True)
    assert np.all(dynamic.params_log == dynamic.params_log[0, 0])  # the outputs really are constant
    rows = {r["agent"]: r for r in evaluate_item(GRNItem(genome, "const", setting, SMALL, 9, (0, 1)))}
    for agent in ("frozen_mean", "per_state_mean", "shuffled"):
        assert rows[agent]["train_score"] == rows["dynamic"]["train_score"] == dynamic.train_score
        assert rows[agent]["test_score"] == rows["dynamic"]["test_score"]
        assert (rows[agent]["alpha"], rows[agent]["gamma"], rows[agent]["lam"]) == tuple(dynamic.params_log[0, 0])


def test_ablations_of_a_trace():
    rng = np.random.default_rng(4)
    log = rng.random((5, 40, 3))
    states = rng.integers(0, 20, size=(5, 40))
    ab = ablate(log, states, np.random.default_rng(0))
    flat = log.reshape(-1, 3)
    # Shuffled: the same multiset of (alpha, gamma, lambda) rows, in another order.
    assert sorted(map(tuple, ab.shuffled.reshape(-1, 3))) == sorted(map(tuple, flat))
    assert not np.array_equal(ab.shuffled, log)
    # Frozen: the mean; per state: the mean over that state's steps, the overall mean where never seen.
    np.testing.assert_allclose(ab.mean, flat.mean(axis=0), rtol=0, atol=1e-15)
    s = int(states[0, 0])
    np.testing.assert_allclose(ab.table[s], flat[states.reshape(-1) == s].mean(axis=0), rtol=0, atol=1e-15)
    assert ab.table.shape == (N_INPUT_STATES, 3) and np.array_equal(ab.table[N_INPUT_STATES - 1], ab.mean)
    # A constant column's mean is that constant, bit for bit (a plain mean can miss it by an ulp).
    x = np.full((10_000, 3), 0.1)
    assert np.all(exact_mean(x) == 0.1)
    # Another seed, another permutation; the same seed, the same one.
    assert np.array_equal(ablate(log, states, np.random.default_rng(0)).shuffled, ab.shuffled)
    assert not np.array_equal(ablate(log, states, np.random.default_rng(1)).shuffled, ab.shuffled)


def test_holm_by_hand():
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    np.testing.assert_allclose(holm([0.5, 0.01]), [0.5, 0.02])
    np.testing.assert_allclose(holm([0.9, 0.3]), [0.9, 0.6])
    np.testing.assert_allclose(holm([0.9, 0.8]), [1.0, 1.0])


def test_paired_stats_by_hand():
    d = -np.arange(1, 11) / 100  # ten distinct negative differences
    st = paired_stats(d, np.random.default_rng(0), 2000)
    assert st["median_diff"] == pytest.approx(-0.055) and st["wins"] == 10 and st["losses"] == 0
    assert st["wilcoxon_W"] == 0 and st["p"] == pytest.approx(2 / 2**10)  # exact: one of 1024 sign patterns, twice
    assert -0.1 <= st["ci_low"] <= st["median_diff"] <= st["ci_high"] <= -0.01
    zero = paired_stats(np.zeros(7), np.random.default_rng(0), 100)
    assert zero["p"] == 1.0 and zero["median_diff"] == 0.0 and zero["ci_low"] == zero["ci_high"] == 0.0


def _hand_table():
    """One genome on one setting, 10 seeds: frozen loses train by 0.01..0.1, shuffled wins test by as much."""
    rows = []
    for seed in range(10):
        step = (seed + 1) / 100
        base = {"genome": "g", "setting": "s", "seed": seed}
        rows.append({**base, "agent": "dynamic", "train_score": 0.5, "test_score": 0.5})
        for agent in ABLATIONS:
            owner = "" if agent.endswith("grid_best") else "g"
            train = 0.5 - step if agent == "frozen_mean" else 0.5
            test = 0.5 + step if agent == "shuffled" else 0.5
            rows.append({**base, "genome": owner, "agent": agent, "train_score": train, "test_score": test})
    return rows


def test_compare_all_on_a_hand_made_table():
    stats = compare_all(_hand_table(), seed=0, n_boot=500)
    assert len(stats) == 2 * len(ABLATIONS)
    by = {(s["column"], s["ablation"]): s for s in stats}
    frozen, shuffled = by[("train_score", "frozen_mean")], by[("test_score", "shuffled")]
    assert frozen["median_diff"] == pytest.approx(-0.055) and shuffled["median_diff"] == pytest.approx(0.055)
    # Holm over 10 tests: the two exact p = 2/1024 become 10 * 2/1024 and max(9 * 2/1024, that).
    assert frozen["p_holm"] == pytest.approx(10 * 2 / 1024) and shuffled["p_holm"] == pytest.approx(10 * 2 / 1024)
    assert frozen["dynamic_better"] and not frozen["dynamic_worse"]
    assert shuffled["dynamic_worse"] and not shuffled["dynamic_better"]
    others = [s for k, s in by.items() if k not in (("train_score", "frozen_mean"), ("test_score", "shuffled"))]
    assert all(s["p_holm"] == 1.0 and not s["dynamic_better"] for s in others)
    assert frozen["dynamic_mean"] == 0.5 and frozen["ablation_mean"] == pytest.approx(0.5 - 0.055)


def _genomes():
    rng = np.random.default_rng(3)
    return [(f"g{i}", random_genome(rng, 3), {"file": f"g{i}"}) for i in range(2)]


def _run(tmp_path, name, pool):
    settings = [Setting(World(15)), Setting(World(30, wrap=False))]
    return run_ablation(_genomes(), settings, TrainConfig(episodes=3, steps=30), [5000, 5001, 5002], [6000],
                        tmp_path / name, pool, seed=1, n_boot=200, progress=False)


@pytest.mark.slow
def test_same_result_for_any_number_of_workers(tmp_path):
    from neuromod.parallel import executor

    one = _run(tmp_path, "one", InlineExecutor())
    with executor(2) as pool:
        two = _run(tmp_path, "two", pool)
    assert one["rows"] == two["rows"] and one["stats"] == two["stats"]
    text = (tmp_path / "one" / "ablation.csv").read_text()
    assert text.split("\n", 1)[1] == (tmp_path / "two" / "ablation.csv").read_text().split("\n", 1)[1]
    rows = list(csv.DictReader(io.StringIO(text.split("\n", 1)[1])))
    assert len(rows) == 2 * 3 * (2 + 4 * 2)  # settings x seeds x (2 fixed + 4 agents per genome)
    meta = json.loads(text.split("\n", 1)[0][2:])
    assert meta["eval_seeds"] == [5000, 5001, 5002] and meta["seed"] == 1 and "version" in meta


@pytest.mark.slow
def test_cli_end_to_end_and_on_dask(tmp_path, capsys):
    from neuromod.cli import main

    genome = tmp_path / "gen.json"
    genome.write_text(random_genome(np.random.default_rng(0), 4).to_json())
    args = ["ablation", "--genome", str(genome), "--obstacles", "30", "--torus", "--seeds", "3",
            "--selection-seeds", "1", "--episodes", "3", "--steps", "30", "--bootstrap", "200", "--quiet"]
    assert main(args + ["--workers", "1", "--out", str(tmp_path / "a")]) == 0
    out = tmp_path / "a"
    data = json.loads((out / "ablation.json").read_text())
    assert list(data)[:5] == ["version", "command", "config", "seed", "wall_s"]  # the one record shape
    assert data["eval_seeds"] == [5000, 5001, 5002] and data["selection_seeds"] == [6000]
    assert len(data["stats"]) == 2 * len(ABLATIONS) and len(data["verdicts"]) == 2
    ext = data["fixed_baselines"]["obstacles30_torus"]["extended_grid_best"]["params"]
    assert all(v in [round(0.1 * i, 1) for i in range(11)] for v in ext)
    md = (out / "ablation.md").read_text()
    assert "extended grid best" in md and "Holm" in md
    for name in ("ablation_train.png", "ablation_test.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None, processes=True) as cluster:
        assert main(args + ["--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "d")]) == 0
    a = (out / "ablation.csv").read_text().split("\n", 1)[1]
    assert a == (tmp_path / "d" / "ablation.csv").read_text().split("\n", 1)[1]
    capsys.readouterr()


@pytest.mark.parametrize("extra, field", [
    (["--genome", "{bad}"], "bad.json"),
    (["--genome", "{missing}"], "missing.json"),
    (["--obstacles", "30,x"], "--obstacles"),
    (["--obstacles", "100"], "--obstacles"),
    (["--first-seed", "0"], "--first-seed"),
    (["--first-selection-seed", "5003"], "--first-selection-seed"),
    (["--seeds", "0"], "--seeds"),
    (["--map", "{missing}"], "missing.json"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, extra, field):
    from neuromod.cli import main

    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"beta": 1.0, "delta": 1.0, "proteins": []}))
    extra = [x.format(bad=bad, missing=tmp_path / "missing.json") for x in extra]
    out = tmp_path / "out"
    assert main(["ablation", *extra, "--out", str(out), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and "Traceback" not in err
    assert not out.exists()
