"""The sweep: same CSV for any number of workers, on a Dask cluster too, and its summaries."""

import csv
import io
import json

import pytest

from neuromod.cli import main
from neuromod.sweep import best_params, best_summary, slice_at

ARGS = ["sweep", "--obstacles", "30", "--seeds", "2", "--values", "0.2,0.9", "--episodes", "5",
        "--steps", "60", "--quiet"]


def _run(tmp_path, name, extra):
    out = tmp_path / name
    assert main(ARGS + extra + ["--out", str(out)]) == 0
    return out


@pytest.mark.slow
def test_workers_one_and_two_write_identical_csv(tmp_path):
    one = _run(tmp_path, "w1", ["--workers", "1"])
    two = _run(tmp_path, "w2", ["--workers", "2"])
    text = (one / "sweep.csv").read_text()
    assert text == (two / "sweep.csv").read_text()
    rows = list(csv.DictReader(io.StringIO(text)))
    assert len(rows) == 2 * 8 and list(rows[0]) == ["alpha", "gamma", "lam", "seed", "train_score", "test_score"]
    meta = json.loads((one / "sweep.json").read_text())
    assert meta["seeds"] == [0, 1] and meta["config"]["obstacles"] == 30 and "best" in meta
    for name in ("alpha", "gamma", "lam"):
        assert (one / f"sweep_{name}.png").stat().st_size > 1000


@pytest.mark.slow
def test_dask_cluster_gives_the_same_csv(tmp_path):
    distributed = pytest.importorskip("distributed")
    local = _run(tmp_path, "local", ["--workers", "1"])
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None, processes=True) as cluster:
        remote = _run(tmp_path, "dask", ["--scheduler", cluster.scheduler_address])
    assert (local / "sweep.csv").read_text() == (remote / "sweep.csv").read_text()


def _rows():
    rows = []
    for seed in (0, 1):
        for a in (0.1, 0.5):
            for g in (0.1, 0.5):
                for lam in (0.1, 0.5):
                    rows.append({"alpha": a, "gamma": g, "lam": lam, "seed": seed,
                                 "train_score": a + g / 10 + lam / 100 + seed, "test_score": g})
    return rows


def test_best_and_modal_parameters_and_slices():
    rows = _rows()
    assert best_params(rows) == (0.5, 0.5, 0.5)
    summary = best_summary(rows)
    assert summary["modal_best"] == {"alpha": 0.5, "gamma": 0.5, "lam": 0.5}
    assert summary["train_mean"] == pytest.approx(0.555 + 0.5)
    cut = slice_at(rows, "alpha", 0.1)
    assert (cut.x, cut.y) == ("gamma", "lam") and cut.grid.shape == (2, 2)
    assert cut.grid[0, 1] == pytest.approx(0.5)  # lam 0.1 row, gamma 0.5 column


def test_rank_of_a_triple():
    from neuromod.sweep import rank_of

    r = rank_of(_rows(), (0.5, 0.5, 0.5))
    assert r["rank"] == 1 and r["of"] == 8
    assert rank_of(_rows(), (0.1, 0.1, 0.1))["rank"] == 8
