"""table2 --baseline extended: an RL row chosen on the grid with 0 added, beside the paper's RL row."""

import json

import pytest

from neuromod.sweep import best_params, mean_by_triple
from neuromod.table2 import extended_values


def test_extended_values_add_zero_once():
    assert extended_values((0.1, 0.5)) == (0.0, 0.1, 0.5)
    assert extended_values((0.0, 1.0)) == (0.0, 1.0)
    from neuromod.sweep import DEFAULT_VALUES, EXTENDED_VALUES

    assert extended_values(DEFAULT_VALUES) == EXTENDED_VALUES and len(EXTENDED_VALUES) ** 3 == 1331


@pytest.mark.slow
def test_table2_quick_with_extended_baseline(tmp_path, capsys):
    from neuromod.cli import main

    out = tmp_path / "t2"
    assert main(["table2", "--out", str(out), "--quick", "--baseline", "extended", "--workers", "1",
                 "--quiet"]) == 0
    data = json.loads((out / "table2.json").read_text())
    assert data["baseline"] == "extended"
    kinds = [(r["obstacles"], r["type"]) for r in data["rows"]]
    assert kinds == [(n, k) for n in (0, 30) for k in ("RL", "RL_extended", "GRN")]
    for n in (0, 30):
        rl, ext = [r for r in data["rows"] if r["obstacles"] == n][:2]
        sweep = json.loads((out / f"sweep_extended_obstacles{n}.json").read_text())["rows"]
        assert {r["gamma"] for r in sweep} == {0.0, 0.1, 0.5, 0.9}
        triple = best_params(sweep)
        assert tuple(ext["params"].values()) == triple
        # The extended grid holds the paper's, so its best mean training score is at least as high.
        assert ext["train_mean"] == pytest.approx(mean_by_triple(sweep, "train_score")[triple])
        assert ext["train_mean"] >= rl["train_mean"]
        assert ext["paper_train_mean"] is None
    assert {s["against"] for s in data["stats"]} == {"RL", "RL_extended"} and len(data["stats"]) == 8
    assert {r["type"] for r in data["held_out"]["per_seed"]} == {"RL", "RL_extended", "GRN"}
    md = (out / "table2.md").read_text()
    assert "RL, paper grid {0.1..1} (α=" in md and "RL, extended grid {0..1} (α=" in md and "| — |" in md
    assert ",RL_extended,3," in (out / "table2.csv").read_text()
    capsys.readouterr()
