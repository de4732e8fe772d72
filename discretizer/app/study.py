"""The coverage study: how good is learned coverage, against classic controllers, a planner and the physical limit?

One study is rooms x controllers x seeds x sensing x robots, every run a
physics run of a fixed simulated time per room (``time_factor`` x the room's
T_min: the time no robot can beat, ``discretizer.app.study_runs.room_limit``),
scored from ground truth every simulated second (``discretizer.app.study_runs``).

Controllers (:func:`catalogue`): the shipped GRN genomes (``assets/genomes``,
by file name), ``fixed`` (the extended fixed baseline alpha=1, gamma=0,
lambda=0), ``NAME+online`` for an agent that keeps learning in physics, and
the bridge's controller registry (``discretizer.controller_registry``): robotsim's
classic controllers and the ``planner`` (coverage planned on the known map,
``discretizer.planner``). Each grid agent is trained once per (room,
policy, seed, episodes, steps) and reused by every run that needs it: its
sensing and robot-count variants and its learning-online twin.

The folder (``--out``/``--resume``) holds ``study.json`` (what the study is:
format, version, the resolved config, the command that started it), one
``runs/NNNNN.json`` per finished run (written atomically as each run ends,
so an interrupted study resumes without redoing them), ``agents/*.npz`` (the
trained Q-tables), ``videos/`` and, when every run is done, ``study.csv``
(one row per run with its curve), ``summary.md``/``summary.json``, one plot
per room and ``report.html`` (:mod:`discretizer.app.study_report`).

Every run is deterministic in its seed: the CSV is the same for any number
of workers, on Dask, and after a resume.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from basekit.assets import GENOMES as GENOMES_DIR
from basekit.assets import MAPS as MAPS_DIR
from basekit.atomic import write_json
from basekit.errors import InputError
from discretizer.app.study_runs import AGENT, CLASSIC, PLANNED, PhysicsRun, room_limit
from discretizer.pace import DEFAULT_PACE, PACES
from robotsim.metrics import LEVELS

FORMAT = "discretizer-study/2"  # what study.json says this folder is; a resume refuses any other
DEFAULT_ROOMS = ("empty_room", "room30_a", "room30_b", "room30_c", "furnished", "ros/room")
"""The six rooms of the transfer table (docs/BRIDGE.md)."""
LIVING_ROOMS = ("furnished_living", "furnished_movers", "furnished_displaced")
"""The lived-in rooms: people and pets moving, furniture displaced between episodes (docs/MAPS.md)."""
NEAREST_DIRT_POLICY = "nearest-dirt"
"""The beyond-paper agent: the extended fixed triple on the state that adds the nearest believed dirt's direction
(``neuromod.nearest_dirt``; its grid comparison with the paper's agent is ``neuromod nearest-dirt``)."""
FIXED_BASELINE = (1.0, 0.0, 0.0)
"""The extended fixed baseline: the best fixed triple on {0, 0.1, ..., 1} of the static ablation (REPRODUCTION.md)."""
ONLINE = "+online"
"""Suffix of an agent that keeps learning during its physics run."""
MAX_TIME_FACTOR = 50.0
MAX_SECONDS = 7200.0  # simulated seconds per run: two hours of cleaning
MAX_RUNS = 100_000
ROBOT_COUNTS = (1, 2, 4)


# ---------------------------------------------------------------- names

@dataclass(frozen=True)
class Controller:
    """One controller of the study: its name, kind (agent, classic or planner) and, for an agent, its policy."""

    name: str
    kind: str
    policy: str | None = None
    """An agent's policy (the name its training is keyed by): a genome's file name or ``fixed``."""
    learn_online: bool = False
    label: str = ""


def _genomes() -> dict[str, Path]:
    return {p.stem: p for p in sorted(GENOMES_DIR.glob("*.json"))}


def _policies() -> tuple[str, ...]:
    """The agents' parameter sources by name: the shipped genomes, the fixed triple, the nearest-dirt agent."""
    return (*_genomes(), "fixed", NEAREST_DIRT_POLICY)


def catalogue() -> dict[str, Controller]:
    """Every controller name a study accepts: agents (frozen and ``+online``) first, then the bridge registry's
    (``discretizer.controller_registry.controller_names``: the classic ones, then the planner)."""
    from discretizer.controller_registry import controller_names
    from discretizer.planner import PLANNER

    out: dict[str, Controller] = {}
    policies = {name: f"GRN {name}" for name in _genomes()}
    policies["fixed"] = "fixed α=1 γ=0 λ=0 (extended baseline)"
    policies[NEAREST_DIRT_POLICY] = "fixed α=1 γ=0 λ=0 with the nearest-dirt state (beyond the paper)"
    for name, label in policies.items():
        out[name] = Controller(name, AGENT, name, False, label)
    for name, label in policies.items():
        out[name + ONLINE] = Controller(name + ONLINE, AGENT, name, True, label + ", learning online")
    for name in controller_names():
        if name == PLANNER:
            out[name] = Controller(name, PLANNED, label="planner (edge pass and boustrophedon on the known map)")
        else:
            out[name] = Controller(name, CLASSIC, label=name)
    return out


def default_controllers() -> tuple[str, ...]:
    """Every frozen agent, every classic controller and the planner."""
    return tuple(n for n, c in catalogue().items() if not c.learn_online)


def agent_spec(policy: str):
    """The parameter source of a policy (``discretizer.prepare.AgentSpec``)."""
    from discretizer.prepare import AgentSpec

    if policy == "fixed":
        return AgentSpec(params=FIXED_BASELINE)
    if policy == NEAREST_DIRT_POLICY:
        from neuromod.nearest_dirt import NEAREST_DIRT

        return AgentSpec(params=FIXED_BASELINE, state=NEAREST_DIRT)
    from neuromod.grn import Genome

    return AgentSpec(genome=Genome.from_json(_genomes()[policy]))


def room_path(name: str) -> Path:
    """A shipped room by its name under assets/maps (``furnished``, ``ros/room``), else a map file."""
    shipped = MAPS_DIR / f"{name}.yaml"
    if shipped.is_file():
        return shipped
    path = Path(name)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        return path
    known = ", ".join(sorted(p.relative_to(MAPS_DIR).with_suffix("").as_posix() for p in MAPS_DIR.rglob("*.yaml")))
    raise InputError(f"unknown room {name!r} (shipped: {known}; or a map file)", None, "--rooms")


# ---------------------------------------------------------------- the config

@dataclass(frozen=True)
class StudyConfig:
    """What a study runs. Every field is a flag of ``discretizer study`` (its help says what it means)."""

    rooms: tuple[str, ...] = DEFAULT_ROOMS
    controllers: tuple[str, ...] = field(default_factory=default_controllers)
    seeds: int = 10
    first_seed: int = 0
    sensings: tuple[str, ...] = ("lidar",)
    robots: tuple[int, ...] = (1,)
    noise: str = "realistic"
    estimator: str = "mcl"
    time_factor: float = 3.0
    seconds: float | None = None
    episodes: int = 50
    steps: int = 200
    videos: bool = True
    bootstrap: int = 10_000
    seed: int = 0
    compare: tuple[str, ...] = ()
    """Pairs ``A:B`` to compare; empty: every agent against every classic controller."""
    metrics: tuple[str, ...] = ("floor", "auc")
    """The CSV columns the paired comparisons test."""
    pace: str = DEFAULT_PACE
    """How hard the planner drives the motors (``discretizer.pace.PACES``); recorded only when not the default."""

    def validate(self) -> StudyConfig:
        """Refuse what no study could run, naming the flag, before anything is written."""
        from discretizer.localisation import ESTIMATORS
        from discretizer.sensing import SENSING_MODES
        from neuromod.training import TrainConfig
        from robotsim import load_room
        from robotsim.noise import NOISE_PRESETS

        if not self.rooms:
            raise InputError("needs at least one room", None, "--rooms")
        for r in self.rooms:
            load_room(str(room_path(r)))  # a bad map fails here, naming its file and field
        if len(set(self.rooms)) != len(self.rooms):
            raise InputError("a room is listed twice", None, "--rooms")
        known = catalogue()
        if not self.controllers:
            raise InputError("needs at least one controller", None, "--controllers")
        for c in self.controllers:
            if c not in known:
                raise InputError(f"unknown controller {c!r} (choose from {', '.join(known)})", None, "--controllers")
        if len(set(self.controllers)) != len(self.controllers):
            raise InputError("a controller is listed twice", None, "--controllers")
        if not (isinstance(self.seeds, int) and 1 <= self.seeds <= 10_000):
            raise InputError(f"must be 1-10000, got {self.seeds!r}", None, "--seeds")
        if not (isinstance(self.first_seed, int) and 0 <= self.first_seed and self.first_seed + self.seeds <= 2**32):
            raise InputError(f"must be a seed >= 0 with room for the seeds after it, got {self.first_seed!r}", None,
                             "--first-seed")
        for s in self.sensings:
            if s not in SENSING_MODES:
                raise InputError(f"unknown sensing {s!r} (choose from {', '.join(SENSING_MODES)})", None,
                                 "--sensing")
        if not self.sensings or len(set(self.sensings)) != len(self.sensings):
            raise InputError("needs distinct sensing modes", None, "--sensing")
        for n in self.robots:
            if n not in ROBOT_COUNTS:
                raise InputError(f"robots per room must be one of {', '.join(map(str, ROBOT_COUNTS))}, got {n!r}",
                                 None, "--robots")
        if not self.robots or len(set(self.robots)) != len(self.robots):
            raise InputError("needs distinct robot counts", None, "--robots")
        if self.noise not in NOISE_PRESETS:
            raise InputError(f"unknown noise preset {self.noise!r} (choose from {', '.join(NOISE_PRESETS)})", None,
                             "--noise")
        if self.estimator not in ESTIMATORS:
            raise InputError(f"unknown estimator {self.estimator!r}", None, "--estimator")
        if not (0 < self.time_factor <= MAX_TIME_FACTOR):
            raise InputError(f"must be in (0, {MAX_TIME_FACTOR:g}], got {self.time_factor!r}", None, "--time-factor")
        if self.seconds is not None and not (1.0 <= self.seconds <= MAX_SECONDS):
            raise InputError(f"must be 1-{MAX_SECONDS:g} simulated seconds, got {self.seconds!r}", None, "--seconds")
        TrainConfig(episodes=self.episodes, steps=self.steps).validate("command line")
        if not (1 <= self.bootstrap <= 1_000_000):
            raise InputError(f"must be 1-1000000, got {self.bootstrap!r}", None, "--bootstrap")
        for pair in self.compare:
            a, _, b = pair.partition(":")
            for c in (a, b):
                if c not in self.controllers:
                    raise InputError(f"{pair!r}: {c!r} is not one of the study's controllers", None, "--compare")
            if a == b:
                raise InputError(f"{pair!r} compares a controller with itself", None, "--compare")
        for m in self.metrics:
            if m not in ("floor", "cells", "auc"):
                raise InputError(f"unknown metric {m!r} (choose from floor, cells, auc)", None, "--metrics")
        if self.pace not in PACES:
            raise InputError(f"unknown pace {self.pace!r} (choose from {', '.join(PACES)})", None, "--pace")
        n = self.n_runs
        if n > MAX_RUNS:
            raise InputError(f"{n} runs is more than a study holds ({MAX_RUNS}, docs/LIMITS.md)", None, "--seeds")
        return self

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.first_seed, self.first_seed + self.seeds))

    @property
    def n_runs(self) -> int:
        return len(self.rooms) * len(self.controllers) * self.seeds * len(self.sensings) * len(self.robots)

    def to_dict(self) -> dict:
        """The config as study.json holds it; ``pace`` only when not the default, so a study at the default pace
        has the same config (and digest) as a study folder written without a pace key, and those folders resume."""
        out = json.loads(json.dumps(asdict(self)))
        if out["pace"] == DEFAULT_PACE:
            del out["pace"]
        return out

    @classmethod
    def from_dict(cls, data: dict, source: str) -> StudyConfig:
        names = {f for f in cls.__dataclass_fields__}
        if not isinstance(data, dict) or set(data) - names:
            raise InputError(f"fields {sorted(set(data) - names) if isinstance(data, dict) else data!r} are not a "
                             "study's", source, "config")
        for name, value in data.items():
            kind = FIELD_KINDS[name]
            if not _is_kind(value, kind):
                raise InputError(f"must be {KIND_WORDS[kind]}, got {value!r}"[:200], source, f"config.{name}")
        tuples = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return cls(**tuples)


FIELD_KINDS = {"rooms": "names", "controllers": "names", "seeds": "int", "first_seed": "int", "sensings": "names",
               "robots": "ints", "noise": "name", "estimator": "name", "time_factor": "number",
               "seconds": "number?", "episodes": "int", "steps": "int", "videos": "bool", "bootstrap": "int",
               "seed": "int", "compare": "names", "metrics": "names", "pace": "name"}
"""What each field of a study.json's ``config`` holds (checked when a study is resumed, before its values are)."""
KIND_WORDS = {"names": "a list of names", "name": "a name", "int": "an integer", "ints": "a list of integers",
              "number": "a finite number", "number?": "a finite number or null", "bool": "true or false"}


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) and bool(np.isfinite(v))


def _is_kind(value, kind: str) -> bool:
    if kind == "names":
        return isinstance(value, list) and all(isinstance(v, str) and v for v in value)
    if kind == "ints":
        return isinstance(value, list) and all(_is_int(v) for v in value)
    if kind == "name":
        return isinstance(value, str)
    if kind == "int":
        return _is_int(value)
    if kind == "number":
        return _is_number(value)
    if kind == "number?":
        return value is None or _is_number(value)
    return isinstance(value, bool)


def learning_preset() -> StudyConfig:
    """Learning on the robot (issue 19): in the living rooms, the dynamic GRN learning online against itself frozen
    and against the extended fixed triple learning online, through the honest lidar robot."""
    grn = "best_obstacles30"
    online = grn + ONLINE
    return StudyConfig(rooms=LIVING_ROOMS, controllers=(online, grn, "fixed" + ONLINE),
                       compare=(f"{online}:{grn}", f"{online}:fixed{ONLINE}"), metrics=("cells", "floor", "auc"))


def small_preset() -> StudyConfig:
    """A small study whose page is quick to build (``make study``): two rooms, every controller, three seeds."""
    return StudyConfig(rooms=("empty_room", "furnished"), seeds=3)


PRESETS = {"learning": learning_preset, "small": small_preset}
SMALL_STUDY_DIR = "runs/study"
"""Where ``make study`` builds the small study (``demo`` points to its page)."""


def small_study_pointer(folder: str = SMALL_STUDY_DIR) -> str:
    """What ``demo`` says at the end: where a small study's report page is, or how to build it."""
    page = Path(folder) / "report.html"
    if page.is_file():
        return f"a small study's report page (every controller, seeds side by side on video): {page}"
    return (f"a small study's report page (2 rooms x every controller x 3 seeds, on video): run `make study` "
            f"(a few minutes) -> {page}; the default study's figures are in docs/COVERAGE.md")


# ---------------------------------------------------------------- the plan

@dataclass(frozen=True)
class PlannedRun:
    """One run of the plan: its place, its key (what it is, checked on resume) and what the runner needs."""

    index: int
    room: str
    controller: str
    seed: int
    sensing: str
    robots: int
    seconds: float
    t_min_s: float
    video: str | None

    @property
    def key(self) -> str:
        return f"{self.room}|{self.controller}|{self.seed}|{self.sensing}|{self.robots}|{self.seconds:g}"


def run_seconds(cfg: StudyConfig, t_min_s: float) -> float:
    """A room's run time: ``--seconds``, or ``time_factor`` x T_min rounded up to a whole second."""
    return float(cfg.seconds) if cfg.seconds is not None else float(np.ceil(cfg.time_factor * t_min_s))


def make_plan(cfg: StudyConfig, limits: dict[str, dict]) -> list[PlannedRun]:
    """Every run, in the order the CSV lists them: room, sensing, robots, controller, seed."""
    plan = []
    first = cfg.seed_list[0]
    for room in cfg.rooms:
        t_min = limits[room]["t_min_s"]
        seconds = run_seconds(cfg, t_min)
        for si, sensing in enumerate(cfg.sensings):
            for ri, n in enumerate(cfg.robots):
                for c in cfg.controllers:
                    for s in cfg.seed_list:
                        # One seed per room on video: the first, for the first sensing and robot count.
                        video = (f"videos/{_slug(room)}/{_slug(c)}.mp4" if cfg.videos and s == first and si == 0
                                 and ri == 0 else None)
                        plan.append(PlannedRun(len(plan), room, c, s, sensing, n, seconds, t_min, video))
    return plan


def _slug(name: str) -> str:
    return name.replace("/", "_").replace("+", "_")


def agent_key(room: str, policy: str, seed: int, cfg: StudyConfig) -> str:
    """The file name (without .npz) a trained agent is kept under: one per (room, policy, seed, episodes, steps)."""
    return f"{_slug(room)}__{policy}__seed{seed}__e{cfg.episodes}x{cfg.steps}"


# ---------------------------------------------------------------- worker entries

@dataclass(frozen=True)
class TrainJob:
    room: str
    room_file: str
    policy: str
    seed: int
    episodes: int
    steps: int


def train_policy(job: TrainJob) -> dict:
    """Train one grid agent on the room's grid version (deterministic in its seed): its Q-table and score."""
    from discretizer.prepare import room_setting, train

    trained = train(room_setting(job.room_file).grid_map, agent_spec(job.policy), job.episodes, job.steps, job.seed)
    return {"Q": np.asarray(trained.Q, dtype=np.float64), "train_score": float(trained.train_score)}


@dataclass(frozen=True)
class RunJob:
    run: PhysicsRun
    index: int
    Q: np.ndarray | None = None


def run_job(job: RunJob) -> dict:
    """One physics run (in a worker): its record, with the wall time it took (kept apart from the CSV)."""
    from discretizer.app.study_runs import run_physics

    t0, c0 = time.perf_counter(), time.process_time()
    out = run_physics(job.run, job.Q)
    return {**out, "index": job.index, "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}


# ---------------------------------------------------------------- the folder

def _study_digest(cfg: StudyConfig) -> str:
    return hashlib.sha256(json.dumps(cfg.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def read_study(folder: Path) -> dict:
    """The study.json of a study folder, checked: this format and this version, or one line naming what differs."""
    from basekit.userfiles import read_json
    from neuromod import __version__

    path = folder / "study.json"
    if not path.is_file():
        raise InputError("not a study folder (no study.json); start one with --out", str(folder), "--resume")
    data = read_json(path, error=InputError)
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(f"written by another kind of run ({data.get('format') if isinstance(data, dict) else None!r}),"
                         f" not a study ({FORMAT})", str(path), "format")
    if data.get("version") != __version__:
        raise InputError(f"written by version {data.get('version')!r}; this is {__version__}: start a new study",
                         str(path), "version")
    unknown = sorted(set(data) - set(META_KEYS))
    if unknown:
        raise InputError(f"unknown field {unknown[0]!r} (a study.json holds {', '.join(META_KEYS)})", str(path),
                         unknown[0])
    for key in ("config", "digest", "runs", "command", "started", "rooms"):
        if key not in data:
            raise InputError("is missing", str(path), key)
    if not isinstance(data["command"], list) or not all(isinstance(c, str) for c in data["command"]):
        raise InputError("must be a list of strings", str(path), "command")
    for key in ("digest", "started"):
        if not isinstance(data[key], str):
            raise InputError(f"must be a string, got {data[key]!r}"[:200], str(path), key)
    if not _is_int(data["runs"]) or not isinstance(data["rooms"], dict):
        bad = "runs" if not _is_int(data["runs"]) else "rooms"
        raise InputError(f"is not what a study writes: {data[bad]!r}"[:200], str(path), bad)
    return data


META_KEYS = ("format", "version", "command", "config", "digest", "runs", "started", "rooms", "complete", "timing")
"""The fields of a study.json (``complete`` and ``timing`` once its report is written)."""


def resumed_config(folder: Path, meta: dict) -> StudyConfig:
    """The config of the study in ``folder`` (its study.json ``meta``), checked as a new study's flags are and
    against the digest it was started with: one line naming study.json and the field."""
    source = str(folder / "study.json")
    cfg = StudyConfig.from_dict(meta["config"], source)
    try:
        cfg.validate()
    except InputError as err:
        field_name = (err.field or "").lstrip("-").replace("-", "_").replace("sensing", "sensings")
        raise InputError(err.message, source, f"config.{field_name}" if field_name else "config") from None
    if _study_digest(cfg) != meta["digest"]:
        raise InputError("does not match the study's config (edited by hand?): start a new study", source, "digest")
    rooms = meta["rooms"]
    if sorted(rooms) != sorted(cfg.rooms):
        raise InputError(f"names rooms {sorted(rooms)}, the config {sorted(cfg.rooms)}"[:200], source, "rooms")
    return cfg


def check_same(stored: StudyConfig, asked: dict, source: str) -> None:
    """Flags given with --resume must say what the folder's study says."""
    for name, value in asked.items():
        have = getattr(stored, name)
        if json.loads(json.dumps(value)) != json.loads(json.dumps(have)):
            raise InputError(f"this folder's study has {name.replace('_', '-')} {have!r}, the command asks for "
                             f"{value!r}: another study", source, name)


def _load_runs(folder: Path, plan: list[PlannedRun], agent_of_run=lambda p: ...) -> dict[int, dict]:
    """The finished runs in ``folder/runs`` (each must be the plan's run at its index, with the agent
    ``agent_of_run(planned run)`` names, and every field a run writes)."""
    from basekit.userfiles import read_json

    done = {}
    runs = folder / "runs"
    if not runs.is_dir():
        return done
    for path in sorted(runs.glob("*.json")):
        data = read_json(path, error=InputError)
        i = data.get("index") if isinstance(data, dict) else None
        if not _is_int(i) or not 0 <= i < len(plan) or path.name != f"{i:05d}.json":
            raise InputError(f"is not a run of this study's plan (index {i!r})"[:200], str(path), "index")
        if data.get("key") != plan[i].key:
            raise InputError("is not a run of this study's plan", str(path), "key")
        check_run_record(data, str(path), agent_of_run(plan[i]))
        done[i] = data
    return done


RUN_KEYS = ("index", "key", "record", "cells", "primitives", "reward", "wall_s", "cpu_s", "agent")
"""The fields of a finished run's file (runs/NNNNN.json)."""
CURVES = ("t", "floor", "distance_m", "bumps", "overlap")
"""The per-sample lists of a run's ``record["curve"]`` (``robotsim.metrics.CoverageRecord.to_dict``), of one length."""
SUMMARY_NUMBERS = ("floor", "distance_m", "bumps", "overlap", "auc", "t_min_s", "cadence_s")
"""The figures of a run's record the report reads (finite numbers)."""
SUMMARY_TIMES = (*(f"time_to_{round(100 * level)}_s" for level in LEVELS), "time_to_90_over_t_min")
"""The record's times to each level (a number, or null when the run never got there)."""


def check_run_record(data: dict, source: str, agent=None) -> None:
    """A finished run's file, field by field, before the report reads it: one line naming the file and field.
    ``agent``: the run's expected agent key (None for a classic controller; ``...``: not checked)."""
    unknown = sorted(set(data) - set(RUN_KEYS))
    if unknown:
        raise InputError(f"unknown field {unknown[0]!r}", source, unknown[0])
    for key in RUN_KEYS:
        if key not in data:
            raise InputError("is missing", source, key)
    rec = data["record"]
    if not isinstance(rec, dict) or not isinstance(rec.get("curve"), dict):
        raise InputError("must be a coverage record (robotsim.metrics.CoverageRecord) with its curve", source,
                         "record")
    for key in SUMMARY_NUMBERS:
        if not _is_number(rec.get(key)):
            raise InputError(f"must be a finite number, got {rec.get(key)!r}"[:200], source, f"record.{key}")
    for key in SUMMARY_TIMES:
        if key not in rec or not (rec[key] is None or _is_number(rec[key])):
            raise InputError(f"must be a finite number or null, got {rec.get(key)!r}"[:200], source, f"record.{key}")
    curve, n = rec["curve"], None
    for key in CURVES:
        v = curve.get(key)
        if not isinstance(v, list) or not v or not all(_is_number(x) for x in v) or (n is not None and len(v) != n):
            raise InputError("must be a non-empty list of finite numbers as long as record.curve.t", source,
                             f"record.curve.{key}")
        n = len(v)
    if not (_is_number(data["cells"]) and 0.0 <= data["cells"] <= 1.0):
        raise InputError(f"must be a fraction in [0, 1], got {data['cells']!r}"[:200], source, "cells")
    if not (data["primitives"] is None or _is_int(data["primitives"]) and data["primitives"] >= 0):
        raise InputError(f"must be a count or null, got {data['primitives']!r}"[:200], source, "primitives")
    for key in ("reward", "wall_s", "cpu_s"):
        if not (data[key] is None or _is_number(data[key])):
            raise InputError(f"must be a finite number, got {data[key]!r}"[:200], source, key)
    if agent is not ... and data["agent"] != agent:
        raise InputError(f"is not this run's agent ({agent!r})", source, "agent")


def _save_npz(path: Path, **arrays) -> None:
    from neuromod.io import save_npz

    save_npz(path, **arrays)


def _load_agent(path: Path) -> dict:
    """A trained agent's file; its Q-table's rows are its policy's states (the file name says the policy)."""
    from basekit.userfiles import open_arrays
    from neuromod.grid import N_ACTIONS, N_STATES
    from neuromod.io import Q_LIMIT
    from neuromod.nearest_dirt import n_states

    policy = path.stem.split("__")[1] if path.stem.count("__") >= 3 else None
    shape = (n_states(agent_spec(policy).state if policy in _policies() else "paper"), N_ACTIONS)
    with open_arrays(path, error=InputError, limit=2 * Q_LIMIT * shape[0] // N_STATES) as z:
        Q, score = z.read("Q"), z.read("train_score")
    if Q.shape != shape or score.shape != () or not (np.all(np.isfinite(Q)) and np.isfinite(score)):
        raise InputError(f"is not a trained agent of this study (Q {shape[0]} x {shape[1]}, train_score)", str(path),
                         "Q")
    return {"Q": Q.astype(np.float64), "train_score": float(score)}


# ---------------------------------------------------------------- running

def run_study(cfg: StudyConfig, out: Path, pool, command: list[str], resume: bool = False, progress: bool = True,
              workers=None, scheduler=None) -> dict:
    """Run every planned run not yet finished in ``out``, then write the CSV, summary, plots and report."""
    from neuromod import __version__
    from neuromod.parallel import run_ordered

    t0 = time.perf_counter()
    out = Path(out)
    limits = {r: room_limit(str(room_path(r))) for r in cfg.rooms}
    plan = make_plan(cfg, limits)
    catalog = catalogue()
    if resume:
        meta = read_study(out)
        if meta["runs"] != len(plan):
            raise InputError(f"says {meta['runs']} runs, its config plans {len(plan)}", str(out / "study.json"),
                             "runs")
    else:
        meta = {"format": FORMAT, "version": __version__, "command": list(command), "config": cfg.to_dict(),
                "digest": _study_digest(cfg), "runs": len(plan),
                "started": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                "rooms": {r: {"file": str(room_path(r)), **limits[r], "seconds": run_seconds(cfg, limits[r]["t_min_s"])}
                          for r in cfg.rooms}}
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "study.json", meta)

    def planned_agent(p: PlannedRun):
        c = catalog[p.controller]
        return agent_key(p.room, c.policy, p.seed, cfg) if c.kind == AGENT else None

    done = _load_runs(out, plan, planned_agent)  # checked before anything is written
    (out / "runs").mkdir(exist_ok=True)
    (out / "agents").mkdir(exist_ok=True)
    todo = [p for p in plan if p.index not in done]

    # Train once: every (room, policy, seed) the remaining runs need and the folder does not hold yet.
    needed: dict[str, TrainJob] = {}
    for p in todo:
        c = catalog[p.controller]
        if c.kind == AGENT:
            key = agent_key(p.room, c.policy, p.seed, cfg)
            if key not in needed and not (out / "agents" / f"{key}.npz").is_file():
                needed[key] = TrainJob(p.room, str(room_path(p.room)), c.policy, p.seed, cfg.episodes, cfg.steps)
    trained = run_ordered(pool, train_policy, list(needed.values()), desc="training", progress=progress)
    for key, t in zip(needed, trained):
        _save_npz(out / "agents" / f"{key}.npz", Q=t["Q"], train_score=np.float64(t["train_score"]))
    agents: dict[str, dict] = {}

    def agent_of(key: str) -> dict:
        if key not in agents:
            agents[key] = _load_agent(out / "agents" / f"{key}.npz")
        return agents[key]

    jobs = []
    for p in todo:
        c = catalog[p.controller]
        Q = None
        policy = None
        if c.kind == AGENT:
            Q = agent_of(agent_key(p.room, c.policy, p.seed, cfg))["Q"]
            policy = agent_spec(c.policy)
        video = None
        if p.video is not None:
            video = str(out / p.video)
            Path(video).parent.mkdir(parents=True, exist_ok=True)
        run = PhysicsRun(str(room_path(p.room)), c.kind, c.policy if c.kind == AGENT else c.name, p.seed, p.sensing,
                         p.robots, cfg.noise, cfg.estimator, p.seconds, policy=policy, learn_online=c.learn_online,
                         video=video, pace=cfg.pace)
        jobs.append(RunJob(run, p.index, Q))

    def save(_, result: dict) -> None:
        p = plan[result["index"]]
        c = catalog[p.controller]
        record = {"index": p.index, "key": p.key, **{k: result[k] for k in ("record", "cells", "primitives", "reward",
                                                                               "wall_s", "cpu_s")},
                  "agent": agent_key(p.room, c.policy, p.seed, cfg) if c.kind == AGENT else None}
        write_json(out / "runs" / f"{p.index:05d}.json", record)
        done[p.index] = record

    try:
        run_ordered(pool, run_job, jobs, desc="study", chunksize=1, progress=progress, on_result=save)
    except KeyboardInterrupt as err:
        from basekit.cli_kit import interrupt_line

        # The same kind (Ctrl-C or SIGTERM, so the same exit code), saying how to finish.
        raise type(err)(f"{interrupt_line(err)}: {len(done)} of {len(plan)} runs done and kept; finish them with: "
                        f"python -m discretizer study --resume {out}") from None
    rows = [row_of(plan[i], done[i], catalog, cfg, agent_of) for i in range(len(plan))]
    from discretizer.app.study_report import write_outputs

    wall = time.perf_counter() - t0
    summary = write_outputs(out, cfg, meta, plan, rows, catalog, wall, workers=workers, scheduler=scheduler,
                            trained=len(needed), ran=len(jobs))
    return {"rows": rows, "trained": len(needed), "ran": len(jobs), "wall_s": wall, **summary}


def row_of(p: PlannedRun, result: dict, catalog: dict, cfg: StudyConfig, agent_of) -> dict:
    """The CSV row of one run, from its record."""
    rec = result["record"]  # robotsim.metrics.CoverageRecord.to_dict: its summary and its curve
    c = catalog[p.controller]
    row = {"room": p.room, "controller": p.controller, "kind": c.kind, "seed": p.seed, "sensing": p.sensing,
           "robots": p.robots, "noise": cfg.noise, "seconds": p.seconds, "t_min_s": p.t_min_s,
           "floor": float(rec["floor"]), "cells": float(result["cells"]), "distance_m": float(rec["distance_m"]),
           "bumps": int(rec["bumps"]), "overlap": float(rec["overlap"])}
    for level in LEVELS:
        row[f"time_to_{round(100 * level)}_s"] = rec[f"time_to_{round(100 * level)}_s"]
    row["time_to_90_over_t_min"] = rec["time_to_90_over_t_min"]
    row["auc"] = float(rec["auc"])
    row["train_score"] = agent_of(result["agent"])["train_score"] if result.get("agent") else None
    row["primitives"] = result.get("primitives")
    row["curve"] = [round(float(v), 5) for v in rec["curve"]["floor"]]
    if cfg.pace != DEFAULT_PACE:  # the planner's pace, on its rows (a column only when not the default)
        row["pace"] = cfg.pace if c.kind == PLANNED else None
    return row
