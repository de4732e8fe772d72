"""The grid command line: a train run end to end, and every bad input gets one line and exit 2."""

import json

import numpy as np
import pytest

from neuromod.cli import main
from tests.support import map_path, refused

TRAIN = ["train", "--alpha", "0.1", "--gamma", "0.9", "--lam", "0.7", "--seed", "3"]


def test_train_writes_result_and_q_table(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(TRAIN + ["--obstacles", "30", "--map-seed", "2", "--episodes", "10", "--out", str(out)]) == 0
    result = json.loads((out / "result.json").read_text())
    for key in ("config", "seed", "version", "train_score", "test_score", "per_episode", "wall_s"):
        assert key in result
    assert len(result["per_episode"]) == 10 and result["config"]["map_seed"] == 2
    with np.load(out / "q_table.npz", allow_pickle=False) as z:
        assert z["Q"].shape == (6561, 4)
    assert "train score" in capsys.readouterr().out
    # Same seed, same numbers.
    again = tmp_path / "again"
    main(TRAIN + ["--obstacles", "30", "--map-seed", "2", "--episodes", "10", "--out", str(again)])
    assert json.loads((again / "result.json").read_text())["per_episode"] == result["per_episode"]


def test_shipped_maps_train(tmp_path):
    out = tmp_path / "m"
    assert main(TRAIN + ["--map", map_path("room30_a"), "--episodes", "2", "--out", str(out)]) == 0
    assert json.loads((out / "result.json").read_text())["config"]["wrap"] is False


BAD_MAPS = {
    "not_yaml.yaml": ("grid: [\n  - '..", "malformed YAML"),
    "list.yaml": ("- 1\n- 2\n", "mapping"),
    "short.yaml": ("wrap: true\ngrid:\n" + "  - '..........'\n" * 9, "exactly 10 rows"),
    "wide.yaml": ("wrap: true\ngrid:\n" + "  - '...........'\n" * 10, "grid[0]: must be a string of exactly 10"),
    "symbol.yaml": ("wrap: true\ngrid:\n" + "  - '....x.....'\n" + "  - '..........'\n" * 9, "unknown symbol"),
    "full.yaml": ("wrap: true\ngrid:\n" + "  - '##########'\n" * 10, "no free cell"),
    "wrap.yaml": ("wrap: maybe\ngrid:\n" + "  - '..........'\n" * 10, "wrap"),
    "python.yaml": ("!!python/object/apply:os.system ['echo hacked']\n", "malformed"),
    "nogrid.yaml": ("wrap: true\n", "grid"),
    "shapes.yaml": ("obstacles:\n  - {type: circle, x: 1, y: 1, r: 0.2}\n", "obstacles: continuous shapes"),
}


@pytest.mark.parametrize("name", sorted(BAD_MAPS))
def test_bad_maps_are_one_line_and_exit_2(tmp_path, capsys, name):
    text, expected = BAD_MAPS[name]
    path = tmp_path / name
    path.write_text(text)
    out = tmp_path / "out"
    refused(main, TRAIN + ["--map", path, "--out", out], capsys, str(path), expected, out=out)


@pytest.mark.parametrize("flags, expected", [
    (["--alpha", "1.5"], "--alpha"),
    (["--gamma", "-0.1"], "--gamma"),
    (["--lam", "x"], "--lam"),
    (["--episodes", "0"], "--episodes"),
    (["--steps", "-5"], "--steps"),
    (["--start", "middle"], "--start"),
    (["--obstacles", "100"], "--obstacles"),
])
def test_bad_flags_are_one_line_and_exit_2(tmp_path, capsys, flags, expected):
    out = tmp_path / "out"
    args = TRAIN + ["--obstacles", "30", "--out", str(out)] + flags
    refused(main, args, capsys, expected, out=out)


def test_missing_map_file(tmp_path, capsys):
    assert main(TRAIN + ["--map", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "nope.yaml" in capsys.readouterr().err


def test_sweep_bad_values_and_obstacles(tmp_path, capsys):
    base = ["sweep", "--seeds", "1", "--out", str(tmp_path / "s")]
    assert main(base + ["--obstacles", "30", "--values", "0.1,2"]) == 2
    assert main(base + ["--obstacles", "12"]) == 2
    assert main(base + ["--obstacles", "0", "--workers", "0"]) == 2
    assert not (tmp_path / "s").exists()


@pytest.mark.slow
def test_bench_json_has_the_keys(capsys):
    assert main(["bench", "--json", "--quick"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("sarsa_steps_per_s", "sarsa_reference_steps_per_s", "sarsa_speedup", "changing_room_vs_static",
                "team_vs_static"):
        assert data[key] > 0
    assert data["sarsa_speedup"] == pytest.approx(data["sarsa_steps_per_s"] / data["sarsa_reference_steps_per_s"])
