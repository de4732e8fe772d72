"""Command line: ``python -m robotsim`` / ``robotsim``.

Subcommands register themselves with the :func:`command` decorator, so a new
one (``transfer``, ``demo``...) is one more decorated function in this file
and touches nothing else. Every handler validates all of its input before it
writes anything; a :class:`basekit.errors.InputError` (or a bad flag) becomes
one ``error: ...`` line on stderr and exit code 2. Outputs are written under
a temporary name in the target folder and renamed into place when complete.
Heavy imports are lazy so ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Callable

from basekit import argtypes
from basekit.cli_kit import build, result_record, run
from basekit.errors import InputError
from basekit.flags import add_out_arg, add_seed_arg
from robotsim import __version__

MAX_EPISODE_S = 86_400.0  # one simulated day; the shipped runs use 600 s
MAX_FRAME_SIZE = 4096  # pixels per side of a video frame
MAX_FPS = 240.0
MAX_FRAMES = 1_000_000  # frames a bench may render
MAX_SIDE_M = 100.0  # UMBmark square side
MAX_DRIFT_RUNS = 1000

episode_seconds = argtypes.positive(float, MAX_EPISODE_S, "one simulated day")


def _controller_names() -> tuple[str, ...]:
    from robotsim.controllers import CONTROLLERS

    return tuple(CONTROLLERS)


def _noise_names() -> tuple[str, ...]:
    from robotsim.noise import NOISE_PRESETS

    return tuple(NOISE_PRESETS)


def _dirt_layouts() -> tuple[str, ...]:
    from robotsim.dirt import DIRT_LAYOUTS

    return DIRT_LAYOUTS


_COMMANDS: list[Callable] = []


def command(register: Callable) -> Callable:
    """Decorator: ``register(subparsers)`` adds one subcommand (and sets ``handler(args)``)."""
    _COMMANDS.append(register)
    return register


def build_parser():
    parser, sub = build("robotsim", "Simulated robot vacuum: run, render and benchmark episodes.", __version__)
    for register in _COMMANDS:
        register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run(build_parser, argv)


def add_episode_args(p: argparse.ArgumentParser) -> None:
    """The flags that define an episode (shared by run and render)."""
    p.add_argument("--map", type=argtypes.in_file, required=True, metavar="FILE",
                   help="room: a map YAML (assets/maps/*.yaml) or a ROS map_server YAML")
    p.add_argument("--controller", type=argtypes.choice(_controller_names), required=True, metavar="NAME",
                   help="coverage controller (robotsim.controllers.CONTROLLERS: bounce, boustrophedon...)")
    p.add_argument("--seconds", type=episode_seconds, default=600.0,
                   help="simulated episode length in seconds (default 600)")
    add_seed_arg(p)
    p.add_argument("--config", type=argtypes.in_file, metavar="FILE",
                   help="simulation config YAML (fields of SimConfig, e.g. the 'config' of a result.json); "
                   "the flags below override it")
    p.add_argument("--noise", type=argtypes.choice(_noise_names), default=None, metavar="PRESET",
                   help="noise preset (robotsim.noise.NOISE_PRESETS: none, mild, realistic...; default none)")
    p.add_argument("--dirt-layout", type=argtypes.choice(_dirt_layouts), default=None, metavar="LAYOUT",
                   help="initial dirt layout: all the floor, whole cells or pixels (robotsim.dirt.DIRT_LAYOUTS; default full); "
                   "neuromod's --dirt is a density, hence the name")
    p.add_argument("--dirt-fraction", type=argtypes.unit_float, default=None,
                   help="probability of a dirty cell/pixel for --dirt-layout cells|speckle (default 1)")
    p.add_argument("--accumulate", type=argtypes.unit_float, default=None, metavar="RATE",
                   help="dynamic dirt: fraction of floor soiled anew per second (default 0)")


def prepare_episode(args):
    """Validate every episode input; returns (room, controller, config) or raises InputError."""
    from dataclasses import replace

    from robotsim.config import SimConfig
    from robotsim.controllers import make_controller
    from robotsim.noise import noise_preset
    from robotsim.room import load_room
    from robotsim.sim import Simulation

    room = load_room(args.map)
    base = SimConfig.from_yaml(args.config) if args.config else SimConfig()
    controller = make_controller(args.controller, base.robot)
    dirt_overrides = {k: v for k, v in (("initial", args.dirt_layout), ("initial_fraction", args.dirt_fraction),
                                        ("accumulate_per_s", args.accumulate)) if v is not None}
    config = replace(
        base,
        noise=noise_preset(args.noise) if args.noise is not None else base.noise,
        dirt=replace(base.dirt, **dirt_overrides),
    )
    config.validate()
    sim = Simulation(room, config, seed=args.seed)  # checks the start pose against the robot
    return room, controller, config, sim


def _result_record(args, config, result, wall: float) -> dict:
    return result_record(
        args, version=__version__, config=config.to_dict(), seed=args.seed, wall_s=wall,
        floor_coverage=result.floor_coverage, time_to_90_s=result.time_to_90_s, path_length_m=result.path_length_m,
        redundancy=result.redundancy, bumps=result.bumps, dirt_removed=result.dirt_removed,
        map=os.fspath(args.map), controller=args.controller,
        noise=_noise_name(args), seconds=args.seconds, metrics=result.to_dict())


def _noise_name(args) -> str:
    """The noise an episode ran with, by name: the preset asked for, else "config" (the --config file's own), else
    the default config's ("none")."""
    return args.noise if args.noise is not None else ("config" if args.config else "none")


# ---------------------------------------------------------------- run


@command
def _add_run(sub) -> None:
    p = sub.add_parser("run", help="run one episode without video; print metrics, write DIR/result.json",
                       description="Run one episode headless; print its metrics and write DIR/result.json.")
    add_episode_args(p)
    add_out_arg(p, "folder for result.json (created if missing)")
    p.set_defaults(handler=_run)


def _run(args) -> int:
    from basekit.atomic import write_json
    from robotsim.episode import run_episode

    room, controller, config, sim = prepare_episode(args)
    t0 = time.perf_counter()
    result = run_episode(room, controller, args.seconds, seed=args.seed, config=config, sim=sim)
    wall = time.perf_counter() - t0
    os.makedirs(args.out, exist_ok=True)
    write_json(os.path.join(args.out, "result.json"), _result_record(args, config, result, wall), allow_nan=False)
    print(result.summary())
    print(f"wrote {os.path.join(args.out, 'result.json')}  ({args.seconds:g} s simulated in {wall:.2f} s)")
    return 0


# ---------------------------------------------------------------- render


@command
def _add_render(sub) -> None:
    p = sub.add_parser("render", help="run one episode and write a top-down H.264 MP4",
                       description="Run one episode and encode it as a browser-playable H.264 MP4.")
    add_episode_args(p)
    p.add_argument("--speedup", type=argtypes.video_speedup, default=10.0,
                   help="simulated seconds per video second (default 10: 10 min -> 1 min clip)")
    p.add_argument("--fps", type=argtypes.positive(float, MAX_FPS, "video frames per second"), default=30.0,
                   help="video frame rate (default 30)")
    p.add_argument("--size", type=argtypes.non_negative(int, MAX_FRAME_SIZE, "pixels per side"), default=640,
                   help="frame size in pixels, even (default 640)")
    p.add_argument("--out", type=argtypes.out_file(".mp4"), required=True, metavar="FILE.mp4",
                   help="output video (e.g. videos/NAME.mp4)")
    p.set_defaults(handler=_render)


def _render(args) -> int:
    from robotsim.episode import run_episode
    from robotsim.render import RenderConfig, Renderer
    from robotsim.video import VideoWriter

    if args.size < 64 or args.size % 2:
        raise InputError(f"must be an even number >= 64, got {args.size}", field="--size")
    room, controller, config, sim = prepare_episode(args)
    renderer = Renderer(room, RenderConfig(size=args.size))
    hud = {"controller": args.controller, "noise": _noise_name(args)}
    t0 = time.perf_counter()
    with VideoWriter(str(args.out), (args.size, args.size), fps=args.fps) as video:
        result = run_episode(
            room, controller, args.seconds, seed=args.seed, config=config, sim=sim,
            on_frame=lambda truth: video.write(renderer.frame(truth.sim_view(), hud=hud)),
            frame_every_s=args.speedup / args.fps,
        )
    wall = time.perf_counter() - t0
    print(result.summary())
    print(f"wrote {args.out}  ({video.frames} frames, {video.frames / args.fps:.1f} s of video, {wall:.1f} s)")
    return 0


# ---------------------------------------------------------------- bench


@command
def _add_bench(sub) -> None:
    p = sub.add_parser("bench", help="measure physics (x real time) and render+encode (frames/s) speed",
                       description="Physics with a controller, no rendering (realtime_factor), and "
                       "rendering + H.264 encoding at 640x640 (render_fps).")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.add_argument("--seconds", type=episode_seconds, default=600.0,
                   help="simulated seconds per physics run (default 600)")
    p.add_argument("--frames", type=argtypes.positive(int, MAX_FRAMES, "frames to render"), default=600,
                   help="frames to render (default 600)")
    p.add_argument("--repeats", type=argtypes.bench_repeats, default=3, help="timed runs, best kept (default 3)")
    p.set_defaults(handler=_bench)


def _bench(args) -> int:
    from robotsim.bench_sim import run_bench

    figures = run_bench(seconds=args.seconds, frames=args.frames, repeats=args.repeats)
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        print(f"physics: {figures['sim_seconds']:g} simulated s in {figures['physics_wall_s']:.3f} s "
              f"-> realtime_factor {figures['realtime_factor']:.0f}x  ({figures['physics_setup']})")
        others = ", ".join(f"{k} {v:.0f}x" for k, v in figures["realtime_factor_by_controller"].items())
        print(f"         one run per controller: {others}")
        print(f"         CPU time, in turn with bare pymunk driving the same robot (Python bounce controller): "
              f"{figures['realtime_factor_cpu']:.0f}x against {figures['bare_pymunk_realtime_factor_cpu']:.0f}x "
              f"-> realtime_factor_vs_bare_pymunk {figures['realtime_factor_vs_bare_pymunk']:.2f}")
        if "living_vs_static" in figures:
            print(f"         living room (furnished_living: person, cat, displaced chairs) "
                  f"{figures['realtime_factor_living']:.0f}x against furnished "
                  f"{figures['realtime_factor_furnished']:.0f}x -> living_vs_static {figures['living_vs_static']:.2f}")
        print(f"fleet:   {figures['fleet_robots']} robots in one room, bounce each: realtime_factor "
              f"{figures['fleet_realtime_factor']:.0f}x = {figures['fleet_vs_one_robot']:.2f} of one robot's "
              f"({figures['fleet_vs_fleet_of_one']:.2f} of one robot through the same loop, "
              f"{figures['fleet_of_one_realtime_factor']:.0f}x)")
        print(f"render:  {figures['frames']} frames {figures['frame_size']} drawn + H.264-encoded in "
              f"{figures['render_wall_s']:.3f} s -> render_fps {figures['render_fps']:.0f}")
        print(f"lidar:   {figures['lidar_beams']}-beam scans: numba {figures['lidar_scans_per_s']:.0f}/s, "
              f"pymunk {figures['pymunk_scans_per_s']:.0f}/s ({figures['pymunk_rays_per_s']:.0f} rays/s) "
              f"-> {figures['lidar_scan_speedup_vs_pymunk']:.0f}x")
    return 0


# ---------------------------------------------------------------- drift


@command
def _add_drift(sub) -> None:
    p = sub.add_parser("drift", help="measure odometry drift per noise preset (UMBmark squares, runs, turns)",
                       description="For each noise preset: UMBmark squares (clockwise and counter-clockwise), "
                       "straight 1 m runs and in-place 90-degree turns; report the odometry error "
                       "(E_max,syst, position error per metre, heading error per turn).")
    p.add_argument("--map", type=argtypes.in_file, default=None, metavar="FILE",
                   help="room (default the shipped assets/maps/empty_room.yaml)")
    p.add_argument("--noise", type=argtypes.name_list(_noise_names), default=None, metavar="PRESETS",
                   help="comma-separated noise presets (default: all of robotsim.noise.NOISE_PRESETS)")
    p.add_argument("--side", type=argtypes.positive(float, MAX_SIDE_M, "metres"), default=2.4,
                   help="side of the UMBmark square in metres (default 2.4, the largest that fits a 4 m room)")
    p.add_argument("--runs", type=argtypes.positive(int, MAX_DRIFT_RUNS, "runs per measurement"), default=10,
                   help="seeded runs per measurement and direction (default 10; UMBmark itself uses 5)")
    add_seed_arg(p, "first seed (runs use seed .. seed+runs-1)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.set_defaults(handler=_drift)


def _drift(args) -> int:
    import platform

    from robotsim.bench_sim import repo_map
    from robotsim.config import SimConfig
    from robotsim.drift import measure_drift, square_start
    from robotsim.noise import noise_preset
    from robotsim.room import load_room

    noises = list(args.noise) if args.noise is not None else list(_noise_names())
    presets = {}
    for n in noises:
        try:
            presets[n] = noise_preset(n)
        except InputError as exc:
            raise InputError(exc.message, field="--noise") from None
    room = load_room(args.map if args.map is not None else repo_map("empty_room.yaml"))
    try:
        square_start(room, args.side, SimConfig().robot.radius)
    except InputError as exc:
        raise InputError(exc.message, room.source, "--side") from None
    seeds = list(range(args.seed, args.seed + args.runs))
    t0 = time.perf_counter()
    results = {n: measure_drift(room, cfg, seeds, args.side) for n, cfg in presets.items()}
    record = result_record(
        args, version=__version__, config={"map": room.source, "side_m": args.side, "noise": noises,
                                           "runs": args.runs},
        seed=args.seed, wall_s=time.perf_counter() - t0, map=room.source, side_m=args.side, seeds=seeds,
        presets=results, machine=f"{platform.machine()} {os.cpu_count()} cpu, Python {platform.python_version()}")
    if args.json:
        print(json.dumps(record, indent=2))
        return 0
    print(f"odometry drift in {room.name}, seeds {seeds[0]}..{seeds[-1]} (true minus dead-reckoned)")
    print(f"{'preset':<10} {'E_max,syst':>11} {'CW r_cg':>8} {'CCW r_cg':>8} {'pos err/m':>14} "
          f"{'head err/m':>14} {'head err/90 deg turn':>21}")
    for n, r in results.items():
        u, st, tu = r["umbmark"], r["straight"], r["turn"]
        print(f"{n:<10} {100 * u['e_max_syst_m']:>9.1f}cm {100 * u['cw']['r_cg_m']:>6.1f}cm "
              f"{100 * u['ccw']['r_cg_m']:>6.1f}cm "
              f"{100 * st['position_error_per_m_mean']:>6.2f}±{100 * st['position_error_per_m_std']:.2f}% "
              f"{st['heading_error_deg_per_m_mean']:>+7.2f}±{st['heading_error_deg_per_m_std']:.2f}° "
              f"{tu['heading_error_deg_per_turn_mean']:>+13.2f}±{tu['heading_error_deg_per_turn_std']:.2f}°")
    print(f"UMBmark square {args.side:g} m (Borenstein & Feng use 4 m; systematic error grows about linearly "
          f"with the side)")
    return 0
