"""The paper's parameter analysis (section VI): alpha, gamma, lambda on a uniform grid.

Every triple is trained on the same seeds; for one seed all triples share one
map and one random stream (common random numbers), so differences between
triples come from the parameters, not from luck.
"""

from __future__ import annotations

import csv
import io
from collections import Counter
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from neuromod.maps import GridMap, empty_map, load_map, random_map
from neuromod.parallel import run_ordered
from neuromod.scenarios import scenarios_for, test_score
from neuromod.stats import sample_std
from neuromod.training import Episodes, TrainConfig, draw_episodes, train_agent

DEFAULT_VALUES = tuple(round(0.1 * i, 1) for i in range(1, 11))  # the paper's grid {0.1, ..., 1}
EXTENDED_VALUES = (0.0,) + DEFAULT_VALUES  # with the corner the paper leaves out: 11^3 = 1331 triples
COLUMNS = ("alpha", "gamma", "lam", "seed", "train_score", "test_score")
PARAMS = ("alpha", "gamma", "lam")


@dataclass(frozen=True)
class World:
    """Where agents train: a shipped map file, or random maps drawn from each run's seed."""

    n_obstacles: int = 0
    wrap: bool = True
    placement: str = "uniform"
    map_file: str | None = None

    def grid_map(self, seed: int) -> GridMap:
        if self.map_file:
            return _load_cached(self.map_file)
        if self.n_obstacles == 0:
            return empty_map(self.wrap, "empty")
        return random_map(self.n_obstacles, seed, wrap=self.wrap, placement=self.placement)


@lru_cache(maxsize=4)
def _load_cached(path: str) -> GridMap:
    return load_map(path)


@lru_cache(maxsize=16)
def _episodes(world: World, cfg: TrainConfig, seed: int) -> tuple[GridMap, Episodes]:
    grid_map = world.grid_map(seed)
    return grid_map, draw_episodes(grid_map, cfg, seed)


@dataclass(frozen=True)
class Job:
    world: World
    cfg: TrainConfig
    seed: int
    params: tuple[float, float, float]
    score_test: bool = True  # False: a selection sweep that ranks by training score only (test_score NaN)


def evaluate(job: Job) -> dict:
    """Train one agent and score it: one row of sweep.csv."""
    grid_map, eps = _episodes(job.world, job.cfg, job.seed)
    result = train_agent(grid_map, job.cfg, job.seed, job.params, episodes=eps)
    a, g, lam = job.params
    if job.score_test:
        scenarios = scenarios_for(int(grid_map.obstacles.sum()), job.cfg.scenarios)
        test = test_score(result.Q, scenarios, job.cfg.epsilon)
    else:
        test = float("nan")
    return {"alpha": a, "gamma": g, "lam": lam, "seed": job.seed, "train_score": result.train_score,
            "test_score": test}


def run_sweep(world: World, seeds, values, cfg: TrainConfig, pool, progress: bool = True) -> list[dict]:
    """Every (alpha, gamma, lambda) in values^3 on every seed; rows ordered by seed, then triple."""
    jobs = [Job(world, cfg, int(seed), (a, g, lam))
            for seed in seeds for a in values for g in values for lam in values]
    # Chunks of whole seeds' neighbourhoods keep each worker's episode cache warm.
    return run_ordered(pool, evaluate, jobs, desc="sweep", chunksize=max(1, len(values) ** 2), progress=progress)


def rows_to_csv(rows: list[dict]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{row[k]:.10g}" if isinstance(row[k], float) else row[k]) for k in COLUMNS})
    return out.getvalue()


def mean_by_triple(rows: list[dict], key: str) -> dict[tuple, float]:
    acc: dict[tuple, list[float]] = {}
    for row in rows:
        acc.setdefault((row["alpha"], row["gamma"], row["lam"]), []).append(row[key])
    return {triple: float(np.mean(v)) for triple, v in acc.items()}


def best_params(rows: list[dict], key: str = "train_score") -> tuple[float, float, float]:
    """The triple with the highest mean ``key`` over seeds ("highest score at the end of training")."""
    means = mean_by_triple(rows, key)
    return max(means, key=lambda t: (means[t], tuple(-x for x in t)))


def best_summary(rows: list[dict]) -> dict:
    """Best triple, its scores (mean and stdev over seeds), and the modal best value of each parameter."""
    triple = best_params(rows)
    chosen = [r for r in rows if (r["alpha"], r["gamma"], r["lam"]) == triple]
    per_seed: dict[int, list[dict]] = {}
    for row in rows:
        per_seed.setdefault(row["seed"], []).append(row)
    modal = {}
    for name in PARAMS:
        winners = [max(rs, key=lambda r: r["train_score"])[name] for rs in per_seed.values()]
        modal[name] = Counter(winners).most_common(1)[0][0]
    return {
        "best": dict(zip(PARAMS, triple)),
        "train_mean": float(np.mean([r["train_score"] for r in chosen])),
        "train_std": sample_std([r["train_score"] for r in chosen]),
        "test_mean": float(np.mean([r["test_score"] for r in chosen])),
        "test_std": sample_std([r["test_score"] for r in chosen]),
        "modal_best": modal,
        "n_seeds": len(per_seed),
    }


def rank_of(rows: list[dict], triple: tuple, key: str = "train_score") -> dict:
    """Where ``triple`` ranks (1 = best) by mean ``key``, and how many triples lie within one stdev of the best."""
    means = mean_by_triple(rows, key)
    order = sorted(means, key=lambda t: (-means[t], tuple(-x for x in t)))
    best = order[0]
    spread = sample_std([r[key] for r in rows if (r["alpha"], r["gamma"], r["lam"]) == best])
    key_t = next((t for t in means if np.allclose(t, triple)), None)
    return {"triple": list(triple), "rank": order.index(key_t) + 1 if key_t else None,
            "mean": means[key_t] if key_t else None, "of": len(order),
            "within_one_sd_of_best": int(sum(means[t] > means[best] - spread for t in means))}


@dataclass
class Slice:
    """A 2-D cut of the sweep at one value of one parameter, averaged over seeds."""

    fixed: str
    value: float
    x: str
    y: str
    xs: list[float] = field(default_factory=list)
    ys: list[float] = field(default_factory=list)
    grid: np.ndarray | None = None


def slice_at(rows: list[dict], fixed: str, value: float, key: str = "test_score") -> Slice:
    x, y = [p for p in PARAMS if p != fixed]
    means = mean_by_triple(rows, key)
    idx = PARAMS.index(fixed)
    xs = sorted({t[PARAMS.index(x)] for t in means})
    ys = sorted({t[PARAMS.index(y)] for t in means})
    grid = np.full((len(ys), len(xs)), np.nan)
    for t, v in means.items():
        if np.isclose(t[idx], value):
            grid[ys.index(t[PARAMS.index(y)]), xs.index(t[PARAMS.index(x)])] = v
    return Slice(fixed, value, x, y, xs, ys, grid)
