"""The grid side of a transfer, made once and reused by every physics run: the room and the trained agent.

:func:`prepare` turns a :class:`discretizer.transfer_config.TransferConfig` into a
:class:`Prepared`: the room loaded and rasterised (a :class:`Setting`), the
agent trained on its grid version (a :class:`TrainedAgent`), the start cell
and the exploration uniforms both worlds share. A :class:`PrepareCache` hands
the same setting to every run in one room and the same trained agent to every
run with the same (grid version, agent, episodes, steps, seed), so a demo, a
table or a study trains each agent once; with a folder it keeps the Q-tables
on disk (``<digest>.npz``, no pickles) for runs in other processes or later.

Training sees only the room's grid version, so the cache key is a digest of
that grid (not of the map file, which for a ROS map is two files), the agent's
description, the episodes, steps and seed, and the package version. A reused
agent gives the very results a fresh one does: training is deterministic in
its seed, and every run copies the Q-table before it learns.

A :class:`Prepared` is plain data (room, arrays, the agent's spec) and pickles,
so a worker process or a Dask worker can be handed one.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from basekit import streams
from basekit.errors import InputError
from neuromod.agent import FixedParams, GRNParams, SarsaAgent
from neuromod.evolution import modulation_of
from neuromod.training import Modulation, TrainConfig, train_agent

FALLBACK_PARAMS = (0.1, 0.9, 0.7)  # how a Q-table trained elsewhere runs, without a spec of its own


@dataclass(frozen=True)
class AgentSpec:
    """Fixed (alpha, gamma, lambda), or a GRN genome that modulates them; ``state``: the paper's state or the
    nearest-dirt one (beyond the paper, ``neuromod.nearest_dirt``)."""

    params: tuple[float, float, float] | None = None
    genome: object | None = None
    state: str = "paper"
    team: int = 1
    """Robots trained together on the grid (neuromod's team kernel: a table each, the others seen as obstacles,
    robot 0 trained on a lone agent's draws); 1: one agent alone."""

    def params_source(self):
        return GRNParams(self.genome) if self.genome is not None else FixedParams(*self.params)

    def modulation(self) -> Modulation | None:
        return None if self.genome is None else modulation_of(self.genome)

    def describe(self) -> dict:
        state = {} if self.state == "paper" else {"state": self.state}  # the paper's agents keep their keys
        if self.team > 1:
            state["team"] = self.team
        if self.genome is not None:
            return {"type": "grn", "genome": self.genome.to_dict(), **state}
        return {"type": "fixed", "alpha": self.params[0], "gamma": self.params[1], "lam": self.params[2], **state}


@dataclass
class Setting:
    """A room made ready once: loaded, its grid version, and the cell every run in it starts from."""

    path: str
    room: object
    grid_map: object
    start: tuple[int, int]

    @property
    def obstacles(self) -> np.ndarray:
        return self.grid_map.obstacles


@dataclass(frozen=True)
class TrainedAgent:
    """An agent trained on a grid version (or a Q-table trained elsewhere: no score, no key)."""

    spec: AgentSpec
    Q: np.ndarray
    train_score: float | None
    key: str | None = None
    """The :func:`agent_key` digest it was trained under."""
    tables: np.ndarray | None = None
    """A team's tables (T, states, actions), learned together on the grid (``neuromod multi``): robot k of a
    fleet's agents runs table k, or every agent table 0 when T is 1; ``Q`` is table 0."""

    def table(self, k: int = 0) -> np.ndarray:
        """The table the k-th agent of a fleet runs."""
        if self.tables is None or len(self.tables) == 1:
            return self.Q
        return self.tables[k]


@dataclass
class Prepared:
    """Everything a transfer's physics runs share: the room, the trained agent, the start cell and the uniforms."""

    setting: Setting
    agent: TrainedAgent
    seed: int
    steps: int
    uniforms: np.ndarray
    described: dict
    """The agent as a result record names it (its spec, or ``{"type": "q_table"}``)."""
    grid_runs: dict = field(default_factory=dict, repr=False)
    """The agent's runs on the grid version by ``learn_online`` (``discretizer.app.transfer.grid_run`` fills it)."""

    @property
    def room(self):
        return self.setting.room

    @property
    def grid_map(self):
        return self.setting.grid_map

    @property
    def start(self) -> tuple[int, int]:
        return self.setting.start

    @property
    def spec(self) -> AgentSpec:
        return self.agent.spec

    @property
    def Q(self) -> np.ndarray:
        return self.agent.Q

    @property
    def train_score(self) -> float | None:
        return self.agent.train_score

    def new_agent(self, learn: bool, k: int = 0) -> SarsaAgent:
        """A fresh copy of the trained agent (its own Q-table), frozen or learning; ``k``: the fleet's k-th agent,
        which runs its own table of a team's (``TrainedAgent.table``)."""
        return SarsaAgent(self.agent.table(k), params=self.spec.params_source(), learn=learn)


def room_setting(room_path: str) -> Setting:
    """The room, its grid version and the start cell every run in it uses (the room's start, or the first free cell)."""
    from discretizer.env_physics import start_cell
    from discretizer.raster import grid_version
    from robotsim import RobotConfig, load_room
    from robotsim.starts import check_starts

    room = load_room(room_path)
    radius = RobotConfig().radius
    grid_map = grid_version(room, radius)
    check_starts(room, radius, [room.default_start(radius)])  # the map's start must have room for the robot
    start = start_cell(room, grid_map.obstacles, radius)
    from robotsim.living import check_movers_clear

    check_movers_clear(room, [room.cell_center(*start)], radius)  # the physics robot starts at the cell's centre
    if room.starts:
        check_map_starts(room, grid_map.obstacles, radius)
    return Setting(str(room_path), room, grid_map, start)


def map_start_cells(room) -> list[tuple[int, int]]:
    """The cells of the map's ``starts`` (a fleet starts on their centres, heading east, as a lone robot does)."""
    return [room.cell_of(p.x, p.y) for p in room.starts]


def check_map_starts(room, obstacles, radius: float) -> None:
    """The map's ``starts``: each clear of walls and furniture, no two bodies overlapping (robotsim's rule), and
    each on its own cell that the grid version has free, since the robots start on the cells' centres."""
    from robotsim.starts import check_starts

    check_starts(room, radius, list(room.starts), fleet=True)
    cells = map_start_cells(room)
    for i, cell in enumerate(cells):
        if obstacles[cell]:
            raise InputError(f"start cell {cell} is obstructed for the robot", room.source, f"starts[{i}]")
        if cell in cells[:i]:
            raise InputError(f"shares cell {cell} with starts[{cells.index(cell)}]: the robots start on the cells' "
                             f"centres", room.source, f"starts[{i}]")


def exploration_uniforms(seed: int, steps: int) -> np.ndarray:
    """The two uniforms per step both worlds' rollouts share (exploration, tie-breaking)."""
    return np.random.default_rng(np.random.SeedSequence([seed, streams.UNIFORMS])).random((steps + 1, 2))


def agent_key(grid_map, spec: AgentSpec, episodes: int, steps: int, seed: int) -> str:
    """The digest naming an agent trained on ``grid_map``: all that training reads, and the code's version."""
    from basekit.version import __version__

    h = hashlib.sha256()
    h.update(json.dumps({"version": __version__, "agent": spec.describe(), "episodes": int(episodes),
                         "steps": int(steps), "seed": int(seed), "wrap": bool(grid_map.wrap),
                         "shape": list(grid_map.obstacles.shape)}, sort_keys=True).encode())
    h.update(np.ascontiguousarray(grid_map.obstacles, dtype=bool).tobytes())
    return h.hexdigest()[:32]


def train(grid_map, spec: AgentSpec, episodes: int, steps: int, seed: int) -> TrainedAgent:
    """A fresh agent (a team of ``spec.team``) trained on ``grid_map`` with neuromod's kernel."""
    trained = train_agent(grid_map, TrainConfig(episodes=episodes, steps=steps, state=spec.state, robots=spec.team),
                          seed, spec.params or (0.0, 0.0, 0.0), modulation=spec.modulation())
    return TrainedAgent(spec, trained.Q, trained.train_score, agent_key(grid_map, spec, episodes, steps, seed),
                        tables=trained.Qs if spec.team > 1 else None)


class PrepareCache:
    """Settings by room file and trained agents by :func:`agent_key`, in memory; on disk too with ``folder``.

    ``trainings`` and ``settings_made`` count the work actually done (what reuse saved).
    """

    def __init__(self, folder: str | Path | None = None):
        self.folder = None if folder is None else Path(folder)
        self._settings: dict[str, Setting] = {}
        self._agents: dict[str, TrainedAgent] = {}
        self.trainings = 0
        self.settings_made = 0

    def setting(self, room_path: str) -> Setting:
        key = str(room_path)
        if key not in self._settings:
            self._settings[key] = room_setting(key)
            self.settings_made += 1
        return self._settings[key]

    def agent(self, setting: Setting, spec: AgentSpec, episodes: int, steps: int, seed: int) -> TrainedAgent:
        key = agent_key(setting.grid_map, spec, episodes, steps, seed)
        if key in self._agents:
            return self._agents[key]
        agent = self._load(key, spec)
        if agent is None:
            agent = train(setting.grid_map, spec, episodes, steps, seed)
            self.trainings += 1
            self._save(agent)
        self._agents[key] = agent
        return agent

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.npz"

    def _load(self, key: str, spec: AgentSpec) -> TrainedAgent | None:
        if self.folder is None or not self._path(key).is_file():
            return None
        from basekit.userfiles import open_arrays
        from neuromod.io import load_q_table

        path = self._path(key)
        q = load_q_table(path, "cache")
        tables = None
        with open_arrays(path, error=InputError) as z:
            score = float(z.read("train_score"))
            if spec.team > 1:
                shape = z.headers.get("tables", (None,))[0]
                if shape != (spec.team,) + q.shape:
                    raise InputError(f"has shape {shape}, a team of {spec.team} needs {(spec.team,) + q.shape}",
                                     str(path), "cache.tables")
                tables = z.read("tables").astype(np.float64)
        return TrainedAgent(spec, q, score, key, tables=tables)

    def _save(self, agent: TrainedAgent) -> None:
        if self.folder is None:
            return
        from neuromod.io import save_npz

        self.folder.mkdir(parents=True, exist_ok=True)
        team = {} if agent.tables is None else {"tables": agent.tables}
        save_npz(self._path(agent.key), Q=agent.Q, train_score=np.float64(agent.train_score), **team)


def prepare(config, spec: AgentSpec | None = None, q_table=None, cache: PrepareCache | None = None) -> Prepared:
    """The grid side of ``config`` (a ``TransferConfig``): its room made ready and its agent trained, both through
    ``cache`` when given (reused if there). ``spec`` and ``q_table``: the agent, when the caller holds it already
    (default: ``config.agent_spec()`` and ``config.load_q_table()``)."""
    cache = cache if cache is not None else PrepareCache()
    team = None
    if spec is None and q_table is None:
        spec, q_table = config.agent_spec(), config.load_q_table()
        team = config.load_team_q_tables()
    setting = cache.setting(config.map)
    if team is not None:
        # Tables learned elsewhere, as --q-table's: no key, never in the cache; they run with the params they
        # were learned with (with --learn-online).
        tables, params = team
        agent = TrainedAgent(AgentSpec(params=params or FALLBACK_PARAMS), tables[0], None, tables=tables)
        described = {"type": "q_table"}
    elif q_table is None:
        agent = cache.agent(setting, spec, config.episodes, config.steps, config.seed)
        described = spec.describe()
    else:
        # A Q-table trained elsewhere runs greedily-with-epsilon and frozen unless --learn-online.
        agent = TrainedAgent(AgentSpec(params=FALLBACK_PARAMS) if spec is None else spec,
                             np.asarray(q_table, dtype=np.float64), None)
        described = {"type": "q_table"}
    return Prepared(setting, agent, int(config.seed), int(config.steps),
                    exploration_uniforms(config.seed, config.steps), described)
