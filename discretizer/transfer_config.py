"""What one transfer is: :class:`TransferConfig`, whose fields are the ``transfer`` command's flags, and its presets.

Each field is declared once, with a one-line doc that is also its flag's help
(``basekit.flags``); ``transfer``, ``demo`` and the tables build their flags
and their runs from it, and a result record's ``config`` is the resolved
config (:meth:`TransferConfig.to_record`). ``demo`` is the preset of that
name (:func:`preset`): a config, not a second list of flags.

Light to import (argparse and the kit): the names a flag accepts are looked
up in their owners' registries when the flag is parsed.
"""

from __future__ import annotations

import argparse
import importlib
import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Callable

from basekit import argtypes
from basekit.assets import genome_path, map_path, shown
from basekit.errors import InputError
from basekit.flags import config_flag
from discretizer.controller_registry import AGENT
from discretizer.pace import DEFAULT_PACE

# The registries that own the names the flags accept ("module:attribute"), read when a flag is parsed.
NOISES = "robotsim.noise:NOISE_PRESETS"
CONTROLLERS = "discretizer.controller_registry:controller_names"
SENSINGS = "discretizer.sensing:SENSING_MODES"
HONEST_SENSINGS = "discretizer.sensing:HONEST_MODES"
ESTIMATORS = "discretizer.localisation:ESTIMATORS"
PACES = "discretizer.pace:PACES"
DEMO_ROOM = map_path("furnished.yaml")
DEMO_GENOME = genome_path("best_obstacles30.json")
DEMO_VIDEO = "videos/demo.mp4"
DEMO_SPEEDUP = 16.0  # simulated seconds per video second in the demo: its 481 s run plays in 30 s


def names_of(owner: str) -> tuple[str, ...]:
    """The names a ``module:attribute`` registry holds (a dict's keys, a tuple, or a function returning them)."""
    module, attr = owner.split(":")
    names = getattr(importlib.import_module(module), attr)
    return tuple(names() if callable(names) else names)


def choice_of(owner: str) -> Callable[[str], str]:
    """A flag type: one name of the registry ``owner``."""
    return argtypes.choice(lambda: names_of(owner))


def names_from(owner: str, none_word: str | None = None) -> Callable[[str], tuple[str, ...]]:
    """A flag type: a comma-separated list of the registry ``owner``'s names (``none_word``: the empty list)."""
    parse_list = argtypes.name_list(lambda: names_of(owner), none_word=none_word)

    def parse(text: str) -> tuple[str, ...]:
        return tuple(parse_list(text))

    parse.__name__ = "list"
    return parse


def _text_path(parse: Callable) -> Callable[[str], str]:
    """A path flag whose value is kept as the text typed (records name files as the user did)."""
    def as_text(text: str) -> str:
        return str(parse(text))

    as_text.__name__ = parse.__name__
    return as_text


def _training(kind: str) -> Callable[[str], int]:
    """Episodes or agent steps, within neuromod's training limits (looked up when parsed: neuromod is heavy)."""
    def parse(text: str) -> int:
        from neuromod.training import MAX_EPISODES, MAX_STEPS

        if kind == "episodes":
            return argtypes.positive(int, MAX_EPISODES, "training episodes per run")(text)
        # Agent steps of a run: primitives in physics and steps per grid episode, so neuromod's limit on the latter.
        return argtypes.number(int, low=0 if kind == "step" else 1, high=MAX_STEPS, limit_reason="steps per run")(text)

    parse.__name__ = "integer"
    return parse


episodes_type, steps_type, step_type = _training("episodes"), _training("steps"), _training("step")


def robot_count(text: str) -> int:
    """A number of robots a room holds (1 to ``basekit.team.MAX_ROBOTS``)."""
    from basekit.team import MAX_ROBOTS

    return argtypes.number(int, low=1, high=MAX_ROBOTS, limit_reason="robots a room holds")(text)


def robot_kinds(text: str) -> tuple[str, ...]:
    """``--robots``: a count of agents, or one kind per robot ('agent' or a controller's name), with an agent."""
    if text.strip().isdigit():
        return (AGENT,) * robot_count(text)
    kinds = tuple(argtypes.name_list(lambda: (AGENT, *names_of(CONTROLLERS)))(text))
    robot_count(str(len(kinds)))
    if AGENT not in kinds:
        raise argparse.ArgumentTypeError(f"needs at least one 'agent', got {text!r}")
    return kinds


def start_cells(text: str) -> tuple[tuple[int, int], ...]:
    """``--starts``: distinct (row, col) cells, 'row,col' separated by ';' (two robots on one cell overlap)."""
    try:
        cells = [tuple(int(v) for v in part.split(",")) for part in text.split(";")]
    except ValueError:
        cells = []
    if not cells or any(len(c) != 2 for c in cells):
        raise argparse.ArgumentTypeError(f"needs cells 'row,col' separated by ';', got {text!r}")
    from basekit.cells import GRID_SIZE

    for i, c in enumerate(cells):
        if not all(0 <= v < GRID_SIZE for v in c):
            raise argparse.ArgumentTypeError(f"robot {i}'s cell {c} is outside the {GRID_SIZE}x{GRID_SIZE} grid "
                                             f"(rows and columns 0..{GRID_SIZE - 1})")
    for i, c in enumerate(cells):
        if c in cells[:i]:
            raise argparse.ArgumentTypeError(f"robot {i} would start on robot {cells.index(c)}'s cell {c}: "
                                             "the bodies overlap")
    return tuple(cells)


def radio_loss_type(text: str) -> float:
    """``--radio-loss``: a probability in [0, 1) (a radio that loses every message is none)."""
    value = argtypes.number(float, low=0.0, high=1.0)(text)
    if value >= 1.0:
        raise argparse.ArgumentTypeError(f"must be below 1 (a radio that loses every message is none), got {text}")
    return value


def _flag(help: str, type=None, metavar: str | None = None) -> dict:
    return config_flag(help, type=type, metavar=metavar)


@dataclass(frozen=True)
class TransferConfig:
    """One grid-to-physics transfer: the room, the agent, its training, the physics run and what runs beside it.

    The agent is one of ``genome``, ``alpha``/``gamma``/``lam``, ``q_table`` or ``team_q_tables``.
    ``controllers`` None means robotsim's classic controllers.
    """

    map: str | None = field(default=None, metadata=_flag(
        "room: a map YAML or a ROS map_server YAML", _text_path(argtypes.in_file), "FILE"))
    genome: str | None = field(default=None, metadata=_flag(
        "evolved GRN genome JSON (assets/genomes/*.json)", _text_path(argtypes.in_file), "FILE"))
    alpha: float | None = field(default=None, metadata=_flag(
        "fixed learning rate (with --gamma and --lam)", argtypes.unit_float))
    gamma: float | None = field(default=None, metadata=_flag("fixed discount factor (with --alpha)",
                                                             argtypes.unit_float))
    lam: float | None = field(default=None, metadata=_flag("fixed trace decay (with --alpha)", argtypes.unit_float))
    q_table: str | None = field(default=None, metadata=_flag(
        "a Q-table from `neuromod train` (key Q), instead of training", _text_path(argtypes.in_file), "NPZ"))
    team_q_tables: str | None = field(default=None, metadata=_flag(
        "the Q-tables a team learned together on the grid (`neuromod multi`'s q_tables.npz), instead of training: "
        "the fleet's k-th agent runs table k (as many agents as tables), or every agent the one table of a file "
        "that holds one", _text_path(argtypes.in_file), "NPZ"))
    episodes: int = field(default=50, metadata=_flag("grid training episodes", episodes_type))
    steps: int = field(default=200, metadata=_flag("agent steps (primitives) per run", steps_type))
    seed: int = field(default=0, metadata=_flag("random seed", argtypes.seed))
    noise: str = field(default="none", metadata=_flag(
        "physics noise preset (robotsim.noise.NOISE_PRESETS)", choice_of(NOISES)))
    sensing: str = field(default="lidar", metadata=_flag(
        "what the robot senses: 'lidar' or 'ir' (robot presets: body-frame ranges, encoders, gyro, bumpers, dirt "
        "sensor; pose from the localiser, dirt from its own belief) or 'oracle' (true pose and dirt: the upper "
        "bound no real robot reaches)", choice_of(SENSINGS)))
    estimator: str = field(default="mcl", metadata=_flag(
        "how an honest robot localises: 'mcl' (Monte Carlo localisation on the known map) or 'odometry' "
        "(dead reckoning)", choice_of(ESTIMATORS)))
    learn_online: bool = field(default=False, metadata=_flag("keep learning during the evaluation runs"))
    controllers: tuple[str, ...] | None = field(default=None, metadata=_flag(
        "controllers to run beside the agent (comma-separated, or 'none'; default: robotsim's classic ones)",
        names_from(CONTROLLERS, none_word="none")))
    pace: str = field(default=DEFAULT_PACE, metadata=_flag(
        "how hard the planner (a controller or a robot) drives the motors along its path: 'cautious' (no wheel past "
        "0.9 of its top speed) or 'motors' (up to the motors' limits, dead ends turned about in a half circle; "
        "discretizer.pace.PACES, docs/COVERAGE.md)", choice_of(PACES)))
    video: str | None = field(default=None, metadata=_flag(
        "also render the physics run to this H.264 file", _text_path(argtypes.out_file(".mp4")), "MP4"))
    speedup: float = field(default=8.0, metadata=_flag("simulated seconds per second of video",
                                                       argtypes.video_speedup))
    kidnap_at: int | None = field(default=None, metadata=_flag(
        "before this step, carry the robot to a random free pose >= 1 m away without telling it", step_type, "STEP"))
    record: str | None = field(default=None, metadata=_flag(
        "record the physics run's sensor log here (robotsim.sensorlog, docs/SENSORLOG.md)",
        _text_path(argtypes.out_file(".npz")), "NPZ"))
    robots: tuple[str, ...] = field(default=(AGENT,), metadata=_flag(
        "robots in the room: a count of agents (1-4), or one kind per robot, 'agent' or a controller (e.g. "
        "agent,agent,bounce); several share the room on one clock (docs/BRIDGE.md)", robot_kinds, "N|KINDS"))
    starts: tuple[tuple[int, int], ...] | None = field(default=None, metadata=_flag(
        "with several robots: each robot's start cell (default: robotsim's start rule)", start_cells, "R,C;R,C.."))
    share_dirt_map: bool = field(default=False, metadata=_flag("with several robots: one dirt belief for all"))
    share_q: bool = field(default=False, metadata=_flag("with several robots: one Q-table for all agents"))
    train_together: bool = field(default=False, metadata=_flag(
        "with several agents: train them together on the room's grid version (neuromod's team kernel: a table "
        "each, the others seen as obstacles) instead of one agent alone whose table every robot copies"))
    share_targets: bool = field(default=False, metadata=_flag(
        "with --share-dirt-map: the agents also share the cells their current primitives start from and head for, "
        "and each percept shows its teammates' as obstructed (docs/BRIDGE.md)"))
    beam_skip: bool = field(default=False, metadata=_flag(
        "localiser: nav2 AMCL's beam skip (once converged, leave out the beams most particles cannot explain)"))
    short_readings: bool = field(default=False, metadata=_flag(
        "localiser: the beam model's short-reading term for beams ending short of the map (Thrun et al. ch. 6)"))
    kld_err: float | None = field(default=None, metadata=_flag(
        "localiser: KLD sampling with this error bound (Fox 2003; AMCL's pf_err, e.g. 0.05): the particle count "
        "adapts at each resampling (default: a fixed count)", argtypes.positive(float, 1.0), "EPS"))
    live_obstacles: bool = field(default=False, metadata=_flag(
        "act on what the scans show that the map lacks (a person, a moved chair): the cells it covers are believed "
        "obstructed for a few seconds, the way back to the grid plans round it and a drive stops short of it"))
    recentre: bool = field(default=False, metadata=_flag(
        "a step ending with the estimate more than 4 cm from its cell's centre drives back onto it before the next "
        "state (a person pushed it, a scan at rest moved the estimate)"))
    wall_relocalise: bool = field(default=False, metadata=_flag(
        "a step ending with the localiser's spread above half a cell follows a wall to a corner and relocalises "
        "there before the next state (the IR vacuum on open floor; discretizer.relocalise)"))
    radio: bool = field(default=False, metadata=_flag(
        "with several robots: teammates share their estimated poses over a simulated radio and each localiser "
        "leaves out the beams ending on a teammate's believed body"))
    radio_latency: float = field(default=0.05, metadata=_flag(
        "with --radio: one-way latency in seconds, in [0, 2] (robotsim.interface.RADIO_MAX_LATENCY_S)",
        argtypes.number(float, low=0.0, high=2.0, limit_reason="a radio's latency"), "S"))
    radio_loss: float = field(default=0.0, metadata=_flag(
        "with --radio: probability a teammate misses a message, in [0, 1)", radio_loss_type, "P"))

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    @property
    def n_agents(self) -> int:
        """The robots that run the agent (the others are controllers)."""
        return sum(kind == AGENT for kind in self.robots)

    @property
    def fleet(self) -> bool:
        """Several robots in the room, or start cells given (discretizer.app.fleet_transfer)."""
        return self.n_robots > 1 or self.starts is not None

    @property
    def hardware(self) -> str:
        """The robot preset: the sensing's, or the lidar vacuum under the oracle."""
        return "lidar" if self.sensing == "oracle" else self.sensing

    @property
    def params(self) -> tuple[float, float, float] | None:
        return None if self.alpha is None else (self.alpha, self.gamma, self.lam)

    def mcl_config(self):
        """The localiser's :class:`~discretizer.localisation.config.MCLConfig`: the defaults (every feature
        off: the lone robot's pinned track) with the ``--beam-skip``, ``--short-readings`` and ``--kld-err``
        features switched on (each feature's constants are MCLConfig's)."""
        from discretizer.localisation.config import SHORT_READING_WEIGHT, MCLConfig

        return MCLConfig(beam_skip=self.beam_skip, z_short=SHORT_READING_WEIGHT if self.short_readings else 0.0,
                         kld_err=0.0 if self.kld_err is None else float(self.kld_err)).validate()

    def radio_spec(self):
        """The teammates' ``robotsim.interface.RadioSpec`` with ``--radio``, else None."""
        if not self.radio:
            return None
        from robotsim.interface import RadioSpec

        return RadioSpec(latency_s=self.radio_latency, loss=self.radio_loss).validate()

    def resolved(self) -> TransferConfig:
        """The config with its defaults filled in (the controllers' names)."""
        if self.controllers is not None:
            return replace(self, controllers=tuple(self.controllers))
        from discretizer.controller_registry import classic_names

        return replace(self, controllers=classic_names())

    def validate(self, source: str = "command line") -> TransferConfig:
        """Refuse what no run could do, before any work (each flag's own range is its type's)."""
        from neuromod.training import TrainConfig
        from robotsim.noise import noise_preset

        self._check_fields(source)
        if self.map is None:
            raise InputError("a transfer needs a room", source, "--map")
        agents = [name for name in AGENT_FIELDS if getattr(self, name) is not None]
        if len(agents) != 1:
            raise InputError("give exactly one agent: --genome, --alpha (with --gamma and --lam), --q-table or "
                             "--team-q-tables", source,
                             "/".join(f"--{a.replace('_', '-')}" for a in agents) or "--genome")
        if self.alpha is not None and (self.gamma is None or self.lam is None):
            raise InputError("--alpha needs --gamma and --lam too", field="--alpha")
        TrainConfig(episodes=self.episodes, steps=self.steps).validate(source)
        noise_preset(self.noise)
        if self.sensing not in names_of(SENSINGS):
            raise InputError(f"unknown sensing {self.sensing!r}", source, "--sensing")
        if self.kidnap_at is not None and not 0 <= self.kidnap_at < self.steps:
            raise InputError(f"step {self.kidnap_at} is outside the run's {self.steps} steps (0..{self.steps - 1})",
                             field="--kidnap-at")
        if self.kidnap_at is not None and self.sensing == "oracle":
            raise InputError("the oracle reads the true pose and cannot be kidnapped; use --sensing lidar or ir",
                             field="--kidnap-at")
        if self.fleet and (self.kidnap_at is not None or self.record is not None):
            raise InputError("are for one robot; leave them out with --robots", field="--kidnap-at/--record")
        if self.share_targets and not (self.n_robots > 1 and self.share_dirt_map):
            raise InputError("teammates' targets are shared over their shared dirt map; add --robots N (N >= 2) "
                             "and --share-dirt-map", source, "--share-targets")
        if self.train_together:
            if self.n_agents < 2:
                raise InputError("a team is several agents; add --robots N (N >= 2 agents)", source,
                                 "--train-together")
            if self.genome is None and self.alpha is None:
                raise InputError("trains the agents; it needs --genome or --alpha, not a Q-table", source,
                                 "--train-together")
            if self.share_q:
                raise InputError("trains a table per agent; --share-q runs one for all", source, "--train-together")
        if self.radio and not self.fleet:
            raise InputError("a radio links several robots; add --robots N (N >= 2)", source, "--radio")
        if self.kld_err is not None and not (math.isfinite(self.kld_err) and 0 < self.kld_err <= 1):
            raise InputError(f"the KLD bound must be finite and in (0, 1], got {self.kld_err!r}", source,
                             "--kld-err")
        try:
            self.radio_spec()
        except ValueError as e:
            raise InputError(str(e), source, "--radio-latency/--radio-loss") from None
        if self.starts is not None and len(self.starts) != self.n_robots:
            raise InputError(f"{len(self.starts)} start cells for {self.n_robots} robots", field="--starts")
        return self

    def _check_fields(self, source: str) -> None:
        """Each field as its flag would have parsed it: a config built in code (a preset changed with ``replace``)
        is held to the command line's types and ranges (one line naming the flag)."""
        for f in fields(self):
            meta, value = f.metadata.get("cli"), getattr(self, f.name)
            if meta is None or value is None:
                continue
            flag = meta["flag"] or "--" + f.name.replace("_", "-")
            if meta["type"] is None:  # a switch
                if not isinstance(value, bool):
                    raise InputError(f"must be true or false, got {value!r}", source, flag)
                continue
            text = _flag_text(value) if _of_type(value, str(f.type)) else None
            if text is None:
                raise InputError(f"is not a value the flag takes: {value!r}", source, flag)
            if f.name in OUTPUT_FIELDS:  # parsed (and its folder planned) when the command line was read
                continue
            try:
                meta["type"](text)
            except (argparse.ArgumentTypeError, ValueError) as err:
                raise InputError(f"{err}", source, flag) from None

    def agent_spec(self):
        """The agent to train (``discretizer.prepare.AgentSpec``: with ``train_together``, a team of the fleet's
        agents), None for a Q-table trained elsewhere."""
        from discretizer.prepare import AgentSpec

        team = self.n_agents if self.train_together else 1
        if self.genome is not None:
            from neuromod.grn import Genome

            return AgentSpec(genome=Genome.from_json(self.genome), team=team)
        if self.alpha is not None:
            return AgentSpec(params=self.params, team=team)
        return None

    def load_q_table(self):
        """The ``--q-table`` array, or None."""
        if self.q_table is None:
            return None
        from neuromod.io import load_q_table

        return load_q_table(self.q_table, "--q-table")

    def load_team_q_tables(self):
        """The ``--team-q-tables`` tables (T, states, actions) and the params they were learned with (the
        header's alpha, gamma, lambda; None when it has none), or None. Refused, naming the file and field, when
        T > 1 and the fleet's agents are not T, or with ``--share-q`` (one table for all)."""
        if self.team_q_tables is None:
            return None
        from neuromod.io import load_team_q_tables
        from neuromod.training import check_params

        path = self.team_q_tables
        tables, header = load_team_q_tables(path)
        n_agents = self.n_agents
        if len(tables) > 1 and len(tables) != n_agents:
            raise InputError(f"holds {len(tables)} robots' tables, one per robot; the room has {n_agents} agent(s) "
                             f"(--robots)", path, "Q")
        if len(tables) > 1 and self.share_q:
            raise InputError(f"holds a table per robot ({len(tables)}); --share-q runs one table for all (train "
                             "with `neuromod multi --share-q`)", path, "Q")
        config = header.get("config")
        values = [config.get(k) for k in ("alpha", "gamma", "lam")] if isinstance(config, dict) else [None]
        params = None
        if all(v is not None for v in values):
            if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
                raise InputError(f"must be numbers, got {values!r}", path, "header.config.alpha/gamma/lam")
            params = tuple(float(v) for v in check_params(*values, f"{path}: header.config"))
        return tables, params

    def to_record(self) -> dict:
        """The resolved config as a result record's ``config`` (JSON: tuples as lists)."""
        return _jsonable(asdict(self.resolved()))


def flag_help(name: str) -> str:
    """A transfer flag's help, as :class:`TransferConfig` declares it (another command's flag of the same name says
    the same)."""
    return TransferConfig.__dataclass_fields__[name].metadata["cli"]["help"]


AGENT_FIELDS = ("genome", "alpha", "q_table", "team_q_tables")
"""The fields naming the agent: a transfer takes exactly one."""
OUTPUT_FIELDS = ("video", "record")
"""Fields naming files a run writes: a config built in code is checked for their type only."""


def _of_type(value, annotation: str) -> bool:
    """Whether ``value`` is of a field's declared type (its annotation's text, without the None)."""
    kind = annotation.replace(" | None", "").split("[")[0]
    if kind == "tuple":
        return isinstance(value, (tuple, list))
    if kind == "str":
        return isinstance(value, str)
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "float":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return True


def _flag_text(value) -> str | None:
    """``value`` as it would be typed on the command line, or None when no typing gives it."""
    if isinstance(value, bool):
        return None
    if isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, (tuple, list)):
        if not value:
            return "none"
        if all(isinstance(v, str) for v in value):
            return ",".join(value)
        if all(isinstance(v, (tuple, list)) and len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool)
                                                                    for x in v) for v in value):
            return ";".join(f"{r},{c}" for r, c in value)
    return None


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def demo_preset() -> TransferConfig:
    """``demo``: the shipped genome in the furnished room on the lidar vacuum, realistic noise, on video (16
    simulated seconds a second: the 8-minute run in a 30 s clip), beside every controller (the classic ones and the
    planner)."""
    from discretizer.controller_registry import controller_names

    return TransferConfig(map=shown(DEMO_ROOM), genome=shown(DEMO_GENOME), noise="realistic", sensing="lidar",
                          video=DEMO_VIDEO, speedup=DEMO_SPEEDUP, controllers=controller_names())


PRESETS: dict[str, Callable[[], TransferConfig]] = {"demo": demo_preset}
"""Named configs, each built when asked for (its shipped paths as typed from the working folder)."""


def preset(name: str) -> TransferConfig:
    if name not in PRESETS:
        raise InputError(f"unknown preset {name!r} (choose from {', '.join(PRESETS)})", field="preset")
    return PRESETS[name]()
