"""Several simulated vacuums in one room: their drivers and ground truths, the scheduler that runs their tick
programmes on the room's one clock (:func:`lockstep`), and the room's joint metrics.

::

    room_sim, robots = make_fleet(room, n_robots=2, preset="lidar", noise="realistic", seed=7)
    for driver, truth in robots: driver.command(0.2, 0.2)
    room_sim.step(12)                       # one clock: every robot moves at once
    fleet_metrics(room_sim)                 # per-robot and combined floor_coverage, redundancy, collisions

Each robot's driver is a :class:`robotsim.driver.SimDriver` on its own
:class:`robotsim.body.Robot` of one :class:`robotsim.world.World`; ``driver.wait(n)`` lets n ticks pass
for the whole room, so a room of robots is stepped by :func:`lockstep`: each robot's moves are a tick
programme (a generator that commands the wheels and yields the ticks to let pass, as
``robotsim.loop.ControlLoop.ticks`` makes of a controller), and the world steps to the nearest end of a wait.
Who runs what next is the caller's (``discretizer.physics_fleet`` chooses each robot's next primitive).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from robotsim.config import SimConfig
from robotsim.driver import SimDriver
from robotsim.metrics import FLOOR_COVERAGE
from robotsim.noise import NoiseConfig, noise_preset
from robotsim.room import Pose, Room
from robotsim.starts import fleet_starts
from robotsim.truth import GroundTruth
from robotsim.world import World


def make_fleet(room: Room, n_robots: int | None = None, preset: str = "lidar", noise: str | NoiseConfig = "none",
               seed=0, starts: list[Pose] | None = None,
               config: SimConfig | None = None) -> tuple[World, list[tuple[SimDriver, GroundTruth]]]:
    """``n_robots`` simulated robots of ``preset`` in ``room`` (or one per pose of ``starts``): the shared room
    and each robot's (driver, ground truth). Start poses default to :func:`robotsim.starts.fleet_starts`."""
    from robotsim.hardware import robot_preset

    base = config if config is not None else SimConfig()
    cfg = replace(base, noise=noise_preset(noise) if isinstance(noise, str) else noise)
    if starts is None:
        starts = fleet_starts(room, cfg.robot.radius, 1 if n_robots is None else n_robots)
    world = World(room, cfg, starts=list(starts), seed=seed)
    spec = robot_preset(preset, cfg)
    return world, [(SimDriver(sim, spec), GroundTruth(sim)) for sim in world.robots]


def lockstep(world, programs, next_program, idle, holds, seconds: float | None = None, on_tick=None) -> None:
    """Run every robot's tick programme on ``world``'s one clock until no robot that ``holds`` the room has
    anything left to do (or ``seconds`` have passed on the clock).

    ``next_program(i, result)``: robot i's next programme when its current one returns ``result`` (None: it is
    done and stands by, ``idle(i)``, while the others go on). Programmes that never end (a classic controller)
    run while the room does. ``world``: what has ``time`` and ``step(ticks)`` (a :class:`World`);
    ``on_tick()`` after each step.
    """
    n = len(programs)
    active, wait = list(programs), [0] * n
    done = [not h for h in holds]
    while True:
        for i in range(n):
            while wait[i] == 0:
                try:
                    wait[i] = next(active[i])
                except StopIteration as stop:
                    nxt = next_program(i, stop.value)
                    if nxt is None:
                        done[i] = True
                        nxt = idle(i)
                    active[i] = nxt
        if all(done) or (seconds is not None and world.time >= seconds - 1e-9):
            return
        k = min(wait)
        world.step(k)
        for i in range(n):
            wait[i] -= k
        if on_tick is not None:
            on_tick()


def fleet_metrics(world: World) -> dict:
    """The room's figures now: per-robot and combined coverage, redundancy between robots, collisions.

    ``floor_coverage`` (``robotsim.metrics.FLOOR_COVERAGE``): fraction of the reachable floor any brush passed
    over; ``robots[i]["floor_coverage"]``: robot i's own brush. ``redundancy``: floor swept
    by more than one robot / floor swept by any (0 for a lone robot).
    ``collisions``: contact onsets between two robots' bodies.
    """
    world.flush()
    owners = world.dirt.owners
    swept = np.count_nonzero(owners)
    shared = np.count_nonzero(owners & (owners - 1))  # two or more bits set
    pa = world.dirt.pixel_area
    return {
        FLOOR_COVERAGE: world.dirt.reach_visited / world.n_reachable,
        "redundancy": float(shared / swept) if swept else 0.0,
        "swept_area_m2": float(swept * pa),
        "shared_area_m2": float(shared * pa),
        "collisions": world.collisions,
        "robots": [{FLOOR_COVERAGE: r.brush.reach_visited / r.n_reachable, "bumps": r.bumpers.bump_count,
                    "robot_collisions": r.robot_collisions, "path_length_m": r.brush.path_length}
                   for r in world.robots],
        "time_s": world.time,
    }
