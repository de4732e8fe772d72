"""Run one episode: a controller drives the robot in a room for a fixed time."""

from __future__ import annotations

from typing import Callable

import numpy as np

from robotsim.metrics import CoverageTracker, EpisodeResult
from robotsim.room import Room
from robotsim.config import SimConfig
from robotsim.sim import Simulation


def seed_sequences(seed) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """(simulation, controller) seed sequences from one user seed, so each has its own stream."""
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    sim_ss, ctrl_ss = root.spawn(2)
    return sim_ss, ctrl_ss


def run_episode(
    room: Room,
    controller,
    seconds: float,
    seed=0,
    config: SimConfig | None = None,
    on_frame: Callable[[Simulation], None] | None = None,
    frame_every_s: float | None = None,
    sim: Simulation | None = None,
) -> EpisodeResult:
    """Drive ``controller`` for ``seconds`` of simulated time and return the episode's metrics.

    ``on_frame(sim)`` is called at t = 0 and then every ``frame_every_s``
    simulated seconds (rounded to control ticks), for rendering.
    """
    sim_ss, ctrl_ss = seed_sequences(seed)
    if sim is None:
        sim = Simulation(room, config, seed=sim_ss)
    else:
        sim.reset(sim_ss)
    controller.reset(np.random.default_rng(ctrl_ss))
    tracker = CoverageTracker(sim)
    ce = sim.control_every
    n_control = int(round(seconds / (sim.config.dt * ce)))
    next_frame = 0.0
    for _ in range(n_control):
        if on_frame is not None and sim.time + 1e-9 >= next_frame:
            on_frame(sim)
            next_frame += frame_every_s or 1.0
        obs = sim.observe()
        vl, vr = controller.act(obs)
        sim.set_wheel_speeds(vl, vr)
        sim.step(ce)
        tracker.update()
    if on_frame is not None:
        on_frame(sim)
    return tracker.result()
