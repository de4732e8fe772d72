"""Grid-to-physics transfer end to end on a small budget, and its bad inputs."""

import json

import numpy as np
import pytest

from discretizer.app.cli import main
from tests.support import map_path, refused, unnamed_coverage_keys

SMALL = ["--episodes", "3", "--steps", "25", "--seed", "1"]


@pytest.mark.slow
def test_transfer_fixed_params_with_video(tmp_path, capsys):
    out, video = tmp_path / "run", tmp_path / "agent.mp4"
    assert main(["transfer", "--map", map_path("room30_a"), "--alpha", "1", "--gamma", "0.1", "--lam", "1",
                 *SMALL, "--controllers", "bounce,boustrophedon", "--video", str(video), "--out", str(out)]) == 0
    r = json.loads((out / "result.json").read_text())
    for key in ("transfer_ratio", "primitive_success_rate", "blocked", "mean_position_error_m", "wall_s"):
        assert key in r
    assert set(r["controllers"]) == {"bounce", "boustrophedon"} and not unnamed_coverage_keys(r)
    assert len(r["grid"]["cell_curve"]) == len(r["physics"]["cell_curve"]) == 26
    # Noise off and a cell-built room: physics replays the grid exactly.
    assert r["physics"]["cell_coverage"] == r["grid"]["cell_coverage"] and r["transfer_ratio"] in (1.0, None)
    assert r["primitive_success_rate"] == 1.0 and r["mean_position_error_m"] < 0.02
    assert (out / "coverage.png").stat().st_size > 1000
    assert b"avc1" in video.read_bytes()[:4096] or b"avc1" in video.read_bytes()
    assert "transfer ratio" in capsys.readouterr().out


def test_transfer_grn_learning_online_with_noise(tmp_path):
    from neuromod.grn import random_genome

    genome = tmp_path / "g.json"
    genome.write_text(random_genome(np.random.default_rng(3), 5).to_json())
    out = tmp_path / "grn"
    assert main(["transfer", "--map", map_path("furnished"), "--genome", str(genome), *SMALL,
                 "--noise", "realistic", "--learn-online", "--controllers", "none", "--out", str(out)]) == 0
    r = json.loads((out / "result.json").read_text())
    assert r["agent"]["type"] == "grn" and r["learn_online"] and r["noise"] == "realistic"
    assert 0 <= r["physics"]["cell_coverage"] <= 1 and not unnamed_coverage_keys(r)
    alphas = [p[0] for p in r["physics"]["params"]]
    assert len(alphas) == 25 and all(0 <= a <= 1 for a in alphas)
    assert 0 <= r["primitive_success_rate"] <= 1


@pytest.mark.slow
def test_same_seed_same_transfer(tmp_path):
    args = ["transfer", "--map", map_path("room30_c"), "--alpha", "0.5", "--gamma", "0.5", "--lam", "0.5",
            *SMALL, "--noise", "mild", "--controllers", "wall"]
    main(args + ["--out", str(tmp_path / "a")])
    main(args + ["--out", str(tmp_path / "b")])
    a, b = (json.loads((tmp_path / d / "result.json").read_text()) for d in "ab")
    for key in ("grid", "physics", "controllers", "primitive_success_rate"):
        assert a[key] == b[key]


def _bad(tmp_path, capsys, args, expected):
    out = tmp_path / "out"
    refused(main, ["transfer", *args, *SMALL, "--out", out], capsys, expected, out=out)


def test_q_table_of_the_wrong_shape(tmp_path, capsys):
    q = tmp_path / "q.npz"
    np.savez(q, Q=np.zeros((100, 4)))
    _bad(tmp_path, capsys, ["--map", map_path("empty_room"), "--q-table", str(q)], "shape")
    np.savez(q, other=np.zeros((6561, 4)))
    _bad(tmp_path, capsys, ["--map", map_path("empty_room"), "--q-table", str(q)], "'Q'")


def test_q_table_from_neuromod_train_runs(tmp_path):
    from neuromod.cli import main as neuromod_main

    assert neuromod_main(["train", "--map", map_path("room30_b"), "--alpha", "1", "--gamma", "0.1",
                          "--lam", "1", "--seed", "0", "--episodes", "5", "--out", str(tmp_path / "t")]) == 0
    assert main(["transfer", "--map", map_path("room30_b"), "--q-table", str(tmp_path / "t/q_table.npz"),
                 *SMALL, "--controllers", "none", "--out", str(tmp_path / "run")]) == 0


@pytest.mark.parametrize("args, expected", [
    (["--map", map_path("nope"), "--alpha", "1", "--gamma", "1", "--lam", "1"], "nope.yaml"),
    (["--map", map_path("empty_room"), "--alpha", "1.5", "--gamma", "1", "--lam", "1"], "--alpha"),
    (["--map", map_path("empty_room"), "--alpha", "1"], "--gamma"),
    (["--map", map_path("empty_room"), "--alpha", "1", "--gamma", "1", "--lam", "1", "--noise", "loud"],
     "--noise"),
    (["--map", map_path("empty_room"), "--alpha", "1", "--gamma", "1", "--lam", "1",
      "--controllers", "roomba"], "roomba"),
])
def test_bad_flags(tmp_path, capsys, args, expected):
    _bad(tmp_path, capsys, args, expected)


def test_bad_genome(tmp_path, capsys):
    g = tmp_path / "g.json"
    g.write_text(json.dumps({"beta": 1.0, "delta": 9.0, "proteins": []}))
    _bad(tmp_path, capsys, ["--map", map_path("empty_room"), "--genome", str(g)], str(g))
    g.write_text("{not json")
    _bad(tmp_path, capsys, ["--map", map_path("empty_room"), "--genome", str(g)], str(g))


@pytest.mark.slow
def test_transfer_table_small(tmp_path, capsys):
    from neuromod.grn import random_genome

    genome = tmp_path / "g.json"
    genome.write_text(random_genome(np.random.default_rng(0), 4).to_json())
    out = tmp_path / "table"
    assert main(["transfer-table", "--maps", map_path("room30_b"), "--noises", "none,mild", "--sensings",
                 "oracle,lidar", "--genome", str(genome), "--episodes", "2", "--steps", "10", "--out", str(out)]) == 0
    rows = json.loads((out / "table.json").read_text())["rows"]
    assert [(r["noise"], r["sensing"], r["learn_online"]) for r in rows] == [
        (n, s, o) for n in ("none", "mild") for s in ("oracle", "lidar") for o in (False, True)]
    assert rows[0]["transfer_ratio"] in (1.0, None) and set(rows[0]["controllers_cell_coverage"]) == {
        "bounce", "spiral", "wall", "boustrophedon"}
    # The classic controllers run once per room and noise, beside the first (oracle, frozen) row.
    assert [bool(r["controllers_cell_coverage"]) for r in rows] == [True, False, False, False] * 2
    for r in rows:
        assert 0 <= r["belief_accuracy"] <= 1 and r["localisation_error_p95_m"] >= r["localisation_error_mean_m"] >= 0
    assert (out / "table.md").read_text().count("| room30_b |") == 8
    assert main(["transfer-table", "--maps", map_path("room30_b"), "--noises", "loud", "--genome",
                 str(genome), "--out", str(tmp_path / "bad")]) == 2
    assert main(["transfer-table", "--maps", map_path("room30_b"), "--sensings", "sonar", "--genome",
                 str(genome), "--out", str(tmp_path / "bad")]) == 2
    assert not (tmp_path / "bad").exists()
