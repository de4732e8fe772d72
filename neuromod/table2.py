"""Table II from one command: RL with the sweep's best fixed parameters against evolved GRNs.

For each obstacle setting the same seeds serve both rows: seed s is the map
(``World.grid_map(s)``) and the agent's random stream, for every sweep triple
and for GRN run s. So the per-seed bars (Figs. 6-7) compare like with like.
The GRN row of seed s is the best genome of evolution run s, scored on its
own training session (the training score) and on the test scenarios.

Evolutions are checkpointed inside ``DIR/evolve_obstacles{n}``; re-running
the command into the same DIR continues them instead of starting over.
"""

from __future__ import annotations

import os
import platform
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
from scipy.stats import mannwhitneyu

from basekit.atomic import write_atomic, write_json
from basekit.errors import InputError
from basekit.userfiles import read_json
from neuromod import __version__
from neuromod.evolution import CoverageTask, StrategyParams, cross_train_scores, train_with_genome
from neuromod.evolve_run import EvolveSpec, check_resumable, run_evolution
from neuromod.grn import Genome, genome_text
from neuromod.parallel import executor
from neuromod.scenarios import scenarios_for, test_score
from neuromod.stats import sample_std
from neuromod.sweep import COLUMNS, DEFAULT_VALUES, World, best_params, run_sweep
from neuromod.training import TrainConfig, train_agent

SETTINGS = (0, 30)
# Table II of the paper: (train mean, train stdev, test mean, test stdev).
PAPER = {
    (0, "RL"): (0.99006, 0.0022557, 0.50496, 0.0041289),
    (0, "GRN"): (0.9945, 0.0020109, 0.52914, 0.010029),
    (30, "RL"): (0.43441, 0.052902, 0.49056, 0.008722),
    (30, "GRN"): (0.44452, 0.047907, 0.52326, 0.014845),
}
FIG8_EPISODES = 12


@dataclass(frozen=True)
class Budget:
    """How much of the paper's experiment to run (the defaults are the paper's Table I)."""

    runs: int = 25  # seeds per obstacle setting, for both rows
    population: int = 50
    generations: int = 50
    values: tuple[float, ...] = DEFAULT_VALUES  # sweep grid of alpha, gamma, lambda
    quick: bool = False

    @classmethod
    def smoke(cls) -> Budget:
        return cls(runs=3, population=8, generations=3, values=(0.1, 0.5, 0.9), quick=True)

    def override(self, runs=None, generations=None, population=None) -> Budget:
        changes = {k: v for k, v in (("runs", runs), ("generations", generations), ("population", population))
                   if v is not None}
        return replace(self, **changes)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["values"] = list(self.values)
        return d


def compare(grn: list[float], rl: list[float]) -> dict:
    """Two-sided Mann-Whitney U of GRN vs RL; rank-biserial r = 2U/(n1 n2) - 1 (> 0: GRN higher)."""
    grn, rl = np.asarray(grn, float), np.asarray(rl, float)
    if np.ptp(np.concatenate([grn, rl])) == 0:
        return {"U": float(len(grn) * len(rl) / 2), "p": 1.0, "rank_biserial": 0.0}
    res = mannwhitneyu(grn, rl, alternative="two-sided")
    return {"U": float(res.statistic), "p": float(res.pvalue),
            "rank_biserial": float(2 * res.statistic / (len(grn) * len(rl)) - 1)}


def machine_description() -> dict:
    """The machine a run happened on (recorded beside its figures)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cores_available": cores, "python": platform.python_version()}


CACHE_LIMIT = 64 * 1024**2
"""Largest sweep cache read back (1331 triples x 25 seeds of rows is about 10 MB)."""


def _cached_rows_fit(rows, seeds, values) -> bool:
    """Whether a cache's ``rows`` are the sweep's: one row per seed and triple, in ``run_sweep``'s order, with its
    columns and numeric scores. Rows that are not (damaged, edited, cut short) are recomputed, not trusted."""
    order = [(seed, a, g, lam) for seed in seeds for a in values for g in values for lam in values]
    if not isinstance(rows, list) or len(rows) != len(order):
        return False
    for row, (seed, a, g, lam) in zip(rows, order):
        if not isinstance(row, dict) or set(row) != set(COLUMNS):
            return False
        if (row["seed"], row["alpha"], row["gamma"], row["lam"]) != (seed, a, g, lam) or isinstance(row["seed"], bool):
            return False
        if not all(isinstance(row[k], (int, float)) and not isinstance(row[k], bool)
                   for k in ("train_score", "test_score")):
            return False
    return True


def _rl_rows(world: World, seeds, budget: Budget, cfg: TrainConfig, pool, progress: bool, cache: Path):
    """The sweep, kept in ``cache`` so that a re-run of table2 does not repeat it."""
    key = {"version": __version__, "world": asdict(world), "seeds": list(seeds), "values": list(budget.values),
           "train": cfg.to_dict()}
    if cache.exists():
        try:
            data = read_json(cache, error=InputError, limit=CACHE_LIMIT)
            if isinstance(data, dict) and data.get("key") == key and _cached_rows_fit(data.get("rows"), seeds,
                                                                                     budget.values):
                return data["rows"]
        except InputError:
            pass  # a damaged cache is recomputed
    rows = run_sweep(world, list(seeds), budget.values, cfg, pool, progress=progress)
    write_json(cache, {"key": key, "rows": rows})
    return rows


BASELINES = ("paper", "extended")
RL_LABELS = {"RL": "RL, paper grid {0.1..1}", "RL_extended": "RL, extended grid {0..1}"}


def extended_values(values) -> tuple[float, ...]:
    """The sweep grid with 0 added: the corner (alpha, gamma or lambda = 0) the paper's grid leaves out."""
    return tuple(sorted(set(values) | {0.0}))


def _specs(budget: Budget, seed: int, cfg: TrainConfig, strategy: StrategyParams) -> dict[int, EvolveSpec]:
    return {n: EvolveSpec(world=World(n_obstacles=n), seed=seed, runs=budget.runs, strategy=strategy, cfg=cfg)
            for n in SETTINGS}


def _check_out(out: Path, specs: dict[int, EvolveSpec]) -> None:
    """Refuse an --out that is a file, or holds an evolution of another budget, before computing anything."""
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", str(out), "--out")
    for spec in specs.values():
        evo_dir = out / f"evolve_obstacles{spec.world.n_obstacles}"
        if (evo_dir / "checkpoint.json").exists():
            try:
                check_resumable(spec, evo_dir)
            except InputError as err:
                raise InputError(f"holds an evolution of another budget or seed ({err}); use another --out",
                                 str(out), "--out") from None


def _rows_of(rows: list[dict], triple: tuple) -> list[dict]:
    return sorted((r for r in rows if (r["alpha"], r["gamma"], r["lam"]) == triple), key=lambda r: r["seed"])


def _baselines(world: World, seeds, budget: Budget, cfg: TrainConfig, pool, progress: bool, out: Path,
               baseline: str) -> list[tuple[str, list[dict], tuple]]:
    """The RL rows: (kind, the best triple's per-seed rows, the triple), the paper grid's first."""
    n = world.n_obstacles
    sweep_rows = _rl_rows(world, seeds, budget, cfg, pool, progress, out / f"sweep_obstacles{n}.json")
    triple = best_params(sweep_rows)
    baselines = [("RL", _rows_of(sweep_rows, triple), triple)]
    if baseline == "extended":
        ext_budget = replace(budget, values=extended_values(budget.values))
        ext_rows = _rl_rows(world, seeds, ext_budget, cfg, pool, progress, out / f"sweep_extended_obstacles{n}.json")
        ext = best_params(ext_rows)
        baselines.append(("RL_extended", _rows_of(ext_rows, ext), ext))
    return baselines


def _score_rows(n: int, baselines, grn: list[dict]) -> tuple[list[dict], list[dict], list[dict]]:
    """One setting's per-seed scores, its Table II rows and the GRN-against-RL tests."""
    per_seed, rows, stats = [], [], []
    for kind, src, _ in baselines:
        for r in src:
            per_seed.append({"obstacles": n, "type": kind, "seed": r["seed"],
                             "train_score": r["train_score"], "test_score": r["test_score"]})
    for r in grn:
        per_seed.append({"obstacles": n, "type": "GRN", "seed": r["env_seed"],
                         "train_score": r["train_score"], "test_score": r["test_score"]})
    for kind, src, params in [*baselines, ("GRN", grn, None)]:
        train = [r["train_score"] for r in src]
        test = [r["test_score"] for r in src]
        p = PAPER.get((n, kind), (None,) * 4)  # the paper has no extended-grid row
        rows.append({"obstacles": n, "type": kind, "n": len(src),
                     "train_mean": float(np.mean(train)), "train_std": sample_std(train),
                     "test_mean": float(np.mean(test)), "test_std": sample_std(test),
                     "paper_train_mean": p[0], "paper_train_std": p[1],
                     "paper_test_mean": p[2], "paper_test_std": p[3],
                     "params": dict(zip(("alpha", "gamma", "lam"), params)) if params else "evolved GRN"})
    for kind, src, _ in baselines:
        for column in ("train_score", "test_score"):
            s = compare([r[column] for r in grn], [r[column] for r in src])
            stats.append({"obstacles": n, "column": column, "against": kind, **s})
    return per_seed, rows, stats


def _best_modulation(world: World, cfg: TrainConfig, evo_dir: Path, grn: list[dict]) -> tuple[Genome, dict]:
    """The fittest run's genome and its alpha, gamma, lambda over the first episodes (Fig. 8)."""
    best_run = min(grn, key=lambda r: r["best_fitness"])
    genome = Genome.from_json(evo_dir / best_run["genome"])
    log = train_with_genome(CoverageTask(world, cfg, best_run["env_seed"]), genome, record_params=True).params_log
    return genome, {"run": best_run["run"], "env_seed": best_run["env_seed"], "params_log": log[:FIG8_EPISODES]}


@dataclass
class _Setting:
    """Everything Table II computes for one obstacle setting."""

    per_seed: list[dict]
    rows: list[dict]
    stats: list[dict]
    curves: np.ndarray
    fig8: dict
    portable: dict
    held_out: list[dict]


def _run_setting(spec: EvolveSpec, budget: Budget, seed: int, cfg: TrainConfig, pool, progress: bool, out: Path,
                 baseline: str, command) -> _Setting:
    """One setting: the RL baselines, the evolution, the scores, Fig. 8's log, the portable genome, held-out."""
    world, n = spec.world, spec.world.n_obstacles
    baselines = _baselines(world, list(range(budget.runs)), budget, cfg, pool, progress, out, baseline)
    evo_dir = out / f"evolve_obstacles{n}"
    record = run_evolution(spec, evo_dir, pool, resume=(evo_dir / "checkpoint.json").exists(),
                           progress=progress, command=command)
    grn = record["runs"]
    per_seed, rows, stats = _score_rows(n, baselines, grn)
    curves = _curves(evo_dir, budget.runs)
    genome, fig8 = _best_modulation(world, cfg, evo_dir, grn)
    portable = _portable_genome(spec, evo_dir, grn, pool, budget, seed)
    write_atomic(out / f"best_obstacles{n}.json", genome_text(portable))
    held_out = _held_out(world, cfg, [(k, t) for k, _, t in baselines], evo_dir, grn, pool, n)
    return _Setting(per_seed, rows, stats, curves, fig8, portable, held_out)


def _write_figures(out: Path, settings: dict[int, _Setting]) -> None:
    from neuromod.table2_plots import fitness_figure, modulation_figure, per_seed_figure

    for n, st in settings.items():
        per_seed_figure(st.per_seed, n, out / f"fig{6 if n == 0 else 7}_per_seed_obstacles{n}.png")
        modulation_figure(st.fig8["params_log"], n, st.fig8["run"], out / f"fig8_modulation_obstacles{n}.png")
    fitness_figure({n: st.curves for n, st in settings.items()}, out / "fitness_generations.png")


def _write_tables(out: Path, meta: dict, settings: dict[int, _Setting]) -> tuple[list, list, str]:
    """table2.csv, per_seed.csv, table2.md and table2.json; returns the rows, the tests and the markdown."""
    rows = [r for st in settings.values() for r in st.rows]
    stats = [s for st in settings.values() for s in st.stats]
    per_seed = [r for st in settings.values() for r in st.per_seed]
    heldout = [r for st in settings.values() for r in st.held_out]
    heldout_rows, heldout_stats = _summarise_held_out(heldout)
    markdown = _markdown(rows, stats, meta) + _markdown_held_out(heldout_rows, heldout_stats, meta)
    write_atomic(out / "table2.csv", _csv(rows))
    write_atomic(out / "per_seed.csv", _per_seed_csv(per_seed))
    write_atomic(out / "table2.md", markdown)
    write_json(out / "table2.json", {**meta, "rows": rows, "stats": stats, "per_seed": per_seed,
                                     "held_out": {"offset": HELD_OUT_OFFSET, "rows": heldout_rows,
                                                  "stats": heldout_stats, "per_seed": heldout},
                                     "fig8": {str(n): {"run": st.fig8["run"], "env_seed": st.fig8["env_seed"]}
                                              for n, st in settings.items()},
                                     "portable": {str(n): st.portable["meta"]["selection"]
                                                  for n, st in settings.items()}})
    return rows, stats, markdown


def run_table2(out, budget: Budget = Budget(), seed: int = 0, workers: int | None = None,
               scheduler: str | None = None, progress: bool = True, command=None, baseline: str = "paper") -> dict:
    """Table II; ``baseline="extended"`` adds an RL row whose triple is the best on the grid with 0 added."""
    if baseline not in BASELINES:
        raise InputError(f"must be one of {', '.join(BASELINES)}, got {baseline!r}", None, "--baseline")
    out = Path(out)
    cfg = TrainConfig()
    strategy = StrategyParams(population=budget.population, generations=budget.generations).validate("budget")
    specs = _specs(budget, seed, cfg, strategy)
    _check_out(out, specs)
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    with executor(workers, scheduler) as pool:
        settings = {n: _run_setting(specs[n], budget, seed, cfg, pool, progress, out, baseline, command)
                    for n in SETTINGS}
    wall = time.perf_counter() - t0
    _write_figures(out, settings)
    scenarios = {str(n): scenarios_for(n, cfg.scenarios).describe() for n in SETTINGS}
    meta = {"version": __version__, "command": command, "config": cfg.to_dict(), "seed": seed, "wall_s": wall,
            "budget": budget.to_dict(), "baseline": baseline, "scenarios": scenarios,
            "strategy": strategy.to_dict(), "workers": workers, "scheduler": scheduler,
            "machine": machine_description()}
    rows, stats, markdown = _write_tables(out, meta, settings)
    return {"rows": rows, "stats": stats, "markdown": markdown, "wall_s": wall}


HELD_OUT_OFFSET = 1000  # held-out seed of run r: r + 1000, a map and stream no one was selected on


def _held_out_scores(item) -> dict:
    """Training and test score of one agent on a held-out seed (a worker entry)."""
    world, cfg, seed, params, genome_dict = item
    task = CoverageTask(world, cfg, seed)
    grid_map = task.grid_map()
    if genome_dict is None:
        res = train_agent(grid_map, cfg, seed, params)
    else:
        res = train_with_genome(task, Genome.from_json(genome_dict))
    scenarios = scenarios_for(int(grid_map.obstacles.sum()), cfg.scenarios)
    return {"train_score": res.train_score, "test_score": test_score(res.Q, scenarios, cfg.epsilon)}


def _held_out(world, cfg, baselines, evo_dir: Path, grn_runs: list[dict], pool, n: int) -> list[dict]:
    """Both agents on seeds that neither the sweep's choice nor any evolution has seen.

    The RL triple is chosen on seeds 0-24 and every GRN on its own seed, so
    the in-sample rows flatter both (the GRN more: one selection per seed).
    Run r's best genome and each RL triple (``baselines``: (type, triple)) are
    trained afresh on seed r + 1000.
    """
    items, keys = [], []
    for r in grn_runs:
        seed = r["env_seed"] + HELD_OUT_OFFSET
        g = read_json(evo_dir / r["genome"], error=InputError)
        g.pop("meta", None)
        items += [(world, cfg, seed, triple, None) for _, triple in baselines] + [(world, cfg, seed, None, g)]
        keys += [(kind, seed) for kind, _ in baselines] + [("GRN", seed)]
    futures = [pool.submit(_held_out_scores, item) for item in items]
    return [{"obstacles": n, "type": kind, "seed": seed, **f.result()} for (kind, seed), f in zip(keys, futures)]


def _summarise_held_out(heldout: list[dict]):
    rows, stats = [], []
    for n in SETTINGS:
        kinds = list(dict.fromkeys(r["type"] for r in heldout if r["obstacles"] == n))
        by = {k: [r for r in heldout if r["obstacles"] == n and r["type"] == k] for k in kinds}
        if not by.get("RL"):
            continue
        for k in kinds:
            train = [r["train_score"] for r in by[k]]
            test = [r["test_score"] for r in by[k]]
            rows.append({"obstacles": n, "type": k, "n": len(train), "train_mean": float(np.mean(train)),
                         "train_std": sample_std(train), "test_mean": float(np.mean(test)),
                         "test_std": sample_std(test)})
        for k in kinds[:-1]:
            for column in ("train_score", "test_score"):
                stats.append({"obstacles": n, "column": column, "against": k,
                              **compare([r[column] for r in by["GRN"]], [r[column] for r in by[k]])})
    return rows, stats


def _type_label(kind: str, meta: dict) -> str:
    return RL_LABELS.get(kind, kind) if meta.get("baseline") == "extended" else kind


def _stats_lines(stats, meta) -> list[str]:
    if meta.get("baseline") != "extended":
        lines = ["| # Obstacles | Column | U | p | rank-biserial r |", "|---|---|---|---|---|"]
        return lines + [f"| {s['obstacles']} | {s['column']} | {s['U']:.1f} | {s['p']:.3g} | "
                        f"{s['rank_biserial']:+.3f} |" for s in stats]
    lines = ["| # Obstacles | Column | GRN vs | U | p | rank-biserial r |", "|---|---|---|---|---|---|"]
    return lines + [f"| {s['obstacles']} | {s['column']} | {_type_label(s['against'], meta)} | {s['U']:.1f} | "
                    f"{s['p']:.3g} | {s['rank_biserial']:+.3f} |" for s in stats]


def _paper_cell(mean, std) -> str:
    return "—" if mean is None else f"{mean:.5f} (stdev {std:.5f})"


def _markdown_held_out(rows, stats, meta) -> str:
    lines = ["", "## Held-out seeds", "",
             f"The same agents trained afresh on seed r + {HELD_OUT_OFFSET} (a new map and random stream): "
             "the RL row keeps the sweep's triple, the GRN row is run r's best genome. Neither was selected "
             "on these seeds.", "",
             "| # Obstacles | Type | score_training | score_test |", "|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['obstacles']} | {_type_label(r['type'], meta)} | {r['train_mean']:.5f} "
                     f"(stdev {r['train_std']:.5f}) | {r['test_mean']:.5f} (stdev {r['test_std']:.5f}) |")
    lines += [""] + _stats_lines(stats, meta)
    return "\n".join(lines) + "\n"


def _portable_genome(spec: EvolveSpec, evo_dir: Path, grn_runs: list[dict], pool, budget: Budget,
                     seed: int) -> dict:
    """The run-best genome that trains best on every run's task, not only its own.

    Each run's best genome is evolved for one map and one random stream; the
    one to ship (assets/genomes) is chosen by its mean training score over
    all the runs' tasks, so it is the one most likely to carry over to a new
    map.
    """
    tasks = spec.tasks()
    genomes = [read_json(evo_dir / r["genome"], error=InputError) for r in grn_runs]
    for g in genomes:
        g.pop("meta", None)
    futures = [pool.submit(cross_train_scores, (g, tasks)) for g in genomes]
    scores = np.array([f.result() for f in futures])  # (genome, task)
    i = int(np.argmax(scores.mean(axis=1)))
    own = float(np.mean(np.diag(scores)))
    chosen = dict(genomes[i])
    chosen["meta"] = {
        "source": f"neuromod table2, {spec.world.n_obstacles} obstacles, run {i} of {len(genomes)}",
        "version": __version__, "evolution_seed": seed, "budget": budget.to_dict(),
        "train": spec.cfg.to_dict(), "run": i, "env_seed": tasks[i].env_seed,
        "selection": {"rule": "highest mean training score over every run's task (map and seed)",
                      "mean_train_all_tasks": float(scores[i].mean()),
                      "std_train_all_tasks": sample_std(scores[i]),
                      "own_task_train": float(scores[i, i]),
                      "mean_own_task_train_all_runs": own,
                      "mean_cross_train_all_runs": float(scores.mean())},
    }
    return chosen


def _curves(evo_dir: Path, runs: int) -> np.ndarray:
    """(runs, generations + 1) best fitness per generation, read back from the runs' CSVs."""
    curves = []
    for r in range(runs):
        lines = (evo_dir / f"run_{r:02d}" / "fitness.csv").read_text().splitlines()
        header = lines[1].split(",")
        col = header.index("best")
        curves.append([float(line.split(",")[col]) for line in lines[2:]])
    return np.array(curves)


CSV_FIELDS = ("obstacles", "type", "n", "train_mean", "train_std", "test_mean", "test_std",
              "paper_train_mean", "paper_train_std", "paper_test_mean", "paper_test_std", "alpha", "gamma", "lam")


def _csv(rows) -> str:
    lines = [",".join(CSV_FIELDS)]
    for r in rows:
        params = r["params"] if isinstance(r["params"], dict) else {}
        values = {**r, **{k: params.get(k, "") for k in ("alpha", "gamma", "lam")}}
        lines.append(",".join(f"{values[f]:.10g}" if isinstance(values[f], float)
                              else "" if values[f] is None else str(values[f]) for f in CSV_FIELDS))
    return "\n".join(lines) + "\n"


def _per_seed_csv(per_seed) -> str:
    lines = ["obstacles,type,seed,train_score,test_score"]
    lines += [f"{r['obstacles']},{r['type']},{r['seed']},{r['train_score']:.10g},{r['test_score']:.10g}"
              for r in per_seed]
    return "\n".join(lines) + "\n"


def _markdown(rows, stats, meta) -> str:
    b = meta["budget"]
    lines = ["# Table II (reproduction)", "",
             f"Budget: {b['runs']} seeds per setting; evolution population {b['population']}, "
             f"{b['generations']} generations; sweep values {', '.join(f'{v:g}' for v in b['values'])}; "
             f"evolution seed {meta['seed']}; neuromod {meta['version']}"
             + (" (--quick: a smoke-test budget, not the paper's)" if b["quick"] else "") + ".",
             f"Wall time {meta['wall_s']:.0f} s on {meta['machine']['cores_available']} cores "
             f"({meta['machine']['processor']}).", "",
             "Mean (sample stdev) over seeds, with the paper's values beside them.", "",
             "| # Obstacles | Type | score_training | paper | score_test | paper |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        kind = _type_label(r["type"], meta)
        if isinstance(r["params"], dict):
            p = r["params"]
            kind += f" (α={p['alpha']:g}, γ={p['gamma']:g}, λ={p['lam']:g})"
        lines.append(f"| {r['obstacles']} | {kind} | {r['train_mean']:.5f} (stdev {r['train_std']:.5f}) | "
                     f"{_paper_cell(r['paper_train_mean'], r['paper_train_std'])} | "
                     f"{r['test_mean']:.5f} (stdev {r['test_std']:.5f}) | "
                     f"{_paper_cell(r['paper_test_mean'], r['paper_test_std'])} |")
    if meta.get("baseline") == "extended":
        lines += ["", "The paper's RL row takes the best triple of its grid {0.1, …, 1}; the extended RL row "
                  "the best of {0, 0.1, …, 1} (1331 triples), chosen the same way (highest mean training "
                  "score over the same seeds). The paper has no extended row (—)."]
    lines += ["", "Mann–Whitney U, GRN vs RL, two-sided (scipy); effect size: rank-biserial "
              "r = 2U/(n₁n₂) − 1, positive when GRN scores tend to be higher.", ""] + _stats_lines(stats, meta)
    return "\n".join(lines) + "\n"
