"""Many seeded evolutions of the coverage task, checkpointed after every generation.

``run_evolution`` drives ``EvolveSpec.runs`` independent runs of
``neuromod.evolution.GRNEvolution`` through any executor, writes each run's
best genome, its fitness per generation and ``result.json``, and resumes a
killed run so that it ends identical to an uninterrupted one.
"""

from __future__ import annotations

import datetime
import hashlib
import itertools
import json
import time
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from basekit.atomic import write_atomic, write_json
from basekit.errors import InputError
from basekit.progress import progress as progress_bar
from basekit.streams import TASK_DRAW_KEY
from basekit.userfiles import check_known_keys, check_mapping, read_json
from neuromod import __version__
from neuromod.evolution import (
    CoverageTask,
    GRNEvolution,
    StabilityFilter,
    StrategyParams,
    cross_train_scores,
    fitness_batch,
    stability_check,
    task_episodes,
    train_with_genome,
)
from neuromod.grn import MODULATED_WITH_EPSILON, STEPS_PER_ACTION, WARMUP_STEPS
from neuromod.scenarios import scenarios_for, test_score
from neuromod.stats import sample_std
from neuromod.sweep import World
from neuromod.training import TrainConfig


@dataclass(frozen=True)
class EvolveSpec:
    """Everything that fixes the outcome of ``runs`` independent evolutions."""

    world: World
    seed: int  # evolution seed: run r draws from SeedSequence(seed, spawn_key=(r,))
    runs: int = 25
    first_env_seed: int = 0  # run r trains on env seed first_env_seed + r (map and agent stream)
    map_seed: int | None = None  # one random map for every run instead of one per env seed
    strategy: StrategyParams = StrategyParams()
    cfg: TrainConfig = TrainConfig()
    stability: StabilityFilter = StabilityFilter()
    tasks_per_eval: int = 1  # K > 1: every genome is scored on K tasks redrawn each generation
    epsilon: bool = False  # evolve four-output genomes that also modulate epsilon (beyond the paper)

    def tasks(self) -> list[CoverageTask]:
        """Each run's own task: its fitness task when K = 1, and its stability filter's always."""
        return [CoverageTask(self.world, self.cfg, self.first_env_seed + r, self.map_seed)
                for r in range(self.runs)]

    def generation_tasks(self, run: int, generation: int) -> tuple[CoverageTask, ...]:
        """The tasks every genome of ``run`` is scored on in ``generation`` (0: the initial population).

        K = 1 is the paper's evolution: the run's own task, every generation.
        K > 1 draws K distinct env seeds (each a map and an agent stream) from
        ``SeedSequence(seed, spawn_key=(run, TASK_DRAW_KEY, generation))`` in
        ``GENERALIST_ENV_SEEDS``, a range no other command trains or selects on.
        """
        if self.tasks_per_eval == 1:
            return (self.tasks()[run],)
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(run, TASK_DRAW_KEY, generation)))
        lo, hi = GENERALIST_ENV_SEEDS
        seeds = lo + rng.choice(hi - lo, size=self.tasks_per_eval, replace=False)
        return tuple(CoverageTask(self.world, self.cfg, int(s), self.map_seed) for s in seeds)

    def to_dict(self) -> dict:
        world = asdict(self.world)
        if self.world.map_file:
            world["map_sha256"] = _file_digest(self.world.map_file)
        stability = asdict(self.stability)
        stability["targets"] = list(self.stability.targets)
        return {"version": __version__, "seed": self.seed, "runs": self.runs,
                "first_env_seed": self.first_env_seed, "map_seed": self.map_seed, "world": world,
                "strategy": self.strategy.to_dict(), "train": self.cfg.to_dict(), "stability": stability,
                "warmup_steps": WARMUP_STEPS, "grn_steps_per_action": STEPS_PER_ACTION,
                # Only K > 1 is recorded, so checkpoints of the paper's evolution stay resumable.
                **({"tasks_per_eval": self.tasks_per_eval,
                    "task_draw": {"seed": self.seed, "spawn_key": ["run", TASK_DRAW_KEY, "generation"],
                                  "env_seeds": list(GENERALIST_ENV_SEEDS)}}
                   if self.tasks_per_eval != 1 else {}),
                # Only when set, like K: the paper's checkpoints stay as they were.
                **({"modulate_epsilon": True} if self.epsilon else {})}

    def validate(self) -> EvolveSpec:
        if not (isinstance(self.tasks_per_eval, int) and 1 <= self.tasks_per_eval <= MAX_TASKS_PER_EVAL):
            raise InputError(f"must be an integer in [1, {MAX_TASKS_PER_EVAL}], got {self.tasks_per_eval!r}",
                             None, "--tasks-per-eval")
        return self


GENERALIST_ENV_SEEDS = (100_000, 1_100_000)  # env seeds drawn for K > 1: disjoint from Table II and ablations
MAX_TASKS_PER_EVAL = 100
# The generalist shipped from a K > 1 evolution is the run-best genome with the highest mean training
# score on these env seeds, on which no genome was evolved (and which the ablation never evaluates on).
GENERALIST_SELECTION_SEEDS = range(4000, 4020)


def _file_digest(path: str) -> str:
    try:
        with open(path, "rb") as fh:
            return hashlib.sha256(fh.read()).hexdigest()
    except OSError as err:
        raise InputError(f"cannot read map file ({err.strerror})", path) from None


def _first_difference(old, new, prefix: str = "") -> str | None:
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            where = f"{prefix}.{key}" if prefix else key
            if key not in old or key not in new:
                return where
            diff = _first_difference(old[key], new[key], where)
            if diff:
                return diff
        return None
    if isinstance(old, (list, tuple)) and isinstance(new, (list, tuple)):
        if len(old) != len(new):
            return prefix
        for i, (a, b) in enumerate(zip(old, new)):
            diff = _first_difference(a, b, f"{prefix}[{i}]")
            if diff:
                return diff
        return None
    return None if old == new else prefix


def _lookup(d: dict, dotted: str):
    cur = d
    for part in dotted.replace("[", ".[").split("."):
        if not part:
            continue
        if part.startswith("["):
            cur = cur[int(part[1:-1])]
        elif isinstance(cur, dict) and part in cur:
            cur = cur[part]
        else:
            return "(absent)"
    return cur


CHECKPOINT = "checkpoint.json"
CHECKPOINT_LIMIT = 256 * 1024**2
"""Largest checkpoint read: 1.6 million proteins at ~160 bytes each (the paper's 25 x 50 genomes are 10 MB)."""
CSV_COLUMNS = ("generation", "best", "mean", "worst", "best_size", "mean_size")


def content_digest(content: dict) -> str:
    """sha256 of the canonical JSON of ``content`` (sorted keys, no spaces; floats by repr, which round-trips)."""
    text = json.dumps(content, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def write_checkpoint(out: Path, config: dict, started: str, runs: list[GRNEvolution]) -> None:
    """The state after a generation, with the digest of it and of the spec that proves it on resume."""
    content = {"config": config, "started": started, "runs": [es.state_dict() for es in runs]}
    write_json(out / CHECKPOINT, {**content, "digest": content_digest(content)}, allow_nan=False)


def _read_checkpoint(out) -> dict:
    path = Path(out) / CHECKPOINT
    if not path.is_file():
        raise InputError("holds no checkpoint.json: nothing to resume", str(out), "--resume")
    state = read_json(path, error=InputError, limit=CHECKPOINT_LIMIT)
    if not isinstance(state, dict) or set(state) != {"config", "started", "runs", "digest"}:
        raise InputError("is not a checkpoint this program wrote (want config, started, runs, digest)", str(path))
    for key, kind, what in (("config", dict, "a mapping"), ("started", str, "a time as text"),
                            ("runs", list, "a list"), ("digest", str, "a sha256 as text")):
        if not isinstance(state[key], kind):
            raise InputError(f"must be {what}, got {type(state[key]).__name__}", str(path), key)
    content = {k: v for k, v in state.items() if k != "digest"}
    if state["digest"] != content_digest(content):
        raise InputError("does not match its digest: it was edited or damaged, so it cannot be resumed",
                         str(path), "digest")
    return state


RUN_KEYS = ("params", "rng", "generation", "population", "fitness", "history", "filter_draws", "filter_passed")
"""A checkpoint run's fields (``GRNEvolution.state_dict``)."""
RNG_KEYS = ("bit_generator", "state", "has_uint32", "uinteger")


def _count(value, high: int) -> bool:
    return not isinstance(value, bool) and isinstance(value, int) and 0 <= value <= high


def _number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float))


def _check_rng(rng, path: str, fld: str) -> None:
    """A PCG64 state as numpy writes it: 128-bit state and increment, a cached 32-bit word."""
    if not isinstance(rng, dict):
        raise InputError("must be a PCG64 generator's state", path, fld)
    check_known_keys(rng, RNG_KEYS, path, fld, error=InputError)
    if rng.get("bit_generator") != "PCG64":
        raise InputError(f"must be 'PCG64', got {rng.get('bit_generator')!r}", path, f"{fld}.bit_generator")
    inner = rng.get("state")
    if not isinstance(inner, dict) or set(inner) != {"state", "inc"}:
        raise InputError("must hold state and inc", path, f"{fld}.state")
    for key in ("state", "inc"):
        if not _count(inner[key], 2**128 - 1):
            raise InputError(f"must be an integer in [0, 2^128), got {inner[key]!r}", path, f"{fld}.state.{key}")
    if rng.get("has_uint32") not in (0, 1) or isinstance(rng.get("has_uint32"), bool):
        raise InputError(f"must be 0 or 1, got {rng.get('has_uint32')!r}", path, f"{fld}.has_uint32")
    if not _count(rng.get("uinteger"), 2**32 - 1):
        raise InputError(f"must be an integer in [0, 2^32), got {rng.get('uinteger')!r}", path, f"{fld}.uinteger")


def _check_history(history, gen: int, spec: EvolveSpec, path: str, fld: str) -> None:
    """One row per generation told (0 .. gen), each with the fitness.csv columns as numbers."""
    keys = CSV_COLUMNS + (("env_seeds",) if spec.tasks_per_eval > 1 else ())
    if not isinstance(history, list) or len(history) != gen + 1:
        raise InputError(f"must be a list of {gen + 1} rows (generations 0..{gen})", path, fld)
    for g, row in enumerate(history):
        where = f"{fld}[{g}]"
        check_mapping(row, keys, path, where, error=InputError)
        if row["generation"] != g or isinstance(row["generation"], bool):
            raise InputError(f"must be {g}, got {row['generation']!r}", path, f"{where}.generation")
        for key in ("best", "mean", "worst", "mean_size"):
            if not _number(row[key]):
                raise InputError(f"must be a number, got {row[key]!r}", path, f"{where}.{key}")
        if not _count(row["best_size"], spec.strategy.max_proteins):
            raise InputError(f"must be an integer in [0, {spec.strategy.max_proteins}], got {row['best_size']!r}",
                             path, f"{where}.best_size")
        if "env_seeds" in keys and not (isinstance(row["env_seeds"], list) and len(row["env_seeds"]) ==
                                        spec.tasks_per_eval and all(_count(v, 2**32 - 1) for v in row["env_seeds"])):
            raise InputError(f"must be {spec.tasks_per_eval} env seeds", path, f"{where}.env_seeds")


def _check_state(state: dict, spec: EvolveSpec, path: str) -> None:
    """What a digest cannot prove: every field of every run is what a run of this spec writes, and its
    strategy is the command line's (a digest recomputed by hand faces these checks)."""
    from neuromod.grn import genome_from_dict

    runs = state["runs"]
    if not isinstance(runs, list) or len(runs) != spec.runs:
        raise InputError(f"must hold {spec.runs} runs", path, "runs")
    params = spec.strategy.to_dict()
    pop_size = spec.strategy.population
    for r, run in enumerate(runs):
        fld = f"runs[{r}]"
        check_mapping(run, RUN_KEYS, path, fld, error=InputError)
        gen = run["generation"]
        if isinstance(gen, bool) or not isinstance(gen, int) or not -1 <= gen <= spec.strategy.generations:
            raise InputError(f"must be an integer in [-1, {spec.strategy.generations}], got {gen!r}", path,
                             f"{fld}.generation")
        key = _first_difference(run["params"], params) if isinstance(run["params"], dict) else ""
        if key is not None:
            raise InputError(f"differ from the command line's strategy: {key or 'params'} is "
                             f"{_lookup(run['params'], key) if key else run['params']!r} there, "
                             f"{_lookup(params, key) if key else params!r} now", path, f"{fld}.params")
        _check_rng(run["rng"], path, f"{fld}.rng")
        pop, fit = run["population"], run["fitness"]
        want = pop_size if gen >= 0 else 0
        if not isinstance(pop, list) or len(pop) != want:
            raise InputError(f"must hold {want} genomes", path, f"{fld}.population")
        for i, genome in enumerate(pop):
            genome_from_dict(genome, f"{path}: {fld}.population[{i}]")
        if gen < 0 and fit is not None:
            raise InputError("must be null before the first generation is told", path, f"{fld}.fitness")
        if gen >= 0 and not (isinstance(fit, list) and len(fit) == pop_size and all(_number(v) for v in fit)):
            raise InputError(f"must hold {pop_size} fitness values", path, f"{fld}.fitness")
        _check_history(run["history"], gen, spec, path, f"{fld}.history")
        draws, passed = run["filter_draws"], run["filter_passed"]
        if not _count(draws, spec.strategy.max_filter_draws):
            raise InputError(f"must be an integer in [0, {spec.strategy.max_filter_draws}], got {draws!r}", path,
                             f"{fld}.filter_draws")
        if not _count(passed, draws):
            raise InputError(f"must be an integer in [0, filter_draws = {draws}], got {passed!r}", path,
                             f"{fld}.filter_passed")


def _fitness_csv(meta: dict, history: list[dict]) -> str:
    lines = ["# " + json.dumps(meta, sort_keys=True), ",".join(CSV_COLUMNS)]
    for h in history:
        lines.append(",".join(f"{h[c]:.10g}" if isinstance(h[c], float) else str(h[c]) for c in CSV_COLUMNS))
    return "\n".join(lines) + "\n"


def _write_run_files(out, spec: EvolveSpec, runs: list[GRNEvolution], started: str) -> None:
    for r, es in enumerate(runs):
        if es.fitness is None:
            continue
        folder = out / f"run_{r:02d}"
        folder.mkdir(exist_ok=True)
        meta = {"seed": spec.seed, "run": r, "env_seed": spec.first_env_seed + r, "version": __version__,
                "started": started}
        if spec.tasks_per_eval > 1:
            meta["tasks_per_eval"] = spec.tasks_per_eval
            meta["last_env_seeds"] = es.history[-1]["env_seeds"]
        if spec.epsilon:
            meta["modulated"] = list(MODULATED_WITH_EPSILON)
        write_atomic(folder / "fitness.csv", _fitness_csv(meta, es.history))
        genome, fit = es.best()
        write_atomic(folder / "best_genome.json", genome.to_json(meta={
            **meta, "fitness": fit, "generation": es.generation,
            "obstacles": spec.world.n_obstacles if not spec.world.map_file else None, "map": spec.world.map_file}))


def check_resumable(spec: EvolveSpec, out) -> dict:
    """The checkpoint in ``out`` if its digest holds and ``spec`` made it, else an InputError."""
    config = spec.to_dict()
    state = _read_checkpoint(out)
    key = _first_difference(state["config"], config)
    if key:
        raise InputError(f"was made with another configuration: {key} is "
                         f"{_lookup(state['config'], key)!r} there, {_lookup(config, key)!r} now",
                         str(out), "--resume")
    _check_state(state, spec, str(Path(out) / CHECKPOINT))
    return state


def resume_runs(spec: EvolveSpec, out: Path, accepts) -> tuple[list[GRNEvolution], str]:
    """The runs and start time of the checkpoint in ``out``, checked by :func:`check_resumable`."""
    state = check_resumable(spec, out)
    try:
        runs = [GRNEvolution.from_state(s, a, str(out / CHECKPOINT)) for s, a in zip(state["runs"], accepts)]
    except (KeyError, TypeError, ValueError, AttributeError) as err:
        raise InputError(f"checkpoint.json is damaged ({err})", str(out), "--resume") from None
    return runs, state["started"]


def start_runs(spec: EvolveSpec, out: Path, accepts) -> tuple[list[GRNEvolution], str]:
    """Fresh runs, run r from ``SeedSequence(seed, spawn_key=(r,))``, into an ``out`` holding no run."""
    if (out / CHECKPOINT).exists():
        raise InputError("already holds a run (checkpoint.json): continue it with --resume, "
                         "or choose another --out", str(out), "--out")
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", str(out), "--out")
    runs = [GRNEvolution(spec.strategy, np.random.SeedSequence(spec.seed, spawn_key=(r,)), a, spec.epsilon)
            for r, a in enumerate(accepts)]
    return runs, datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def trainings_per_run(spec: EvolveSpec, generation: int) -> int:
    """Training sessions one run has done once ``generation`` has been told (-1: none)."""
    pop, k = spec.strategy.population, spec.tasks_per_eval
    per_gen = pop * k * (2 if k > 1 else 1)  # later generations re-score the parents when k > 1
    return 0 if generation < 0 else pop * k + generation * per_gen


def evolve_generation(spec: EvolveSpec, runs: list[GRNEvolution], pool, on_done=lambda n: None) -> None:
    """Ask every unfinished run for a generation, score it through ``pool`` and tell the fitness back."""
    chunk = max(1, -(-spec.strategy.population // 2))
    active = [r for r, es in enumerate(runs) if not es.done]
    asked = {r: runs[r].ask() for r in active}
    gen_tasks = {r: spec.generation_tasks(r, runs[r].generation + 1) for r in active}
    # With tasks redrawn every generation the parents are scored again beside their children.
    rescore = {r: spec.tasks_per_eval > 1 and runs[r].generation >= 0 for r in active}
    batch = {r: asked[r] + (runs[r].population if rescore[r] else []) for r in active}
    items = [(r, i, batch[r][i:i + chunk]) for r in active for i in range(0, len(batch[r]), chunk)]
    futures = {pool.submit(fitness_batch, (gen_tasks[r], genomes)): (r, i, len(genomes))
               for r, i, genomes in items}
    fitness = {r: [None] * len(batch[r]) for r in active}
    for fut in as_completed(futures):
        r, i, n = futures[fut]
        fitness[r][i:i + n] = fut.result()
        on_done(n * len(gen_tasks[r]))
    for r in active:
        n = len(asked[r])
        runs[r].tell(fitness[r][:n], fitness[r][n:] if rescore[r] else None)
        if spec.tasks_per_eval > 1:
            runs[r].history[-1]["env_seeds"] = [t.env_seed for t in gen_tasks[r]]


def finish_evolution(spec: EvolveSpec, out: Path, runs: list[GRNEvolution], pool, started: str,
                     command, t0: float) -> dict:
    """Score each run's best genome, pick the generalist (K > 1) and write ``result.json`` (timed from ``t0``)."""
    result = _final_scores(spec, spec.tasks(), runs)
    if spec.tasks_per_eval > 1:
        generalist = select_generalist(spec, runs, pool, started, command)
        write_atomic(out / GENERALIST_FILE, json.dumps(generalist, indent=2) + "\n")
        result["generalist"] = {"file": GENERALIST_FILE, **generalist["meta"]["selection"]}
    record = {"version": __version__, "command": command, "config": spec.to_dict(), "seed": spec.seed,
              "wall_s": time.perf_counter() - t0, "started": started, **result,
              "timing": {"finished": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}}
    write_json(out / "result.json", record)
    return record


def run_evolution(spec: EvolveSpec, out, pool, resume: bool = False, progress: bool = True,
                  stop_after: int | None = None, command: list[str] | None = None) -> dict | None:
    """Evolve ``spec.runs`` runs generation by generation, checkpointing ``out`` after each one.

    All runs advance together so that one generation's evaluations fill the
    pool. With ``resume`` the checkpoint in ``out`` must prove itself (its
    digest) and hold the same configuration; it then continues exactly where
    it stopped. ``stop_after`` (tests) returns None after that many
    generations of this call, as a kill would.
    """
    out = Path(out)
    spec.validate()
    config = spec.to_dict()
    accepts = [stability_check(t, spec.stability) for t in spec.tasks()]
    runs, started = (resume_runs if resume else start_runs)(spec, out, accepts)
    out.mkdir(parents=True, exist_ok=True)
    for es, a in zip(runs, accepts):
        es.accept = a
    t0 = time.perf_counter()
    total = trainings_per_run(spec, spec.strategy.generations) * spec.runs
    done = sum(trainings_per_run(spec, es.generation) for es in runs)
    with progress_bar(total=total, initial=done, desc=f"evolve seed {spec.seed}", unit="training",
                      quiet=not progress) as bar:
        for step in itertools.count():
            if all(es.done for es in runs):
                break
            if stop_after is not None and step >= stop_after:
                return None
            evolve_generation(spec, runs, pool, bar.update)
            write_checkpoint(out, config, started, runs)
            _write_run_files(out, spec, runs, started)
    return finish_evolution(spec, out, runs, pool, started, command, t0)


def _final_scores(spec: EvolveSpec, tasks: list[CoverageTask], runs: list[GRNEvolution]) -> dict:
    rows = []
    for r, (task, es) in enumerate(zip(tasks, runs)):
        genome, fit = es.best()
        res = train_with_genome(task, genome)
        grid_map = task_episodes(task)[0]
        scenarios = scenarios_for(int(grid_map.obstacles.sum()), task.cfg.scenarios)
        rows.append({"run": r, "env_seed": task.env_seed, "map": grid_map.name, "best_fitness": fit,
                     "train_score": res.train_score, "test_score": test_score(res.Q, scenarios, task.cfg.epsilon),
                     "best_size": genome.size, "filter_draws": es.filter_draws, "filter_passed": es.filter_passed,
                     "genome": f"run_{r:02d}/best_genome.json"})
    train = [row["train_score"] for row in rows]
    test = [row["test_score"] for row in rows]
    return {"runs": rows, "summary": {"train_mean": float(np.mean(train)), "train_std": sample_std(train),
                                      "test_mean": float(np.mean(test)), "test_std": sample_std(test),
                                      "best_fitness_mean": float(np.mean([r["best_fitness"] for r in rows]))}}


GENERALIST_FILE = "best_generalist.json"


def select_generalist(spec: EvolveSpec, runs: list[GRNEvolution], pool, started: str, command=None) -> dict:
    """The run-best genome with the highest mean training score on GENERALIST_SELECTION_SEEDS.

    Those env seeds (maps and agent streams) are disjoint from every task the
    evolution drew, so the choice rewards what carries over, not what was
    tuned; the genome file's ``meta`` records the rule and the scores.
    """
    tasks = [CoverageTask(spec.world, spec.cfg, s, spec.map_seed) for s in GENERALIST_SELECTION_SEEDS]
    bests = [es.best()[0] for es in runs]
    futures = [pool.submit(cross_train_scores, (g, tasks)) for g in bests]
    scores = np.array([f.result() for f in futures])  # (run, selection task)
    i = int(np.argmax(scores.mean(axis=1)))
    chosen = json.loads(bests[i].to_json())
    chosen["meta"] = {
        "source": f"neuromod evolve --tasks-per-eval {spec.tasks_per_eval}, run {i} of {spec.runs}",
        "version": __version__, "evolution_seed": spec.seed, "started": started, "run": i, "command": command,
        "config": spec.to_dict(),
        "selection": {"rule": "highest mean training score over the selection env seeds",
                      "env_seeds": [GENERALIST_SELECTION_SEEDS.start, GENERALIST_SELECTION_SEEDS.stop - 1],
                      "mean_train": float(scores[i].mean()), "std_train": sample_std(scores[i]),
                      "mean_train_per_run": [float(x) for x in scores.mean(axis=1)],
                      "best_fitness": runs[i].best()[1]},
    }
    return chosen
