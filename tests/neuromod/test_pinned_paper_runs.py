"""The paper's three-output runs, pinned bit for bit before epsilon could be modulated (issue 19).

PINNED REGRESSION VALUES in ``tests/pins/paper_runs.json``, written by
``python -m tests.neuromod.test_pinned_paper_runs`` (from the checkout) on commit 33e11eb (before the
optional fourth GRN output and the nearest-dirt state existed) on the
project's 2-core container. Every new option of the grid agent is off by
default; if one of these moves, a change altered the default path: training
(Q-tables by digest, scores, fitness, the GRN's alpha/gamma/lambda trace),
``table2 --quick`` (every row, statistic, per-seed and held-out score), a
sweep (its CSV) or ``ablation`` on a tiny budget (every row and statistic).
Floats are stored by repr, so the comparison is exact.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.support import PINS, ROOT

PIN_FILE = PINS / "paper_runs.json"
GENOMES = ("best_obstacles0", "best_obstacles30", "generalist_obstacles30")


def _digest(arr) -> str:
    return hashlib.sha256(np.ascontiguousarray(arr).tobytes()).hexdigest()


def training_pins() -> dict:
    from neuromod.evolution import modulation_of
    from neuromod.grn import Genome
    from neuromod.maps import random_map
    from neuromod.scenarios import scenarios_for, test_score
    from neuromod.training import TrainConfig, train_agent

    cfg = TrainConfig(episodes=20, steps=100)
    out = {}
    for wrap in (True, False):
        for n in (0, 30):
            grid_map = random_map(n, 7, wrap=wrap)
            runs = {"fixed": train_agent(grid_map, cfg, 7, (0.3, 0.8, 0.6), record_params=True)}
            for name in GENOMES:
                genome = Genome.from_json(ROOT / "assets" / "genomes" / f"{name}.json")
                runs[name] = train_agent(grid_map, cfg, 7, modulation=modulation_of(genome), record_params=True)
            for agent, r in runs.items():
                out[f"{'torus' if wrap else 'walled'}_{n}_{agent}"] = {
                    "train_score": r.train_score, "fitness": r.fitness, "cleaned": r.cleaned.tolist(),
                    "Q": _digest(r.Q), "params_log": _digest(r.params_log), "inputs_log": _digest(r.inputs_log),
                    "test_score": test_score(r.Q, scenarios_for(n), cfg.epsilon)}
    return out


def _strip(record: dict) -> dict:
    """A result record without what legitimately changes between runs (times, version, machine, command)."""
    drop = {"wall_s", "version", "machine", "command", "started", "selection_wall_s", "timing", "workers"}
    if isinstance(record, dict):
        return {k: _strip(v) for k, v in record.items() if k not in drop}
    if isinstance(record, list):
        return [_strip(v) for v in record]
    return record


def command_pins(tmp: Path) -> dict:
    from neuromod.cli import main

    out = {}
    assert main(["table2", "--out", str(tmp / "t2"), "--quick", "--workers", "1", "--quiet"]) == 0
    t2 = json.loads((tmp / "t2" / "table2.json").read_text())
    out["table2_quick"] = _strip({k: t2[k] for k in ("rows", "stats", "per_seed", "held_out")})
    for n in (0, 30):
        out[f"table2_quick_best_obstacles{n}"] = json.loads((tmp / "t2" / f"best_obstacles{n}.json").read_text())[
            "proteins"]
    assert main(["sweep", "--obstacles", "30", "--seeds", "2", "--values", "0.1,0.9", "--episodes", "10",
                 "--steps", "50", "--workers", "1", "--quiet", "--out", str(tmp / "sw")]) == 0
    out["sweep_csv"] = (tmp / "sw" / "sweep.csv").read_text()
    args = ["ablation", "--obstacles", "30", "--seeds", "3", "--selection-seeds", "1", "--episodes", "3",
            "--steps", "30", "--bootstrap", "200", "--workers", "1", "--quiet", "--out", str(tmp / "ab")]
    for name in GENOMES:
        args += ["--genome", str(ROOT / "assets" / "genomes" / f"{name}.json")]
    assert main(args) == 0
    ab = json.loads((tmp / "ab" / "ablation.json").read_text())
    out["ablation_tiny"] = _strip({k: ab[k] for k in ("stats", "verdicts", "fixed_baselines")})
    out["ablation_tiny_csv"] = (tmp / "ab" / "ablation.csv").read_text().split("\n", 1)[1]
    return out


def collect(tmp: Path) -> dict:
    return {"training": training_pins(), **command_pins(tmp)}


@pytest.fixture(scope="module")
def pins():
    return json.loads(PIN_FILE.read_text())


def test_training_is_unchanged(pins):
    got = training_pins()
    assert set(got) == set(pins["training"])
    for key, value in got.items():
        assert value == pins["training"][key], key


@pytest.mark.slow
def test_table2_sweep_and_ablation_are_unchanged(pins, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    got = command_pins(tmp_path)
    capsys.readouterr()
    for key, value in got.items():
        assert value == pins[key], key


if __name__ == "__main__":
    import os
    import tempfile

    os.chdir(ROOT)
    sys.path.insert(0, str(ROOT))
    with tempfile.TemporaryDirectory() as tmp:
        data = collect(Path(tmp))
    PIN_FILE.parent.mkdir(exist_ok=True)
    PIN_FILE.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {PIN_FILE}")
