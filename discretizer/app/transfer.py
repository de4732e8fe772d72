"""Grid-to-physics transfer: one agent, trained on the grid version of a room, run in both worlds.

The agent trains on the rasterised room (``wrap: false``) with the grid
kernel, then runs for the same number of steps from the same start cell on
the grid (``neuromod/GridCoverage-v0``) and in physics
(``neuromod/PhysicsCoverage-v0``), frozen or still learning, with the very
same exploration uniforms. The classic controllers of robotsim then drive the
same room for the same simulated time.
"""

from __future__ import annotations

import math
import time

import numpy as np

from basekit import streams
from basekit.cells import CELL_COVERAGE, MOVES
from basekit.errors import InputError
from discretizer.env_physics import PhysicsCoverageEnv
from discretizer.pace import DEFAULT_PACE
from discretizer.prepare import AgentSpec, Prepared, prepare  # noqa: F401 (AgentSpec: the transfer's agent)
from discretizer.raster import room_grid_ceiling
from discretizer.sensing import SensingConfig
from discretizer.transfer_config import TransferConfig
from neuromod.agent import SarsaAgent

AGREEMENT_TOL_M = 0.05  # a primitive ends "on" its cell centre within this
KIDNAP_RECOVERED_M = 0.05  # a kidnapped robot has found itself again when its estimate is this close
KIDNAP_MIN_M = 1.0  # the experimenter carries a kidnapped robot at least this far


def kidnap(env, rng: np.random.Generator, min_distance: float = KIDNAP_MIN_M) -> dict:
    """The experimenter carries ``env``'s robot (in the simulator, unknown to it) to a random free pose
    ``min_distance`` away or more, through its ground truth (``env.truth``); where from and where to."""
    truth = env.truth
    if truth is None:
        raise ValueError("only a simulated robot can be kidnapped")
    room, radius = env.room, env.radius
    p = truth.pose()
    size = room.size
    for _ in range(10_000):
        x, y = rng.uniform(radius, size - radius, 2)
        if math.hypot(x - p[0], y - p[1]) >= min_distance and room.point_clear(x, y, radius + 0.02):
            theta = float(rng.uniform(-math.pi, math.pi))
            try:
                truth.teleport(float(x), float(y), theta)
            except ValueError:  # free on the map, taken by displaced furniture in the room
                continue
            return {"from": [float(v) for v in p[:3]], "to": [float(x), float(y), theta]}
    raise InputError(f"no free pose {min_distance:g} m or more from the robot to carry it to", room.source,
                     "--kidnap-at")


def run_agent(env, agent: SarsaAgent, steps: int, uniforms: np.ndarray, start, seed: int,
              options: dict | None = None, on_step=None, kidnap_at: int | None = None) -> dict:
    """Roll the agent out for ``steps`` steps; the coverage after each step and the primitive results.

    ``kidnap_at``: before that step (0-based), the robot is carried to a random free pose at least
    KIDNAP_MIN_M away (:func:`kidnap`), without telling it.
    """
    obs, info = env.reset(seed=seed, options={"start": start, **(options or {})})
    action = agent.begin(obs, uniforms[0])
    curve, params, primitives, rewards = [0.0], [], [], 0.0
    states, actions = [int(obs)], [int(action)]
    carried = None
    for t in range(steps):
        if t == kidnap_at:
            rng = np.random.default_rng(np.random.SeedSequence([seed, streams.KIDNAP]))
            carried = {"step": t, **kidnap(env, rng), "first_primitive": len(primitives)}
        prev_info = info
        obs, reward, terminated, truncated, info = env.step(action)
        rewards += reward
        if info.get("primitive") is not None:
            primitives.append((info["primitive"], prev_info, info))
        action = agent.step(reward, obs, uniforms[t + 1])
        states.append(int(obs))
        actions.append(int(action))
        curve.append(info.get(CELL_COVERAGE))
        params.append(tuple(float(v) for v in agent.values))
        if on_step is not None:
            on_step(t, reward, action, agent.values)
    return {"cell_coverage": info.get(CELL_COVERAGE), "cell_curve": curve, "params": params, "reward": rewards,
            "info": info, "primitives": primitives, "kidnap": carried, "states": states, "actions": actions}


def primitive_stats(primitives, obstacles: np.ndarray) -> dict:
    """How often a primitive did what the grid does, judged by ground truth; localisation and belief figures.

    A primitive agrees with the grid when, from the robot's true cell, it
    moved into a free neighbour (and truly ends within AGREEMENT_TOL_M of its
    centre) or stayed put at an obstructed one: ``primitive_success_rate``,
    against the map's grid. A free neighbour that a moving obstacle or
    another robot truly held at some time during the primitive
    (``held_cells`` in the step info) is one the dynamic grid refuses while
    it is held: ``moves_into_held_cells`` counts the moves into one, and
    ``primitive_success_dynamic`` also counts such a move as agreeing when the
    robot stayed put on its own cell's centre (the grid counterpart refuses
    it; a move made once the mover had gone agrees already). Localisation
    error is the true distance of the pose estimate from the true pose after
    each primitive, the robot at rest.
    """
    agree, errors, cell_offsets, loc_errors, accuracy, lost, reasons = 0, [], [], [], [], 0, {}
    held_moves = held_agree = 0  # held_agree: the moves into a held cell only the dynamic grid agrees with
    for result, before, after in primitives:
        reasons[result.reason] = reasons.get(result.reason, 0) + 1
        r, c = before["true_position"]
        tr, tc = r + MOVES[result.action][0], c + MOVES[result.action][1]
        free = 0 <= tr < obstacles.shape[0] and 0 <= tc < obstacles.shape[1] and not obstacles[tr, tc]
        expected = (tr, tc) if free else (r, c)
        on_cell = after["true_position"] == expected and after["cell_offset_m"] <= AGREEMENT_TOL_M
        ok = on_cell and (result.success if free else not result.success)
        agree += ok
        if free and (tr, tc) in {tuple(h) for h in after.get("held_cells", ())}:
            held_moves += 1
            stayed = after["true_position"] == (r, c) and not result.success
            held_agree += not ok and after["cell_offset_m"] <= AGREEMENT_TOL_M and stayed
        lost += after["position"] != after["true_position"]
        errors.append(result.position_error_m)
        cell_offsets.append(after["cell_offset_m"])
        loc_errors.append(after["localisation_error_m"])
        accuracy.append(after["belief_accuracy"])
    n = len(primitives)

    def stat(values, f):
        return float(f(values)) if n else 0.0

    return {"primitives": n, "primitive_success_rate": agree / n if n else 1.0,
            "moves_into_held_cells": held_moves,
            "primitive_success_dynamic": (agree + held_agree) / n if n else 1.0,
            "blocked": sum(1 for p, _, _ in primitives if p.blocked), "reasons": reasons,
            "mean_position_error_m": stat(cell_offsets, np.mean), "max_position_error_m": stat(cell_offsets, np.max),
            "mean_estimated_error_m": stat(errors, np.mean),
            "localisation_error_mean_m": stat(loc_errors, np.mean),
            "localisation_error_p95_m": stat(loc_errors, lambda v: np.percentile(v, 95)),
            "belief_accuracy": stat(accuracy, np.mean),
            "steps_in_wrong_cell": int(lost),
            "mean_primitive_s": float(np.mean([p.time_s for p, _, _ in primitives if p.reason != "refused"] or [0]))}


def kidnap_stats(kidnap, primitives, within_m: float = KIDNAP_RECOVERED_M) -> dict | None:
    """Primitives after a kidnapping until the estimate is back within ``within_m`` of the truth (None: never)."""
    if kidnap is None:
        return None
    after = primitives[kidnap["first_primitive"]:]
    recovered = next((i + 1 for i, (_, _, info) in enumerate(after) if info["localisation_error_m"] <= within_m),
                     None)
    return {**kidnap, "recovered_after_primitives": recovered, "within_m": within_m}


def run_controllers(room, names, seconds: float, seed: int, noise, start_pose, obstacles, threshold,
                    hardware: str = "lidar", sensing: str | None = None, estimator: str = "mcl", pool=None,
                    mcl_config=None, pace=DEFAULT_PACE) -> dict:
    """Each controller of ``names`` (``discretizer.controller_registry``) for ``seconds`` in the same room from the same
    pose, on the same robot as the agent: through its driver (``robotsim.loop.DriverLoop``), its fan read from the
    robot's range sensor. A controller that localises (the ``planner``) does it as the agent does (``sensing``, default
    ``hardware``, ``estimator`` and ``mcl_config``, the localiser's ``MCLConfig``; at ``pace``,
    ``discretizer.pace``) on the agent's robot of the same seed; given a ``pool`` (a ``concurrent.futures.Executor``), it runs there while the others run here (the same
    result: each run has its own seeds). Each entry carries its coverage ``record``, in the order of ``names``."""
    from discretizer.controller_registry import ControllerSetting, make_bridge_controller
    from discretizer.scoring import CellCoverage
    from robotsim import RobotConfig
    from robotsim.driver import make_sim_driver
    from robotsim.episode import seed_sequences
    from robotsim.loop import DriverLoop
    from robotsim.metrics import CoverageTracker

    rc = RobotConfig()
    setting = ControllerSetting(rc, room, obstacles, hardware, sensing, estimator, mcl_config, pace)
    out, elsewhere = {}, {}
    for name in names:
        controller = make_bridge_controller(name, setting)
        if getattr(controller, "localises", False):
            start = room.cell_of(start_pose.x, start_pose.y)
            if pool is None:
                out[name] = controller.run(room, seconds, seed, noise=noise, start=start)
            else:
                elsewhere[name] = pool.submit(controller.run, room, seconds, seed, noise=noise, start=start)
            continue
        sim_ss, ctrl_ss = seed_sequences(seed)
        driver, truth = make_sim_driver(room, preset=hardware, noise=noise, seed=sim_ss, start=start_pose)
        cells = CellCoverage(truth, obstacles, threshold, (room.cell_of(start_pose.x, start_pose.y),))
        loop = DriverLoop(driver, rc.fan_angles_deg, rc.fan_range_max,
                          fan_sensor="ir_fan" if hardware == "ir" else None)  # the driver's control period
        tracker = CoverageTracker(truth.sim_view(), cells=cells)  # scoring: the simulator's counters
        loop.run(controller, seconds, np.random.default_rng(ctrl_ss),
                 on_step=lambda k, tracker=tracker: tracker.update())
        result = tracker.result()
        out[name] = {"cell_coverage": cells(), "floor_coverage": result.floor_coverage,
                     "time_to_90_s": result.time_to_90_s,
                     "path_length_m": result.path_length_m, "bumps": result.bumps,
                     "floor_curve": [(float(t), float(c)) for t, c in result.floor_curve], "record": result.record}
    out.update((name, future.result()) for name, future in elsewhere.items())
    return {name: out[name] for name in names}


def recording_factory(path, meta: dict, factory=None):
    """A robot factory whose driver records its whole sensor stream to ``path`` (robotsim.sensorlog)."""
    from discretizer.env_physics import sim_robot
    from robotsim.sensorlog import RecordingDriver

    inner = factory or sim_robot
    made = []

    def make(room, hardware, noise, seed, start):
        driver, truth = inner(room, hardware, noise, seed, start)
        rec = RecordingDriver(driver, path, meta=meta)
        made.append(rec)
        return rec, truth

    make.recorders = made
    return make


def run_physics(run: Prepared, config: TransferConfig, robot_factory=None, video=None) -> dict:
    """The prepared agent in the physical room, from the same cell with the same uniforms as on the grid
    (``mover_paths``: the episode's mover scripts, for the dynamic grid counterpart)."""
    phys_env = PhysicsCoverageEnv(run.room, noise=config.noise, sensing=SensingConfig(mode=config.sensing),
                                  estimator=config.estimator, max_steps=config.steps, render_mode=None,
                                  robot_factory=robot_factory, obstacles=run.setting.obstacles,
                                  mcl_config=config.mcl_config(), live_obstacles=config.live_obstacles,
                                  recentre=config.recentre, wall_relocalise=config.wall_relocalise)
    agent = run.new_agent(config.learn_online)
    steps, seed, kidnap_at = config.steps, config.seed, config.kidnap_at
    if video is None:
        out = run_agent(phys_env, agent, steps, run.uniforms, run.start, seed, kidnap_at=kidnap_at)
    else:
        with video.recording(phys_env) as (options, on_step):
            out = run_agent(phys_env, agent, steps, run.uniforms, run.start, seed, options=options,
                            on_step=on_step, kidnap_at=kidnap_at)
    record = phys_env.coverage_record()
    out["record"] = None if record is None else record.to_dict()
    # The episode's mover scripts (scoring only: the grid counterpart replays them), empty when nothing moves.
    out["mover_paths"] = phys_env.truth.mover_paths() if phys_env.truth is not None else []
    return out


def check_setting(config: TransferConfig) -> SensingConfig:
    """Refuse a bad sensing mode, noise preset or kidnap step before any training."""
    from robotsim import noise_preset

    sensing_cfg = SensingConfig(mode=config.sensing).validate()
    noise_preset(config.noise)
    if config.kidnap_at is not None and not 0 <= config.kidnap_at < config.steps:
        raise ValueError(f"--kidnap-at {config.kidnap_at} is outside the run's {config.steps} steps "
                         f"(0..{config.steps - 1})")
    return sensing_cfg


def dynamic_grid_run(run: Prepared, paths, step_seconds: float, steps: int, seed: int, learn_online: bool) -> dict:
    """The grid counterpart of a physics run in a room with movers: the same agent on the map's grid with the
    movers' cells obstructed step by step (``DynamicGridCoverageEnv``), on the physics episode's scripts, one grid
    step lasting ``step_seconds`` (the physics run's mean seconds per primitive)."""
    from neuromod.env_dynamic import DynamicGridCoverageEnv
    from neuromod.moving_cells import MovingCells

    env = DynamicGridCoverageEnv(MovingCells(paths, run.room.cell_size, step_seconds), grid_map=run.grid_map,
                                 max_steps=steps)
    out = run_agent(env, run.new_agent(learn_online), steps, run.uniforms, run.start, seed)
    return {"cell_coverage": out["cell_coverage"], "cell_curve": out["cell_curve"], "reward": out["reward"],
            "step_seconds": step_seconds,
            "blocked_by_movers": int(out["info"]["blocked_by_movers"])}


def grid_run(run: Prepared, learn_online: bool) -> dict:
    """The prepared agent's run on the grid version, from the start cell with the shared uniforms (made once per
    ``learn_online`` and kept in ``run``)."""
    if learn_online not in run.grid_runs:
        from neuromod.env_grid import GridCoverageEnv

        env = GridCoverageEnv(run.grid_map, max_steps=run.steps)
        run.grid_runs[learn_online] = run_agent(env, run.new_agent(learn_online), run.steps, run.uniforms, run.start,
                                                run.seed)
    return run.grid_runs[learn_online]


def check_prepared(run: Prepared, config: TransferConfig) -> None:
    """``run`` must be the grid side of ``config``: its room, seed and steps."""
    if (run.setting.path, run.seed, run.steps) != (str(config.map), int(config.seed), int(config.steps)):
        raise ValueError(f"prepared for {run.setting.path} (seed {run.seed}, {run.steps} steps), not for "
                         f"{config.map} (seed {config.seed}, {config.steps} steps)")


def transfer(config: TransferConfig, prepared: Prepared | None = None, video=None, robot_factory=None,
             pool=None) -> dict:
    """The whole comparison for ``config``, on its grid side ``prepared`` (default: ``prepare(config)``).

    ``video``: an optional ``discretizer.app.agent_video.AgentVideo``; ``robot_factory``: who builds the robot
    (``PhysicsCoverageEnv``'s, default robotsim's vacuum). ``config.sensing``: "oracle" (the labelled upper
    bound), "lidar" or "ir" (robot presets, honest); ``config.record``: write the physics run's sensor log there
    (robotsim.sensorlog format, with what ``replay`` needs in its meta). ``pool``: an optional
    ``concurrent.futures.Executor`` where the controllers that localise run meanwhile (:func:`run_controllers`).
    """
    from robotsim import Pose

    t0 = time.perf_counter()
    config = config.resolved()
    sensing_cfg = check_setting(config)
    run = prepare(config) if prepared is None else prepared
    check_prepared(run, config)
    steps, seed, learn_online = config.steps, config.seed, config.learn_online
    agent = run.described
    factory = robot_factory
    if config.record is not None:
        from robotsim.sensorlog import map_meta

        meta = {**map_meta(config.map), "seed": seed, "noise": config.noise, "sensing": config.sensing,
                "estimator": config.estimator, "episodes": config.episodes, "steps": steps,
                "learn_online": learn_online, "agent": agent}
        factory = recording_factory(config.record, meta, robot_factory)
    phys_run = run_physics(run, config, factory, video)
    if config.record is not None:
        for rec in factory.recorders:
            rec.close()
    physics_time = float(phys_run["info"]["time_s"])
    start = Pose(*run.room.cell_center(*run.start), 0.0)
    ctrl = run_controllers(run.room, config.controllers, physics_time, seed, config.noise, start,
                           run.grid_map.obstacles, sensing_cfg.dirty_threshold,
                           config.hardware, config.sensing, config.estimator, pool,
                           config.mcl_config(), config.pace) if config.controllers else {}
    grid_dynamic = None
    if run.room.movers and phys_run["mover_paths"]:
        grid_dynamic = dynamic_grid_run(run, phys_run["mover_paths"], physics_time / steps, steps, seed, learn_online)
    grid = grid_run(run, learn_online)
    grid_cov, phys_cov = grid["cell_coverage"], phys_run["cell_coverage"]
    return {
        "map": str(config.map), "seed": seed, "noise": config.noise, "sensing": config.sensing,
        "estimator": "oracle" if config.sensing == "oracle" else config.estimator,
        "learn_online": learn_online, "episodes": config.episodes, "steps": steps,
        "agent": agent, "start_cell": list(run.start),
        "grid_obstacles": ["".join("#" if o else "." for o in row) for row in run.grid_map.obstacles],
        "train_score": run.train_score,
        "grid": {"cell_coverage": grid_cov, "cell_curve": grid["cell_curve"], "reward": grid["reward"]},
        "grid_dynamic": grid_dynamic,
        "physics": {"cell_coverage": phys_cov, "cell_curve": phys_run["cell_curve"], "reward": phys_run["reward"],
                    "floor_coverage": float(phys_run["info"]["floor_coverage"]), "time_s": physics_time,
                    "params": phys_run["params"], "record": phys_run["record"],
                    "grid_ceiling": room_grid_ceiling(run.room, start)},
        "transfer_ratio": phys_cov / grid_cov if grid_cov > 0 else None,
        **primitive_stats(phys_run["primitives"], run.grid_map.obstacles),
        "recoveries": int(phys_run["info"]["recoveries"]),
        "returns_to_grid": int(phys_run["info"]["returns"]),
        "recentres": int(phys_run["info"]["recentres"]),
        "relocalise": phys_run["info"]["relocalise"],
        "localiser_updates": int(phys_run["info"]["localiser_updates"]),
        "kidnap": kidnap_stats(phys_run["kidnap"], phys_run["primitives"]),
        "states": phys_run["states"], "actions": phys_run["actions"],
        "record": config.record,
        "controllers": ctrl,
        "wall_s": time.perf_counter() - t0,
    }
