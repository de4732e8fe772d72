"""Speed benchmark: physics with a controller (x real time) and render + encode (frames/s).

Both are timed after a warm-up (numba compiles the dirt kernel on first use,
or loads it from its cache) and the best of ``repeats`` runs is kept, the
usual way to measure a shared machine.
"""

from __future__ import annotations

import os
import platform
import tempfile
import time

from basekit.assets import MAPS
from basekit.errors import InputError
from basekit.timing import best_time, round_robin
from robotsim.room import Room, load_room

MAPS_DIR = MAPS
BENCH_MAP = MAPS_DIR / "room30_a.yaml"


def repo_map(name: str) -> str:
    """Path of a map shipped in the repository's assets/maps (a InputError when the checkout has none)."""
    path = MAPS_DIR / name
    if not path.is_file():
        raise InputError("the repository's shipped maps are not here; give --map", str(path), "--map")
    return str(path)


def bench_room() -> Room:
    """The 30-obstacle room if the repository's maps are present, else an empty room."""
    if BENCH_MAP.is_file():
        return load_room(BENCH_MAP)
    return Room(cell_size=0.4, name="empty (built in)")


def time_physics(room: Room, seconds: float, repeats: int, controller: str = "bounce",
                 clock=time.perf_counter) -> tuple[float, list[float]]:
    """Seconds of ``clock`` (best, all) for ``seconds`` of ``controller`` in ``room`` (run_episode), after a warm-up."""
    from robotsim.controllers import make_controller
    from robotsim.episode import run_episode
    from robotsim.sim import Simulation

    sim = Simulation(room, seed=0)
    run_episode(room, make_controller(controller), 5.0, seed=0, sim=sim)  # warm-up
    return best_time(lambda i: lambda: run_episode(room, make_controller(controller), seconds, seed=i, sim=sim),
                     repeats, clock)


def time_bare_pymunk(room: Room, seconds: float, repeats: int) -> tuple[float, list[float]]:
    """CPU seconds (best, all) of bare pymunk driving the same robot through the same room for ``seconds``: the
    simulator's robot body and space, stepped as the simulator steps them (dt 1/60 s x 2 substeps, control at
    20 Hz), but through pymunk's own API with a plain Python bounce controller (forward; on a bumper contact
    back off 0.5 s and turn a random 0.3-1.5 s) and nothing else: no motors, encoders, noise, brush or dirt.
    The same-run reference for ``realtime_factor``."""
    import random

    from robotsim.config import SimConfig
    from robotsim.robot import RobotBody
    from robotsim.room import COLLISION_OBSTACLE
    from robotsim.starts import fleet_starts

    cfg = SimConfig()
    start = fleet_starts(room, cfg.robot.radius, 1)[0]  # where the simulator starts it
    n_ticks = int(round(seconds / cfg.dt))

    def prepare(i):
        space = room.build_space()
        robot = RobotBody(space, cfg.robot, start, 0)
        pressed = [False]

        def on_bumper(arbiter, space_, data):
            if arbiter.contact_point_set.points:
                pressed[0] = True

        space.on_collision(robot.bumper.collision_type, COLLISION_OBSTACLE, pre_solve=on_bumper)
        ticks = n_ticks if i else n_ticks // 10
        return lambda: _bare_bounce(space, robot.body, robot.control, pressed, random.Random(i), ticks, cfg)

    times = round_robin({"bare": prepare}, repeats + 1)["bare"][1:]  # round 0: a short warm-up
    return min(times), times


def _bare_bounce(space, body, ctrl, pressed, rng, n_ticks: int, cfg) -> None:
    """The bare-pymunk reference's loop: a plain Python bounce controller at 20 Hz on pymunk's own API."""
    import math

    h, ce = cfg.dt / cfg.substeps, cfg.control_every
    plan, v, w = [], 0.3, 0.0
    for tick in range(n_ticks):
        if tick % ce == 0:  # the controller
            t = tick * cfg.dt
            if pressed[0] and not plan:
                turn = rng.uniform(0.3, 1.5)
                plan = [("back", t + 0.5), ("turn", t + 0.5 + turn)]
            pressed[0] = False
            while plan and plan[0][1] <= t:
                plan.pop(0)
            v, w = (0.3, 0.0) if not plan else ((-0.15, 0.0) if plan[0][0] == "back" else (0.0, 2.0))
        th = body.angle
        ctrl.position = body.position
        ctrl.velocity = (v * math.cos(th), v * math.sin(th))
        ctrl.angular_velocity = w
        for _ in range(cfg.substeps):
            space.step(h)


def bench_fleet(room: Room, seconds: float, n_robots: int = 4, controller: str = "bounce", seed: int = 0):
    """The fleet bench's room: ``n_robots`` robots of robotsim's own (:func:`robotsim.driver.fan_driver`) in one
    :class:`robotsim.world.World` seeded ``seed`` (robotsim's start rule places them), each driven by its own
    ``controller`` (reset with stream ``[seed, k]``) through its :class:`robotsim.loop.DriverLoop`.

    Returns (the world, a callable that runs the room for ``seconds``, rounded to whole control periods, on the
    world's scheduler :func:`robotsim.fleet.lockstep`, as every room of classic controllers runs)."""
    import numpy as np

    from robotsim.controllers import make_controller
    from robotsim.driver import fan_driver
    from robotsim.fleet import lockstep
    from robotsim.hardware import FAN
    from robotsim.loop import DriverLoop
    from robotsim.robot import RobotConfig
    from robotsim.starts import fleet_starts
    from robotsim.world import World

    rc = RobotConfig()
    world = World(room, starts=fleet_starts(room, rc.radius, n_robots), seed=seed)
    loops = [DriverLoop(fan_driver(robot)[0], rc.fan_angles_deg, rc.fan_range_max, fan_sensor=FAN)
             for robot in world.robots]
    controllers = [make_controller(controller) for _ in world.robots]
    for k, c in enumerate(controllers):
        c.reset(np.random.default_rng(np.random.SeedSequence([seed, k])))
    period = world.config.dt * world.config.control_every
    until = int(round(seconds / period)) * period

    def run():
        programs = [loop.ticks(c) for loop, c in zip(loops, controllers)]
        lockstep(world, programs, lambda i, result: None, lambda i: programs[i], [True] * len(programs),
                 seconds=until)
    return world, run


def time_fleet_physics(room: Room, seconds: float, repeats: int, n_robots: int = 4,
                       controller: str = "bounce") -> tuple[float, list[float]]:
    """Wall seconds (best, all) for ``seconds`` of :func:`bench_fleet`'s room (``n_robots`` robots, each driven
    by its own ``controller``, on the world's scheduler), after a warm-up run of 5 s."""
    def prepare(i):
        return bench_fleet(room, 5.0 if i == 0 else seconds, n_robots, controller, seed=i)[1]

    times = round_robin({"fleet": prepare}, repeats + 1, time.perf_counter)["fleet"][1:]  # round 0: a warm-up
    return min(times), times


def time_render(room: Room, frames: int, repeats: int, size: int = 640) -> tuple[float, list[float]]:
    from robotsim.render import RenderConfig, Renderer
    from robotsim.sim import Simulation
    from robotsim.video import VideoWriter

    with tempfile.TemporaryDirectory() as tmp:
        def prepare(i):
            sim = Simulation(room, seed=i)
            renderer = Renderer(room, RenderConfig(size=size))
            sim.drive.set_wheel_speeds(0.3, 0.28)
            renderer.frame(sim)  # warm-up draws the static layers

            def run():
                with VideoWriter(os.path.join(tmp, "bench.mp4"), (size, size), fps=30) as video:
                    for k in range(frames):
                        # One control period between frames, steering so the frame changes.
                        sim.drive.set_wheel_speeds(0.3, 0.28 if (k // 60) % 2 else 0.3)
                        sim.step(sim.control_every)
                        video.write(renderer.frame(sim, hud={"alpha": 0.1, "gamma": 0.9, "lambda": 0.8}))
            return run

        return best_time(prepare, repeats, time.perf_counter)


def time_scans(room: Room, repeats: int, n_poses: int = 200) -> dict:
    """360-beam lidar scans per second: the numba caster against pymunk's segment queries, same poses, same run."""
    import math

    import numpy as np

    from robotsim.hardware import ROBOT_PRESETS
    from robotsim.raycast import RayCaster
    from robotsim.room import OBSTACLE_FILTER

    laser = ROBOT_PRESETS["lidar"].ranger("lidar")
    angles = np.asarray(laser.angles)
    rmax = laser.range_max
    rng = np.random.default_rng(0)
    poses = []
    while len(poses) < n_poses:
        x, y = rng.uniform(0.0, room.size, 2)
        if room.point_clear(x, y, 0.17):
            poses.append((x, y, rng.uniform(-math.pi, math.pi)))
    caster = RayCaster(room)
    caster.cast(*poses[0], angles, rmax)  # compile or load from the cache
    best, _ = best_time(lambda _: lambda: [caster.cast(*p, angles, rmax) for p in poses], repeats, time.perf_counter)
    query = room.space.segment_query_first
    n_ref = max(1, n_poses // 10)  # pymunk is slow: a tenth of the poses is plenty to time it
    hits = []

    def pymunk_scans(_):
        hits.clear()

        def run():
            for x, y, th in poses[:n_ref]:
                for a in angles:
                    hits.append(query((x, y), (x + rmax * math.cos(th + a), y + rmax * math.sin(th + a)), 0.0,
                                      OBSTACLE_FILTER))
        return run

    ref, _ = best_time(pymunk_scans, repeats, time.perf_counter)
    pymunk_ranges = np.array([rmax if h is None else h.alpha * rmax for h in hits])
    ours = np.concatenate([caster.cast(*p, angles, rmax) for p in poses[:n_ref]])
    scans_per_s = n_poses / best
    ref_rays_per_s = n_ref * len(angles) / ref
    return {"lidar_scans_per_s": scans_per_s, "lidar_beams": len(angles),
            "pymunk_rays_per_s": ref_rays_per_s, "pymunk_scans_per_s": ref_rays_per_s / len(angles),
            "lidar_scan_speedup_vs_pymunk": scans_per_s * len(angles) / ref_rays_per_s,
            "lidar_max_abs_diff_vs_pymunk_m": float(np.abs(ours - pymunk_ranges).max())}


def time_living(seconds: float, repeats: int) -> dict:
    """Physics in the furnished room and in it lived in (a person, a cat, displaced chairs), same run, same seeds."""
    if not (MAPS_DIR / "furnished_living.yaml").is_file():
        return {}
    static = seconds / time_physics(load_room(MAPS_DIR / "furnished.yaml"), seconds, repeats)[0]
    living = seconds / time_physics(load_room(MAPS_DIR / "furnished_living.yaml"), seconds, repeats)[0]
    return {"realtime_factor_furnished": static, "realtime_factor_living": living, "living_vs_static": living / static}


def run_bench(seconds: float = 600.0, frames: int = 600, repeats: int = 3) -> dict:
    room = bench_room()
    phys, phys_all = time_physics(room, seconds, repeats)
    # CPU time, the simulator and bare pymunk taken in turn, so that load elsewhere lands on both alike.
    sim_cpu, bare_cpu = [], []
    for _ in range(repeats):
        sim_cpu.append(time_physics(room, seconds, 1, clock=time.process_time)[0])
        bare_cpu.append(time_bare_pymunk(room, seconds, 1)[0])
    from robotsim.controllers import CONTROLLERS

    by_controller = {name: seconds / time_physics(room, seconds, 1, controller=name)[0] for name in CONTROLLERS}
    fleet, fleet_all = time_fleet_physics(room, seconds, repeats)
    fleet_one, _ = time_fleet_physics(room, seconds, repeats, n_robots=1)
    rend, rend_all = time_render(room, frames, repeats)
    scans = time_scans(room, repeats)
    return {
        **scans,
        **time_living(seconds, repeats),
        "realtime_factor": seconds / phys,
        "realtime_factor_cpu": seconds / min(sim_cpu),
        "bare_pymunk_realtime_factor_cpu": seconds / min(bare_cpu),
        "realtime_factor_vs_bare_pymunk": min(bare_cpu) / min(sim_cpu),
        "render_fps": frames / rend,
        "sim_seconds": seconds,
        "physics_wall_s": phys,
        "physics_wall_all_s": phys_all,
        "physics_setup": f"controller bounce, room {room.name}, dt 1/60 s x 2 substeps, control 20 Hz",
        "realtime_factor_by_controller": by_controller,
        "fleet_robots": 4,
        "fleet_realtime_factor": seconds / fleet,
        "fleet_vs_one_robot": phys / fleet,
        "fleet_of_one_realtime_factor": seconds / fleet_one,
        "fleet_vs_fleet_of_one": fleet_one / fleet,
        "fleet_wall_all_s": fleet_all,
        "frames": frames,
        "frame_size": "640x640",
        "render_wall_s": rend,
        "render_wall_all_s": rend_all,
        "machine": f"{platform.machine()} {os.cpu_count()} cpu, Python {platform.python_version()}",
    }
