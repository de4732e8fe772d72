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
from pathlib import Path

from robotsim.errors import RoomError
from robotsim.room import Room, load_room

MAPS_DIR = Path(__file__).resolve().parents[1] / "assets" / "maps"
BENCH_MAP = MAPS_DIR / "room30_a.yaml"


def repo_map(name: str) -> str:
    """Path of a map shipped in the repository's assets/maps (a RoomError when the checkout has none)."""
    path = MAPS_DIR / name
    if not path.is_file():
        raise RoomError("the repository's shipped maps are not here; give --map", str(path), "--map")
    return str(path)


def bench_room() -> Room:
    """The 30-obstacle room if the repository's maps are present, else an empty room."""
    if BENCH_MAP.is_file():
        return load_room(BENCH_MAP)
    return Room(cell_size=0.4, name="empty (built in)")


def time_physics(room: Room, seconds: float, repeats: int, controller: str = "bounce") -> tuple[float, list[float]]:
    from robotsim.controllers import make_controller
    from robotsim.episode import run_episode
    from robotsim.sim import Simulation

    sim = Simulation(room, seed=0)
    run_episode(room, make_controller(controller), 5.0, seed=0, sim=sim)  # warm-up
    times = []
    for i in range(repeats):
        t0 = time.perf_counter()
        run_episode(room, make_controller(controller), seconds, seed=i, sim=sim)
        times.append(time.perf_counter() - t0)
    return min(times), times


def time_render(room: Room, frames: int, repeats: int, size: int = 640) -> tuple[float, list[float]]:
    from robotsim.render import RenderConfig, Renderer
    from robotsim.sim import Simulation
    from robotsim.video import VideoWriter

    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            sim = Simulation(room, seed=i)
            renderer = Renderer(room, RenderConfig(size=size))
            sim.set_wheel_speeds(0.3, 0.28)
            renderer.frame(sim)  # warm-up draws the static layers
            t0 = time.perf_counter()
            with VideoWriter(os.path.join(tmp, "bench.mp4"), (size, size), fps=30) as video:
                for k in range(frames):
                    # One control period between frames, steering so the frame changes.
                    sim.set_wheel_speeds(0.3, 0.28 if (k // 60) % 2 else 0.3)
                    sim.step(sim.control_every)
                    video.write(renderer.frame(sim, hud={"alpha": 0.1, "gamma": 0.9, "lambda": 0.8}))
            times.append(time.perf_counter() - t0)
    return min(times), times


def run_bench(seconds: float = 600.0, frames: int = 600, repeats: int = 3) -> dict:
    room = bench_room()
    phys, phys_all = time_physics(room, seconds, repeats)
    by_controller = {
        name: seconds / time_physics(room, seconds, 1, controller=name)[0]
        for name in ("bounce", "spiral", "wall", "boustrophedon")
    }
    rend, rend_all = time_render(room, frames, repeats)
    return {
        "realtime_factor": seconds / phys,
        "render_fps": frames / rend,
        "sim_seconds": seconds,
        "physics_wall_s": phys,
        "physics_wall_all_s": phys_all,
        "physics_setup": f"controller bounce, room {room.name}, dt 1/60 s x 2 substeps, control 20 Hz",
        "realtime_factor_by_controller": by_controller,
        "frames": frames,
        "frame_size": "640x640",
        "render_wall_s": rend,
        "render_wall_all_s": rend_all,
        "machine": f"{platform.machine()} {os.cpu_count()} cpu, Python {platform.python_version()}",
    }
