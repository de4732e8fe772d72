"""Evolution: operators, the ask/tell strategy, the stability filter, modulated SARSA, checkpoints."""

import json

import numpy as np
import pytest

from basekit.errors import InputError
from neuromod.evolution import (
    CoverageTask,
    GRNEvolution,
    StabilityFilter,
    StrategyParams,
    crossover,
    fitness_of,
    gene_distance,
    modulation_of,
    mutate,
    train_with_genome,
)
from neuromod.evolve_run import EvolveSpec, run_evolution
from neuromod.grn import GRN, N_INPUTS, N_OUTPUTS, Genome, Protein, ReferenceGRN, random_genome
from neuromod.parallel import InlineExecutor
from neuromod.sweep import World
from neuromod.training import TrainConfig, draw_episodes

SMALL = TrainConfig(episodes=6, steps=60)


def _valid(g: Genome, params: StrategyParams):
    Genome.from_json(g.to_json())  # every field re-validated from its file form
    assert g.n_regulatory >= params.min_regulatory
    assert g.size <= params.max_proteins


def test_operators_always_give_valid_genomes():
    params = StrategyParams()
    rng = np.random.default_rng(0)
    pool = [random_genome(rng, int(rng.integers(1, 11))) for _ in range(20)]
    for _ in range(600):
        a = pool[int(rng.integers(len(pool)))]
        if rng.random() < 0.5:
            child = mutate(a, rng, params)
        else:
            child = crossover(a, pool[int(rng.integers(len(pool)))], rng, params)
        _valid(child, params)
        pool[int(rng.integers(len(pool)))] = child


def test_mutation_respects_the_size_limits():
    params = StrategyParams()
    rng = np.random.default_rng(1)
    g = random_genome(rng, 1)
    for _ in range(300):  # add-heavy walk to the cap and back
        g = mutate(g, rng, params)
        _valid(g, params)
    smallest = random_genome(rng, 1)
    for _ in range(50):
        assert mutate(smallest, rng, StrategyParams(p_add=0, p_change=1, p_delete=1)).n_regulatory == 1


def test_gene_distance():
    a, b = Protein(0, 0, 0, "regulatory"), Protein(4, 8, 16, "regulatory")
    assert gene_distance(a, b) == pytest.approx((0.75 * 4 + 0.125 * 8 + 0.125 * 16) / 32)
    assert gene_distance(a, Protein(0, 0, 0, "input")) == 1.0


def test_crossover_aligns_identical_parents():
    rng = np.random.default_rng(2)
    g = random_genome(rng, 8)
    child = crossover(g, g, rng, StrategyParams())
    assert sorted(child.proteins[7:], key=repr) == sorted(g.proteins[7:], key=repr)
    assert child.proteins[:7] == g.proteins[:7]


def test_crossover_keeps_unpaired_genes_of_both_parents():
    head = tuple(Protein(1, 1, 1, t) for t in ["input"] * 3 + ["output"] * 4)
    a = Genome(1.0, 1.0, head + (Protein(0, 0, 0, "regulatory"),))
    b = Genome(1.5, 1.5, head + (Protein(31, 31, 31, "regulatory"),))
    child = crossover(a, b, np.random.default_rng(3), StrategyParams())
    assert child.n_regulatory == 2


def toy_fitness(g: Genome) -> float:
    return abs(g.beta - 1.9) + abs(g.delta - 0.6) + 0.01 * g.size


def test_ask_tell_elitist_per_parent():
    params = StrategyParams(population=12, generations=15)
    es = GRNEvolution(params, 5)
    best = []
    while not es.done:
        xs = es.ask()
        before = None if es.fitness is None else es.fitness.copy()
        f = [toy_fitness(x) for x in xs]
        es.tell(f)
        if before is not None:
            assert np.all(es.fitness <= before)
            assert np.array_equal(es.fitness, np.minimum(before, f))
        best.append(es.best()[1])
    assert best == sorted(best, reverse=True) and best[-1] < best[0]
    assert len(es.history) == params.generations + 1


def test_ask_tell_state_round_trip():
    params = StrategyParams(population=10, generations=6)
    a = GRNEvolution(params, 9)
    for _ in range(3):
        a.tell([toy_fitness(x) for x in a.ask()])
    b = GRNEvolution.from_state(json.loads(json.dumps(a.state_dict())))
    while not a.done:
        xa, xb = a.ask(), b.ask()
        assert xa == xb
        a.tell([toy_fitness(x) for x in xa])
        b.tell([toy_fitness(x) for x in xb])
    assert a.state_dict() == b.state_dict()


def test_initial_population_half_filtered():
    params = StrategyParams(population=10, generations=1)
    seen = []

    def accept(g):
        seen.append(g)
        return g.beta > 1.5

    es = GRNEvolution(params, 1, accept)
    pop = es.ask()
    assert all(g.beta > 1.5 for g in pop[:5])
    assert es.filter_passed == 5 and es.filter_draws == len(seen)


def test_stability_filter_criteria():
    f = StabilityFilter()
    t = np.zeros((1, 200, 3))
    t[..., :] = (0.75, 0.75, 0.25)
    assert f.passes(t)
    t[..., 2] = 0.9  # lambda misses its mean: 2 of 3 still hold
    assert f.passes(t)
    t[..., 1] = 0.5  # gamma 0.25 off: beyond the 0.2 tolerance
    assert not f.passes(t)
    t[..., 1] = 0.56  # within tolerance
    assert f.passes(t)
    noisy = np.tile([[0.75, 0.75, 0.25]], (200, 1)).reshape(1, 200, 3).copy()
    noisy[0, ::2, 0] = 0.2  # alpha's mean 0.475 and stdev 0.275
    noisy[0, 1::2, 0] = 0.75
    noisy[0, ::2, 1] = 1.0
    noisy[0, 1::2, 1] = 0.45  # gamma's stdev 0.275 >= 0.25
    assert not f.passes(noisy)


def test_fitness_is_deterministic():
    task = CoverageTask(World(30), SMALL, 4)
    g = random_genome(np.random.default_rng(5), 4)
    assert fitness_of(task, g) == fitness_of(task, g)
    r = train_with_genome(task, g, record_params=True)
    assert r.params_log.shape == (6, 60, 3)
    assert np.all((r.params_log >= 0) & (r.params_log <= 1))


def test_modulated_kernel_matches_reference_sarsa():
    from neuromod.training_reference import train_reference

    task = CoverageTask(World(30), TrainConfig(episodes=3, steps=80), 7)
    grid_map = task.grid_map()
    eps = draw_episodes(grid_map, task.cfg, task.env_seed)
    for seed in range(4):
        g = random_genome(np.random.default_rng(seed), 5)
        fast = train_with_genome(task, g, record_params=True)
        ref = ReferenceGRN(g)
        ref.warm_up()

        def grn_step(inputs, ref=ref):
            ref.step(inputs, 5)
            return ref.outputs()

        Q = np.zeros_like(fast.Q)
        log = np.zeros_like(fast.params_log)
        cleaned = train_reference(grid_map.obstacles, grid_map.wrap, eps.dirt, eps.starts, eps.rand,
                                  task.cfg.epsilon, Q, (0.5, 0.5, 0.5), grn_step=grn_step, params_log=log)
        np.testing.assert_allclose(log, fast.params_log, rtol=0, atol=1e-12)
        np.testing.assert_allclose(Q, fast.Q, rtol=0, atol=1e-12)
        assert list(cleaned) == list(fast.cleaned)


def test_modulation_is_the_warmed_up_state():
    g = random_genome(np.random.default_rng(8), 3)
    m = modulation_of(g)
    grn = GRN(g)
    grn.warm_up(50)
    np.testing.assert_array_equal(m.conc, grn.concentrations)
    assert m.n_inputs == N_INPUTS and m.steps_per_action == 5 and m.W.shape == (g.size, g.size)
    assert g.size == N_INPUTS + N_OUTPUTS + 3


def _spec(generations=4, **kw):
    return EvolveSpec(World(30), seed=11, runs=2, cfg=SMALL,
                      strategy=StrategyParams(population=6, generations=generations), **kw)


def _strip(record):
    return {k: v for k, v in record.items() if k not in ("timing", "started", "wall_s")}


def test_kill_and_resume_is_identical(tmp_path):
    straight = run_evolution(_spec(), tmp_path / "a", InlineExecutor(), progress=False)
    assert run_evolution(_spec(), tmp_path / "b", InlineExecutor(), progress=False, stop_after=3) is None
    assert not (tmp_path / "b" / "result.json").exists()
    resumed = run_evolution(_spec(), tmp_path / "b", InlineExecutor(), progress=False, resume=True)
    assert _strip(straight) == _strip(resumed)
    for r in range(2):
        for name in ("best_genome.json", "fitness.csv"):
            a = (tmp_path / "a" / f"run_{r:02d}" / name).read_text().splitlines()
            b = (tmp_path / "b" / f"run_{r:02d}" / name).read_text().splitlines()
            assert [x for x in a if "started" not in x] == [x for x in b if "started" not in x]
    lines = (tmp_path / "a" / "run_00" / "fitness.csv").read_text().splitlines()
    meta = json.loads(lines[0][2:])
    assert {"seed", "version", "started"} <= set(meta) and len(lines) == 2 + 5


def test_resume_with_other_configuration_is_refused(tmp_path):
    run_evolution(_spec(2), tmp_path / "a", InlineExecutor(), progress=False, stop_after=1)
    before = {p.name: p.read_bytes() for p in (tmp_path / "a").rglob("*") if p.is_file()}
    with pytest.raises(InputError, match="strategy.generations"):
        run_evolution(_spec(3), tmp_path / "a", InlineExecutor(), progress=False, resume=True)
    with pytest.raises(InputError, match="--resume"):
        run_evolution(_spec(2), tmp_path / "empty", InlineExecutor(), progress=False, resume=True)
    with pytest.raises(InputError, match="already holds a run"):
        run_evolution(_spec(2), tmp_path / "a", InlineExecutor(), progress=False)
    after = {p.name: p.read_bytes() for p in (tmp_path / "a").rglob("*") if p.is_file()}
    assert before == after


def test_cli_evolve_and_refused_resume(tmp_path, capsys):
    from neuromod.cli import main

    out = tmp_path / "evo"
    base = ["evolve", "--obstacles", "0", "--runs", "2", "--population", "4", "--generations", "1",
            "--episodes", "4", "--steps", "50", "--seed", "3", "--workers", "1", "--quiet"]
    assert main(base + ["--out", str(out)]) == 0
    result = json.loads((out / "result.json").read_text())
    assert len(result["runs"]) == 2 and result["seed"] == 3
    assert list(result)[:5] == ["version", "command", "config", "seed", "wall_s"]  # the one record shape
    assert result["command"] == ["neuromod", *base, "--out", str(out)]
    assert Genome.from_json(out / "run_01" / "best_genome.json").size >= 8
    snapshot = (out / "checkpoint.json").read_bytes()
    capsys.readouterr()
    code = main([a if a != "3" else "4" for a in base] + ["--resume", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "seed" in err
    assert (out / "checkpoint.json").read_bytes() == snapshot
    assert main(base + ["--out", str(out)]) == 2


def test_same_results_for_any_number_of_workers(tmp_path):
    from neuromod.parallel import executor

    one = run_evolution(_spec(2), tmp_path / "one", InlineExecutor(), progress=False)
    with executor(2) as pool:
        two = run_evolution(_spec(2), tmp_path / "two", pool, progress=False)
    assert _strip(one) == _strip(two)
