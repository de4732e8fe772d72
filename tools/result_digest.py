"""A digest of results, to check that a speed change moved none: ``PYTHONPATH=<checkout> python tools/result_digest.py``.

Prints one short hash per case: bridge episodes (``PhysicsCoverageEnv``, two seeds of random primitives; every
step's state, reward, true and estimated pose, time, odometry and info, then the coverage record, the particles
and the weights) in four rooms with the oracle, lidar and IR robots under three noise presets, and classic
controllers through ``run_episode`` with realistic noise. Run it on two checkouts in turn: equal hashes mean the
same results bit for bit. ``[steps]``: primitives per episode (default 60). Names are hashed with their values (the
info's keys, ``EpisodeResult``'s fields: ``cell_coverage``, ``floor_coverage``, ``floor_curve``...), so a checkout
whose records name a score otherwise hashes differently even where every value is the same.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import replace

import numpy as np

BRIDGE_CASES = (("furnished", "oracle", "none"), ("furnished", "oracle", "realistic"),
                ("furnished", "lidar", "realistic"), ("furnished", "lidar", "none"),
                ("furnished_living", "lidar", "realistic"), ("furnished_living", "oracle", "realistic"),
                ("room30_a", "ir", "realistic"), ("room30_b", "lidar", "mild"))
EPISODE_CASES = (("room30_a", "bounce"), ("room30_a", "wall"), ("furnished_living", "bounce"),
                 ("furnished_living", "wall"))


def _feed(acc, obj) -> None:
    acc.update(repr(obj).encode())


def bridge_digests(steps: int) -> dict:
    from basekit.assets import map_path
    from discretizer.env_physics import PhysicsCoverageEnv

    out = {}
    for room, sensing, noise in BRIDGE_CASES:
        acc = hashlib.sha256()
        env = PhysicsCoverageEnv(str(map_path(room + ".yaml")), sensing=sensing, noise=noise, max_steps=steps)
        for seed in (0, 3):
            env.reset(seed=seed)
            for a in np.random.default_rng(seed).integers(4, size=steps):
                state, reward, _, truncated, info = env.step(int(a))
                _feed(acc, (state, reward, truncated, env.truth.pose(), env.est.pose(), env.driver.time,
                            env.driver.odometry()))
                _feed(acc, sorted((k, v.tolist() if isinstance(v, np.ndarray) else v) for k, v in info.items()))
            _feed(acc, env.coverage_record().to_dict())
            if hasattr(env.est, "loc"):
                acc.update(env.est.loc.particles.tobytes())
                acc.update(env.est.loc.weights.tobytes())
        out[f"{room}/{sensing}/{noise}"] = acc.hexdigest()[:16]
    return out


def episode_digests() -> dict:
    from basekit.assets import map_path
    from robotsim.controllers import make_controller
    from robotsim.episode import run_episode
    from robotsim.noise import noise_preset
    from robotsim.room import load_room

    try:
        from robotsim.config import SimConfig
    except ImportError:  # before the world and its robots were split
        from robotsim.sim import SimConfig

    out = {}
    for room, controller in EPISODE_CASES:
        acc = hashlib.sha256()
        _feed(acc, run_episode(load_room(map_path(room + ".yaml")), make_controller(controller), 60.0, seed=1,
                               config=replace(SimConfig(), noise=noise_preset("realistic"))))
        out[f"episode/{room}/{controller}"] = acc.hexdigest()[:16]
    return out


if __name__ == "__main__":
    print(json.dumps({**bridge_digests(int(sys.argv[1]) if len(sys.argv) > 1 else 60), **episode_digests()},
                     indent=1))
