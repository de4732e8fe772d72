"""Table II end to end (--quick) and its statistics."""

import json

import numpy as np
import pytest

from neuromod.table2 import compare


def test_compare_rank_biserial():
    s = compare([3.0, 4.0, 5.0], [0.0, 1.0, 2.0])
    assert s["U"] == 9.0 and s["rank_biserial"] == 1.0 and 0 < s["p"] < 0.2
    s = compare([0.0, 1.0], [0.0, 1.0])
    assert s["rank_biserial"] == 0.0 and s["p"] == pytest.approx(1.0)
    assert compare([1.0, 1.0], [1.0, 1.0]) == {"U": 2.0, "p": 1.0, "rank_biserial": 0.0}


@pytest.mark.slow
def test_table2_quick_end_to_end(tmp_path, capsys):
    from neuromod.cli import main

    out = tmp_path / "t2"
    assert main(["table2", "--out", str(out), "--quick", "--workers", "1", "--quiet"]) == 0
    data = json.loads((out / "table2.json").read_text())
    assert list(data)[:5] == ["version", "command", "config", "seed", "wall_s"]  # the one record shape
    rows = data["rows"]
    assert [(r["obstacles"], r["type"]) for r in rows] == [(0, "RL"), (0, "GRN"), (30, "RL"), (30, "GRN")]
    for r in rows:
        for k in ("train_mean", "train_std", "test_mean", "test_std"):
            assert np.isfinite(r[k])
        assert 0 <= r["train_mean"] <= 1 and 0 <= r["test_mean"] <= 1
    assert len(data["stats"]) == 4 and all(0 <= s["p"] <= 1 for s in data["stats"])
    held = data["held_out"]
    assert len(held["rows"]) == 4 and len(held["per_seed"]) == 4 * 3
    assert {r["seed"] for r in held["per_seed"]} == {1000, 1001, 1002}
    md = (out / "table2.md").read_text()
    assert "0.99006" in md and "0.52326" in md and "Mann" in md
    assert (out / "table2.csv").read_text().startswith("obstacles,type,")
    for name in ("fig6_per_seed_obstacles0.png", "fig7_per_seed_obstacles30.png",
                 "fig8_modulation_obstacles30.png", "fitness_generations.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    from neuromod.grn import Genome

    for n in (0, 30):
        g = Genome.from_json(out / f"best_obstacles{n}.json")
        assert g.size >= 8 and "selection" in json.loads((out / f"best_obstacles{n}.json").read_text())["meta"]
    # A second call into the same folder reuses the finished evolutions and sweeps.
    before = (out / "evolve_obstacles30" / "checkpoint.json").read_bytes()
    assert main(["table2", "--out", str(out), "--quick", "--workers", "1", "--quiet"]) == 0
    assert (out / "evolve_obstacles30" / "checkpoint.json").read_bytes() == before
    assert json.loads((out / "table2.json").read_text())["rows"] == rows
    capsys.readouterr()
    # Another budget into the same folder is refused without touching it.
    assert main(["table2", "--out", str(out), "--quick", "--generations", "2", "--workers", "1", "--quiet"]) == 2
    assert "another budget" in capsys.readouterr().err
    assert (out / "evolve_obstacles30" / "checkpoint.json").read_bytes() == before


def test_budgets_serialise():
    from neuromod.table2 import Budget

    for b in (Budget(), Budget.smoke(), Budget().override(runs=5)):
        assert json.loads(json.dumps(b.to_dict()))["runs"] == b.runs
    assert Budget().quick is False and Budget.smoke().quick is True
