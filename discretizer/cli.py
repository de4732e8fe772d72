"""The bridge's commands, registered into ``python -m robotsim``: ``transfer`` and ``demo``.

Registration imports only argparse; the work imports neuromod, robotsim and
the discretizer when a command runs. Every input is checked before anything
is written; bad input becomes a RoomError (one line, exit code 2).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from neuromod.argtypes import non_negative, positive, unit_float

DEFAULT_GENOME = Path(__file__).resolve().parent.parent / "assets" / "genomes" / "best_obstacles30.json"
DEFAULT_ROOM = Path(__file__).resolve().parent.parent / "assets" / "maps" / "furnished.yaml"
CONTROLLER_NAMES = ("bounce", "spiral", "wall", "boustrophedon")
TABLE_ROOMS = ("empty_room", "room30_a", "room30_b", "room30_c", "furnished", "ros/room")


def _shown(path: Path) -> str:
    """A shipped asset's path as the user would type it from the checkout, else absolute."""
    rel = os.path.relpath(path)
    return path.as_posix() if rel.startswith("..") else rel


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episodes", type=positive("--episodes"), default=50, help="grid training episodes")
    p.add_argument("--steps", type=positive("--steps"), default=200, help="agent steps (primitives) per run")
    p.add_argument("--seed", type=non_negative("--seed"), default=0)
    p.add_argument("--noise", choices=("none", "mild", "realistic"), default="none",
                   help="physics noise preset; with noise the robot localises by odometry")
    p.add_argument("--localisation", choices=("odometry", "odometry+rays"), default="odometry",
                   help="with noise: dead reckoning, or odometry corrected by matching 3 m rangers to the map "
                   "(experimental)")
    p.add_argument("--learn-online", action="store_true", help="keep learning during the evaluation runs")
    p.add_argument("--controllers", default=",".join(CONTROLLER_NAMES),
                   help="classic controllers to run beside the agent (comma-separated, or 'none')")
    p.add_argument("--video", default=None, metavar="MP4", help="also render the physics run to this H.264 file")
    p.add_argument("--speedup", type=positive("--speedup", float), default=8.0,
                   help="simulated seconds per second of video (default 8)")


def add_commands(sub) -> None:
    p = sub.add_parser("transfer", help="train on the grid version of a room, then run the agent on the grid "
                       "and in physics, beside the classic controllers",
                       description="Grid-to-physics transfer of a SARSA(lambda) agent (fixed or GRN-modulated).")
    p.add_argument("--map", required=True, metavar="FILE", help="room: a map YAML or a ROS map_server YAML")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--genome", metavar="FILE", help="evolved GRN genome JSON (assets/genomes/*.json)")
    g.add_argument("--alpha", type=unit_float("--alpha"), help="fixed learning rate (with --gamma and --lam)")
    g.add_argument("--q-table", metavar="NPZ", help="a Q-table from `neuromod train` (key Q), instead of training")
    p.add_argument("--gamma", type=unit_float("--gamma"), default=None)
    p.add_argument("--lam", type=unit_float("--lam"), default=None)
    _common(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (result.json, coverage.png)")
    p.set_defaults(handler=_transfer)

    p = sub.add_parser("demo", help="the main job: a shipped evolved GRN trained on the grid version of the "
                       "furnished room, run in physics, on video, beside the classic controllers")
    p.add_argument("--map", default=_shown(DEFAULT_ROOM), metavar="FILE")
    p.add_argument("--genome", default=_shown(DEFAULT_GENOME), metavar="FILE")
    _common(p)
    p.set_defaults(video="videos/demo.mp4", out="runs/demo")
    p.add_argument("--out", default="runs/demo", metavar="DIR")
    p.set_defaults(handler=_demo, q_table=None, alpha=None, gamma=None, lam=None)

    _add_table(sub)


def _add_table(sub) -> None:
    p = sub.add_parser("transfer-table", help="transfer on several rooms and noise presets, frozen and learning "
                       "online: one Markdown table (docs/BRIDGE.md)")
    p.add_argument("--maps", default=",".join(_shown(DEFAULT_ROOM.parent / f"{m}.yaml") for m in TABLE_ROOMS),
                   help="comma-separated room files (default: every shipped room)")
    p.add_argument("--genome", default=_shown(DEFAULT_GENOME), metavar="FILE")
    p.add_argument("--noises", default="none,mild,realistic", help="comma-separated noise presets")
    p.add_argument("--episodes", type=positive("--episodes"), default=50)
    p.add_argument("--steps", type=positive("--steps"), default=200)
    p.add_argument("--seed", type=non_negative("--seed"), default=0)
    p.add_argument("--localisation", choices=("odometry", "odometry+rays"), default="odometry",
                   help="pose estimate under noise (see transfer --help)")
    p.add_argument("--out", required=True, metavar="DIR", help="writes table.md and table.json")
    p.set_defaults(handler=_table, alpha=None, q_table=None)


def _table(args, argv) -> int:
    from tqdm import tqdm

    from discretizer.transfer import transfer
    from neuromod.io import write_atomic, write_json
    from robotsim.errors import RoomError
    from robotsim.room import load_room

    maps = [m.strip() for m in args.maps.split(",") if m.strip()]
    noises = [n.strip() for n in args.noises.split(",") if n.strip()]
    for n in noises:
        if n not in ("none", "mild", "realistic"):
            raise RoomError(f"unknown noise preset {n!r} (none, mild, realistic)", field="--noises")
    for m in maps:
        load_room(m)
    spec = _spec(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise RoomError("exists and is not a folder", str(out), "--out")
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    jobs = [(m, n, online) for m in maps for n in noises for online in (False, True)]
    for m, n, online in tqdm(jobs, desc="transfer", unit="run", leave=False):
        r = transfer(m, spec, episodes=args.episodes, steps=args.steps, seed=args.seed, noise=n,
                     learn_online=online, controllers=() if online else CONTROLLER_NAMES,
                     localisation=args.localisation)
        rows.append({k: r[k] for k in ("map", "noise", "learn_online", "transfer_ratio", "primitive_success_rate",
                                       "blocked", "mean_position_error_m", "steps_in_wrong_cell", "wall_s")}
                    | {"grid": r["grid"]["coverage"], "physics": r["physics"]["coverage"],
                       "controllers": {k: v["coverage"] for k, v in r["controllers"].items()}})
    table = table_markdown(rows)
    write_json(out / "table.json", {"command": ["robotsim", *argv], "seed": args.seed, "genome": args.genome,
                                    "localisation": args.localisation, "rows": rows})
    write_atomic(out / "table.md", table)
    print(table)
    return 0


def _room_name(path: str) -> str:
    """A shipped room by its place under assets/maps (ros/room), any other by its file name."""
    p = Path(path).resolve()
    maps = DEFAULT_ROOM.parent
    return p.relative_to(maps).with_suffix("").as_posix() if p.is_relative_to(maps) else p.stem


def table_markdown(rows) -> str:
    lines = ["| room | noise | agent | grid cells cleaned | physics cells cleaned | transfer ratio "
             "| primitive success | mean position error | steps in wrong cell "
             "| bounce | boustrophedon | wall | spiral |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    frozen = {(r["map"], r["noise"]): r for r in rows if not r["learn_online"]}
    for r in rows:
        c = frozen[(r["map"], r["noise"])]["controllers"]
        ratio = "n/a" if r["transfer_ratio"] is None else f"{r['transfer_ratio']:.3f}"
        ctrl = " | ".join(f"{c[k]:.3f}" if k in c else "" for k in ("bounce", "boustrophedon", "wall", "spiral"))
        lines.append(f"| {_room_name(r['map'])} | {r['noise']} | {'learning' if r['learn_online'] else 'frozen'} | "
                     f"{r['grid']:.3f} | {r['physics']:.3f} | {ratio} | {r['primitive_success_rate']:.3f} | "
                     f"{100 * r['mean_position_error_m']:.1f} cm | {r['steps_in_wrong_cell']} | {ctrl} |")
    return "\n".join(lines) + "\n"


def _spec(args):
    from discretizer.transfer import AgentSpec
    from neuromod.errors import InputError
    from robotsim.errors import RoomError

    if args.genome:
        from neuromod.grn import Genome

        try:
            return AgentSpec(genome=Genome.from_json(args.genome))
        except InputError as err:
            raise RoomError(str(err)) from None
        except OSError as err:
            raise RoomError(f"cannot read genome ({err.strerror})", args.genome, "--genome") from None
    if args.q_table:
        return None
    if args.gamma is None or args.lam is None:
        raise RoomError("--alpha needs --gamma and --lam too", field="--alpha")
    return AgentSpec(params=(args.alpha, args.gamma, args.lam))


def _load_q(path):
    import numpy as np

    from neuromod.grid import N_ACTIONS, N_STATES
    from robotsim.errors import RoomError

    try:
        with np.load(path, allow_pickle=False) as z:
            if "Q" not in z.files:
                raise RoomError(f"has no array 'Q' (found {', '.join(z.files) or 'none'})", path, "--q-table")
            Q = z["Q"]
    except (OSError, ValueError) as err:
        raise RoomError(f"not a readable .npz file ({err})", path, "--q-table") from None
    if Q.shape != (N_STATES, N_ACTIONS):
        raise RoomError(f"Q has shape {Q.shape}, the state space needs {(N_STATES, N_ACTIONS)}", path,
                        "--q-table")
    if not np.all(np.isfinite(Q)):
        raise RoomError("Q holds NaN or infinite values", path, "--q-table")
    return Q.astype(np.float64)


def _controllers(text):
    from robotsim.errors import RoomError

    if text.strip().lower() == "none":
        return ()
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    for n in names:
        if n not in CONTROLLER_NAMES:
            raise RoomError(f"unknown controller {n!r} (choose from {', '.join(CONTROLLER_NAMES)})",
                            field="--controllers")
    return names


def _run(args, argv) -> int:
    from discretizer.plots import coverage_figure
    from discretizer.transfer import transfer
    from discretizer.video import AgentVideo
    from neuromod.io import write_json
    from robotsim.errors import RoomError
    from robotsim.room import load_room

    t0 = time.perf_counter()
    load_room(args.map)  # a bad room fails here, before anything is written
    spec = _spec(args)
    q = _load_q(args.q_table) if args.q_table else None
    controllers = _controllers(args.controllers)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise RoomError("exists and is not a folder", str(out), "--out")
    if args.video and not str(args.video).endswith(".mp4"):
        raise RoomError("must end in .mp4", args.video, "--video")
    out.mkdir(parents=True, exist_ok=True)
    video = AgentVideo(args.video, speedup=args.speedup) if args.video else None
    try:
        result = transfer(args.map, spec, episodes=args.episodes, steps=args.steps, seed=args.seed,
                          noise=args.noise, learn_online=args.learn_online, controllers=controllers,
                          video=video, q_table=q, localisation=args.localisation)
    except ValueError as err:  # a room with no cell for the robot, a start cell that is obstructed
        raise RoomError(str(err)) from None
    result["command"] = ["robotsim", *argv]
    result["video"] = args.video
    write_json(out / "result.json", result)
    coverage_figure(result, out / "coverage.png")
    print(format_table(result))
    where = f"{out}/result.json, {out}/coverage.png" + (f", {args.video}" if args.video else "")
    print(f"{time.perf_counter() - t0:.1f} s wall -> {where}")
    return 0


def _score(value) -> str:
    return "n/a" if value is None else f"{value:.3f}"


def format_table(r: dict) -> str:
    a = r["agent"]
    who = "GRN-modulated" if a["type"] == "grn" else (
        "Q-table" if a["type"] == "q_table" else f"fixed a={a['alpha']:g} g={a['gamma']:g} l={a['lam']:g}")
    trained = "from a Q-table" if a["type"] == "q_table" else f"trained {r['episodes']} grid episodes"
    lines = [f"{r['map']}: SARSA(lambda) agent ({who}), {trained} "
             f"(train score {_score(r['train_score'])}), {r['steps']} steps, noise {r['noise']} "
             f"(pose: {r['pose_source']}), seed {r['seed']}",
             f"{'':24s}{'cells cleaned':>14s}{'floor covered':>15s}{'sim time':>10s}",
             f"{'agent on the grid':24s}{r['grid']['coverage']:14.3f}{'':>15s}{'':>10s}",
             f"{'agent in physics':24s}{r['physics']['coverage']:14.3f}{r['physics']['floor_coverage']:15.3f}"
             f"{r['physics']['time_s']:9.0f}s"]
    for name, c in r.get("controllers", {}).items():
        lines.append(f"{name + ' controller':24s}{c['coverage']:14.3f}{c['floor_coverage']:15.3f}"
                     f"{r['physics']['time_s']:9.0f}s")
    ratio = r["transfer_ratio"]
    lines.append(f"transfer ratio {ratio:.3f}" if ratio is not None else "transfer ratio undefined (grid cleaned 0)")
    lines.append(f"primitives: {r['primitives']}, success rate {r['primitive_success_rate']:.3f}, blocked "
                 f"{r['blocked']}, mean position error {100 * r['mean_position_error_m']:.1f} cm (true), "
                 f"steps in the wrong cell {r['steps_in_wrong_cell']}, outcomes {r['reasons']}")
    return "\n".join(lines)


def _transfer(args, argv) -> int:
    return _run(args, argv)


_demo = _transfer  # the demo is a transfer with the shipped genome, room and video as defaults
