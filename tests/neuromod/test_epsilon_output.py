"""A fourth GRN output, epsilon (issue 19): the kernel against the plain-Python agent, and the genome kinds."""

import json
from dataclasses import replace

import numpy as np
import pytest

from basekit.errors import InputError
from neuromod.agent import GRNParams
from neuromod.evolution import GRNEvolution, StrategyParams, crossover, modulation_of, mutate
from neuromod.grid import N_ACTIONS, N_STATES
from neuromod.grn import GRN, Genome, Protein, ReferenceGRN, genome_from_dict, random_genome
from neuromod.maps import GridMap, random_map
from neuromod.sarsa import N_INPUT_STATES
from neuromod.training import TrainConfig, draw_episodes, train_agent
from neuromod.training_reference import SequenceParams, TableParams, train_reference
from tests.support import genome_path

CFG = TrainConfig(episodes=3, steps=90)
MAPS = [random_map(30, 4, wrap=True), random_map(15, 6, wrap=False), GridMap(np.zeros((10, 10), bool), False)]


def _four_output(seed: int, n_regulatory: int = 5) -> Genome:
    return random_genome(np.random.default_rng(seed), n_regulatory, epsilon=True)


def _lively(n: int) -> list[Genome]:
    """Four-output genomes that learn (alpha > 0) and explore away from 0.1, the first n seeds that do."""
    out, seed = [], 0
    grid_map = random_map(0, 0)
    while len(out) < n:
        g = _four_output(seed)
        log = train_agent(grid_map, TrainConfig(episodes=1, steps=50), 0, modulation=modulation_of(g),
                          record_params=True).params_log
        if log[..., 0].min() > 0.05 and np.abs(log[..., 3] - 0.1).min() > 0.05:
            out.append(g)
        seed += 1
    return out


def _constant(epsilon: bool) -> Genome:
    # enh == inh for every protein: W = E - I = 0, so every output stays 1/N and every parameter is 0.5.
    kinds = ["input"] * 3 + ["output"] * (5 if epsilon else 4) + ["regulatory"] * 3
    return Genome(1.3, 1.1, tuple(Protein(i * 3 % 32, (7 * i) % 32, (7 * i) % 32, k) for i, k in enumerate(kinds)))


def _reference(grid_map, eps, source, q_init=0.0, width=4):
    Q = np.full((N_STATES, N_ACTIONS), q_init)
    log = np.zeros((CFG.episodes, CFG.steps, width))
    cleaned = train_reference(grid_map.obstacles, grid_map.wrap, eps.dirt, eps.starts, eps.rand, CFG.epsilon, Q,
                              (0.5, 0.5, 0.5), grn_step=source, params_log=log)
    return Q, log, cleaned


def test_a_four_output_genome_lists_epsilon_before_the_threshold():
    g = _four_output(0)
    assert g.n_outputs == 5 and g.modulates_epsilon and g.modulated == ("alpha", "gamma", "lambda", "epsilon")
    assert [p.type for p in g.proteins[:8]] == ["input"] * 3 + ["output"] * 5
    grn, ref = GRN(g), ReferenceGRN(g)
    for _ in range(20):
        grn.step((1.0, 0.25, 0.125), 5)
        ref.step((1.0, 0.25, 0.125), 5)
    assert len(grn.outputs()) == 4
    np.testing.assert_allclose(grn.outputs(), ref.outputs(), rtol=0, atol=1e-12)
    c = grn.concentrations
    assert grn.outputs()[3] == pytest.approx(c[6] / (c[6] + c[7]))  # epsilon against the threshold, protein 7
    # The outputs do not regulate: the paper's kernel skips all five of them.
    assert np.all(GRN(g).W[:, 3:8] == 0.0)


def test_the_constant_grn_explores_at_its_epsilon_and_can_be_told_not_to():
    grid_map = random_map(30, 2)
    eps = draw_episodes(grid_map, CFG, 2)
    mod = modulation_of(_constant(True))
    assert mod.epsilon and mod.n_modulated == 4
    grn = train_agent(grid_map, CFG, 2, modulation=mod, episodes=eps, record_params=True)
    fixed_half = train_agent(grid_map, replace(CFG, epsilon=0.5), 2, (0.5, 0.5, 0.5), episodes=eps)
    np.testing.assert_array_equal(grn.Q, fixed_half.Q)
    assert np.all(grn.params_log == 0.5) and grn.params_log.shape == (3, 90, 4)
    # The same GRN with its epsilon output replaced by Table I's 0.1 is the fixed (0.5, 0.5, 0.5) agent.
    table_one = train_agent(grid_map, CFG, 2, modulation=replace(mod, epsilon=False), episodes=eps)
    np.testing.assert_array_equal(table_one.Q, train_agent(grid_map, CFG, 2, (0.5, 0.5, 0.5), episodes=eps).Q)
    assert not np.array_equal(grn.Q, table_one.Q)
    # A fixed fourth value is epsilon too.
    four = train_agent(grid_map, CFG, 2, (0.5, 0.5, 0.5, 0.5), episodes=eps)
    np.testing.assert_array_equal(four.Q, fixed_half.Q)


@pytest.mark.parametrize("grid_map", MAPS)
def test_four_output_kernel_matches_the_plain_python_agent_exactly(grid_map):
    eps = draw_episodes(grid_map, CFG, 5)
    for g in _lively(3):
        fast = train_agent(grid_map, CFG, 5, modulation=modulation_of(g), episodes=eps, record_params=True)
        Q, log, cleaned = _reference(grid_map, eps, GRNParams(g))
        np.testing.assert_array_equal(log, fast.params_log)
        np.testing.assert_array_equal(Q, fast.Q)
        assert cleaned == fast.cleaned.tolist()
        # The slow GRN (factors per pair, math.exp) agrees to rounding.
        ref = ReferenceGRN(g)
        ref.warm_up()

        def slow(inputs, ref=ref):
            ref.step(inputs, 5)
            return ref.outputs()

        Q2, log2, cleaned2 = _reference(grid_map, eps, slow)
        np.testing.assert_allclose(log2, fast.params_log, rtol=0, atol=1e-12)
        np.testing.assert_allclose(Q2, fast.Q, rtol=0, atol=1e-12)
        # The GRN's epsilon is not 0.1, and the same GRN exploring at 0.1 learns otherwise.
        off = train_agent(grid_map, CFG, 5, modulation=replace(modulation_of(g), epsilon=False), episodes=eps,
                          record_params=True)
        Q3, _, _ = _reference(grid_map, eps, GRNParams(g, epsilon=False), width=3)
        np.testing.assert_array_equal(Q3, off.Q)
        np.testing.assert_array_equal(off.params_log[0, 0], fast.params_log[0, 0])  # same GRN, until paths part
        assert not np.array_equal(off.Q, fast.Q)


@pytest.mark.parametrize("grid_map", MAPS)
def test_sequence_table_and_fixed_epsilon_match_the_reference(grid_map):
    eps = draw_episodes(grid_map, CFG, 9)
    rng = np.random.default_rng(4)
    seq = rng.random((3, 90, 4))
    seq[..., 3] *= 0.6
    fast = train_agent(grid_map, CFG, 9, param_seq=seq, episodes=eps, record_params=True)
    Q, log, cleaned = _reference(grid_map, eps, SequenceParams(seq))
    np.testing.assert_array_equal(Q, fast.Q)
    np.testing.assert_array_equal(fast.params_log, seq)
    table = rng.random((N_INPUT_STATES, 4))
    fast = train_agent(grid_map, CFG, 9, param_table=table, episodes=eps, record_params=True)
    Q, log, cleaned = _reference(grid_map, eps, TableParams(table))
    np.testing.assert_array_equal(Q, fast.Q)
    np.testing.assert_array_equal(log, fast.params_log)
    fast = train_agent(grid_map, CFG, 9, (0.4, 0.7, 0.2, 0.35), episodes=eps)
    Q = np.zeros((N_STATES, N_ACTIONS))
    train_reference(grid_map.obstacles, grid_map.wrap, eps.dirt, eps.starts, eps.rand, CFG.epsilon, Q,
                    (0.4, 0.7, 0.2, 0.35))
    np.testing.assert_array_equal(Q, fast.Q)


def test_epsilon_outside_the_unit_interval_is_refused():
    grid_map = random_map(0, 0)
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(InputError, match="epsilon"):
            train_agent(grid_map, CFG, 0, (0.1, 0.9, 0.7, bad))
        with pytest.raises(InputError, match="epsilon"):
            TrainConfig(epsilon=bad).validate()


def test_loaders_refuse_the_other_kind_in_one_line(tmp_path):
    three, four = tmp_path / "three.json", tmp_path / "four.json"
    three.write_text(random_genome(np.random.default_rng(1), 3).to_json())
    four.write_text(_four_output(1).to_json())
    assert Genome.from_json(three).n_outputs == 4
    assert Genome.from_json(four, epsilon=True).modulates_epsilon
    with pytest.raises(InputError) as err:
        Genome.from_json(four)
    assert str(err.value).startswith(f"{four}: proteins: has 5 output proteins") and "--modulate-epsilon" in str(err.value)
    with pytest.raises(InputError) as err:
        Genome.from_json(three, epsilon=True)
    assert str(err.value).startswith(f"{three}: proteins: has 4 output proteins") and "three-output" in str(err.value)
    assert genome_from_dict(json.loads(four.read_text()), "x", epsilon=None).modulates_epsilon
    six = json.loads(four.read_text())
    six["proteins"].insert(3, {"id": 1, "enh": 2, "inh": 3, "type": "output"})
    with pytest.raises(InputError, match="has 6 output proteins"):
        genome_from_dict(six, "six.json", epsilon=None)


def test_evolution_keeps_four_outputs_and_resumes():
    params = StrategyParams(population=6, generations=3)
    es = GRNEvolution(params, 3, epsilon=True)
    rng = np.random.default_rng(0)
    for _ in range(3):
        pop = es.ask()
        assert all(g.modulates_epsilon for g in pop)
        es.tell(rng.random(len(pop)))
    state = json.loads(json.dumps(es.state_dict()))
    assert state["epsilon"] is True
    again = GRNEvolution.from_state(state)
    assert again.epsilon and again.population == es.population
    assert "epsilon" not in GRNEvolution(params, 3).state_dict()  # the paper's checkpoints are as they were
    a, b = _four_output(1), _four_output(2)
    for _ in range(50):
        assert mutate(a, rng, params).n_outputs == 5 and crossover(a, b, rng, params).n_outputs == 5
    with pytest.raises(ValueError, match="three-output and a four-output"):
        crossover(a, random_genome(rng, 3), rng, params)


def test_the_ablation_adds_epsilon_alone_for_a_four_output_genome(tmp_path):
    from neuromod.ablation import EPSILON_ABLATIONS, Setting, ablations_of, run_ablation
    from neuromod.parallel import InlineExecutor
    from neuromod.sweep import World

    genomes = [("const4", _constant(True), {"file": "const4"}), ("g4", _lively(1)[0], {"file": "g4"})]
    settings = [Setting(World(30))]
    result = run_ablation(genomes, settings, TrainConfig(episodes=3, steps=30), [5000, 5001, 5002], [6000],
                          tmp_path / "ab", InlineExecutor(), seed=1, n_boot=200, progress=False)
    rows = {(r["genome"], r["agent"], r["seed"]): r for r in result["rows"]}
    assert len(result["stats"]) == 2 * 2 * len(ablations_of(True))
    for s in (5000, 5001, 5002):
        assert rows[("g4", "epsilon_fixed", s)]["epsilon"] == 0.1
        # The constant GRN explores at 0.5 throughout: frozen at its mean is the dynamic agent exactly.
        assert rows[("const4", "epsilon_frozen", s)]["train_score"] == rows[("const4", "dynamic", s)]["train_score"]
        assert rows[("const4", "dynamic", s)]["epsilon"] == 0.5
    frozen = [st for st in result["stats"] if st["genome"] == "const4" and st["ablation"] == "epsilon_frozen"]
    assert all(st["median_diff"] == 0.0 and st["p"] == 1.0 for st in frozen)
    text = (tmp_path / "ab" / "ablation.csv").read_text().split("\n")
    assert text[1].split(",")[10] == "epsilon"
    md = (tmp_path / "ab" / "ablation.md").read_text()
    assert "ε fixed (--epsilon)" in md and "ε frozen at mean" in md
    assert set(EPSILON_ABLATIONS) <= {r["agent"] for r in result["rows"]}


@pytest.mark.parametrize("command, kind, field", [
    (["train-grn", "--obstacles", "30"], "four", "has 5 output proteins"),
    (["train-grn", "--obstacles", "30", "--modulate-epsilon"], "three", "has 4 output proteins"),
    (["ablation", "--obstacles", "30", "--torus", "--seeds", "2"], "four", "has 5 output proteins"),
    (["ablation", "--obstacles", "30", "--torus", "--seeds", "2", "--modulate-epsilon"], "three",
     "has 4 output proteins"),
])
def test_a_genome_of_the_other_kind_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, command, kind, field):
    from neuromod.cli import main

    path = tmp_path / f"{kind}.json"
    path.write_text((_four_output(3) if kind == "four" else random_genome(np.random.default_rng(3), 3)).to_json())
    out = tmp_path / "out"
    assert main([*command, "--genome", str(path), "--out", str(out), "--quiet" if command[0] == "ablation"
                 else "--seed", *(["--workers", "1"] if command[0] == "ablation" else ["0"])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {path}: proteins: {field}") and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("command", [["train", "--alpha", "0.1", "--gamma", "0.9", "--lam", "0.7"],
                                     ["train-grn", "--genome", genome_path("best_obstacles30")],
                                     ["evolve", "--runs", "1"]])
@pytest.mark.parametrize("value", ["1.5", "-0.1", "nan"])
def test_epsilon_outside_the_unit_interval_on_the_command_line(tmp_path, capsys, command, value):
    from neuromod.cli import main

    out = tmp_path / "out"
    assert main([*command, "--obstacles", "30", "--epsilon", value, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--epsilon" in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.slow
def test_evolve_with_epsilon_end_to_end_and_its_resume_checks(tmp_path, capsys):
    from neuromod.cli import main

    base = ["evolve", "--obstacles", "30", "--runs", "2", "--population", "4", "--generations", "2",
            "--episodes", "3", "--steps", "40", "--workers", "1", "--quiet"]
    out = tmp_path / "e"
    assert main([*base, "--modulate-epsilon", "--out", str(out)]) == 0
    data = json.loads((out / "result.json").read_text())
    assert data["config"]["modulate_epsilon"] is True
    best = json.loads((out / "run_00" / "best_genome.json").read_text())
    assert best["meta"]["modulated"] == ["alpha", "gamma", "lambda", "epsilon"]
    assert Genome.from_json(out / "run_00" / "best_genome.json", epsilon=True).n_outputs == 5
    capsys.readouterr()
    # Resuming without the flag is another configuration: refused, nothing touched.
    before = (out / "checkpoint.json").read_bytes()
    assert main([*base, "--resume", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "modulate_epsilon" in err
    assert (out / "checkpoint.json").read_bytes() == before
    # train-grn takes the evolved file with the flag, and records epsilon's mean.
    assert main(["train-grn", "--genome", str(out / "run_00" / "best_genome.json"), "--modulate-epsilon",
                 "--obstacles", "30", "--episodes", "3", "--steps", "40", "--out", str(tmp_path / "t")]) == 0
    rec = json.loads((tmp_path / "t" / "result.json").read_text())
    assert set(rec["params_mean"]) == {"alpha", "gamma", "lam", "epsilon"} and rec["label"] == "beyond the paper"
    capsys.readouterr()
