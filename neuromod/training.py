"""Training one SARSA(lambda) agent on one map: configuration, random stream, scores.

Each training run draws everything random from one ``SeedSequence(seed)``:
the dirt at each episode start, the start cells and the two uniforms per
action (exploration and tie-breaking). The kernel and the reference are fed
the same draws, so they can be compared exactly. A changing room
(``TrainConfig.regrowth``, ``movers``, ``displace``, ``change_every``) is
drawn by ``neuromod.changes`` from child streams of the same seed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from basekit.argtypes import non_negative, number, positive, unit_float
from basekit.cells import GRID_SIZE
from basekit.errors import InputError
from basekit.flags import config_flag
from basekit.team import MAX_ROBOTS
from neuromod import changes
from neuromod.grid import N_ACTIONS
from neuromod.grn import EPSILON_INDEX, N_MODULATED, STEPS_PER_ACTION
from neuromod.maps import GridMap, reachable
from neuromod.nearest_dirt import BEYOND_PAPER, NEAREST_DIRT, PAPER, STATE_KINDS, n_states
from neuromod.sarsa import MODE_FIXED, MODE_GRN, MODE_SEQUENCE, MODE_TABLE, N_INPUT_STATES, _train

STARTS = ("random", "fixed")
DENOMINATORS = ("all", "reachable")
SCENARIO_SETS = ("shared", "matched")


MAX_EPISODES = 100_000  # training episodes per run (the paper: 50)
MAX_STEPS = 100_000  # steps per episode (the paper: 200)
MAX_TRAIN_STEPS = 10_000_000  # episodes x steps: the up-front random draws take 16 bytes a step (160 MB)
MAX_REGROWTH_EVENTS = MAX_TRAIN_STEPS  # expected regrowth events per run: 16 bytes each, drawn up front
MAX_MOVERS = 10  # wandering obstacles in a 10 x 10 room


@dataclass(frozen=True)
class TrainConfig:
    """What the paper fixes (Table I) and the choices it leaves open (docs/REPRODUCTION.md).

    Each field's metadata is its command-line flag (basekit.flags).
    """

    episodes: int = field(default=50, metadata=config_flag(
        "training episodes (Table I)", positive(int, MAX_EPISODES, "training episodes per run")))
    steps: int = field(default=200, metadata=config_flag(
        "steps per episode (Table I)", positive(int, MAX_STEPS, "steps per episode")))
    epsilon: float = field(default=0.1, metadata=config_flag("p(random move) (Table I)", unit_float))
    q_init: float = field(default=0.0, metadata=config_flag(
        "the uniform initial Q value (an open point)", number(float, low=-1e6, high=1e6)))
    dirt_density: float = field(default=1.0, metadata=config_flag(
        "probability that a free cell starts an episode dirty (an open point)", unit_float, flag="--dirt"))
    start: str = field(default="random", metadata=config_flag(
        "start cell: 'random' (a new free cell each episode) or 'fixed' (one per run)", choices=STARTS))
    denominator: str = field(default="all", metadata=config_flag(
        "dirt counted in 'fraction cleaned': 'all' present, or only 'reachable' from the start cell",
        choices=DENOMINATORS))
    trace_floor: float = field(default=0.0, metadata=config_flag(
        "eligibility traces below this are dropped; 0 is exact SARSA(lambda)", non_negative(float)))
    scenarios: str = field(default="shared", metadata=config_flag(
        "generalisation set: the one 'shared' by all agents, or 'matched' to the map's obstacles",
        choices=SCENARIO_SETS))
    # The changing room (neuromod.changes). Off by default: the paper's room stands still.
    regrowth: float = field(default=0.0, metadata=config_flag(
        "per-step probability that a clean cell becomes dirty again during an episode; 0 (the paper's "
        "room, dirt only comes back between episodes); the authors' multi-robot code uses 1.089e-4 with "
        "10,000-step episodes, 5.4e-3 is that per 200-step episode", unit_float))
    movers: int = field(default=0, metadata=config_flag(
        "obstacles that wander the room during each episode, one cell each, seen as obstructed",
        non_negative(int, MAX_MOVERS, "movers in a 10 x 10 room")))
    mover_speed: float = field(default=0.5, metadata=config_flag(
        "cells per step of each mover (at most 1: a mover never jumps a cell)",
        number(float, low=0.0, low_open=True, high=1.0)))
    displace: int = field(default=0, metadata=config_flag(
        "obstacle cells moved one cell in every arrangement of the room: a new arrangement each episode "
        "(or every --change-every episodes)", non_negative(int, GRID_SIZE * GRID_SIZE, "cells")))
    change_every: int | None = field(default=None, metadata=config_flag(
        "the room changes every K episodes: a new displaced arrangement with --displace, otherwise a new "
        "random map with as many obstacle cells (not set: the room stands still)",
        positive(int, MAX_EPISODES, "episodes")))
    robots: int = field(default=1, metadata=config_flag(
        "robots learning at once on the grid (teammates), each with its own Q-table and parameter source "
        "and seeing the others as obstacles; scores are the team's, the test score robot 0's",
        number(int, low=1, high=MAX_ROBOTS)))
    state: str = field(default=PAPER, metadata=config_flag(
        f"the agent's state: '{PAPER}' (the 8 view cells, the paper's) or '{NEAREST_DIRT}' ({BEYOND_PAPER}: "
        "plus the direction N/E/S/W of the nearest dirty cell outside the view, docs/GRN.md)",
        choices=STATE_KINDS))

    def validate(self, source: str = "config") -> TrainConfig:
        if not (isinstance(self.episodes, int) and self.episodes > 0):
            raise InputError(f"must be a positive integer, got {self.episodes!r}", source, "episodes")
        if not (isinstance(self.steps, int) and self.steps > 0):
            raise InputError(f"must be a positive integer, got {self.steps!r}", source, "steps")
        for name, limit in (("episodes", MAX_EPISODES), ("steps", MAX_STEPS)):
            if getattr(self, name) > limit:
                raise InputError(f"must be at most {limit} (docs/LIMITS.md), got {getattr(self, name)}",
                                 source, name)
        if self.episodes * self.steps > MAX_TRAIN_STEPS:
            raise InputError(f"episodes x steps = {self.episodes * self.steps} is above the limit of "
                             f"{MAX_TRAIN_STEPS} training steps per run (docs/LIMITS.md)", source, "steps")
        for name in ("epsilon", "dirt_density"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
                raise InputError(f"must be in [0, 1], got {value!r}", source, name)
        if not np.isfinite(self.q_init):
            raise InputError(f"must be finite, got {self.q_init!r}", source, "q_init")
        if self.start not in STARTS:
            raise InputError(f"must be one of {', '.join(STARTS)}, got {self.start!r}", source, "start")
        if self.denominator not in DENOMINATORS:
            raise InputError(f"must be one of {', '.join(DENOMINATORS)}, got {self.denominator!r}",
                             source, "denominator")
        if self.scenarios not in SCENARIO_SETS:
            raise InputError(f"must be shared or matched, got {self.scenarios!r}", source, "scenarios")
        if not (0.0 <= self.trace_floor < float("inf")):
            raise InputError(f"must be finite and >= 0, got {self.trace_floor!r}", source, "trace_floor")
        self._validate_changes(source)
        if self.state not in STATE_KINDS:
            raise InputError(f"must be one of {', '.join(STATE_KINDS)}, got {self.state!r}", source, "state")
        return self

    def _validate_changes(self, source: str) -> None:
        if not (isinstance(self.regrowth, (int, float)) and 0.0 <= self.regrowth <= 1.0):
            raise InputError(f"must be in [0, 1], got {self.regrowth!r}", source, "regrowth")
        expected = self.episodes * self.steps * GRID_SIZE * GRID_SIZE * self.regrowth
        if expected > MAX_REGROWTH_EVENTS:
            raise InputError(f"episodes x steps x {GRID_SIZE * GRID_SIZE} cells x regrowth = {expected:.0f} "
                             f"expected regrowth events, above the limit of {MAX_REGROWTH_EVENTS} per run "
                             "(docs/LIMITS.md)", source, "regrowth")
        for name, low, high in (("movers", 0, MAX_MOVERS), ("displace", 0, GRID_SIZE * GRID_SIZE),
                                ("robots", 1, MAX_ROBOTS)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise InputError(f"must be an integer in [{low}, {high}], got {value!r}", source, name)
        if not (isinstance(self.mover_speed, (int, float)) and 0.0 < self.mover_speed <= 1.0):
            raise InputError(f"must be in (0, 1] cells per step, got {self.mover_speed!r}", source, "mover_speed")
        k = self.change_every
        if k is not None:
            if isinstance(k, bool) or not isinstance(k, int) or k < 1:
                raise InputError(f"must be a positive number of episodes, got {k!r}", source, "change_every")
            if k >= self.episodes:
                raise InputError(f"must be below the run's {self.episodes} episodes, or the room never "
                                 f"changes, got {k}", source, "change_every")
        if self.robots > 1 and self.state != PAPER:
            raise InputError(f"a team's robots have the paper's state only, got {self.state!r}", source, "state")
        if self.start == "fixed" and (self.displace or k is not None or self.robots > 1):
            raise InputError("a fixed start cell needs one robot in a room that stands still (no --displace, "
                             "--change-every or --robots)", source, "start")

    @property
    def changes_room(self) -> bool:
        """Whether the obstacles differ between episodes (displaced furniture, a changing map)."""
        return self.displace > 0 or self.change_every is not None

    def to_dict(self) -> dict:
        """The fields; those of the changing room and the state only when set, so a static run's record is
        the paper's (and its checkpoints resume); the nearest-dirt state is labelled beyond the paper."""
        d = asdict(self)
        for name in CHANGE_FIELDS:
            if d[name] == getattr(TrainConfig, name):
                del d[name]
        if self.state == PAPER:
            del d["state"]
        else:
            d["state_label"] = BEYOND_PAPER
        return d


CHANGE_FIELDS = ("regrowth", "movers", "mover_speed", "displace", "change_every", "robots")


@dataclass
class Episodes:
    """Everything random about one training run, drawn up front (the changing room's parts None when off)."""

    dirt: np.ndarray  # (E, 10, 10) bool: dirt at each episode start (start cell excluded)
    starts: np.ndarray  # (E, 2) int64
    rand: np.ndarray  # (E, T + 1, 2) float64 uniforms
    present: np.ndarray  # (E,) dirt counted in the denominator of "fraction cleaned", at the start
    obstacles: np.ndarray | None = None  # (E, 10, 10) bool: each episode's obstacles (None: the map's)
    regrowth: tuple | None = None  # (ev_t, ev_cell, n_events): changes.regrowth_events
    counted: np.ndarray | None = None  # (E, 10, 10) bool: cells whose regrown dirt enters the denominator
    movers: np.ndarray | None = None  # (E, T + 1, M) flat cell of each mover (changes.mover_tracks)
    team_starts: np.ndarray | None = None  # (E, R, 2): every robot's start, robot 0's = starts
    team_rand: np.ndarray | None = None  # (E, T + 1, R, 2): every robot's uniforms, robot 0's = rand

    def episode_obstacles(self, grid_map: GridMap) -> np.ndarray:
        """(E, 10, 10) obstacles, the map's in every episode unless the room changes."""
        if self.obstacles is not None:
            return self.obstacles
        return np.ascontiguousarray(np.broadcast_to(grid_map.obstacles, (len(self.dirt),) + grid_map.obstacles.shape))


def draw_episodes(grid_map: GridMap, cfg: TrainConfig, seed: int) -> Episodes:
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    free = np.argwhere(~grid_map.obstacles)
    fixed_start = free[rng.integers(len(free))]
    obstacles = None
    if cfg.changes_room:
        obstacles = changes.arrangements(grid_map.obstacles, grid_map.wrap, cfg.episodes, cfg.displace,
                                         cfg.change_every, seed)
    dirt = (rng.random((cfg.episodes, GRID_SIZE, GRID_SIZE)) < cfg.dirt_density) & ~(
        grid_map.obstacles if obstacles is None else obstacles)
    if cfg.start == "random":
        picks = rng.integers(len(free), size=cfg.episodes)
        if obstacles is None:
            starts = free[picks]
        else:  # every arrangement has as many free cells as the map
            starts = np.array([np.argwhere(~obstacles[ep])[i] for ep, i in enumerate(picks)])
    else:
        starts = np.repeat(fixed_start[None, :], cfg.episodes, axis=0)
    starts = np.ascontiguousarray(starts, dtype=np.int64)
    dirt[np.arange(cfg.episodes), starts[:, 0], starts[:, 1]] = False
    rand = rng.random((cfg.episodes, cfg.steps + 1, 2))
    eps = Episodes(dirt=dirt, starts=starts, rand=rand, present=np.zeros(cfg.episodes, dtype=np.int64),
                   obstacles=obstacles)
    if cfg.robots > 1:
        eps.team_starts, team_rand = changes.teammates(eps.episode_obstacles(grid_map), starts, cfg.robots,
                                                       cfg.steps, seed)
        eps.team_rand = np.ascontiguousarray(np.concatenate([rand[:, :, None, :], team_rand], axis=2))
        for i in range(1, cfg.robots):
            dirt[np.arange(cfg.episodes), eps.team_starts[:, i, 0], eps.team_starts[:, i, 1]] = False
    counted = _counted_cells(grid_map, cfg, eps)
    eps.present = (dirt & counted).sum(axis=(1, 2)).astype(np.int64)
    if cfg.regrowth > 0:
        eps.regrowth = changes.regrowth_events(cfg.regrowth, cfg.episodes, cfg.steps, GRID_SIZE * GRID_SIZE, seed)
        eps.counted = counted
    if cfg.movers > 0:
        eps.movers = changes.mover_tracks(cfg.movers, cfg.mover_speed, cfg.episodes, cfg.steps,
                                          grid_map.obstacles.shape, seed)
    return eps


def _counted_cells(grid_map: GridMap, cfg: TrainConfig, eps: Episodes) -> np.ndarray:
    """(E, 10, 10): the cells whose dirt enters the denominator: all, or those reachable from a start."""
    shape = (cfg.episodes, GRID_SIZE, GRID_SIZE)
    if cfg.denominator == "all":
        return np.ones(shape, dtype=bool)
    obstacles = eps.episode_obstacles(grid_map)
    starts = eps.team_starts if eps.team_starts is not None else eps.starts[:, None, :]
    cache: dict[tuple, np.ndarray] = {}
    counted = np.zeros(shape, dtype=bool)
    for ep in range(cfg.episodes):
        layout = obstacles[ep] if eps.obstacles is not None else grid_map.obstacles
        for r, c in starts[ep]:
            key = (ep if eps.obstacles is not None else -1, int(r), int(c))
            if key not in cache:
                cache[key] = reachable(layout, grid_map.wrap, key[1:])
            counted[ep] |= cache[key]
    return counted


def NO_REGROWTH(episodes: int):
    """The kernel's regrowth arguments of a room whose dirt does not come back."""
    return np.zeros((1, 1), dtype=np.int64), np.zeros((1, 1), dtype=np.int64), np.zeros(episodes, dtype=np.int64)


NO_COUNTED = np.zeros((1, 1, 1), dtype=bool)


@dataclass
class TrainResult:
    Q: np.ndarray  # (6561, 4) learned action values
    cleaned: np.ndarray  # (E,) dirt cleaned per episode
    present: np.ndarray  # (E,) dirt in the denominator per episode
    params_log: np.ndarray | None = field(default=None, repr=False)  # (E, T, N_MODULATED) alpha, gamma, lambda
    inputs_log: np.ndarray | None = field(default=None, repr=False)  # (E, T) GRN input state of each step
    Qs: np.ndarray | None = field(default=None, repr=False)  # (R, 6561, 4) every robot's table (a team)
    team: dict | None = field(default=None, repr=False)  # per robot cleaned, collisions (E, R); redundancy (E,)

    @property
    def per_episode(self) -> np.ndarray:
        """Fraction of dirt cleaned in each episode (1.0 when an episode had no dirt)."""
        present = self.present.astype(float)
        return np.where(present > 0, self.cleaned / np.maximum(present, 1), 1.0)

    @property
    def train_score(self) -> float:
        """Dirt cleaned over all episodes / dirt present over all episodes (Table II)."""
        total = int(self.present.sum())
        return float(self.cleaned.sum() / total) if total else 1.0

    @property
    def fitness(self) -> float:
        """Sum over episodes of (1 - fraction cleaned): lower is better (evolution)."""
        return float(np.sum(1.0 - self.per_episode))


@dataclass(frozen=True)
class Modulation:
    """A GRN prepared for the kernel: W = E - I, the initial concentrations and delta.

    ``n_modulated`` outputs precede its threshold (3, or 4 with epsilon);
    ``epsilon``: the fourth output sets the exploration rate. False on a
    four-output GRN explores with the configured epsilon instead (the
    ablation that replaces the GRN's epsilon by Table I's 0.1).
    """

    W: np.ndarray
    conc: np.ndarray
    delta: float
    n_inputs: int = 3
    steps_per_action: int = STEPS_PER_ACTION
    n_modulated: int = N_MODULATED
    epsilon: bool = False


def check_params(alpha: float, gamma: float, lam: float, source: str | None = None) -> np.ndarray:
    for name, value in (("alpha", alpha), ("gamma", gamma), ("lam", lam)):
        if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
            raise InputError(f"must be in [0, 1], got {value!r}", source, name)
    return np.array([alpha, gamma, lam], dtype=np.float64)


def _fixed_params(params) -> np.ndarray:
    """(alpha, gamma, lambda), or with a fourth value, epsilon, that then replaces the configured one."""
    params = tuple(params)
    if len(params) not in (N_MODULATED, N_MODULATED + 1):
        raise ValueError(f"params must be (alpha, gamma, lambda) or (alpha, gamma, lambda, epsilon), got {params}")
    fixed = check_params(*params[:N_MODULATED])
    if len(params) == N_MODULATED:
        return fixed
    eps = params[EPSILON_INDEX]
    if not (isinstance(eps, (int, float, np.floating)) and 0.0 <= eps <= 1.0):
        raise InputError(f"must be in [0, 1], got {eps!r}", None, "epsilon")
    return np.append(fixed, float(eps))


def _param_array(values, shape: tuple, name: str) -> np.ndarray:
    arr = np.ascontiguousarray(values, dtype=np.float64)
    if arr.shape[-1:] == (N_MODULATED + 1,):
        shape = shape[:-1] + (N_MODULATED + 1,)  # a fourth column: epsilon
    if arr.shape != shape:
        raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
    if not (np.all(np.isfinite(arr)) and arr.min() >= 0.0 and arr.max() <= 1.0):
        raise ValueError(f"{name} must hold values in [0, 1]")
    return arr


def train_agent(grid_map: GridMap, cfg: TrainConfig, seed: int, params=(0.5, 0.5, 0.5),
                modulation: Modulation | None = None, record_params: bool = False,
                episodes: Episodes | None = None, param_seq: np.ndarray | None = None,
                param_table: np.ndarray | None = None) -> TrainResult:
    """Train a fresh agent (``cfg.robots`` > 1: a team) for ``cfg.episodes`` episodes.

    ``params`` is a fixed (alpha, gamma, lambda); with ``modulation`` the GRN
    sets them before every action instead, its state carrying across episodes
    (``modulation.conc`` is copied, not changed). ``param_seq`` (E, T, P)
    gives the parameters of every step; ``param_table`` (N_INPUT_STATES, P)
    gives them per GRN input state (``neuromod.sarsa.input_state_of``).
    At most one of the three is given. P is 3 (alpha, gamma, lambda); a
    fourth value or column (fixed params, sequence, table) or a four-output
    GRN with ``modulation.epsilon`` is the exploration rate, used instead of
    ``cfg.epsilon`` (beyond the paper). ``cfg.state`` picks the paper's
    state or the nearest-dirt one (``neuromod.nearest_dirt``). A team of R
    robots trains together (``neuromod.multi_grid._train_team``), each with
    its own Q-table and its own copy of the parameter source; ``param_seq``
    and the logs then have shape (E, T, R, ...), ``cleaned`` is the team's,
    ``Q`` robot 0's table (``Qs`` every robot's).
    """
    fixed = _fixed_params(params)
    if sum(x is not None for x in (modulation, param_seq, param_table)) > 1:
        raise ValueError("give at most one of modulation, param_seq, param_table")
    eps = episodes if episodes is not None else draw_episodes(grid_map, cfg, seed)
    team = (cfg.robots,) if cfg.robots > 1 else ()
    per_step = (cfg.episodes, cfg.steps) + team
    Q = np.full(team + (n_states(cfg.state), N_ACTIONS), float(cfg.q_init))
    cleaned = np.zeros((cfg.episodes,) + team, dtype=np.int64)
    seq = np.zeros((1,) * len(per_step) + (N_MODULATED,)) if param_seq is None else _param_array(
        param_seq, per_step + (N_MODULATED,), "param_seq")
    table = np.zeros((1, N_MODULATED)) if param_table is None else _param_array(
        param_table, (N_INPUT_STATES, N_MODULATED), "param_table")
    mode = (MODE_GRN if modulation is not None else MODE_SEQUENCE if param_seq is not None
            else MODE_TABLE if param_table is not None else MODE_FIXED)
    if modulation is None:
        W = np.zeros((1, 1))
        conc = np.zeros(team + (1,))
        delta, n_inputs, grn_steps = 0.0, 0, 0
        width = seq.shape[-1] if mode == MODE_SEQUENCE else table.shape[-1] if mode == MODE_TABLE else len(fixed)
        if width != len(fixed):
            fixed = np.zeros(width)  # sized for the sequence's or table's columns; overwritten before use
        eps_index = EPSILON_INDEX if len(fixed) > N_MODULATED else -1
    else:
        W = modulation.W
        conc = np.array(np.broadcast_to(modulation.conc, team + modulation.conc.shape))  # a copy per robot
        delta, n_inputs, grn_steps = modulation.delta, modulation.n_inputs, modulation.steps_per_action
        if modulation.n_modulated != N_MODULATED:
            fixed = np.zeros(modulation.n_modulated)  # sized for the GRN's outputs; overwritten before use
        eps_index = EPSILON_INDEX if modulation.epsilon and modulation.n_modulated > N_MODULATED else -1
    n_params = len(fixed)
    log = np.zeros((per_step if record_params else (1,) * len(per_step)) + (n_params,))
    inputs_log = np.zeros(per_step if record_params else (1,) * len(per_step), dtype=np.int64)
    ev_t, ev_cell, n_events = eps.regrowth if eps.regrowth is not None else NO_REGROWTH(cfg.episodes)
    counted = eps.counted if eps.counted is not None else NO_COUNTED
    movers = eps.movers if eps.movers is not None else np.zeros((cfg.episodes, cfg.steps + 1, 0), dtype=np.int64)
    regrown = np.zeros(cfg.episodes, dtype=np.int64)
    common = (float(cfg.epsilon), Q, mode, fixed, W, conc, float(delta), int(n_inputs), int(grn_steps), seq, table,
              float(cfg.trace_floor), cleaned)
    changing = (ev_t, ev_cell, n_events, counted, regrown, movers, int(eps_index))
    if team:
        from neuromod.multi_grid import _train_team

        collisions = np.zeros_like(cleaned)
        redundancy = np.zeros(cfg.episodes)
        _train_team(eps.episode_obstacles(grid_map), grid_map.wrap, eps.dirt, eps.team_starts, eps.team_rand,
                    *common, collisions, redundancy, log, inputs_log, record_params, *changing)
        return TrainResult(Q=Q[0], cleaned=cleaned.sum(axis=1), present=eps.present + regrown,
                           params_log=log if record_params else None,
                           inputs_log=inputs_log if record_params else None, Qs=Q,
                           team={"cleaned": cleaned, "collisions": collisions, "redundancy": redundancy})
    _train(eps.episode_obstacles(grid_map), grid_map.wrap, eps.dirt, eps.starts, eps.rand, *common, log,
           inputs_log, record_params, *changing, cfg.state == NEAREST_DIRT)
    return TrainResult(Q=Q, cleaned=cleaned, present=eps.present + regrown,
                       params_log=log if record_params else None,
                       inputs_log=inputs_log if record_params else None)
