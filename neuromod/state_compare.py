"""Beyond the paper: the nearest-dirt agent against the paper's, paired, on seeds nobody selected on.

For every setting (map family), every evaluation seed s (the map
``World.grid_map(s)`` and the agent's random stream, shared by both agents)
and every parameter source, two agents train and are scored: one with the
paper's state (the 8 view cells), one with the nearest-dirt state (plus the
direction of the nearest dirty cell outside the view, ``neuromod.nearest_dirt``).
Same SARSA(lambda), same episodes and uniforms; only the state differs.

Sources: each genome (its GRN sets alpha, gamma, lambda from the paper's
three inputs, for both agents); the best fixed triple on the extended grid
{0, 0.1, ..., 1}, chosen on separate selection seeds once with the paper's
state (``paper_state_best``) and once with the nearest-dirt state
(``nearest_state_best``), each run by both agents; and ``own_best``, each
agent with the triple chosen for its own state. Statistics as in
``neuromod.ablation`` (their one owner): per source, setting and score column
the paired difference (nearest-dirt - paper) per seed, its median with a
seeded bootstrap 95 % interval, a two-sided Wilcoxon signed-rank test and
Holm's correction across the whole table.
"""

from __future__ import annotations

import datetime
import json
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from basekit.atomic import write_atomic, write_json
from neuromod import __version__
from neuromod.ablation import ALPHA, Setting, check_seeds, holm, paired_stats, select_fixed
from neuromod.evolution import CoverageTask, task_episodes, train_with_genome
from neuromod.grn import Genome
from neuromod.nearest_dirt import BEYOND_PAPER, NEAREST_DIRT, PAPER
from neuromod.parallel import run_ordered
from neuromod.scenarios import scenarios_for, test_score
from neuromod.training import TrainConfig, train_agent

STATES = (PAPER, NEAREST_DIRT)
COLUMNS = ("train_score", "test_score")
FIXED = {"paper_state_best": PAPER, "nearest_state_best": NEAREST_DIRT}  # source -> the state it was chosen with
OWN_BEST = "own_best"
CSV_FIELDS = ("source", "setting", "obstacles", "wrap", "map", "seed", "state", "alpha", "gamma", "lam",
              "train_score", "test_score")


@dataclass(frozen=True)
class Item:
    """One seed of one setting under one source: the paper's agent and the nearest-dirt agent."""

    setting: Setting
    cfg: TrainConfig
    seed: int
    source: str
    genome: Genome | None = None
    params: tuple[float, float, float] | None = None


def evaluate_item(item: Item) -> list[dict]:
    """Both agents of one item (a worker entry)."""
    rows = []
    w = item.setting.world
    for state in STATES:
        cfg = replace(item.cfg, state=state)
        task = CoverageTask(w, cfg, item.seed)
        grid_map, eps = task_episodes(task)
        if item.genome is not None:
            res = train_with_genome(task, item.genome, record_params=True)
            a, g, lam = (float(v) for v in res.params_log.reshape(-1, res.params_log.shape[-1]).mean(axis=0)[:3])
        else:
            res = train_agent(grid_map, cfg, item.seed, item.params, episodes=eps)
            a, g, lam = item.params
        scenarios = scenarios_for(int(grid_map.obstacles.sum()), cfg.scenarios)
        rows.append({"source": item.source, "setting": item.setting.key,
                     "obstacles": None if w.map_file else w.n_obstacles, "wrap": w.wrap, "map": w.map_file,
                     "seed": item.seed, "state": state, "alpha": a, "gamma": g, "lam": lam,
                     "train_score": float(res.train_score),
                     "test_score": float(test_score(res.Q, scenarios, cfg.epsilon))})
    return rows


def _pairs(by: dict, source: str, setting: str, column: str):
    """(paper, nearest-dirt) scores per seed of one comparison; own_best pairs the two fixed sources."""
    paper_src, near_src = ("paper_state_best", "nearest_state_best") if source == OWN_BEST else (source, source)
    seeds = sorted(k[3] for k in by if k[:3] == (paper_src, setting, PAPER))
    return (np.array([by[(paper_src, setting, PAPER, x)][column] for x in seeds]),
            np.array([by[(near_src, setting, NEAREST_DIRT, x)][column] for x in seeds]))


def compare(rows: list[dict], seed: int, n_boot: int = 10_000) -> list[dict]:
    """Per source (and own_best), setting and column: nearest-dirt - paper per seed, Holm across the table."""
    by = {(r["source"], r["setting"], r["state"], r["seed"]): r for r in rows}
    sources = list(dict.fromkeys(r["source"] for r in rows))
    if all(s in sources for s in FIXED):
        sources.append(OWN_BEST)
    settings = list(dict.fromkeys(r["setting"] for r in rows))
    stats = []
    for oi, src in enumerate(sources):
        for si, s in enumerate(settings):
            for ci, column in enumerate(COLUMNS):
                paper, nearest = _pairs(by, src, s, column)
                rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(oi, si, ci)))
                st = paired_stats(nearest - paper, rng, n_boot)
                stats.append({"source": src, "setting": s, "column": column, "paper_mean": float(paper.mean()),
                              "nearest_mean": float(nearest.mean()), **st})
    for st, p in zip(stats, holm([st["p"] for st in stats])):
        st["p_holm"] = float(p)
        # paired_stats' wins count d < 0; here d = nearest - paper, so they are the paper agent's wins.
        st["paper_wins"], st["nearest_wins"] = st.pop("wins"), st.pop("losses")
        st["nearest_better"] = bool(st["p_holm"] < ALPHA and st["median_diff"] > 0)
        st["nearest_worse"] = bool(st["p_holm"] < ALPHA and st["median_diff"] < 0)
    return stats


def run_compare(genomes: list[tuple[str, Genome, dict]], settings: list[Setting], cfg: TrainConfig,
                eval_seeds: list[int], selection_seeds: list[int], out, pool, seed: int = 0,
                n_boot: int = 10_000, progress: bool = True, command=None, workers=None, scheduler=None) -> dict:
    """The whole comparison: selection, training, statistics; writes nearest_dirt.{csv,md,json}."""
    from neuromod.table2 import machine_description

    out = Path(out)
    check_seeds(eval_seeds, selection_seeds)
    t0 = time.perf_counter()
    started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    chosen = {}
    for source, state in FIXED.items():
        picked = select_fixed(settings, replace(cfg, state=state), selection_seeds, pool, progress)
        chosen[source] = {k: v["extended_grid_best"] for k, v in picked.items()}
    t_select = time.perf_counter() - t0
    items = []
    for st in settings:
        for s in eval_seeds:
            for source in FIXED:
                items.append(Item(st, cfg, s, source, params=tuple(chosen[source][st.key]["params"])))
            for name, genome, _ in genomes:
                items.append(Item(st, cfg, s, name, genome=genome))
    rows = [r for chunk in run_ordered(pool, evaluate_item, items, desc="nearest-dirt vs paper", chunksize=4,
                                       progress=progress) for r in chunk]
    stats = compare(rows, seed, n_boot)
    wall = time.perf_counter() - t0
    meta = {"version": __version__, "command": command, "config": cfg.to_dict(), "seed": seed, "wall_s": wall,
            "label": BEYOND_PAPER, "started": started, "eval_seeds": eval_seeds, "selection_seeds": selection_seeds,
            "bootstrap": n_boot, "settings": [{"key": st.key, "label": st.label, **asdict(st.world)}
                                              for st in settings],
            "genomes": {name: rec for name, _, rec in genomes}, "fixed_baselines": chosen,
            "selection_wall_s": t_select, "workers": workers, "scheduler": scheduler,
            "machine": machine_description()}
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "nearest_dirt.csv", rows_csv(rows, meta))
    markdown = compare_markdown(stats, meta, settings)
    write_atomic(out / "nearest_dirt.md", markdown)
    write_json(out / "nearest_dirt.json", {**meta, "stats": stats})
    return {"rows": rows, "stats": stats, "markdown": markdown, "wall_s": wall, "fixed": chosen}


def rows_csv(rows: list[dict], meta: dict) -> str:
    header = {k: meta[k] for k in ("version", "seed", "started", "command", "label", "eval_seeds",
                                    "selection_seeds")}
    lines = ["# " + json.dumps(header, sort_keys=True), ",".join(CSV_FIELDS)]
    for r in rows:
        lines.append(",".join("" if r[f] is None else f"{r[f]:.10g}" if isinstance(r[f], float) else str(r[f])
                              for f in CSV_FIELDS))
    return "\n".join(lines) + "\n"


def _cell(st: dict) -> str:
    mark = "**" if st["p_holm"] < ALPHA else ""
    return (f"{st['paper_mean']:.3f} → {st['nearest_mean']:.3f}: {mark}{st['median_diff']:+.3f}{mark} "
            f"[{st['ci_low']:+.3f}, {st['ci_high']:+.3f}] p={st['p_holm']:.2g}")


SOURCE_LABEL = {"paper_state_best": "triple best for the paper's state",
                "nearest_state_best": "triple best for the nearest-dirt state", OWN_BEST: "each its own best triple"}


def compare_markdown(stats: list[dict], meta: dict, settings: list[Setting]) -> str:
    n = len(meta["eval_seeds"])
    labels = {st.key: st.label for st in settings}
    sources = list(dict.fromkeys(s["source"] for s in stats))
    lines = [f"# The nearest-dirt agent ({BEYOND_PAPER}) against the paper's (neuromod nearest-dirt)", "",
             f"{n} evaluation seeds ({meta['eval_seeds'][0]}-{meta['eval_seeds'][-1]}), the same map and stream "
             "for both agents; fixed triples chosen on the extended grid on "
             f"{len(meta['selection_seeds'])} selection seeds ({meta['selection_seeds'][0]}-"
             f"{meta['selection_seeds'][-1]}) by mean training score, once per state. neuromod {meta['version']}; "
             f"wall time {meta['wall_s']:.0f} s ({meta['selection_wall_s']:.0f} s of it the selection sweeps) "
             f"with {'a Dask cluster' if meta['scheduler'] else str(meta['workers'] or 'all') + ' worker(s)'} on a "
             f"{meta['machine']['cores_available']}-core machine.", "",
             "Each cell: mean paper → mean nearest-dirt; median over seeds of (nearest-dirt − paper) [bootstrap "
             "95 % interval], Holm-adjusted p of a two-sided Wilcoxon signed-rank test across the whole table; "
             "**bold** when p < 0.05. Positive: the nearest-dirt agent scores higher.", ""]
    for column in COLUMNS:
        lines += [f"## {column.replace('_', ' ')}", "",
                  "| setting | " + " | ".join(SOURCE_LABEL.get(s, s) for s in sources) + " |",
                  "|---" * (1 + len(sources)) + "|"]
        for key in labels:
            cells = {s["source"]: s for s in stats if s["setting"] == key and s["column"] == column}
            lines.append(f"| {labels[key]} | " + " | ".join(_cell(cells[s]) for s in sources) + " |")
        lines.append("")
    lines += ["## Fixed triples (extended grid, chosen on the selection seeds)", "",
              "| setting | best for the paper's state (α, γ, λ) | selection train | best for the nearest-dirt state "
              "(α, γ, λ) | selection train |", "|---|---|---|---|---|"]
    for key in labels:
        p, q = meta["fixed_baselines"]["paper_state_best"][key], meta["fixed_baselines"]["nearest_state_best"][key]
        lines.append(f"| {labels[key]} | ({', '.join(f'{x:g}' for x in p['params'])}) | "
                     f"{p['selection_train_mean']:.3f} | ({', '.join(f'{x:g}' for x in q['params'])}) | "
                     f"{q['selection_train_mean']:.3f} |")
    return "\n".join(lines) + "\n"
