"""Offline runs on a recorded sensor log, as people do with bag files.

``replay_agent``: the agent of a recorded transfer, rebuilt from the log's
meta (room, seed, agent, budgets: the grid training is deterministic), is run
against :class:`robotsim.sensorlog.LogDriver` instead of a robot. The replay
is strict: each wheel command must be the one recorded, so it proves that
the whole control path — primitives, localiser, dirt belief, percept,
agent — used nothing but the logged sensor stream. No ground truth is
involved: a log has none.

``replay_localiser``: the localiser alone, open loop over the log's ticks
(commands ignored), e.g. to try another localiser on the same data; the
estimate at every tick is returned for plotting or comparison.
"""

from __future__ import annotations

import numpy as np

from basekit.errors import InputError
from discretizer.transfer_config import TransferConfig
from discretizer.env_physics import PhysicsCoverageEnv
from discretizer.prepare import AgentSpec, prepare
from discretizer.sensing import SensingConfig
from discretizer.app.transfer import run_agent

NEEDED = ("map", "seed", "sensing", "estimator", "episodes", "steps", "learn_online", "agent")
TRANSFER_META = ("format", "version", "spec", "created", "map", "map_sha256", "map_text", "seed", "noise",
                 "sensing", "estimator", "episodes", "steps", "learn_online", "agent")
"""Every field of a log ``transfer --record`` wrote (``discretizer.app.transfer.transfer``); any other is refused."""
AGENT_KEYS = {"grn": ("type", "genome"), "fixed": ("type", "alpha", "gamma", "lam"), "q_table": ("type",)}


def _integer(meta: dict, key: str, path: str, low: int, high: int, why: str) -> int:
    value = meta[key]
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise InputError(f"must be an integer in [{low}, {high}] ({why}), got {value!r}", path, f"meta.{key}")
    return value


def _named(value, names) -> bool:
    """Whether ``value`` is one of ``names`` (a registry's keys): a string among them, never a list or other value
    a hand-edited meta may hold, which a dict could not even look up."""
    return isinstance(value, str) and value in names


def check_meta(log) -> dict:
    """The meta of a log ``transfer --record`` wrote, every field checked against what a transfer accepts.

    Returns it; a field that is missing, unknown, of the wrong type or out of range is an InputError naming
    ``meta.FIELD``, before anything is loaded or trained. The sensing must be the log's robot (its spec's
    preset): a log recorded with IR does not replay as lidar.
    """
    from basekit.argtypes import MAX_SEED
    from basekit.userfiles import check_known_keys
    from discretizer.localisation import ESTIMATORS
    from discretizer.sensing import HONEST_MODES
    from neuromod.training import MAX_EPISODES, MAX_STEPS, MAX_TRAIN_STEPS
    from robotsim.noise import NOISE_PRESETS
    from robotsim.sensorlog import check_map_meta

    meta, path = log.meta, log.path
    for key in NEEDED:
        if key not in meta:
            raise InputError("was not recorded by a transfer (its meta has no agent to replay)", path, f"meta.{key}")
    check_known_keys(meta, TRANSFER_META, path, "meta", error=InputError)
    check_map_meta(meta, path)
    _integer(meta, "seed", path, 0, MAX_SEED, "seeds are 32-bit")
    episodes = _integer(meta, "episodes", path, 1, MAX_EPISODES, "training episodes per run")
    steps = _integer(meta, "steps", path, 1, MAX_STEPS, "steps per run")
    if episodes * steps > MAX_TRAIN_STEPS:
        raise InputError(f"episodes x steps is {episodes * steps}, more than {MAX_TRAIN_STEPS}", path, "meta.steps")
    if steps > log.ticks:
        raise InputError(f"{steps} steps cannot fit in the log's {log.ticks} ticks", path, "meta.steps")
    if not isinstance(meta["learn_online"], bool):
        raise InputError(f"must be true or false, got {meta['learn_online']!r}", path, "meta.learn_online")
    if "noise" in meta and not _named(meta["noise"], NOISE_PRESETS):
        raise InputError(f"unknown noise preset {meta['noise']!r} (known: {', '.join(NOISE_PRESETS)})", path,
                         "meta.noise")
    sensing = meta["sensing"]
    if sensing == "oracle":
        raise InputError("records an oracle run, which read the simulator's truth: nothing to replay from a log",
                         path, "meta.sensing")
    if not _named(sensing, HONEST_MODES):
        raise InputError(f"unknown sensing {sensing!r} (known: {', '.join(HONEST_MODES)})", path, "meta.sensing")
    if sensing != log.spec.name:
        raise InputError(f"says {sensing!r}, but the log was recorded by the {log.spec.name!r} robot (meta.spec)",
                         path, "meta.sensing")
    if not _named(meta["estimator"], ESTIMATORS):
        raise InputError(f"unknown estimator {meta['estimator']!r} (known: {', '.join(ESTIMATORS)})", path,
                         "meta.estimator")
    agent = meta["agent"]
    if not isinstance(agent, dict) or not _named(agent.get("type"), AGENT_KEYS):
        kind = agent.get("type") if isinstance(agent, dict) else agent
        raise InputError(f"unknown agent type {kind!r} (known: {', '.join(AGENT_KEYS)})", path, "meta.agent.type")
    check_known_keys(agent, AGENT_KEYS[agent["type"]], path, "meta.agent", error=InputError)
    return meta


def _agent_spec(agent: dict, path: str) -> AgentSpec | None:
    from neuromod.grn import genome_from_dict
    from neuromod.training import check_params

    kind = agent["type"]
    if kind == "grn":
        if "genome" not in agent:
            raise InputError("missing", path, "meta.agent.genome")
        return AgentSpec(genome=genome_from_dict(agent["genome"], f"{path}: meta.agent.genome"))
    if kind == "fixed":
        for key in ("alpha", "gamma", "lam"):
            if key not in agent:
                raise InputError("missing", path, f"meta.agent.{key}")
        values = [agent[k] for k in ("alpha", "gamma", "lam")]
        if any(isinstance(v, bool) for v in values):
            raise InputError(f"must be numbers, got {values!r}", path, "meta.agent")
        return AgentSpec(params=tuple(float(v) for v in check_params(*values, f"{path}: meta.agent")))
    return None


def replay_agent(log_path: str, q_table=None) -> dict:
    """Run the recorded agent on the log; the states and actions it took (identical to the recording's)."""
    from robotsim.sensorlog import LogDriver, load_log, log_map

    log = load_log(log_path)
    meta = check_meta(log)
    spec = _agent_spec(meta["agent"], str(log_path))
    if spec is None and q_table is None:
        raise InputError("was recorded with a Q-table: give it again with --q-table", str(log_path), "meta.agent")
    steps = int(meta["steps"])
    with log_map(log) as room_path:
        config = TransferConfig(map=room_path, episodes=int(meta["episodes"]), steps=steps, seed=int(meta["seed"]),
                                learn_online=bool(meta["learn_online"]))
        run = prepare(config, spec=spec, q_table=q_table)

    def factory(room, hardware, noise, seed, start):
        return LogDriver(log_path), None

    env = PhysicsCoverageEnv(run.room, sensing=SensingConfig(mode=meta["sensing"]), estimator=meta["estimator"],
                             max_steps=steps, robot_factory=factory, obstacles=run.setting.obstacles)
    agent = run.new_agent(bool(meta["learn_online"]))
    out = run_agent(env, agent, steps, run.uniforms, run.start, int(meta["seed"]))
    return {"log": str(log_path), "map": meta["map"], "seed": int(meta["seed"]), "steps": steps,
            "states": out["states"], "actions": out["actions"], "reward": out["reward"],
            "final_estimate": [float(v) for v in env.est.pose()], "time_s": env.driver.time}


def replay_localiser(log_path: str, room_path: str | None = None, estimator: str = "mcl", seed: int = 0,
                     start=None) -> np.ndarray:
    """(ticks + 1, 4) array of (time, x, y, theta): the estimator run open loop over every tick of the log.

    ``start``: the pose the robot set off from (default: the room's start cell centre, heading east, as a
    transfer starts).
    """
    from robotsim import load_room
    from robotsim.sensorlog import LogDriver, load_log, log_map

    log = load_log(log_path)
    if room_path is not None:
        room = load_room(room_path)
    else:
        if "map" not in log.meta:
            raise InputError("missing: the log names no room to localise in", log.path, "meta.map")
        with log_map(log) as recorded:
            room = load_room(recorded)
    return localise_open_loop(LogDriver(log, strict=False), room, estimator, seed, start)


def default_start(room):
    """Where a replay assumes the robot set off: the room's start cell centre, heading east, as a transfer starts."""
    from discretizer.env_physics import start_pose
    from robotsim import RobotConfig

    radius = RobotConfig().radius
    return start_pose(room, room.obstructed_cells(radius), radius)


def localise_open_loop(driver, room, estimator: str = "mcl", seed: int = 0, start="default",
                       observer=None) -> np.ndarray:
    """(ticks + 1, 4) array of (time, x, y, theta) in the room's frame: ``estimator`` ("mcl" or "odometry") run
    open loop over every remaining tick of ``driver`` (a replay: it must raise EOFError past its end).

    ``start``: the pose the robot set off from; "default" (or None) for :func:`default_start`; for MCL,
    "global" for no start at all (particles over the whole free space, as AMCL's global localisation).
    ``observer(driver, estimator)``, if given, is called at the start and after every tick (to record the
    localiser's outputs).
    """
    from discretizer.localisation import MCLEstimator, OdometryEstimator

    if start is None or (isinstance(start, str) and start == "default"):
        start = default_start(room)
    global_start = isinstance(start, str) and start == "global"
    if estimator == "mcl":
        from discretizer.env_physics import START_SIGMA
        from discretizer.localisation import LikelihoodField, MCLConfig, MonteCarloLocaliser

        loc = MonteCarloLocaliser(LikelihoodField.from_room(room), driver.spec, MCLConfig(), seed=seed,
                                  initial_pose=None if global_start else tuple(start), initial_sigma=START_SIGMA)
        est = MCLEstimator(driver, loc)
    elif global_start:
        raise InputError("dead reckoning needs a start pose", field="start")
    else:
        est = OdometryEstimator(driver, start)
    rows = []
    est.observe(resting=True)
    rows.append((driver.time, *est.pose()))
    if observer is not None:
        observer(driver, est)
    previous = tuple(driver.odometry()[:3])
    while True:
        try:
            driver.wait(1)
        except EOFError:
            break
        now = tuple(driver.odometry()[:3])
        # Open loop there is no primitive to say so: the robot rests when its wheels have not turned.
        est.observe(resting=max(abs(a - b) for a, b in zip(now, previous)) < 1e-9)
        previous = now
        rows.append((driver.time, *est.pose()))
        if observer is not None:
            observer(driver, est)
    return np.array(rows, dtype=np.float64).reshape(-1, 4)
