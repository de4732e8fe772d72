"""Does dynamic neuromodulation matter? Each GRN against ablations of itself and a fair fixed baseline.

For every genome, every setting (map family) and every evaluation seed s
(the map ``World.grid_map(s)`` and the agent's random stream, shared by all
agents, so every comparison is paired), six agents train and are scored:

- ``dynamic``: the GRN as evolved, setting alpha, gamma, lambda before every action;
- ``frozen_mean``: fixed at the mean alpha, gamma, lambda of the dynamic run on that seed;
- ``per_state_mean``: a table of the dynamic run's mean per GRN input state
  (reward, dirty and obstructed view cells), so the parameters still follow
  perception but the network's own dynamics are gone; input states the
  dynamic run never met get its overall mean;
- ``shuffled``: the dynamic run's per-step parameters in a random order (the
  same multiset, no link to what the agent perceives);
- ``paper_grid_best``: the best fixed triple on the paper's grid {0.1, ..., 1};
- ``extended_grid_best``: the best fixed triple on {0, 0.1, ..., 1} (1331 triples).

A four-output genome (``--modulate-epsilon``, beyond the paper: its GRN sets
epsilon too) has its four parameters ablated together as above, and two
ablations of epsilon alone, alpha, gamma, lambda still from the dynamic GRN:

- ``epsilon_fixed``: the GRN's epsilon output replaced by the configured
  epsilon (Table I's 0.1), the question of issue 19;
- ``epsilon_frozen``: epsilon frozen at the dynamic run's mean epsilon.

Both fixed triples are chosen by mean training score on separate selection
seeds, never on the evaluation seeds. Statistics: per genome, setting, score
column and ablation, the paired difference (ablation - dynamic) per seed, its
median with a seeded bootstrap 95 % interval, a two-sided Wilcoxon
signed-rank test, and Holm's correction across the whole table.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
from scipy.stats import wilcoxon

from basekit.assets import EPSILON_GENOMES, GENOMES
from basekit.atomic import write_atomic, write_json
from basekit.errors import InputError
from neuromod import __version__
from neuromod.evolution import CoverageTask, modulation_of, task_episodes, train_with_genome
from neuromod.evolve_run import GENERALIST_ENV_SEEDS, GENERALIST_SELECTION_SEEDS
from neuromod.grn import EPSILON_INDEX, N_MODULATED, Genome
from neuromod.parallel import run_ordered
from neuromod.sarsa import N_INPUT_STATES
from neuromod.scenarios import scenarios_for, test_score
from neuromod.sweep import DEFAULT_VALUES, EXTENDED_VALUES, Job, World, best_params, evaluate
from neuromod.table2 import Budget
from neuromod.training import CHANGE_FIELDS, TrainConfig, train_agent

AGENTS = ("dynamic", "frozen_mean", "per_state_mean", "shuffled", "paper_grid_best", "extended_grid_best")
ABLATIONS = AGENTS[1:]
GRN_AGENTS = AGENTS[:4]
EPSILON_ABLATIONS = ("epsilon_fixed", "epsilon_frozen")  # four-output genomes only, after the others
COLUMNS = ("train_score", "test_score")
DEFAULT_OBSTACLES = (0, 15, 30, 45)
FIRST_EVAL_SEED = 5000  # evaluation seeds 5000-5024 by default
FIRST_SELECTION_SEED = 6000  # selection seeds of the fixed baselines, 6000-6004 by default
GENOMES_DIR = GENOMES
ALPHA = 0.05  # the level the table marks, after Holm's correction
CSV_FIELDS = ("genome", "setting", "obstacles", "wrap", "map", "seed", "agent", "alpha", "gamma", "lam",
              "train_score", "test_score")
EPSILON_CSV_FIELDS = CSV_FIELDS[:10] + ("epsilon",) + CSV_FIELDS[10:]  # when a genome modulates epsilon


def ablations_of(genome_modulates_epsilon: bool) -> tuple[str, ...]:
    """The agents a genome is compared with, in table order."""
    return ABLATIONS + EPSILON_ABLATIONS if genome_modulates_epsilon else ABLATIONS


def reserved_seeds() -> dict[str, range]:
    """Env seeds that shipped genomes were evolved or selected on: no evaluation seed may be one of them."""
    lo, hi = GENERALIST_ENV_SEEDS
    return {"table2 evolution and sweep (seeds 0-%d)" % (Budget().runs - 1): range(Budget().runs),
            "generalist genome selection": GENERALIST_SELECTION_SEEDS,
            "generalist evolution tasks": range(lo, hi)}


@dataclass(frozen=True)
class Setting:
    """One map family: random maps with n obstacles (torus or walled room), or one map file."""

    world: World

    @property
    def key(self) -> str:
        if self.world.map_file:
            return "map_" + Path(self.world.map_file).stem
        return f"obstacles{self.world.n_obstacles}_{'torus' if self.world.wrap else 'walled'}"

    @property
    def label(self) -> str:
        if self.world.map_file:
            return f"map {Path(self.world.map_file).name}"
        return f"{self.world.n_obstacles} obstacles, {'torus' if self.world.wrap else 'walled room'}"


def default_genomes(epsilon: bool = False) -> list[Path]:
    """The shipped genomes of one kind: the paper's three-output ones (``assets/genomes``), or (``epsilon``) the
    four-output ones (``assets/genomes/epsilon``)."""
    folder = EPSILON_GENOMES if epsilon else GENOMES_DIR
    return [p for p in sorted(folder.glob("*.json"))
            if Genome.from_json(p, epsilon=None).modulates_epsilon == bool(epsilon)]


def default_settings(obstacles=DEFAULT_OBSTACLES, rooms=("torus", "walled"), placement="uniform") -> list[Setting]:
    return [Setting(World(n_obstacles=n, wrap=room == "torus", placement=placement))
            for room in rooms for n in obstacles]


# ---------------------------------------------------------------- the ablated parameter sources

def exact_mean(x: np.ndarray) -> np.ndarray:
    """Column means of x (n, N_MODULATED), shifted by the first row so that a constant column's mean is that constant.

    A plain mean of n copies of v can miss v by an ulp; the frozen ablation of
    a GRN whose outputs never change must be that GRN exactly.
    """
    x = np.asarray(x, dtype=np.float64)
    x = x.reshape(-1, x.shape[-1] if x.ndim > 1 else N_MODULATED)
    return x[0] + np.mean(x - x[0], axis=0)


@dataclass
class Ablated:
    mean: np.ndarray  # (3,) frozen alpha, gamma, lambda
    table: np.ndarray  # (N_INPUT_STATES, N_MODULATED) mean per GRN input state
    shuffled: np.ndarray  # (E, T, N_MODULATED) the run's parameters permuted in time


def ablate(params_log: np.ndarray, inputs_log: np.ndarray, rng: np.random.Generator) -> Ablated:
    """The three ablations of one dynamic run's parameter trace."""
    log = np.asarray(params_log, dtype=np.float64)
    flat = log.reshape(-1, log.shape[-1])
    states = np.asarray(inputs_log).reshape(-1)
    mean = exact_mean(flat)
    table = np.tile(mean, (N_INPUT_STATES, 1))
    for s in np.unique(states):
        table[s] = exact_mean(flat[states == s])
    shuffled = flat[rng.permutation(len(flat))].reshape(log.shape)
    return Ablated(mean=np.clip(mean, 0.0, 1.0), table=np.clip(table, 0.0, 1.0), shuffled=shuffled)


# ---------------------------------------------------------------- worker entries

@dataclass(frozen=True)
class GRNItem:
    genome: Genome
    genome_name: str
    setting: Setting
    cfg: TrainConfig
    seed: int
    shuffle_seed: tuple[int, ...]  # SeedSequence entropy of the permutation


@dataclass(frozen=True)
class FixedItem:
    setting: Setting
    cfg: TrainConfig
    seed: int
    agent: str
    params: tuple[float, float, float]


def _row(name, setting: Setting, seed, agent, params, train, test, epsilon: float | None = None) -> dict:
    """One agent's scores; ``epsilon``, the (mean) exploration rate, is kept for four-output genomes' agents."""
    w = setting.world
    return {"genome": name, "setting": setting.key, "obstacles": None if w.map_file else w.n_obstacles,
            "wrap": w.wrap, "map": w.map_file, "seed": seed, "agent": agent,
            "alpha": float(params[0]), "gamma": float(params[1]), "lam": float(params[2]),
            **({} if epsilon is None else {"epsilon": float(epsilon)}),
            "train_score": float(train), "test_score": float(test)}


def evaluate_item(item: GRNItem | FixedItem) -> list[dict]:
    """One seed of one setting: the four GRN agents of a genome, or one fixed triple."""
    if isinstance(item, FixedItem):
        r = evaluate(Job(item.setting.world, item.cfg, item.seed, item.params))
        return [_row("", item.setting, item.seed, item.agent, item.params, r["train_score"], r["test_score"])]
    task = CoverageTask(item.setting.world, item.cfg, item.seed)
    grid_map, eps = task_episodes(task)
    scenarios = scenarios_for(int(grid_map.obstacles.sum()), item.cfg.scenarios)
    dynamic = train_with_genome(task, item.genome, record_params=True)
    ab = ablate(dynamic.params_log, dynamic.inputs_log,
                np.random.default_rng(np.random.SeedSequence(list(item.shuffle_seed))))
    results = {
        "dynamic": dynamic,
        "frozen_mean": train_agent(grid_map, item.cfg, item.seed, tuple(ab.mean), episodes=eps, record_params=True),
        "per_state_mean": train_agent(grid_map, item.cfg, item.seed, param_table=ab.table, episodes=eps,
                                      record_params=True),
        "shuffled": train_agent(grid_map, item.cfg, item.seed, param_seq=ab.shuffled, episodes=eps,
                                record_params=True),
    }
    if not item.genome.modulates_epsilon:
        return [_row(item.genome_name, item.setting, item.seed, agent, exact_mean(res.params_log),
                     res.train_score, test_score(res.Q, scenarios, item.cfg.epsilon))
                for agent, res in results.items()]
    # Epsilon alone ablated: the GRN still sets alpha, gamma, lambda; it explores at a constant instead.
    own = replace(modulation_of(item.genome), epsilon=False)
    used = {agent: exact_mean(res.params_log)[EPSILON_INDEX] for agent, res in results.items()}
    used["epsilon_fixed"] = item.cfg.epsilon
    used["epsilon_frozen"] = float(ab.mean[EPSILON_INDEX])
    for agent in EPSILON_ABLATIONS:
        results[agent] = train_agent(grid_map, replace(item.cfg, epsilon=used[agent]), item.seed, modulation=own,
                                     episodes=eps, record_params=True)
    return [_row(item.genome_name, item.setting, item.seed, agent, exact_mean(res.params_log), res.train_score,
                 test_score(res.Q, scenarios, item.cfg.epsilon), used[agent]) for agent, res in results.items()]


# ---------------------------------------------------------------- statistics

def holm(pvalues) -> np.ndarray:
    """Holm's step-down adjusted p-values (same order as given)."""
    p = np.asarray(pvalues, dtype=np.float64)
    order = np.argsort(p, kind="stable")
    m = len(p)
    adjusted = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return adjusted


def paired_stats(diff, rng: np.random.Generator, n_boot: int = 10_000) -> dict:
    """Median of paired differences, its percentile-bootstrap 95 % interval, and a two-sided Wilcoxon test.

    Zero differences are dropped by the test (Wilcoxon's convention); when
    every difference is zero there is nothing to test and p = 1.
    """
    d = np.asarray(diff, dtype=np.float64)
    medians = np.median(d[rng.integers(0, len(d), size=(n_boot, len(d)))], axis=1)
    lo, hi = np.percentile(medians, [2.5, 97.5])
    if np.all(d == 0):
        stat, p = 0.0, 1.0
    else:
        res = wilcoxon(d, alternative="two-sided")
        stat, p = float(res.statistic), float(res.pvalue)
    return {"n": int(len(d)), "median_diff": float(np.median(d)), "mean_diff": float(np.mean(d)),
            "ci_low": float(lo), "ci_high": float(hi), "wilcoxon_W": stat, "p": p,
            "wins": int(np.sum(d < 0)), "losses": int(np.sum(d > 0))}  # d < 0: the first agent scored higher


def compare_all(rows: list[dict], seed: int, n_boot: int = 10_000) -> list[dict]:
    """Every (genome, setting, column, ablation): ablation - dynamic per seed, with Holm across the table.

    ``wins`` counts seeds where the dynamic GRN scores higher than the
    ablation (difference < 0), ``losses`` the opposite.
    """
    by = {}
    for r in rows:
        by[(r["genome"], r["setting"], r["agent"], r["seed"])] = r
    genomes = sorted({r["genome"] for r in rows if r["genome"]})
    with_epsilon = {r["genome"] for r in rows if r["agent"] in EPSILON_ABLATIONS}
    settings = list(dict.fromkeys(r["setting"] for r in rows))
    stats = []
    for gi, g in enumerate(genomes):
        for si, s in enumerate(settings):
            seeds = sorted(k[3] for k in by if k[:3] == (g, s, "dynamic"))
            for ci, column in enumerate(COLUMNS):
                base = np.array([by[(g, s, "dynamic", x)][column] for x in seeds])
                for ai, agent in enumerate(ablations_of(g in with_epsilon)):
                    owner = "" if agent in ("paper_grid_best", "extended_grid_best") else g
                    other = np.array([by[(owner, s, agent, x)][column] for x in seeds])
                    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(gi, si, ci, ai)))
                    st = paired_stats(other - base, rng, n_boot)
                    stats.append({"genome": g, "setting": s, "column": column, "ablation": agent,
                                  "dynamic_mean": float(base.mean()), "ablation_mean": float(other.mean()), **st})
    for st, p in zip(stats, holm([st["p"] for st in stats])):
        st["p_holm"] = float(p)
        st["dynamic_better"] = bool(st["p_holm"] < ALPHA and st["median_diff"] < 0)
        st["dynamic_worse"] = bool(st["p_holm"] < ALPHA and st["median_diff"] > 0)
    return stats


def verdicts(stats: list[dict]) -> list[dict]:
    """Per genome, setting and column: does the dynamic GRN beat every ablation, significantly?"""
    out = {}
    for st in stats:
        key = (st["genome"], st["setting"], st["column"])
        v = out.setdefault(key, {"genome": key[0], "setting": key[1], "column": key[2], "beats_all": True,
                                 "beaten_by": [], "ties": []})
        if not st["dynamic_better"]:
            v["beats_all"] = False
            (v["beaten_by"] if st["dynamic_worse"] else v["ties"]).append(st["ablation"])
    return list(out.values())


# ---------------------------------------------------------------- the command

def select_fixed(settings: list[Setting], cfg: TrainConfig, seeds: list[int], pool, progress: bool) -> dict:
    """Per setting, the best triple on the paper's grid and on the extended grid, by mean training score."""
    values = EXTENDED_VALUES
    # Chosen by training score only, so the 1331 x seeds runs skip the test scenarios.
    jobs = [Job(st.world, cfg, s, (a, g, lam), score_test=False) for st in settings for s in seeds
            for a in values for g in values for lam in values]
    rows = run_ordered(pool, evaluate, jobs, desc="selection sweep", chunksize=len(values) ** 2,
                       progress=progress)
    per = len(seeds) * len(values) ** 3
    chosen = {}
    paper = set(DEFAULT_VALUES)
    for i, st in enumerate(settings):
        part = rows[i * per:(i + 1) * per]
        ext = best_params(part)
        pap = best_params([r for r in part if {r["alpha"], r["gamma"], r["lam"]} <= paper])

        def score(t, part=part):
            return float(np.mean([r["train_score"] for r in part if (r["alpha"], r["gamma"], r["lam"]) == t]))
        chosen[st.key] = {"paper_grid_best": {"params": list(pap), "selection_train_mean": score(pap)},
                          "extended_grid_best": {"params": list(ext), "selection_train_mean": score(ext)}}
    return chosen


def check_seeds(eval_seeds: list[int], selection_seeds: list[int]) -> None:
    if set(eval_seeds) & set(selection_seeds):
        raise InputError(f"selection seeds {selection_seeds[0]}-{selection_seeds[-1]} overlap the evaluation "
                         f"seeds {eval_seeds[0]}-{eval_seeds[-1]}", None, "--first-selection-seed")
    for what, used in reserved_seeds().items():
        for flag, seeds in (("--first-seed", eval_seeds), ("--first-selection-seed", selection_seeds)):
            clash = [s for s in seeds if s in used]
            if clash:
                raise InputError(f"seed {clash[0]} is one the shipped genomes were evolved or selected on "
                                 f"({what}); choose seeds outside it", None, flag)


def load_genomes(paths, epsilon: bool = False) -> list[tuple[str, Genome, dict]]:
    """(name, genome, record) for each file, every file checked before anything runs (and of the kind asked)."""
    out, names = [], set()
    for path in paths:
        genome = Genome.from_json(Path(path), epsilon=epsilon)
        name = Path(path).stem
        if name in names:
            raise InputError("two genome files share this name; rename one", str(path), "--genome")
        names.add(name)
        data = Path(path).read_bytes()
        meta = json.loads(data).get("meta", {})
        out.append((name, genome, {"file": str(path), "sha256": hashlib.sha256(data).hexdigest(),
                                   "proteins": genome.size, "meta_source": meta.get("source")}))
    if not out:
        raise InputError("no genome files given or found", str(EPSILON_GENOMES if epsilon else GENOMES_DIR), "--genome")
    return out


def run_ablation(genomes: list[tuple[str, Genome, dict]], settings: list[Setting], cfg: TrainConfig,
                 eval_seeds: list[int], selection_seeds: list[int], out, pool, seed: int = 0,
                 n_boot: int = 10_000, progress: bool = True, command=None, workers=None,
                 scheduler=None) -> dict:
    from neuromod.ablation_plots import ablation_figure
    from neuromod.table2 import machine_description

    out = Path(out)
    check_seeds(eval_seeds, selection_seeds)
    t0 = time.perf_counter()
    started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    chosen = select_fixed(settings, cfg, selection_seeds, pool, progress)
    t_select = time.perf_counter() - t0
    items: list = []
    for si, st in enumerate(settings):
        for s in eval_seeds:
            for agent in ("paper_grid_best", "extended_grid_best"):
                items.append(FixedItem(st, cfg, s, agent, tuple(chosen[st.key][agent]["params"])))
            for gi, (name, genome, _) in enumerate(genomes):
                items.append(GRNItem(genome, name, st, cfg, s, (seed, gi, si, s)))
    rows = [r for chunk in run_ordered(pool, evaluate_item, items, desc="ablation", chunksize=4,
                                       progress=progress) for r in chunk]
    stats = compare_all(rows, seed, n_boot)
    wall = time.perf_counter() - t0
    meta = {"version": __version__, "command": command, "config": cfg.to_dict(), "seed": seed, "wall_s": wall,
            "started": started, "eval_seeds": eval_seeds, "selection_seeds": selection_seeds, "bootstrap": n_boot,
            "settings": [{"key": st.key, "label": st.label, **asdict(st.world)}
                                                 for st in settings],
            "genomes": {name: rec for name, _, rec in genomes}, "fixed_baselines": chosen,
            "extended_values": list(EXTENDED_VALUES), "paper_values": list(DEFAULT_VALUES),
            "selection_wall_s": t_select, "workers": workers, "scheduler": scheduler,
            "machine": machine_description()}
    v = verdicts(stats)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "ablation.csv", rows_csv(rows, meta, any(g.modulates_epsilon for _, g, _ in genomes)))
    markdown = ablation_markdown(stats, v, meta, settings)
    write_atomic(out / "ablation.md", markdown)
    write_json(out / "ablation.json", {**meta, "stats": stats, "verdicts": v})
    for column in COLUMNS:
        ablation_figure(rows, settings, column, out / f"ablation_{column.split('_')[0]}.png",
                        labels={a: SHORT[a] for a in dict.fromkeys(s["ablation"] for s in stats)})
    return {"rows": rows, "stats": stats, "verdicts": v, "markdown": markdown, "wall_s": wall}


def rows_csv(rows: list[dict], meta: dict, epsilon: bool = False) -> str:
    """The CSV; ``epsilon`` (a four-output genome ran) adds the exploration rate column, empty for fixed rows."""
    header = {k: meta[k] for k in ("version", "seed", "started", "command", "eval_seeds", "selection_seeds")}
    fields = EPSILON_CSV_FIELDS if epsilon else CSV_FIELDS
    lines = ["# " + json.dumps(header, sort_keys=True), ",".join(fields)]
    for r in rows:
        lines.append(",".join("" if r.get(f) is None else f"{r[f]:.10g}" if isinstance(r[f], float) else str(r[f])
                              for f in fields))
    return "\n".join(lines) + "\n"


SHORT = {"frozen_mean": "frozen mean", "per_state_mean": "per-state mean", "shuffled": "shuffled",
         "paper_grid_best": "paper grid best", "extended_grid_best": "extended grid best",
         "epsilon_fixed": "ε fixed (--epsilon)", "epsilon_frozen": "ε frozen at mean"}


def _cell(st: dict) -> str:
    mark = "**" if st["p_holm"] < ALPHA else ""
    return (f"{mark}{st['median_diff']:+.3f}{mark} [{st['ci_low']:+.3f}, {st['ci_high']:+.3f}] "
            f"p={st['p_holm']:.2g}")


def ablation_markdown(stats: list[dict], v: list[dict], meta: dict, settings: list[Setting]) -> str:
    n = len(meta["eval_seeds"])
    lines = ["# Does dynamic modulation matter? (neuromod ablation)", "",
             f"{n} evaluation seeds ({meta['eval_seeds'][0]}-{meta['eval_seeds'][-1]}), the same for every agent; "
             f"fixed baselines chosen on {len(meta['selection_seeds'])} selection seeds "
             f"({meta['selection_seeds'][0]}-{meta['selection_seeds'][-1]}) by mean training score. "
             f"neuromod {meta['version']}; wall time {meta['wall_s']:.0f} s "
             f"({meta['selection_wall_s']:.0f} s of it the selection sweep) with "
             f"{'a Dask cluster' if meta['scheduler'] else str(meta['workers'] or 'all') + ' worker(s)'} on a "
             f"{meta['machine']['cores_available']}-core machine.", "",
             "Each cell: median over seeds of (ablation − dynamic GRN) [bootstrap 95 % interval], Holm-adjusted "
             "p of a two-sided Wilcoxon signed-rank test across the whole table; **bold** when p < 0.05. "
             "Negative: the dynamic GRN scores higher.", ""]
    changed = {k: meta["config"][k] for k in CHANGE_FIELDS if k in meta["config"]}
    if changed:
        lines += ["The room changes (neuromod.changes), for every agent alike: "
                  + ", ".join(f"{k.replace('_', ' ')} {v:g}" for k, v in changed.items()) + ".", ""]
    labels = {st.key: st.label for st in settings}
    for genome in dict.fromkeys(s["genome"] for s in stats):
        ablations = list(dict.fromkeys(s["ablation"] for s in stats if s["genome"] == genome))
        for column in COLUMNS:
            lines += [f"## {genome}: {column.replace('_', ' ')}", "",
                      "| setting | dynamic (mean) | " + " | ".join(SHORT[a] for a in ablations) + " |",
                      "|---" * (2 + len(ablations)) + "|"]
            for key in labels:
                cells = {s["ablation"]: s for s in stats
                         if s["genome"] == genome and s["setting"] == key and s["column"] == column}
                if not cells:
                    continue
                first = next(iter(cells.values()))
                lines.append(f"| {labels[key]} | {first['dynamic_mean']:.3f} | "
                             + " | ".join(_cell(cells[a]) for a in ablations) + " |")
            lines.append("")
    lines += ["## Fixed baselines (chosen on the selection seeds)", "",
              "| setting | paper grid best (α, γ, λ) | selection train | extended grid best (α, γ, λ) | "
              "selection train |", "|---|---|---|---|---|"]
    for key, c in meta["fixed_baselines"].items():
        p, e = c["paper_grid_best"], c["extended_grid_best"]
        lines.append(f"| {labels[key]} | ({', '.join(f'{x:g}' for x in p['params'])}) | "
                     f"{p['selection_train_mean']:.3f} | ({', '.join(f'{x:g}' for x in e['params'])}) | "
                     f"{e['selection_train_mean']:.3f} |")
    lines += ["", "## Where the dynamic GRN beats every ablation (Holm p < 0.05, median in its favour)", "",
              "| genome | setting | column | beats all | significantly worse than | no significant difference |",
              "|---|---|---|---|---|---|"]
    for x in v:
        lines.append(f"| {x['genome']} | {labels[x['setting']]} | {x['column']} | "
                     f"{'yes' if x['beats_all'] else 'no'} | {', '.join(SHORT[a] for a in x['beaten_by']) or '-'} | "
                     f"{', '.join(SHORT[a] for a in x['ties']) or '-'} |")
    return "\n".join(lines) + "\n"
