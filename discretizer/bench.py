"""Speed of the bridge: motion primitives per second of wall time, one core, no rendering."""

from __future__ import annotations

import time

import numpy as np


def primitive_figures(room: str = "assets/maps/furnished.yaml", steps: int = 200, repeats: int = 3) -> dict:
    """Best of ``repeats`` physics episodes of ``steps`` random primitives."""
    from discretizer.env_physics import PhysicsCoverageEnv

    env = PhysicsCoverageEnv(room, max_steps=steps)
    actions = np.random.default_rng(0).integers(4, size=steps)
    best = float("inf")
    for i in range(repeats):
        env.reset(seed=i)
        t0 = time.perf_counter()
        for a in actions:
            env.step(int(a))
        best = min(best, time.perf_counter() - t0)
    return {"primitives_per_s": steps / best, "primitive_episode_wall_s": best, "primitive_episode_steps": steps,
            "primitive_sim_s": env.sim.time}
