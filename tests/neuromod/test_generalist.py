"""Generalist evolution (--tasks-per-eval K): K = 1 is the paper's loop, K > 1 redraws tasks per generation."""

import json

import numpy as np
import pytest

from basekit.errors import InputError
from neuromod.evolution import GRNEvolution, StrategyParams, fitness_of, stability_check
from neuromod.evolve_run import GENERALIST_ENV_SEEDS, EvolveSpec, run_evolution
from neuromod.grn import Genome
from neuromod.parallel import InlineExecutor
from neuromod.sweep import World
from neuromod.training import TrainConfig

SMALL = TrainConfig(episodes=4, steps=50)


def _spec(k=1, generations=3, **kw):
    return EvolveSpec(World(30), seed=5, runs=2, cfg=SMALL, tasks_per_eval=k,
                      strategy=StrategyParams(population=5, generations=generations), **kw)


def _strip(record):
    return {k: v for k, v in record.items() if k not in ("timing", "started", "wall_s")}


def test_one_task_per_eval_is_the_papers_loop(tmp_path):
    """K = 1: run r scores every genome on its own task, exactly as a hand-written ask/tell loop does."""
    spec = _spec(1)
    record = run_evolution(spec, tmp_path / "k1", InlineExecutor(), progress=False)
    assert "tasks_per_eval" not in spec.to_dict()  # checkpoints of the paper's evolution stay resumable
    for r, task in enumerate(spec.tasks()):
        es = GRNEvolution(spec.strategy, np.random.SeedSequence(spec.seed, spawn_key=(r,)),
                          stability_check(task, spec.stability))
        while not es.done:
            es.tell([fitness_of(task, g) for g in es.ask()])
        genome, fit = es.best()
        assert record["runs"][r]["best_fitness"] == fit
        saved = json.loads((tmp_path / "k1" / f"run_{r:02d}" / "best_genome.json").read_text())
        saved.pop("meta")
        assert Genome.from_json(saved) == genome
    state = json.loads((tmp_path / "k1" / "checkpoint.json").read_text())
    assert all("env_seeds" not in h for run in state["runs"] for h in run["history"])


def test_k_tasks_are_shared_by_a_generation_and_redrawn_from_the_seed():
    spec = _spec(4)
    t0, t1 = spec.generation_tasks(0, 0), spec.generation_tasks(0, 1)
    assert len(t0) == 4 and len({t.env_seed for t in t0}) == 4
    assert {t.env_seed for t in t0} != {t.env_seed for t in t1}
    assert spec.generation_tasks(1, 0) != t0  # each run draws its own
    assert spec.generation_tasks(0, 1) == _spec(4).generation_tasks(0, 1)  # from the recorded seed only
    lo, hi = GENERALIST_ENV_SEEDS
    assert all(lo <= t.env_seed < hi for t in t0 + t1)
    assert spec.to_dict()["tasks_per_eval"] == 4 and spec.to_dict()["task_draw"]["seed"] == spec.seed


def test_k_tasks_fitness_is_the_mean_over_the_generations_tasks(tmp_path):
    spec = _spec(3, generations=2)
    run_evolution(spec, tmp_path / "k3", InlineExecutor(), progress=False)
    state = json.loads((tmp_path / "k3" / "checkpoint.json").read_text())
    for r, run in enumerate(state["runs"]):
        last = run["history"][-1]
        assert [t.env_seed for t in spec.generation_tasks(r, 2)] == last["env_seeds"]
        # Every parent's stored fitness is its mean over the last generation's tasks (re-scored, not stale).
        tasks = spec.generation_tasks(r, 2)
        for g, f in zip(run["population"], run["fitness"]):
            genome = Genome.from_json(g)
            assert f == sum(fitness_of(t, genome) for t in tasks) / len(tasks)


def test_k_tasks_kill_and_resume_is_identical(tmp_path):
    straight = run_evolution(_spec(2), tmp_path / "a", InlineExecutor(), progress=False)
    assert run_evolution(_spec(2), tmp_path / "b", InlineExecutor(), progress=False, stop_after=2) is None
    resumed = run_evolution(_spec(2), tmp_path / "b", InlineExecutor(), progress=False, resume=True)
    assert _strip(straight) == _strip(resumed)
    a = json.loads((tmp_path / "a" / "checkpoint.json").read_text())
    b = json.loads((tmp_path / "b" / "checkpoint.json").read_text())
    assert a["runs"] == b["runs"]
    with pytest.raises(InputError, match="tasks_per_eval"):
        run_evolution(_spec(3), tmp_path / "b", InlineExecutor(), progress=False, resume=True)


def test_k_tasks_same_for_any_number_of_workers(tmp_path):
    from neuromod.parallel import executor

    one = run_evolution(_spec(2, generations=1), tmp_path / "one", InlineExecutor(), progress=False)
    with executor(2) as pool:
        two = run_evolution(_spec(2, generations=1), tmp_path / "two", pool, progress=False)
    assert _strip(one) == _strip(two)


def test_parent_rescoring_is_checked():
    es = GRNEvolution(StrategyParams(population=3, generations=2), 0)
    es.ask()
    with pytest.raises(ValueError, match="no parents"):
        es.tell([1.0, 2.0, 3.0], [1.0, 1.0, 1.0])
    es.tell([1.0, 2.0, 3.0])
    es.ask()
    es.tell([5.0, 5.0, 0.5], [9.0, 1.5, 0.7])  # re-scored parents: the first child now wins
    assert es.fitness.tolist() == [5.0, 1.5, 0.5]


def test_cli_tasks_per_eval_bad_value(tmp_path, capsys):
    from neuromod.cli import main

    base = ["evolve", "--obstacles", "30", "--runs", "1", "--population", "3", "--generations", "0",
            "--episodes", "2", "--steps", "20", "--seed", "1", "--workers", "1", "--quiet",
            "--out", str(tmp_path / "e")]
    for bad in ("0", "x", "101"):
        assert main(base + ["--tasks-per-eval", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--tasks-per-eval" in err
    assert not (tmp_path / "e").exists()
    assert main(base + ["--tasks-per-eval", "2"]) == 0
    assert json.loads((tmp_path / "e" / "result.json").read_text())["config"]["tasks_per_eval"] == 2


def test_generalist_is_the_run_best_that_trains_best_on_the_selection_seeds(tmp_path):
    from neuromod.evolution import CoverageTask, cross_train_scores
    from neuromod.evolve_run import GENERALIST_FILE, GENERALIST_SELECTION_SEEDS

    spec = _spec(2, generations=1)
    record = run_evolution(spec, tmp_path / "g", InlineExecutor(), progress=False)
    shipped = json.loads((tmp_path / "g" / GENERALIST_FILE).read_text())
    genome = Genome.from_json(shipped)
    bests = []
    for r in range(spec.runs):
        g = json.loads((tmp_path / "g" / f"run_{r:02d}" / "best_genome.json").read_text())
        g.pop("meta")
        bests.append(Genome.from_json(g))
    tasks = [CoverageTask(spec.world, spec.cfg, s) for s in GENERALIST_SELECTION_SEEDS]
    means = [float(np.mean(cross_train_scores((g, tasks)))) for g in bests]
    assert genome == bests[int(np.argmax(means))]
    sel = shipped["meta"]["selection"]
    assert sel["mean_train_per_run"] == means and record["generalist"]["mean_train"] == max(means)
    assert shipped["meta"]["config"]["tasks_per_eval"] == 2
    assert not set(GENERALIST_SELECTION_SEEDS) & {t.env_seed for r in range(2) for g in (0, 1)
                                                   for t in spec.generation_tasks(r, g)}
