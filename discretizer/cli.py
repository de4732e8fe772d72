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
TABLE_ROOMS = ("empty_room", "room30_a", "room30_b", "room30_c", "furnished", "furnished_living", "ros/room")
NOISES = ("none", "mild", "realistic")
# Owned by the modules that implement them; looked up only when a flag is parsed (registration stays light).
SENSINGS = "discretizer.sensing:SENSING_MODES"
HONEST_SENSINGS = "discretizer.sensing:HONEST_MODES"
ESTIMATOR_NAMES = "discretizer.localisation:ESTIMATORS"


def _shown(path: Path) -> str:
    """A shipped asset's path as the user would type it from the checkout, else absolute."""
    rel = os.path.relpath(path)
    return path.as_posix() if rel.startswith("..") else rel


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episodes", type=positive("--episodes"), default=50, help="grid training episodes")
    p.add_argument("--steps", type=positive("--steps"), default=200, help="agent steps (primitives) per run")
    p.add_argument("--seed", type=non_negative("--seed"), default=0)
    p.add_argument("--noise", choices=NOISES, default="none", help="physics noise preset")
    _sensing_flags(p)
    p.add_argument("--learn-online", action="store_true", help="keep learning during the evaluation runs")
    p.add_argument("--controllers", default=",".join(CONTROLLER_NAMES),
                   help="classic controllers to run beside the agent (comma-separated, or 'none')")
    p.add_argument("--video", default=None, metavar="MP4", help="also render the physics run to this H.264 file")
    p.add_argument("--speedup", type=positive("--speedup", float), default=8.0,
                   help="simulated seconds per second of video (default 8)")


def _sensing_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sensing", type=_choice("--sensing", SENSINGS), default="lidar",
                   help="what the robot senses: 'lidar' (default) or 'ir' (robot presets: body-frame ranges, "
                   "encoders, gyro, bumpers, dirt sensor; pose from the localiser, dirt from its own belief) or "
                   "'oracle' (true pose and dirt: the upper bound no real robot reaches)")
    p.add_argument("--estimator", type=_choice("--estimator", ESTIMATOR_NAMES), default="mcl",
                   help="how an honest robot localises: 'mcl' (Monte Carlo localisation on the known map, default) "
                   "or 'odometry' (dead reckoning)")


def _known(owner: str) -> tuple[str, ...]:
    """The names a ``module:attribute`` owner holds."""
    import importlib

    module, attr = owner.split(":")
    return tuple(getattr(importlib.import_module(module), attr))


def _choice(flag: str, owner: str):
    def parse(text: str) -> str:
        names = _known(owner)
        if text not in names:
            raise argparse.ArgumentTypeError(f"{flag}: unknown value {text!r} (choose from {', '.join(names)})")
        return text

    return parse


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
    p.add_argument("--kidnap-at", type=non_negative("--kidnap-at"), default=None, metavar="STEP",
                   help="before this step, carry the robot to a random free pose >= 1 m away without telling it")
    p.add_argument("--record", default=None, metavar="NPZ",
                   help="record the physics run's sensor log here (robotsim.sensorlog, docs/SENSORLOG.md)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (result.json, coverage.png)")
    p.set_defaults(handler=_transfer)

    p = sub.add_parser("demo", help="the main job: a shipped evolved GRN trained on the grid version of the "
                       "furnished room, run on the lidar vacuum with realistic noise (on video), beside the "
                       "classic controllers and the oracle upper bound")
    p.add_argument("--map", default=_shown(DEFAULT_ROOM), metavar="FILE")
    p.add_argument("--genome", default=_shown(DEFAULT_GENOME), metavar="FILE")
    _common(p)
    p.set_defaults(video="videos/demo.mp4", out="runs/demo", noise="realistic", sensing="lidar")
    p.add_argument("--out", default="runs/demo", metavar="DIR")
    p.set_defaults(handler=_demo, q_table=None, alpha=None, gamma=None, lam=None, kidnap_at=None, record=None)

    _add_table(sub)
    _add_kidnap_table(sub)
    _add_replay(sub)


def _add_kidnap_table(sub) -> None:
    p = sub.add_parser("kidnap-table", help="kidnapped-robot trials: how many primitives each room's localiser "
                       "needs to find the robot again (docs/BRIDGE.md)")
    p.add_argument("--maps", default=",".join(_shown(DEFAULT_ROOM.parent / f"{m}.yaml") for m in TABLE_ROOMS),
                   help="comma-separated room files (default: every shipped room)")
    p.add_argument("--trials", type=positive("--trials"), default=10, help="seeded trials per room (seeds 0..N-1)")
    p.add_argument("--noise", choices=NOISES, default="realistic")
    p.add_argument("--sensing", type=_choice("--sensing", HONEST_SENSINGS), default="lidar")
    p.add_argument("--steps", type=positive("--steps"), default=30, help="primitives per trial")
    p.add_argument("--kidnap-at", type=non_negative("--kidnap-at"), default=8, metavar="STEP")
    p.add_argument("--within", type=positive("--within"), default=10,
                   help="a trial succeeds when the estimate is back within 5 cm after at most this many primitives")
    p.add_argument("--out", required=True, metavar="DIR", help="writes kidnap.md and kidnap.json")
    p.set_defaults(handler=_kidnap_table)


def _kidnap_table(args, argv) -> int:
    from tqdm import tqdm

    from discretizer.transfer import AgentSpec, transfer
    from neuromod.io import write_atomic, write_json
    from robotsim.errors import RoomError
    from robotsim.room import load_room

    maps = [m.strip() for m in args.maps.split(",") if m.strip()]
    if not maps:
        raise RoomError("needs at least one room", field="--maps")
    for m in maps:
        load_room(m)
    if args.kidnap_at >= args.steps:
        raise RoomError(f"step {args.kidnap_at} is outside the run's {args.steps} steps", field="--kidnap-at")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise RoomError("exists and is not a folder", str(out), "--out")
    out.mkdir(parents=True, exist_ok=True)
    spec = AgentSpec(params=(1.0, 0.1, 1.0))  # the agent only has to keep the robot moving
    rows = []
    for m in tqdm(maps, desc="rooms", leave=False):
        trials = []
        for seed in range(args.trials):
            r = transfer(m, spec, episodes=3, steps=args.steps, seed=seed, noise=args.noise, sensing=args.sensing,
                         controllers=(), kidnap_at=args.kidnap_at)
            trials.append(r["kidnap"] | {"seed": seed, "recoveries": r["recoveries"]})
        back = [t["recovered_after_primitives"] for t in trials]
        rows.append({"map": m, "trials": trials, "recovered": sum(1 for b in back if b is not None and
                                                                   b <= args.within),
                     "primitives_to_recover": back})
    lines = [f"| room | recovered within {args.within} primitives | primitives to recover, per seed |", "|---|---|---|"]
    for r in rows:
        per_seed = ", ".join("never" if b is None else str(b) for b in r["primitives_to_recover"])
        lines.append(f"| {_room_name(r['map'])} | {r['recovered']} / {args.trials} | {per_seed} |")
    table = "\n".join(lines) + "\n"
    write_json(out / "kidnap.json", {"command": ["robotsim", *argv], "noise": args.noise, "sensing": args.sensing,
                                     "steps": args.steps, "kidnap_at": args.kidnap_at, "rows": rows})
    write_atomic(out / "kidnap.md", table)
    print(table)
    return 0


def _add_replay(sub) -> None:
    p = sub.add_parser("replay", help="run a recorded transfer's agent, or a localiser alone, offline on its "
                       "sensor log (transfer --record)",
                       description="Replay a sensor log (docs/SENSORLOG.md). By default the recorded agent is "
                       "rebuilt from the log's meta and driven by the log strictly: every wheel command must be the "
                       "recorded one. With --localiser-only the localiser runs open loop over the log and its "
                       "estimate at every tick is written to track.csv.")
    p.add_argument("--log", required=True, metavar="NPZ", help="a sensor log written by transfer --record")
    p.add_argument("--q-table", metavar="NPZ", default=None, help="the Q-table, if the run was recorded with one")
    p.add_argument("--localiser-only", action="store_true", help="run only the localiser, open loop")
    p.add_argument("--estimator", type=_choice("--estimator", ESTIMATOR_NAMES), default="mcl",
                   help="with --localiser-only: which localiser (mcl, odometry)")
    p.add_argument("--out", required=True, metavar="DIR", help="writes replay.json (and track.csv)")
    p.set_defaults(handler=_replay)


def _replay(args, argv) -> int:
    from discretizer.replay import replay_agent, replay_localiser
    from neuromod.io import write_atomic, write_json
    from robotsim.errors import RoomError
    from robotsim.sensorlog import load_log

    t0 = time.perf_counter()
    load_log(args.log)  # a bad log fails here, before anything is written
    q = _load_q(args.q_table) if args.q_table else None
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise RoomError("exists and is not a folder", str(out), "--out")
    if args.localiser_only:
        track = replay_localiser(args.log, estimator=args.estimator)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "track.csv", "t,x,y,theta\n" + "".join(f"{t:.4f},{x:.5f},{y:.5f},{th:.5f}\n"
                                                                   for t, x, y, th in track))
        result = {"log": args.log, "estimator": args.estimator, "ticks": len(track) - 1,
                  "final_estimate": [float(v) for v in track[-1, 1:]]}
    else:
        result = replay_agent(args.log, q_table=q)
        out.mkdir(parents=True, exist_ok=True)
    result.update({"command": ["robotsim", *argv], "wall_s": time.perf_counter() - t0})
    write_json(out / "replay.json", result)
    if args.localiser_only:
        print(f"{args.log}: {result['ticks']} ticks, final estimate {result['final_estimate']} -> {out}/track.csv")
    else:
        print(f"{args.log}: replayed {result['steps']} steps strictly (every command as recorded), "
              f"reward {result['reward']:g} -> {out}/replay.json")
    return 0


def _add_table(sub) -> None:
    p = sub.add_parser("transfer-table", help="transfer on several rooms and noise presets, frozen and learning "
                       "online: one Markdown table (docs/BRIDGE.md)")
    p.add_argument("--maps", default=",".join(_shown(DEFAULT_ROOM.parent / f"{m}.yaml") for m in TABLE_ROOMS),
                   help="comma-separated room files (default: every shipped room)")
    p.add_argument("--genome", default=_shown(DEFAULT_GENOME), metavar="FILE")
    p.add_argument("--noises", default="none,mild,realistic", help="comma-separated noise presets")
    p.add_argument("--sensings", default=None,
                   help="comma-separated sensing modes (default: all of oracle, lidar, ir; see transfer --help)")
    p.add_argument("--estimator", type=_choice("--estimator", ESTIMATOR_NAMES), default="mcl",
                   help="how the honest robots localise (mcl, odometry)")
    p.add_argument("--episodes", type=positive("--episodes"), default=50)
    p.add_argument("--steps", type=positive("--steps"), default=200)
    p.add_argument("--seed", type=non_negative("--seed"), default=0)
    p.add_argument("--out", required=True, metavar="DIR", help="writes table.md and table.json")
    p.set_defaults(handler=_table, alpha=None, q_table=None)


def _table(args, argv) -> int:
    from tqdm import tqdm

    from discretizer.transfer import transfer
    from neuromod.io import write_atomic, write_json
    from robotsim.errors import RoomError
    from robotsim.room import load_room

    maps = [m.strip() for m in args.maps.split(",") if m.strip()]
    noises = _names(args.noises, NOISES, "--noises")
    known = _known(SENSINGS)
    sensings = _names(args.sensings, known, "--sensings") if args.sensings is not None else list(known)
    for m in maps:
        load_room(m)
    spec = _spec(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise RoomError("exists and is not a folder", str(out), "--out")
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    jobs = [(m, n, sn, online) for m in maps for n in noises for sn in sensings for online in (False, True)]
    controllers_done = set()
    for m, n, sn, online in tqdm(jobs, desc="transfer", unit="run", leave=False):
        # The classic controllers do not depend on the agent's sensing: run them once per room and noise.
        run_ctrl = not online and (m, n) not in controllers_done
        r = transfer(m, spec, episodes=args.episodes, steps=args.steps, seed=args.seed, noise=n,
                     learn_online=online, controllers=CONTROLLER_NAMES if run_ctrl else (), sensing=sn,
                     estimator=args.estimator)
        if run_ctrl:
            controllers_done.add((m, n))
        rows.append({k: r[k] for k in TABLE_KEYS} | {"grid": r["grid"]["coverage"], "physics": r["physics"]["coverage"],
                                                     "grid_dynamic": (r["grid_dynamic"] or {}).get("coverage"),
                                                     "time_s": r["physics"]["time_s"],
                                                     "controllers": {k: v["coverage"]
                                                                     for k, v in r["controllers"].items()}})
    table = table_markdown(rows)
    write_json(out / "table.json", {"command": ["robotsim", *argv], "seed": args.seed, "genome": args.genome,
                                    "estimator": args.estimator, "rows": rows})
    write_atomic(out / "table.md", table)
    print(table)
    return 0


def _room_name(path: str) -> str:
    """A shipped room by its place under assets/maps (ros/room), any other by its file name."""
    p = Path(path).resolve()
    maps = DEFAULT_ROOM.parent
    return p.relative_to(maps).with_suffix("").as_posix() if p.is_relative_to(maps) else p.stem


TABLE_KEYS = ("map", "noise", "sensing", "estimator", "learn_online", "transfer_ratio", "primitive_success_rate",
              "blocked", "mean_position_error_m", "localisation_error_mean_m", "localisation_error_p95_m",
              "belief_accuracy", "recoveries", "steps_in_wrong_cell", "wall_s")


def table_markdown(rows) -> str:
    lines = ["| room | noise | sensing | agent | grid cells cleaned | physics cells cleaned | transfer ratio "
             "| primitive success | localisation error mean / p95 | belief accuracy | recoveries | steps in wrong cell "
             "| bounce | boustrophedon | wall | spiral |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    ctrl_of = {(r["map"], r["noise"]): r["controllers"] for r in rows if r["controllers"]}
    for r in rows:
        c = ctrl_of.get((r["map"], r["noise"]), {})
        ratio = "n/a" if r["transfer_ratio"] is None else f"{r['transfer_ratio']:.3f}"
        ctrl = " | ".join(f"{c[k]:.3f}" if k in c else "" for k in ("bounce", "boustrophedon", "wall", "spiral"))
        sensing = r["sensing"] if r["sensing"] == "oracle" else f"{r['sensing']} ({r['estimator']})"
        lines.append(f"| {_room_name(r['map'])} | {r['noise']} | {sensing} | "
                     f"{'learning' if r['learn_online'] else 'frozen'} | "
                     f"{r['grid']:.3f} | {r['physics']:.3f} | {ratio} | {r['primitive_success_rate']:.3f} | "
                     f"{100 * r['localisation_error_mean_m']:.1f} / {100 * r['localisation_error_p95_m']:.1f} cm | "
                     f"{r['belief_accuracy']:.3f} | {r['recoveries']} | {r['steps_in_wrong_cell']} | {ctrl} |")
    return "\n".join(lines) + "\n"


def _names(text: str, known: tuple[str, ...], flag: str) -> list[str]:
    from robotsim.errors import RoomError

    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise RoomError(f"needs at least one of {', '.join(known)}", field=flag)
    for n in names:
        if n not in known:
            raise RoomError(f"unknown value {n!r} (choose from {', '.join(known)})", field=flag)
    return names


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
    if args.kidnap_at is not None and args.kidnap_at >= args.steps:
        raise RoomError(f"step {args.kidnap_at} is outside the run's {args.steps} steps (0..{args.steps - 1})",
                        field="--kidnap-at")
    if args.kidnap_at is not None and args.sensing == "oracle":
        raise RoomError("the oracle reads the true pose and cannot be kidnapped; use --sensing lidar or ir",
                        field="--kidnap-at")
    if args.record and not str(args.record).endswith(".npz"):
        raise RoomError("must end in .npz", args.record, "--record")
    if args.record and not Path(args.record).resolve().parent.is_dir():
        raise RoomError("its folder does not exist", args.record, "--record")
    out.mkdir(parents=True, exist_ok=True)
    video = AgentVideo(args.video, speedup=args.speedup) if args.video else None
    try:
        result = transfer(args.map, spec, episodes=args.episodes, steps=args.steps, seed=args.seed,
                          noise=args.noise, learn_online=args.learn_online, controllers=controllers,
                          video=video, q_table=q, sensing=args.sensing, estimator=args.estimator,
                          kidnap_at=args.kidnap_at, record=args.record)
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
             f"(train score {_score(r['train_score'])}), {r['steps']} steps, noise {r['noise']}, "
             f"sensing {_sensing(r)}, seed {r['seed']}",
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
    if r["sensing"] != "oracle":
        lines.append(f"localisation error {100 * r['localisation_error_mean_m']:.1f} cm mean, "
                     f"{100 * r['localisation_error_p95_m']:.1f} cm 95th percentile; belief accuracy "
                     f"{r['belief_accuracy']:.3f}; recoveries {r['recoveries']}; localiser updates "
                     f"{r['localiser_updates']}")
    k = r.get("kidnap")
    if k:
        back = k["recovered_after_primitives"]
        lines.append(f"kidnapped before step {k['step']}: " + (
            f"estimate back within {100 * k['within_m']:.0f} cm after {back} primitives" if back is not None
            else "the estimate never came back"))
    return "\n".join(lines)


def _sensing(r: dict) -> str:
    return "oracle (true pose and dirt: upper bound)" if r["sensing"] == "oracle" else (
        f"{r['sensing']} vacuum, {r['estimator']} localisation, own dirt belief")


def _transfer(args, argv) -> int:
    return _run(args, argv)


def _demo(args, argv) -> int:
    """A transfer with the shipped genome, room and video as defaults, then the oracle upper bound beside it."""
    from discretizer.transfer import transfer
    from neuromod.io import write_json

    code = _run(args, argv)
    if args.sensing == "oracle":
        return code
    oracle = transfer(args.map, _spec(args), episodes=args.episodes, steps=args.steps, seed=args.seed,
                      noise=args.noise, learn_online=args.learn_online, controllers=(), sensing="oracle")
    oracle["command"] = ["robotsim", *argv, "(oracle)"]
    write_json(Path(args.out) / "oracle.json", oracle)
    print(f"oracle upper bound (true pose and dirt, same seed): physics cells cleaned "
          f"{oracle['physics']['coverage']:.3f}, transfer ratio {_score(oracle['transfer_ratio'])}, "
          f"primitive success {oracle['primitive_success_rate']:.3f} -> {args.out}/oracle.json")
    return code
