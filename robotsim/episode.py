"""Run one episode: a controller drives a simulated robot in a room for a fixed time (``robotsim run``, ``render``).

The controller runs as every controller runs, through :class:`robotsim.loop.DriverLoop` on a robot driver:
here :func:`robotsim.driver.fan_driver`, the simulated robot the classic controllers were made for (its
forward fan, bumpers, encoders; its odometry from its known start). The episode's metrics and its pictures
read the robot's :class:`robotsim.truth.GroundTruth`, the one door to what the simulator knows.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from robotsim.config import SimConfig
from robotsim.driver import fan_driver
from robotsim.hardware import FAN
from robotsim.loop import DriverLoop
from robotsim.metrics import CoverageTracker, EpisodeResult
from robotsim.room import Room
from robotsim.sim import Simulation
from robotsim.truth import GroundTruth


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
    on_frame: Callable[[GroundTruth], None] | None = None,
    frame_every_s: float | None = None,
    sim: Simulation | None = None,
) -> EpisodeResult:
    """Drive ``controller`` for ``seconds`` of simulated time and return the episode's metrics.

    ``sim``: a simulation to reset and reuse (default: a new one of ``room`` and ``config``).
    ``on_frame(truth)`` (the robot's :class:`GroundTruth`, for pictures) is called at t = 0 and then every
    ``frame_every_s`` simulated seconds (rounded to control ticks), for rendering.
    """
    sim_ss, ctrl_ss = seed_sequences(seed)
    if sim is None:
        sim = Simulation(room, config, seed=sim_ss)
    else:
        sim.reset(sim_ss)
    driver, truth = fan_driver(sim)
    rc = sim.config.robot
    loop = DriverLoop(driver, rc.fan_angles_deg, rc.fan_range_max, fan_sensor=FAN)
    tracker = CoverageTracker(truth.sim_view())  # scoring: the simulator's counters
    n_control = loop.steps(seconds)

    def on_step(k: int) -> None:
        tracker.update()

    if on_frame is not None:
        every, due = frame_every_s or 1.0, [0.0]

        def frame() -> None:
            # Before each control step whose time has reached the next frame's.
            if truth.time + 1e-9 >= due[0]:
                on_frame(truth)
                due[0] += every

        def on_step(k: int) -> None:
            tracker.update()
            if k + 1 < n_control:
                frame()

        if n_control > 0:
            frame()
    loop.run(controller, seconds, np.random.default_rng(ctrl_ss), on_step=on_step)
    if on_frame is not None:
        on_frame(truth)
    return tracker.result()
