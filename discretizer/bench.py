"""Speed of the bridge: motion primitives per second of wall time, one core, no rendering.

The oracle robot (true pose and dirt) and the honest lidar robot (Monte
Carlo localisation, its own dirt belief) run the same random primitives in
the same room in the same run, so their ratio means something on a machine
whose speed varies from day to day.
"""

from __future__ import annotations

import time

import numpy as np


def _episode_rate(sensing: str, room: str, steps: int, repeats: int) -> tuple[float, object]:
    from discretizer.env_physics import PhysicsCoverageEnv

    env = PhysicsCoverageEnv(room, sensing=sensing, noise="realistic" if sensing != "oracle" else "none",
                             max_steps=steps)
    actions = np.random.default_rng(0).integers(4, size=steps)
    env.reset(seed=99)
    env.step(0)  # warm-up: numba kernels compile or load from their cache
    best = float("inf")
    for i in range(repeats):
        env.reset(seed=i)
        t0 = time.perf_counter()
        for a in actions:
            env.step(int(a))
        best = min(best, time.perf_counter() - t0)
    return best, env


def primitive_figures(room: str = "assets/maps/furnished.yaml", steps: int = 200, repeats: int = 3) -> dict:
    """Best of ``repeats`` physics episodes of ``steps`` random primitives, oracle and lidar; localiser speed."""
    from discretizer.mcl import bench_weighting

    oracle_s, env = _episode_rate("oracle", room, steps, repeats)
    lidar_s, lidar_env = _episode_rate("lidar", room, steps, repeats)
    weighting = bench_weighting()
    return {"primitives_per_s": steps / oracle_s, "primitive_episode_wall_s": oracle_s,
            "primitive_episode_steps": steps, "primitive_sim_s": env.driver.time,
            "primitives_per_s_lidar": steps / lidar_s, "primitive_episode_wall_s_lidar": lidar_s,
            "lidar_vs_oracle": oracle_s / lidar_s,
            "lidar_localiser_updates_per_primitive": lidar_env.est.updates / steps,
            "lidar_setup": "lidar preset, realistic noise, MCL, own dirt belief; oracle: noise none, true pose",
            **weighting}
