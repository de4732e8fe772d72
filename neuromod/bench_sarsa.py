"""SARSA figures for ``neuromod bench``: the kernel against its plain-Python reference, both measured in this run,
and the kernel in a changing room and in a team against the static room.

Single-threaded: one process, the numba kernels are serial. A step is one
agent step (perceive, choose, move, update) of fixed-parameter SARSA(lambda)
on the empty torus with the paper's budget (50 episodes x 200 steps).
"""

from __future__ import annotations

import numpy as np

from basekit.timing import best_rate
from neuromod.grid import N_ACTIONS, N_STATES
from neuromod.maps import GridMap
from neuromod.training import TrainConfig, draw_episodes, train_agent
from neuromod.training_reference import train_reference


def sarsa_figures(quick: bool = False) -> dict:
    grid_map = GridMap(np.zeros((10, 10), dtype=bool), True, "empty")
    cfg = TrainConfig()
    params = (0.1, 0.9, 0.7)
    episodes = [draw_episodes(grid_map, cfg, seed) for seed in range(20)]
    train_agent(grid_map, cfg, 0, params, episodes=episodes[0])  # compile / load the cache

    def kernel_batch():
        for eps in episodes:
            train_agent(grid_map, cfg, 0, params, episodes=eps)

    steps = cfg.episodes * cfg.steps
    kernel = best_rate(kernel_batch, steps * len(episodes), 0.5 if quick else 2.0)

    ref_cfg = TrainConfig(episodes=2)
    ref_eps = draw_episodes(grid_map, ref_cfg, 0)

    def reference_run():
        Q = np.zeros((N_STATES, N_ACTIONS))
        train_reference(grid_map.obstacles, True, ref_eps.dirt, ref_eps.starts, ref_eps.rand, 0.1, Q, params)

    reference = best_rate(reference_run, ref_cfg.episodes * ref_cfg.steps, 0.3 if quick else 1.5)
    return {"sarsa_steps_per_s": kernel, "sarsa_reference_steps_per_s": reference,
            "sarsa_speedup": kernel / reference, **changing_figures(quick)}


def changing_figures(quick: bool = False) -> dict:
    """The kernel in a changing room (regrowth, two movers, three displaced cells) and a team of two,
    each against the static room, on a torus with 12 obstacle cells; a team's step counts each robot's."""
    obstacles = np.zeros((10, 10), dtype=bool)
    obstacles[::3, ::4] = True
    grid_map = GridMap(obstacles, True, "bench")
    params = (0.1, 0.9, 0.7)
    rates = {}
    for name, cfg, robots in (("static", TrainConfig(), 1),
                              ("changing", TrainConfig(regrowth=0.005445, movers=2, displace=3), 1),
                              ("team", TrainConfig(robots=2), 2)):
        episodes = [draw_episodes(grid_map, cfg, seed) for seed in range(10)]
        train_agent(grid_map, cfg, 0, params, episodes=episodes[0])

        def batch(cfg=cfg, episodes=episodes):
            for eps in episodes:
                train_agent(grid_map, cfg, 0, params, episodes=eps)

        rates[name] = best_rate(batch, cfg.episodes * cfg.steps * robots * len(episodes), 0.5 if quick else 2.0)
    return {"changing_room_steps_per_s": rates["changing"],
            "changing_room_vs_static": rates["changing"] / rates["static"],
            "team_robot_steps_per_s": rates["team"], "team_vs_static": rates["team"] / rates["static"]}
