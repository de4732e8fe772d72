"""docs/pair_genomes.py: two genomes' dynamic agents paired by setting and seed across ablation.csv files."""

import importlib.util

import pytest

from tests.support import ROOT

spec = importlib.util.spec_from_file_location("pair_genomes", ROOT / "docs" / "pair_genomes.py")
pair_genomes = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pair_genomes)

HEADER = "# {}\ngenome,setting,obstacles,wrap,map,seed,agent,alpha,gamma,lam,train_score,test_score\n"


def _csv(path, genome, scores, agent="dynamic"):
    rows = [f"{genome},obstacles30_walled,30,False,,{5000 + i},{agent},,,,{s},{s / 2}" for i, s in enumerate(scores)]
    path.write_text(HEADER + "\n".join(rows) + "\n")
    return path


def test_pairs_across_files_by_seed_and_ignores_the_ablated_agents(tmp_path):
    a = _csv(tmp_path / "a.csv", "g", [0.5, 0.6, 0.7, 0.8, 0.9, 0.4])
    b = _csv(tmp_path / "b.csv", "h", [0.6, 0.8, 1.0, 0.9, 1.0, 0.5])
    c = _csv(tmp_path / "c.csv", "h", [0.0] * 6, agent="frozen_mean")
    lines = pair_genomes.compare(pair_genomes.dynamic_scores([a, b, c]), [("g", "h")], n_boot=200)
    assert [x["column"] for x in lines] == ["train_score", "test_score"]
    train, test = lines
    assert train["median_diff"] == pytest.approx(0.1) and train["wins"] == 0 and train["losses"] == 6
    assert test["median_diff"] == pytest.approx(0.05)
    smaller = min(lines, key=lambda x: x["p"])
    assert smaller["p_holm"] == pytest.approx(min(1.0, 2 * smaller["p"]))  # Holm over the two lines printed
    assert "| g | h | obstacles30_walled | train |" in pair_genomes.markdown(lines)


def test_files_that_disagree_or_seeds_that_differ_are_refused(tmp_path):
    a = _csv(tmp_path / "a.csv", "g", [0.5, 0.6])
    a2 = _csv(tmp_path / "a2.csv", "g", [0.5, 0.7])
    with pytest.raises(SystemExit, match="disagree"):
        pair_genomes.dynamic_scores([a, a2])
    b = _csv(tmp_path / "b.csv", "h", [0.5, 0.6, 0.7])
    with pytest.raises(SystemExit, match="same seeds"):
        pair_genomes.compare(pair_genomes.dynamic_scores([a, b]), [("g", "h")], n_boot=10)
