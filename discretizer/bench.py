"""Speed of the bridge: motion primitives per second of this process's CPU time, one core, no rendering.

The oracle robot (true pose and dirt) and the honest lidar robot (Monte
Carlo localisation, its own dirt belief) run the same random primitives in
the same room in the same run, so their ratio means something on a machine
whose speed varies from day to day. The episodes are timed by
``time.process_time`` (the whole pipeline is single-threaded), so other
processes sharing the machine do not take their time slices out of one
pipeline and not the other.
"""

from __future__ import annotations

import time

import numpy as np

from basekit.assets import map_path

BENCH_ROOM = str(map_path("furnished.yaml"))
REPEATS = 7
"""Episodes per pipeline, best kept: with 3 the lidar/oracle ratio moved 0.46-0.54 between runs of an hour on
the shared container; with 7 it moved 0.507-0.517."""


def _episodes(pipelines, room: str, steps: int, repeats: int) -> tuple[dict, dict]:
    """Best CPU time of ``repeats`` episodes of ``steps`` random primitives per (sensing, noise) pipeline, the
    repeats taken in turn across the pipelines, so that a burst of load elsewhere lands on all of them alike."""
    from discretizer.env_physics import PhysicsCoverageEnv

    actions = np.random.default_rng(0).integers(4, size=steps)
    envs = {}
    for sensing, noise in pipelines:
        env = envs[sensing, noise] = PhysicsCoverageEnv(room, sensing=sensing, noise=noise, max_steps=steps)
        env.reset(seed=99)
        env.step(0)  # warm-up: numba kernels compile or load from their cache
    best = dict.fromkeys(envs, float("inf"))
    for i in range(repeats):
        for key, env in envs.items():
            env.reset(seed=i)
            t0 = time.process_time()
            for a in actions:
                env.step(int(a))
            best[key] = min(best[key], time.process_time() - t0)
    return best, envs


def primitive_figures(room: str = BENCH_ROOM, steps: int = 200, repeats: int = REPEATS) -> dict:
    """Best of ``repeats`` physics episodes of ``steps`` random primitives: the oracle and the lidar vacuum,
    each without noise and under the realistic preset (simulating the noise costs time of its own, so the
    pipelines are compared at equal noise too); the localiser's weighting kernel against its reference."""
    from discretizer.mcl import bench_weighting

    cpu, envs = _episodes([(s, n) for s in ("oracle", "lidar") for n in ("none", "realistic")], room, steps, repeats)
    lidar_env = envs["lidar", "realistic"]
    return {"primitives_per_s": steps / cpu["oracle", "none"], "primitive_episode_cpu_s": cpu["oracle", "none"],
            "primitive_episode_steps": steps, "primitive_sim_s": envs["oracle", "none"].driver.time,
            "primitives_per_s_oracle_realistic": steps / cpu["oracle", "realistic"],
            "primitives_per_s_lidar_noiseless": steps / cpu["lidar", "none"],
            "primitives_per_s_lidar": steps / cpu["lidar", "realistic"],
            "lidar_vs_oracle": cpu["oracle", "none"] / cpu["lidar", "realistic"],
            "lidar_vs_oracle_same_noise": {"none": cpu["oracle", "none"] / cpu["lidar", "none"],
                                           "realistic": cpu["oracle", "realistic"] / cpu["lidar", "realistic"]},
            "lidar_localiser_updates_per_primitive": lidar_env.est.updates / steps,
            # Noise lengthens turns and drives, and the honest robot's rests wait for a scan: simulated time.
            "primitive_sim_s_by_pipeline": {f"{s}/{n}": e.driver.time for (s, n), e in envs.items()},
            "lidar_setup": "primitives_per_s_lidar: lidar preset, realistic noise, MCL, own dirt belief; "
                           "primitives_per_s: the oracle (true pose and dirt), noise off",
            **bench_weighting()}
