"""Run one episode: a controller drives a simulated robot in a room for a fixed time (``robotsim run``, ``render``).

The controller runs through :class:`robotsim.loop.ControlLoop`, the loop every classic controller runs
through, fed by the simulation's own observation (``Simulation.observe``: room-frame odometry, the fan cast
from the simulation); on a robot driver the same loop is :class:`robotsim.loop.DriverLoop`.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from robotsim.config import SimConfig
from robotsim.loop import ControlLoop
from robotsim.metrics import CoverageTracker, EpisodeResult
from robotsim.room import Room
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
    tracker = CoverageTracker(sim)
    loop = ControlLoop(sim.observe, sim.set_wheel_speeds, sim.step, sim.config.dt, sim.control_every)
    n_control = loop.steps(seconds)

    def on_step(k: int) -> None:
        tracker.update()

    if on_frame is not None:
        every, due = frame_every_s or 1.0, [0.0]

        def frame() -> None:
            # Before each control step whose time has reached the next frame's.
            if sim.time + 1e-9 >= due[0]:
                on_frame(sim)
                due[0] += every

        def on_step(k: int) -> None:
            tracker.update()
            if k + 1 < n_control:
                frame()

        if n_control > 0:
            frame()
    loop.run(controller, seconds, np.random.default_rng(ctrl_ss), on_step=on_step)
    if on_frame is not None:
        on_frame(sim)
    return tracker.result()
