"""Transfers with several robots in the room: :func:`fleet_transfer` (``transfer --robots``) and the transfer
table's fleet rows (:func:`same_time_rows`), run on :class:`discretizer.physics_fleet.PhysicsFleet`."""

from __future__ import annotations

import numpy as np

from basekit import streams
from discretizer.controller_registry import AGENT
from discretizer.physics_fleet import FleetSpec, PhysicsFleet

SAME_TIME_PRIMITIVES = 4  # a same-time run's budget, in lone runs' primitives: more than the time allows


def fleet_transfer(config, prepared=None, video=None, seconds: float | None = None,
                   primitives: int | None = None) -> dict:
    """The transfer of ``discretizer.app.transfer`` with the several robots of ``config.robots`` in the room
    (``config``: a ``discretizer.transfer_config.TransferConfig``), on its grid side ``prepared`` (default:
    ``prepare(config)``): the agent trained once on the grid version, each agent robot running its own copy
    (``config.share_q``: one table they all read and update), the others controllers; ``seconds`` stops the room
    (e.g. at a lone robot's time, to compare in the same time); ``video``: a ``discretizer.app.agent_video.FleetVideo``;
    ``primitives``: each agent's budget (default ``config.steps``, the grid's episode length);
    ``config.starts``: one (row, col) per robot (default: the cells of the map's ``starts`` if it gives them,
    else robot 0 where the lone transfer starts and the others by robotsim's start rule). Robot 0 is the lone transfer's robot, seeds and all."""
    import time

    from discretizer.app.transfer import check_prepared, grid_run, primitive_stats
    from discretizer.prepare import prepare
    from discretizer.sensing import SensingConfig

    t0 = time.perf_counter()
    run = prepare(config) if prepared is None else prepared
    check_prepared(run, config)
    tables = run.agent.tables
    if tables is not None and len(tables) > 1 and len(tables) != config.n_agents:
        raise ValueError(f"prepared with a team of {len(tables)} tables for {config.n_agents} agents")
    steps, seed, learn_online = config.steps, config.seed, config.learn_online
    fleet = PhysicsFleet(run.room, FleetSpec(tuple(config.robots), config.share_dirt_map, config.share_targets),
                         noise=config.noise,
                         sensing=SensingConfig(mode=config.sensing).validate(), estimator=config.estimator,
                         max_steps=steps, obstacles=run.setting.obstacles, mcl_config=config.mcl_config(),
                         radio=config.radio_spec(), live_obstacles=config.live_obstacles,
                         recentre=config.recentre, wall_relocalise=config.wall_relocalise, pace=config.pace)
    first = fleet.reset(seed, run.start, config.starts)
    budget = steps if primitives is None else int(primitives)
    agents, uniforms = {}, {}
    for k, i in enumerate(sorted(fleet.envs)):
        agents[i] = run.new_agent(learn_online, k)  # a team's tables: the k-th agent runs table k
        own = np.random.default_rng(np.random.SeedSequence([seed, streams.UNIFORMS, i])).random((budget + 1, 2))
        # Robot 0's first rows are the lone run's, so a fleet of one is that run.
        uniforms[i] = np.vstack([run.uniforms, own[steps + 1:]]) if i == 0 else own
    if config.share_q:
        for i in agents:
            agents[i].q = agents[0].q
    if video is None:
        runs = fleet.run_agents(agents, budget, uniforms, first, seconds=seconds)
    else:
        with video.recording(fleet) as on_tick:
            runs = fleet.run_agents(agents, budget, uniforms, first, seconds=seconds, on_tick=on_tick)
    m = fleet.metrics()
    for i, r in runs.items():
        est = fleet.envs[i].est
        team = getattr(est, "team", None)
        m["robots"][i].update({"reward": r["rewards"], "states": r["states"], "actions": r["actions"],
                               "recoveries": int(getattr(getattr(est, "loc", None), "recoveries", 0)),
                               "beams_masked": 0 if team is None else int(team.masked),
                               **primitive_stats(r["primitives"], run.grid_map.obstacles)})
    return {"map": str(config.map), "seed": seed, "noise": config.noise, "sensing": config.sensing,
            "estimator": config.estimator, "learn_online": learn_online, "episodes": config.episodes,
            "steps": steps, "agent": run.described, "kinds": list(config.robots), "share_q": config.share_q,
            "share_dirt_map": config.share_dirt_map, "share_targets": config.share_targets, "seconds": seconds,
            "grid_cell_coverage": grid_run(run, learn_online)["cell_coverage"], **m, "wall_s": time.perf_counter() - t0}


def same_time_rows(lone: dict, config, counts, prepared=None, share_targets: bool = False) -> list[dict]:
    """Rows comparing ``n`` robots (each of ``counts`` above 1, dirt maps apart and shared, and with
    ``share_targets`` shared with the targets too) with the lone robot of the transfer result ``lone`` (of
    ``config``, on its grid side ``prepared``, reused by every row), the room stopped at the lone robot's time
    (each agent moving until then, however many primitives that takes): the transfer table's fleet rows."""
    from dataclasses import replace

    from discretizer.prepare import prepare

    run = prepare(config) if prepared is None else prepared
    seconds = float(lone["physics"]["time_s"])
    rows = [{"map": lone["map"], "noise": lone["noise"], "sensing": lone["sensing"], "estimator": lone["estimator"],
             "robots": 1, "share_dirt_map": False, "share_targets": False,
             "cell_coverage": lone["physics"]["cell_coverage"],
             "floor_coverage": lone["physics"]["floor_coverage"], "redundancy": 0.0, "collisions": 0,
             "primitives": lone["primitives"], "primitive_success_rate": lone["primitive_success_rate"],
             "localisation_error_mean_m": lone["localisation_error_mean_m"], "time_s": seconds}]
    for n in counts:
        if n == 1:
            continue
        for share, targets in ((False, False), (True, False)) + (((True, True),) if share_targets else ()):
            r = fleet_transfer(replace(config, robots=(AGENT,) * n, share_dirt_map=share, share_targets=targets,
                                       starts=None), run,
                               seconds=seconds, primitives=SAME_TIME_PRIMITIVES * config.steps)
            agents = r["robots"]
            rows.append({"map": r["map"], "noise": r["noise"], "sensing": r["sensing"], "estimator": r["estimator"],
                         "robots": n, "share_dirt_map": share, "share_targets": targets,
                         "cell_coverage": r["cell_coverage"],
                         "floor_coverage": r["floor_coverage"], "redundancy": r["redundancy"], "collisions": r["collisions"],
                         "primitives": sum(a["primitives"] for a in agents),
                         "primitive_success_rate": float(np.mean([a["primitive_success_rate"] for a in agents])),
                         "localisation_error_mean_m": float(np.mean([a["localisation_error_mean_m"] for a in agents])),
                         "time_s": r["time_s"]})
    return rows
