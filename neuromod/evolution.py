"""Evolving GRNs: GRNEAT's operators and the paper's ask/tell evolution strategy.

The strategy (section V) is a (mu + lambda)-like scheme: every parent makes
one child, by mutation (0.75) or by GRNEAT's aligning crossover (0.25) with a
partner chosen by a tournament of 7; the child replaces its parent when its
fitness is lower. Half of the initial population is drawn until it passes a
stability filter. Fitness lives outside: ``ask()`` hands out genomes,
``tell(fitness)`` takes their fitness (lower is better), so the same strategy
serves any task. The coverage task (``CoverageTask``) and the stability filter
are below it, and ``neuromod.evolve_run`` runs many seeded runs with
checkpoints.

Operators follow the authors' GRNEAT Java code (see docs/GRN.md for the two
places where this deliberately differs).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache

import numpy as np

from basekit.argtypes import non_negative, positive
from basekit.errors import InputError
from basekit.flags import config_flag
from neuromod.grn import (
    BETA_RANGE,
    DELTA_RANGE,
    GRN,
    N_INPUTS,
    N_MODULATED,
    N_OUTPUTS,
    REGULATORY,
    STEPS_PER_ACTION,
    TAG_SIZE,
    WARMUP_STEPS,
    Genome,
    Protein,
    genome_from_dict,
    random_genome,
    random_protein,
)
from neuromod.maps import GridMap, random_map
from neuromod.sweep import World
from neuromod.training import Episodes, Modulation, TrainConfig, TrainResult, draw_episodes, train_agent

MAX_POPULATION = 10_000  # parents (the paper: 50)
MAX_GENERATIONS = 10_000  # the paper: 50


@dataclass(frozen=True)
class StrategyParams:
    """The evolution strategy's constants (Table I and GRNEAT's defaults); the first two are flags (basekit.flags)."""

    population: int = field(default=50, metadata=config_flag(
        "parents, each making one child per generation (Table I)",
        positive(int, MAX_POPULATION, "parents")))
    generations: int = field(default=50, metadata=config_flag(
        "generations after the initial one (Table I)", non_negative(int, MAX_GENERATIONS, "generations")))
    p_crossover: float = 0.25  # a child is a crossover with this probability, else a mutation (GRNEAT)
    tournament: int = 7  # size of the tournament that picks the crossover partner (Table I)
    p_add: float = 0.5  # mutation: add a random regulatory gene (GRNEAT)
    p_delete: float = 0.25  # mutation: delete a random regulatory gene (GRNEAT)
    p_change: float = 0.25  # mutation: redraw one tag, or beta, or delta (GRNEAT)
    align_threshold: float = 0.15  # crossover pairs regulatory genes closer than this (GRNEAT)
    min_regulatory: int = 1  # never fewer regulatory genes than this (GRNEAT: inputs + outputs + 1)
    max_proteins: int = 50  # growth cap (GRNEAT's non-GREAT default); keeps a step cheap
    initial_regulatory: tuple[int, int] = (1, 10)  # initial regulatory genes, uniform in [lo, hi]
    stable_fraction: float = 0.5  # share of the initial population that must pass the filter (paper)
    max_filter_draws: int = 20_000  # per run; beyond it the rest of the population is unfiltered

    def validate(self, source: str = "strategy") -> StrategyParams:
        for name in ("population", "tournament", "max_proteins", "max_filter_draws"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 1):
                raise InputError(f"must be a positive integer, got {getattr(self, name)!r}", source, name)
        if self.population < 2:
            raise InputError(f"must be at least 2, got {self.population}", source, "population")
        if not (isinstance(self.generations, int) and self.generations >= 0):
            raise InputError(f"must be a non-negative integer, got {self.generations!r}", source, "generations")
        for name, limit in (("population", MAX_POPULATION), ("generations", MAX_GENERATIONS)):
            if getattr(self, name) > limit:
                raise InputError(f"must be at most {limit} (docs/LIMITS.md), got {getattr(self, name)}",
                                 source, name)
        for name in ("p_crossover", "stable_fraction", "align_threshold"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise InputError(f"must be in [0, 1], got {getattr(self, name)!r}", source, name)
        if min(self.p_add, self.p_delete, self.p_change) < 0 or self.p_add + self.p_change <= 0:
            raise InputError("mutation probabilities must be >= 0 with p_add + p_change > 0", source, "p_add")
        lo, hi = self.initial_regulatory
        if not (self.min_regulatory <= lo <= hi and N_INPUTS + N_OUTPUTS + hi <= self.max_proteins):
            raise InputError(f"must satisfy min_regulatory <= lo <= hi within max_proteins, got {lo, hi}",
                             source, "initial_regulatory")
        return self

    def to_dict(self) -> dict:
        d = asdict(self)
        d["initial_regulatory"] = list(self.initial_regulatory)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> StrategyParams:
        d = dict(d)
        d["initial_regulatory"] = tuple(d["initial_regulatory"])
        return cls(**d)


# ---------------------------------------------------------------- operators

def gene_distance(a: Protein, b: Protein) -> float:
    """GRNEAT's gene distance: (0.75 |d id| + 0.125 |d enh| + 0.125 |d inh|) / p; 1 across types."""
    if a.type != b.type:
        return 1.0
    return (0.75 * abs(a.id - b.id) + 0.125 * abs(a.enh - b.enh) + 0.125 * abs(a.inh - b.inh)) / TAG_SIZE


def _with(genome: Genome, proteins=None, beta=None, delta=None) -> Genome:
    return Genome(genome.beta if beta is None else beta, genome.delta if delta is None else delta,
                  tuple(genome.proteins if proteins is None else proteins))


def mutate(genome: Genome, rng: np.random.Generator, params: StrategyParams) -> Genome:
    """One of add / delete / change, picked by their probabilities; an impossible pick is redrawn."""
    weights = np.array([params.p_add, params.p_delete, params.p_change], dtype=float)
    while True:
        op = int(np.searchsorted(np.cumsum(weights), rng.random() * weights.sum(), side="right"))
        op = min(op, 2)
        if op == 0:
            if genome.size >= params.max_proteins:
                continue
            return _with(genome, genome.proteins + (random_protein(rng, REGULATORY),))
        if op == 1:
            if genome.n_regulatory <= params.min_regulatory:
                continue
            victim = N_INPUTS + genome.n_outputs + int(rng.integers(genome.n_regulatory))
            return _with(genome, genome.proteins[:victim] + genome.proteins[victim + 1:])
        # Change: uniform over every gene and the two dynamics coefficients. GRNEAT's
        # loop is off by two (its first two genes can never change); here all can.
        which = int(rng.integers(genome.size + 2))
        if which == genome.size:
            return _with(genome, beta=float(rng.uniform(*BETA_RANGE)))
        if which == genome.size + 1:
            return _with(genome, delta=float(rng.uniform(*DELTA_RANGE)))
        p = genome.proteins[which]
        tag = int(rng.integers(3))
        value = int(rng.integers(TAG_SIZE))
        q = Protein(value if tag == 0 else p.id, value if tag == 1 else p.enh, value if tag == 2 else p.inh,
                    p.type)
        proteins = list(genome.proteins)
        proteins[which] = q
        return _with(genome, proteins)


def crossover(a: Genome, b: Genome, rng: np.random.Generator, params: StrategyParams) -> Genome:
    """GRNEAT's aligning crossover (v1b).

    Each input and output gene comes from either parent; regulatory genes are
    paired greedily (after shuffling both lists) with the closest unpaired gene
    of the other parent below ``align_threshold``, one of each pair is kept,
    and every unpaired gene of both parents is kept. beta and delta come from
    either parent. A child above ``max_proteins`` loses random regulatory genes.
    """
    if a.n_outputs != b.n_outputs:
        raise ValueError("crossover of a three-output and a four-output genome")
    head = N_INPUTS + a.n_outputs
    proteins = [a.proteins[i] if rng.random() < 0.5 else b.proteins[i] for i in range(head)]
    reg_a = list(a.proteins[head:])
    reg_b = list(b.proteins[head:])
    reg_a = [reg_a[i] for i in rng.permutation(len(reg_a))]
    reg_b = [reg_b[i] for i in rng.permutation(len(reg_b))]
    paired_b = [False] * len(reg_b)
    kept_a = []
    chosen = []
    for ga in reg_a:
        best, best_d = -1, np.inf
        for j, gb in enumerate(reg_b):
            if not paired_b[j]:
                d = gene_distance(ga, gb)
                if d < params.align_threshold and d < best_d:
                    best, best_d = j, d
        if best >= 0:
            chosen.append(ga if rng.random() < 0.5 else reg_b[best])
            paired_b[best] = True
        else:
            kept_a.append(ga)
    regulatory = chosen + kept_a + [gb for j, gb in enumerate(reg_b) if not paired_b[j]]
    beta = a.beta if rng.random() < 0.5 else b.beta
    delta = a.delta if rng.random() < 0.5 else b.delta
    room = params.max_proteins - head
    if len(regulatory) > room:
        keep = np.sort(rng.choice(len(regulatory), size=room, replace=False))
        regulatory = [regulatory[i] for i in keep]
    return Genome(beta, delta, tuple(proteins + regulatory))


# ---------------------------------------------------------------- the strategy

class GRNEvolution:
    """Ask/tell evolution strategy over GRN genomes (lower fitness is better).

    ``accept`` is the stability filter used for the initial population (a
    deterministic genome -> bool); the strategy never evaluates fitness itself.
    ``epsilon``: evolve four-output genomes, which also modulate epsilon.
    """

    def __init__(self, params: StrategyParams, seed: np.random.SeedSequence | int,
                 accept: Callable[[Genome], bool] | None = None, epsilon: bool = False):
        self.params = params.validate()
        self.epsilon = bool(epsilon)
        if self.epsilon and N_INPUTS + N_OUTPUTS + 1 + params.initial_regulatory[1] > params.max_proteins:
            raise InputError("leaves no room for a four-output genome's initial regulatory genes", "strategy",
                             "initial_regulatory")
        seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self.rng = np.random.default_rng(seq)
        self.accept = accept
        self.generation = -1  # -1: the initial population has not been evaluated yet
        self.population: list[Genome] = []
        self.fitness: np.ndarray | None = None
        self.history: list[dict] = []
        self.filter_draws = 0
        self.filter_passed = 0
        self._pending: list[Genome] | None = None

    @property
    def done(self) -> bool:
        return self.generation >= self.params.generations

    def ask(self) -> list[Genome]:
        if self._pending is not None:
            raise RuntimeError("ask() called twice without tell()")
        if self.done:
            raise RuntimeError("the evolution is finished")
        self._pending = self._initial() if self.generation < 0 else self._children()
        return list(self._pending)

    def tell(self, fitness, parent_fitness=None) -> None:
        """Fitness of the asked genomes; each child replaces its parent iff strictly lower.

        ``parent_fitness`` re-scores the parents first, on the same tasks as
        their children (needed when the tasks change from one generation to
        the next, so that child and parent are compared on equal terms).
        """
        if self._pending is None:
            raise RuntimeError("tell() without ask()")
        fitness = np.asarray(fitness, dtype=np.float64)
        if fitness.shape != (len(self._pending),) or not np.all(np.isfinite(fitness)):
            raise ValueError(f"need {len(self._pending)} finite fitness values, got {fitness!r}")
        if parent_fitness is not None:
            if self.generation < 0:
                raise ValueError("the initial population has no parents to re-score")
            parent_fitness = np.asarray(parent_fitness, dtype=np.float64)
            if parent_fitness.shape != (len(self.population),) or not np.all(np.isfinite(parent_fitness)):
                raise ValueError(f"need {len(self.population)} finite parent fitness values")
            self.fitness = parent_fitness
        if self.generation < 0:
            self.population = self._pending
            self.fitness = fitness
        else:
            better = fitness < self.fitness
            for i in np.flatnonzero(better):
                self.population[i] = self._pending[i]
            self.fitness = np.where(better, fitness, self.fitness)
        self._pending = None
        self.generation += 1
        self.history.append(self._stats())

    def best(self) -> tuple[Genome, float]:
        i = int(np.argmin(self.fitness))
        return self.population[i], float(self.fitness[i])

    def _stats(self) -> dict:
        f = self.fitness
        i = int(np.argmin(f))
        return {"generation": self.generation, "best": float(f[i]), "mean": float(f.mean()),
                "worst": float(f.max()), "best_size": self.population[i].size,
                "mean_size": float(np.mean([g.size for g in self.population]))}

    def _random(self) -> Genome:
        lo, hi = self.params.initial_regulatory
        return random_genome(self.rng, int(self.rng.integers(lo, hi + 1)), self.epsilon)

    def _initial(self) -> list[Genome]:
        p = self.params
        n_stable = int(round(p.population * p.stable_fraction)) if self.accept is not None else 0
        stable: list[Genome] = []
        while len(stable) < n_stable and self.filter_draws < p.max_filter_draws:
            g = self._random()
            self.filter_draws += 1
            if self.accept(g):
                stable.append(g)
        self.filter_passed = len(stable)
        return stable + [self._random() for _ in range(p.population - len(stable))]

    def _tournament(self, exclude: int) -> int:
        p = self.params
        others = np.delete(np.arange(p.population), exclude)
        picks = self.rng.choice(others, size=min(p.tournament, len(others)), replace=False)
        return int(picks[np.argmin(self.fitness[picks])])

    def _children(self) -> list[Genome]:
        p = self.params
        children = []
        for i, parent in enumerate(self.population):
            if self.rng.random() < p.p_crossover:
                children.append(crossover(parent, self.population[self._tournament(i)], self.rng, p))
            else:
                children.append(mutate(parent, self.rng, p))
        return children

    # A checkpoint is plain JSON: floats round-trip exactly through repr.
    def state_dict(self) -> dict:
        if self._pending is not None:
            raise RuntimeError("checkpoint between tell() and ask() only")
        return {"params": self.params.to_dict(), "rng": self.rng.bit_generator.state,
                "generation": self.generation, "population": [g.to_dict() for g in self.population],
                "fitness": None if self.fitness is None else [float(x) for x in self.fitness],
                "history": self.history, "filter_draws": self.filter_draws, "filter_passed": self.filter_passed,
                # Only when set, so the paper's checkpoints are as they were.
                **({"epsilon": True} if self.epsilon else {})}

    @classmethod
    def from_state(cls, state: dict, accept: Callable[[Genome], bool] | None = None,
                   source: str = "checkpoint") -> GRNEvolution:
        epsilon = state.get("epsilon", False) is True
        es = cls(StrategyParams.from_dict(state["params"]), 0, accept, epsilon)
        es.rng.bit_generator.state = state["rng"]
        es.generation = int(state["generation"])
        es.population = [genome_from_dict(g, source, epsilon) for g in state["population"]]
        es.fitness = None if state["fitness"] is None else np.array(state["fitness"], dtype=np.float64)
        es.history = list(state["history"])
        es.filter_draws = int(state["filter_draws"])
        es.filter_passed = int(state["filter_passed"])
        return es


# ---------------------------------------------------------------- the coverage task

def modulation_of(genome: Genome, warmup: int = WARMUP_STEPS) -> Modulation:
    """The GRN ready for the SARSA kernel: E - I, and the state after reset and the warm-up.

    A four-output genome modulates epsilon too (``Modulation.epsilon``).
    """
    grn = GRN(genome)
    grn.warm_up(warmup)
    return Modulation(grn.W, grn.concentrations, float(genome.delta), N_INPUTS, STEPS_PER_ACTION,
                      genome.n_modulated, genome.modulates_epsilon)


@dataclass(frozen=True)
class StabilityFilter:
    """The paper's filter: pass 2 of 3 criteria on alpha, gamma, lambda over a short run.

    A criterion holds when the parameter's standard deviation is below
    ``max_std`` and its mean is within ``tolerance`` of its target
    (0.75 for alpha and gamma, 0.25 for lambda). The run is ``episodes``
    training episode(s) of the task with the GRN modulating a fresh agent.
    """

    targets: tuple[float, float, float] = (0.75, 0.75, 0.25)
    max_std: float = 0.25
    tolerance: float = 0.2
    needed: int = 2
    episodes: int = 1

    def passes(self, params_log: np.ndarray) -> bool:
        """Judged on alpha, gamma, lambda only (a four-output genome's epsilon is free)."""
        log = np.asarray(params_log)
        x = log.reshape(-1, log.shape[-1])[:, :N_MODULATED]
        mean, std = x.mean(axis=0), x.std(axis=0)
        ok = (std < self.max_std) & (np.abs(mean - np.array(self.targets)) <= self.tolerance)
        return int(ok.sum()) >= self.needed


@dataclass(frozen=True)
class CoverageTask:
    """One run's training world: its map and the agent's random stream (seed ``env_seed``).

    The map is ``world.grid_map(env_seed)`` (the sweep's convention, so a GRN
    run and the RL rows with the same seed train on the same map and stream)
    unless ``map_seed`` pins one random map for every run.
    """

    world: World
    cfg: TrainConfig
    env_seed: int
    map_seed: int | None = None

    def grid_map(self) -> GridMap:
        if self.map_seed is not None and not self.world.map_file:
            return random_map(self.world.n_obstacles, self.map_seed, wrap=self.world.wrap,
                              placement=self.world.placement)
        return self.world.grid_map(self.env_seed)


@lru_cache(maxsize=64)
def task_episodes(task: CoverageTask) -> tuple[GridMap, Episodes]:
    """The task's map and its training episodes, drawn once per task (every genome meets the same ones)."""
    grid_map = task.grid_map()
    return grid_map, draw_episodes(grid_map, task.cfg, task.env_seed)


def train_with_genome(task: CoverageTask, genome: Genome, record_params: bool = False) -> TrainResult:
    """Train a fresh agent under the genome's GRN; deterministic given (genome, task)."""
    grid_map, eps = task_episodes(task)
    return train_agent(grid_map, task.cfg, task.env_seed, modulation=modulation_of(genome),
                       record_params=record_params, episodes=eps)


def fitness_of(task: CoverageTask, genome: Genome) -> float:
    """Sum over the training episodes of (1 - fraction cleaned): lower is better."""
    return train_with_genome(task, genome).fitness


def fitness_batch(item: tuple[CoverageTask | tuple[CoverageTask, ...], list[Genome]]) -> list[float]:
    """Picklable worker entry: the fitness of several genomes on one task, or their mean over several.

    The mean over one task is that task's fitness bit for bit (0 + f = f).
    """
    tasks, genomes = item
    if isinstance(tasks, CoverageTask):
        tasks = (tasks,)
    return [sum(fitness_of(t, g) for t in tasks) / len(tasks) for g in genomes]


def cross_train_scores(item: tuple[dict | Genome, list[CoverageTask]]) -> list[float]:
    """Training score of one genome on each task (a worker entry; the genome as a dict or a Genome)."""
    genome, tasks = item
    genome = genome if isinstance(genome, Genome) else genome_from_dict(genome)
    return [train_with_genome(task, genome).train_score for task in tasks]


def stability_check(task: CoverageTask, filt: StabilityFilter) -> Callable[[Genome], bool]:
    short = replace(task, cfg=replace(task.cfg, episodes=filt.episodes))

    def accept(genome: Genome) -> bool:
        return filt.passes(train_with_genome(short, genome, record_params=True).params_log)
    return accept
