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
from discretizer.config import TransferConfig
from discretizer.env_physics import PhysicsCoverageEnv
from discretizer.prepare import AgentSpec, prepare
from discretizer.sensing import SensingConfig
from discretizer.transfer import run_agent

NEEDED = ("map", "seed", "sensing", "estimator", "episodes", "steps", "learn_online", "agent")


def _meta(log) -> dict:
    meta = log.meta
    for key in NEEDED:
        if key not in meta:
            raise InputError("was not recorded by a transfer (its meta has no agent to replay)", log.path,
                            f"meta.{key}")
    if meta["sensing"] == "oracle":
        raise InputError("records an oracle run, which read the simulator's truth: nothing to replay from a log",
                        log.path, "meta.sensing")
    return meta


def _agent_spec(agent: dict, path: str) -> AgentSpec | None:
    from basekit.errors import InputError
    from neuromod.grn import genome_from_dict

    kind = agent.get("type")
    if kind == "grn":
        try:
            return AgentSpec(genome=genome_from_dict(agent["genome"], f"{path}: meta.agent.genome"))
        except (InputError, KeyError, TypeError, ValueError) as err:
            raise InputError(f"holds no valid genome ({err})", path, "meta.agent.genome") from None
    if kind == "fixed":
        try:
            return AgentSpec(params=(float(agent["alpha"]), float(agent["gamma"]), float(agent["lam"])))
        except (KeyError, TypeError, ValueError):
            raise InputError("needs numeric alpha, gamma, lam", path, "meta.agent") from None
    if kind == "q_table":
        return None
    raise InputError(f"unknown agent type {kind!r}", path, "meta.agent.type")


def replay_agent(log_path: str, q_table=None) -> dict:
    """Run the recorded agent on the log; the states and actions it took (identical to the recording's)."""
    from robotsim.sensorlog import LogDriver, load_log

    log = load_log(log_path)
    meta = _meta(log)
    spec = _agent_spec(meta["agent"], str(log_path))
    if spec is None and q_table is None:
        raise InputError("was recorded with a Q-table: give it again with --q-table", str(log_path), "meta.agent")
    steps = int(meta["steps"])
    config = TransferConfig(map=meta["map"], episodes=int(meta["episodes"]), steps=steps, seed=int(meta["seed"]),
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
    from discretizer.localisation import MCLEstimator, OdometryEstimator
    from robotsim import load_room
    from robotsim.sensorlog import LogDriver, load_log

    log = load_log(log_path)
    room = load_room(room_path or log.meta.get("map") or "")
    driver = LogDriver(log_path, strict=False)
    if start is None:
        from discretizer.env_physics import start_pose
        from discretizer.raster import obstacle_cells
        from robotsim import RobotConfig

        radius = RobotConfig().radius
        start = start_pose(room, obstacle_cells(room, radius), radius)
    if estimator == "mcl":
        from discretizer.env_physics import START_SIGMA
        from discretizer.localisation import LikelihoodField, MCLConfig, MonteCarloLocaliser

        loc = MonteCarloLocaliser(LikelihoodField.from_room(room), driver.spec, MCLConfig(), seed=seed,
                                  initial_pose=tuple(start), initial_sigma=START_SIGMA)
        est = MCLEstimator(driver, loc)
    else:
        est = OdometryEstimator(driver, start)
    n = log.ticks
    track = np.empty((n + 1, 4))
    est.observe(resting=True)
    track[0] = (driver.time, *est.pose())
    previous = tuple(driver.odometry()[:3])
    for i in range(n):
        driver.wait(1)
        now = tuple(driver.odometry()[:3])
        # Open loop there is no primitive to say so: the robot rests when its wheels have not turned.
        est.observe(resting=max(abs(a - b) for a, b in zip(now, previous)) < 1e-9)
        previous = now
        track[i + 1] = (driver.time, *est.pose())
    return track
