"""Command line of the application layer: ``python -m discretizer`` / ``discretizer``.

It hosts the commands that need both the paper's model and the simulator:
``transfer``, ``transfer-table``, ``kidnap-table``, ``replay``, ``demo`` and
``bench`` (the bridge's speed). Building the parser imports only argparse and
the kit; the work imports neuromod, robotsim and the discretizer when a
command runs. Every input is checked before anything is written; bad input
becomes one line on stderr and exit code 2 (basekit.cli.run).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from basekit import argtypes
from basekit.cli import build, result_record, run
from basekit.errors import InputError
from discretizer.report import (
    MAPS_DIR,
    TABLE_KEYS,
    format_table,
    kidnap_markdown,
    same_time_markdown,
    score_text,
    table_markdown,
)

DEFAULT_GENOME = Path(__file__).resolve().parent.parent / "assets" / "genomes" / "best_obstacles30.json"
DEFAULT_ROOM = MAPS_DIR / "furnished.yaml"
CONTROLLER_NAMES = ("bounce", "spiral", "wall", "boustrophedon")
TABLE_ROOMS = ("empty_room", "room30_a", "room30_b", "room30_c", "furnished", "ros/room")
NOISES = ("none", "mild", "realistic")
# Owned by the modules that implement them; looked up only when a flag is parsed (registration stays light).
SENSINGS = "discretizer.sensing:SENSING_MODES"
HONEST_SENSINGS = "discretizer.sensing:HONEST_MODES"
ESTIMATOR_NAMES = "discretizer.localisation:ESTIMATORS"
MAX_TRIALS = 10_000  # kidnap trials per room


def _shown(path: Path) -> str:
    """A shipped asset's path as the user would type it from the checkout, else absolute."""
    rel = os.path.relpath(path)
    return path.as_posix() if rel.startswith("..") else rel


def _episodes_arg(p: argparse.ArgumentParser) -> None:
    from neuromod.training import MAX_EPISODES

    p.add_argument("--episodes", type=argtypes.positive(int, MAX_EPISODES, "training episodes per run"), default=50,
                   help="grid training episodes (default 50)")


def _agent_steps(low: int = 1):
    """Agent steps of a run: primitives in physics and steps per grid episode, so neuromod's limit on the latter."""
    from neuromod.training import MAX_STEPS

    return argtypes.number(int, low=low, high=MAX_STEPS, limit_reason="steps per run")


def _check_budget(args) -> None:
    """The grid training a transfer runs (episodes x steps) within neuromod's limits, before any work."""
    from neuromod.training import TrainConfig

    TrainConfig(episodes=args.episodes, steps=args.steps).validate("command line")


def _seed_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=argtypes.seed, default=0, help="random seed (default 0)")


def _common(p: argparse.ArgumentParser) -> None:
    _episodes_arg(p)
    p.add_argument("--steps", type=_agent_steps(), default=200, help="agent steps (primitives) per run (default 200)")
    _seed_arg(p)
    p.add_argument("--noise", choices=NOISES, default="none", help="physics noise preset")
    _sensing_flags(p)
    p.add_argument("--learn-online", action="store_true", help="keep learning during the evaluation runs")
    p.add_argument("--controllers", type=argtypes.name_list(CONTROLLER_NAMES, none_word="none"),
                   default=list(CONTROLLER_NAMES),
                   help="classic controllers to run beside the agent (comma-separated, or 'none')")
    p.add_argument("--video", type=argtypes.out_file(".mp4"), default=None, metavar="MP4",
                   help="also render the physics run to this H.264 file")
    p.add_argument("--speedup", type=argtypes.video_speedup, default=8.0,
                   help="simulated seconds per second of video (default 8)")


def _sensing_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sensing", type=_choice(SENSINGS), default="lidar",
                   help="what the robot senses: 'lidar' (default) or 'ir' (robot presets: body-frame ranges, "
                   "encoders, gyro, bumpers, dirt sensor; pose from the localiser, dirt from its own belief) or "
                   "'oracle' (true pose and dirt: the upper bound no real robot reaches)")
    p.add_argument("--estimator", type=_choice(ESTIMATOR_NAMES), default="mcl",
                   help="how an honest robot localises: 'mcl' (Monte Carlo localisation on the known map, default) "
                   "or 'odometry' (dead reckoning)")


def _known(owner: str) -> tuple[str, ...]:
    """The names a ``module:attribute`` owner holds."""
    import importlib

    module, attr = owner.split(":")
    return tuple(getattr(importlib.import_module(module), attr))


def _choice(owner: str):
    return argtypes.choice(lambda: _known(owner))


def _out_arg(p: argparse.ArgumentParser, help: str, default: str | None = None) -> None:
    p.add_argument("--out", type=argtypes.out_dir, required=default is None, default=default, metavar="DIR",
                   help=help)


def build_parser():
    parser, sub = build("discretizer", "The application layer: a grid-trained SARSA(lambda) agent driving the "
                        "simulated robot vacuum on what a real one senses.", _version())
    add_commands(sub)
    return parser


def _version() -> str:
    from neuromod import __version__

    return __version__


def main(argv: list[str] | None = None) -> int:
    return run(build_parser, argv)


def add_commands(sub) -> None:
    p = sub.add_parser("transfer", help="train on the grid version of a room, then run the agent on the grid "
                       "and in physics, beside the classic controllers",
                       description="Grid-to-physics transfer of a SARSA(lambda) agent (fixed or GRN-modulated).")
    p.add_argument("--map", type=argtypes.in_file, required=True, metavar="FILE",
                   help="room: a map YAML or a ROS map_server YAML")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--genome", type=argtypes.in_file, metavar="FILE",
                   help="evolved GRN genome JSON (assets/genomes/*.json)")
    g.add_argument("--alpha", type=argtypes.unit_float, help="fixed learning rate (with --gamma and --lam)")
    g.add_argument("--q-table", type=argtypes.in_file, metavar="NPZ",
                   help="a Q-table from `neuromod train` (key Q), instead of training")
    p.add_argument("--gamma", type=argtypes.unit_float, default=None)
    p.add_argument("--lam", type=argtypes.unit_float, default=None)
    _common(p)
    p.add_argument("--kidnap-at", type=_agent_steps(low=0), default=None, metavar="STEP",
                   help="before this step, carry the robot to a random free pose >= 1 m away without telling it")
    p.add_argument("--record", type=argtypes.out_file(".npz"), default=None, metavar="NPZ",
                   help="record the physics run's sensor log here (robotsim.sensorlog, docs/SENSORLOG.md)")
    p.add_argument("--robots", type=_robot_kinds, default=("agent",), metavar="N|KINDS",
                   help="robots in the room: a count of agents (1-4), or one kind per robot, 'agent' or a classic "
                   "controller (e.g. agent,agent,bounce); several share the room on one clock (docs/BRIDGE.md)")
    p.add_argument("--starts", type=_start_cells, default=None, metavar="R,C;R,C..",
                   help="with several robots: each robot's start cell (default: robotsim's start rule)")
    p.add_argument("--share-dirt-map", action="store_true", help="with several robots: one dirt belief for all")
    p.add_argument("--share-q", action="store_true", help="with several robots: one Q-table for all agents")
    _out_arg(p, "output folder (result.json, coverage.png)")
    p.set_defaults(handler=_run)

    p = sub.add_parser("demo", help="the main job: a shipped evolved GRN trained on the grid version of the "
                       "furnished room, run on the lidar vacuum with realistic noise (on video), beside the "
                       "classic controllers and the oracle upper bound")
    p.add_argument("--map", type=argtypes.in_file, default=_shown(DEFAULT_ROOM), metavar="FILE")
    p.add_argument("--genome", type=argtypes.in_file, default=_shown(DEFAULT_GENOME), metavar="FILE")
    _common(p)
    p.set_defaults(video=Path("videos/demo.mp4"), noise="realistic", sensing="lidar")
    _out_arg(p, "output folder (default runs/demo)", default="runs/demo")
    p.set_defaults(handler=_demo, q_table=None, alpha=None, gamma=None, lam=None, kidnap_at=None, record=None,
                   robots=("agent",), starts=None, share_dirt_map=False, share_q=False)

    _add_table(sub)
    _add_kidnap_table(sub)
    _add_replay(sub)
    _add_bench(sub)
    from discretizer.cli_study import add_study

    add_study(sub)


def _add_kidnap_table(sub) -> None:
    p = sub.add_parser("kidnap-table", help="kidnapped-robot trials: how many primitives each room's localiser "
                       "needs to find the robot again (docs/BRIDGE.md)")
    _maps_arg(p)
    p.add_argument("--trials", type=argtypes.positive(int, MAX_TRIALS, "trials per room"), default=10,
                   help="seeded trials per room (seeds 0..N-1)")
    p.add_argument("--noise", choices=NOISES, default="realistic")
    p.add_argument("--sensing", type=_choice(HONEST_SENSINGS), default="lidar")
    p.add_argument("--steps", type=_agent_steps(), default=30, help="primitives per trial")
    p.add_argument("--kidnap-at", type=_agent_steps(low=0), default=8, metavar="STEP")
    p.add_argument("--within", type=_agent_steps(), default=10,
                   help="a trial succeeds when the estimate is back within 5 cm after at most this many primitives")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _out_arg(p, "writes kidnap.md and kidnap.json")
    p.set_defaults(handler=_kidnap_table)


def _maps_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--maps", type=argtypes.name_list(),
                   default=[_shown(DEFAULT_ROOM.parent / f"{m}.yaml") for m in TABLE_ROOMS],
                   help="comma-separated room files (default: the six rooms of the transfer table in docs/BRIDGE.md)")


def _kidnap_table(args) -> int:
    from tqdm import tqdm

    from basekit.atomic import write_atomic, write_json
    from discretizer.transfer import AgentSpec, transfer

    maps = args.maps
    for m in maps:
        _check_room(m)
    if args.kidnap_at >= args.steps:
        raise InputError(f"step {args.kidnap_at} is outside the run's {args.steps} steps", field="--kidnap-at")
    out = args.out
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    spec = AgentSpec(params=(1.0, 0.1, 1.0))  # the agent only has to keep the robot moving
    rows = []
    for m in tqdm(maps, desc="rooms", leave=False, disable=args.quiet):
        trials = []
        for seed in range(args.trials):
            r = transfer(m, spec, episodes=3, steps=args.steps, seed=seed, noise=args.noise, sensing=args.sensing,
                         controllers=(), kidnap_at=args.kidnap_at)
            trials.append(r["kidnap"] | {"seed": seed, "recoveries": r["recoveries"]})
        back = [t["recovered_after_primitives"] for t in trials]
        rows.append({"map": m, "trials": trials, "recovered": sum(1 for b in back if b is not None and
                                                                   b <= args.within),
                     "primitives_to_recover": back})
    table = kidnap_markdown(rows, args.within, args.trials)
    config = {"maps": maps, "trials": args.trials, "noise": args.noise, "sensing": args.sensing, "steps": args.steps,
              "kidnap_at": args.kidnap_at, "within": args.within}
    write_json(out / "kidnap.json", result_record(args, version=_version(), config=config,
                                                  seed=list(range(args.trials)), wall_s=time.perf_counter() - t0,
                                                  rows=rows))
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
    p.add_argument("--log", type=argtypes.in_file, required=True, metavar="NPZ",
                   help="a sensor log written by transfer --record")
    p.add_argument("--q-table", type=argtypes.in_file, metavar="NPZ", default=None,
                   help="the Q-table, if the run was recorded with one")
    p.add_argument("--localiser-only", action="store_true", help="run only the localiser, open loop")
    p.add_argument("--estimator", type=_choice(ESTIMATOR_NAMES), default="mcl",
                   help="with --localiser-only: which localiser (mcl, odometry)")
    _out_arg(p, "writes replay.json (and track.csv)")
    p.set_defaults(handler=_replay)


def _replay(args) -> int:
    from basekit.atomic import write_atomic, write_json
    from discretizer.replay import replay_agent, replay_localiser
    from robotsim.sensorlog import load_log

    t0 = time.perf_counter()
    log = load_log(args.log)  # a bad log fails here, before anything is written
    q = _load_q(args.q_table) if args.q_table else None
    out = args.out
    if args.localiser_only:
        track = replay_localiser(args.log, estimator=args.estimator)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "track.csv", "t,x,y,theta\n" + "".join(f"{t:.4f},{x:.5f},{y:.5f},{th:.5f}\n"
                                                                   for t, x, y, th in track))
        result = {"log": str(args.log), "estimator": args.estimator, "ticks": len(track) - 1,
                  "final_estimate": [float(v) for v in track[-1, 1:]]}
    else:
        result = replay_agent(args.log, q_table=q)
        out.mkdir(parents=True, exist_ok=True)
    config = {"log": str(args.log), "q_table": None if args.q_table is None else str(args.q_table),
              "localiser_only": args.localiser_only, "estimator": args.estimator}
    write_json(out / "replay.json", result_record(args, version=_version(), config=config,
                                                  seed=log.meta.get("seed"), wall_s=time.perf_counter() - t0,
                                                  **{k: v for k, v in result.items() if k != "seed"}))
    if args.localiser_only:
        print(f"{args.log}: {result['ticks']} ticks, final estimate {result['final_estimate']} -> {out}/track.csv")
    else:
        print(f"{args.log}: replayed {result['steps']} steps strictly (every command as recorded), "
              f"reward {result['reward']:g} -> {out}/replay.json")
    return 0


def _add_table(sub) -> None:
    p = sub.add_parser("transfer-table", help="transfer on several rooms and noise presets, frozen and learning "
                       "online: one Markdown table (docs/BRIDGE.md)")
    _maps_arg(p)
    p.add_argument("--genome", type=argtypes.in_file, default=_shown(DEFAULT_GENOME), metavar="FILE")
    p.add_argument("--noises", type=argtypes.name_list(NOISES), default=list(NOISES),
                   help="comma-separated noise presets (default none,mild,realistic)")
    p.add_argument("--sensings", type=argtypes.name_list(lambda: _known(SENSINGS)), default=None,
                   help="comma-separated sensing modes (default: all of oracle, lidar, ir; see transfer --help)")
    p.add_argument("--estimator", type=_choice(ESTIMATOR_NAMES), default="mcl",
                   help="how the honest robots localise (mcl, odometry)")
    _episodes_arg(p)
    p.add_argument("--steps", type=_agent_steps(), default=200, help="agent steps (primitives) per run (default 200)")
    _seed_arg(p)
    p.add_argument("--robots", type=argtypes.number_list(_robot_count), default=(1,), metavar="N,..",
                   help="room sizes (1-4 robots) to compare in the same time as the lone frozen agent, dirt maps "
                   "apart and shared: rows of a second table (default 1: none)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _out_arg(p, "writes table.md and table.json")
    p.set_defaults(handler=_table, alpha=None, q_table=None)


def _table(args) -> int:
    from tqdm import tqdm

    from basekit.atomic import write_atomic, write_json
    from discretizer.fleet import same_time_rows
    from discretizer.transfer import transfer

    maps = args.maps
    noises = args.noises
    sensings = args.sensings if args.sensings is not None else list(_known(SENSINGS))
    _check_budget(args)
    for m in maps:
        _check_room(m, max(args.robots))
    spec = _spec(args)
    out = args.out
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    rows, fleet_rows = [], []
    counts = sorted(set(args.robots))
    jobs = [(m, n, sn, online) for m in maps for n in noises for sn in sensings for online in (False, True)]
    controllers_done = set()
    for m, n, sn, online in tqdm(jobs, desc="transfer", unit="run", leave=False, disable=args.quiet):
        # The classic controllers do not depend on the agent's sensing: run them once per room and noise.
        run_ctrl = not online and (m, n) not in controllers_done
        r = transfer(m, spec, episodes=args.episodes, steps=args.steps, seed=args.seed, noise=n,
                     learn_online=online, controllers=CONTROLLER_NAMES if run_ctrl else (), sensing=sn,
                     estimator=args.estimator)
        if run_ctrl:
            controllers_done.add((m, n))
        if not online and counts != [1]:
            fleet_rows += same_time_rows(r, spec, counts, args.episodes, args.steps)
        rows.append({k: r[k] for k in TABLE_KEYS} | {"grid": r["grid"]["coverage"], "physics": r["physics"]["coverage"],
                                                     "grid_dynamic": (r["grid_dynamic"] or {}).get("coverage"),
                                                     "time_s": r["physics"]["time_s"],
                                                     "controllers": {k: v["coverage"]
                                                                     for k, v in r["controllers"].items()}})
    table = table_markdown(rows)
    if fleet_rows:
        table += "\nSeveral vacuums, in the lone frozen agent's time:\n\n" + same_time_markdown(fleet_rows)
    config = {"maps": maps, "genome": str(args.genome), "noises": noises, "sensings": sensings,
              "estimator": args.estimator, "episodes": args.episodes, "steps": args.steps, "robots": counts}
    write_json(out / "table.json", result_record(args, version=_version(), config=config, seed=args.seed,
                                                 wall_s=time.perf_counter() - t0, genome=str(args.genome),
                                                 estimator=args.estimator, rows=rows, fleet_rows=fleet_rows))
    write_atomic(out / "table.md", table)
    print(table)
    return 0


def _spec(args):
    from discretizer.transfer import AgentSpec

    if args.genome:
        from neuromod.grn import Genome

        return AgentSpec(genome=Genome.from_json(args.genome))
    if args.q_table:
        return None
    if args.gamma is None or args.lam is None:
        raise InputError("--alpha needs --gamma and --lam too", field="--alpha")
    return AgentSpec(params=(args.alpha, args.gamma, args.lam))


def _load_q(path):
    from neuromod.io import load_q_table

    return load_q_table(path, "--q-table")


def _transfer_config(args) -> dict:
    """The resolved inputs of one transfer, as its result record's ``config``."""
    return {"map": str(args.map), "genome": None if args.genome is None else str(args.genome),
            "q_table": None if args.q_table is None else str(args.q_table),
            "params": None if args.alpha is None else [args.alpha, args.gamma, args.lam],
            "episodes": args.episodes, "steps": args.steps, "noise": args.noise, "sensing": args.sensing,
            "estimator": args.estimator, "learn_online": args.learn_online, "controllers": list(args.controllers),
            "kidnap_at": args.kidnap_at, "video": None if args.video is None else str(args.video),
            "speedup": args.speedup, "record": None if args.record is None else str(args.record)}


def _record_of(args, result: dict, **extra) -> dict:
    rest = {k: v for k, v in result.items() if k not in ("seed", "wall_s")}
    return result_record(args, version=_version(), config=_transfer_config(args), seed=result["seed"],
                         wall_s=result["wall_s"], **rest, **extra)


def _run(args) -> int:
    from basekit.atomic import write_json
    from discretizer.plots import coverage_figure
    from discretizer.transfer import transfer
    from discretizer.video import AgentVideo

    t0 = time.perf_counter()
    _check_budget(args)
    _check_room(args.map, len(args.robots), args.starts)  # a bad room fails here, before anything is written
    spec = _spec(args)
    q = _load_q(args.q_table) if args.q_table else None
    if args.kidnap_at is not None and args.kidnap_at >= args.steps:
        raise InputError(f"step {args.kidnap_at} is outside the run's {args.steps} steps (0..{args.steps - 1})",
                         field="--kidnap-at")
    if args.kidnap_at is not None and args.sensing == "oracle":
        raise InputError("the oracle reads the true pose and cannot be kidnapped; use --sensing lidar or ir",
                         field="--kidnap-at")
    out = args.out
    if len(args.robots) > 1 or args.starts is not None:
        return _run_fleet(args, spec, q, t0)
    out.mkdir(parents=True, exist_ok=True)
    video = AgentVideo(str(args.video), speedup=args.speedup) if args.video else None
    try:
        result = transfer(str(args.map), spec, episodes=args.episodes, steps=args.steps, seed=args.seed,
                          noise=args.noise, learn_online=args.learn_online, controllers=tuple(args.controllers),
                          video=video, q_table=q, sensing=args.sensing, estimator=args.estimator,
                          kidnap_at=args.kidnap_at, record=None if args.record is None else str(args.record))
    except ValueError as err:  # a room with no cell for the robot, a start cell that is obstructed
        raise InputError(str(err)) from None
    record = _record_of(args, result, video=None if args.video is None else str(args.video))
    write_json(out / "result.json", record)
    coverage_figure(record, out / "coverage.png")
    print(format_table(record))
    where = f"{out}/result.json, {out}/coverage.png" + (f", {args.video}" if args.video else "")
    print(f"{time.perf_counter() - t0:.1f} s wall -> {where}")
    return 0


def _robot_count(text: str) -> int:
    """A number of robots a room holds (1 to ``basekit.fleet.MAX_ROBOTS``)."""
    from basekit.fleet import MAX_ROBOTS

    return argtypes.number(int, low=1, high=MAX_ROBOTS, limit_reason="robots a room holds")(text)


def _robot_kinds(text: str) -> tuple[str, ...]:
    """``--robots``: a count of agents, or one kind per robot ('agent' or a classic controller), with an agent."""
    from discretizer.fleet import AGENT

    if text.strip().isdigit():
        return (AGENT,) * _robot_count(text)
    kinds = tuple(argtypes.name_list((AGENT, *CONTROLLER_NAMES))(text))
    _robot_count(str(len(kinds)))
    if AGENT not in kinds:
        raise argparse.ArgumentTypeError(f"needs at least one 'agent', got {text!r}")
    return kinds


def _start_cells(text: str) -> list[tuple[int, int]]:
    """``--starts``: distinct (row, col) cells, 'row,col' separated by ';' (two robots on one cell overlap)."""
    try:
        cells = [tuple(int(v) for v in part.split(",")) for part in text.split(";")]
    except ValueError:
        cells = []
    if not cells or any(len(c) != 2 for c in cells):
        raise argparse.ArgumentTypeError(f"needs cells 'row,col' separated by ';', got {text!r}")
    from basekit.cells import GRID_SIZE

    for i, c in enumerate(cells):
        if not all(0 <= v < GRID_SIZE for v in c):
            raise argparse.ArgumentTypeError(f"robot {i}'s cell {c} is outside the {GRID_SIZE}x{GRID_SIZE} grid "
                                             f"(rows and columns 0..{GRID_SIZE - 1})")
    for i, c in enumerate(cells):
        if c in cells[:i]:
            raise argparse.ArgumentTypeError(f"robot {i} would start on robot {cells.index(c)}'s cell {c}: "
                                             "the bodies overlap")
    return cells


def _check_room(path, robots: int = 1, starts=None) -> None:
    """Before anything runs: the room loads and the robot fits it (its start, a free cell of its grid version), and
    so do ``robots`` robots (the ``starts`` cells, each free, or else the start rule's)."""
    from discretizer.fleet import fleet_start_cells
    from discretizer.transfer import room_setting
    from robotsim import RobotConfig

    room, grid_map, start = room_setting(str(path))
    if starts is not None:
        for i, cell in enumerate(starts):
            if grid_map.obstacles[cell]:
                raise InputError(f"robot {i}'s start cell {cell} is obstructed for the robot in {room.source}",
                                 field="--starts")
    elif robots > 1:
        fleet_start_cells(room, grid_map.obstacles, RobotConfig().radius, robots, start)


def _run_fleet(args, spec, q, t0) -> int:
    """``transfer`` with several robots in the room (discretizer.fleet.fleet_transfer)."""
    from basekit.atomic import write_json
    from discretizer.fleet import fleet_transfer
    from discretizer.video import FleetVideo

    kinds = args.robots
    if args.kidnap_at is not None or args.record is not None:
        raise InputError("are for one robot; leave them out with --robots", field="--kidnap-at/--record")
    if args.starts is not None and len(args.starts) != len(kinds):
        raise InputError(f"{len(args.starts)} start cells for {len(kinds)} robots", field="--starts")
    args.out.mkdir(parents=True, exist_ok=True)
    video = FleetVideo(str(args.video), speedup=args.speedup) if args.video else None
    try:
        result = fleet_transfer(str(args.map), spec, kinds, episodes=args.episodes, steps=args.steps,
                                seed=args.seed, noise=args.noise, learn_online=args.learn_online,
                                sensing=args.sensing, estimator=args.estimator, share_q=args.share_q,
                                share_dirt_map=args.share_dirt_map, q_table=q, video=video, start_cells=args.starts)
    except ValueError as err:  # a start cell that is obstructed
        raise InputError(str(err)) from None
    config = {**_transfer_config(args), "robots": list(kinds), "starts": args.starts,
              "share_dirt_map": args.share_dirt_map, "share_q": args.share_q}
    rest = {k: v for k, v in result.items() if k not in ("seed", "wall_s")}
    write_json(args.out / "result.json", result_record(args, version=_version(), config=config, seed=args.seed,
                                                       wall_s=result["wall_s"], **rest))
    robots = ", ".join(f"robot {i} ({r['kind']}) {r['coverage']:.3f}" for i, r in enumerate(result["robots"]))
    print(f"{len(kinds)} robots, {result['time_s']:.0f} s: floor covered {result['coverage']:.3f} ({robots}); "
          f"cells cleaned {result['cell_coverage']:.3f}; redundancy {result['redundancy']:.3f}; "
          f"robot collisions {result['collisions']}")
    where = f"{args.out}/result.json" + (f", {args.video}" if args.video else "")
    print(f"{time.perf_counter() - t0:.1f} s wall -> {where}")
    return 0


def _demo(args) -> int:
    """A transfer with the shipped genome, room and video as defaults, then the oracle upper bound beside it."""
    from basekit.atomic import write_json
    from discretizer.transfer import transfer

    code = _run(args)
    if args.sensing == "oracle":
        return code
    oracle = transfer(str(args.map), _spec(args), episodes=args.episodes, steps=args.steps, seed=args.seed,
                      noise=args.noise, learn_online=args.learn_online, controllers=(), sensing="oracle")
    write_json(args.out / "oracle.json", _record_of(args, oracle, upper_bound="oracle: true pose and dirt"))
    print(f"oracle upper bound (true pose and dirt, same seed): physics cells cleaned "
          f"{oracle['physics']['coverage']:.3f}, transfer ratio {score_text(oracle['transfer_ratio'])}, "
          f"primitive success {oracle['primitive_success_rate']:.3f} -> {args.out}/oracle.json")
    from discretizer.study import small_study_pointer

    print(small_study_pointer())
    return code


def _add_bench(sub) -> None:
    p = sub.add_parser("bench", help="the bridge's speed: motion primitives per second (oracle and lidar vacuum), "
                       "the localiser against its reference, beside a same-run physics reference",
                       description="Best of --repeats episodes of random primitives in the furnished room: the "
                       "oracle and the honest lidar vacuum, each without noise and under the realistic preset; "
                       "the localiser's weighting kernel against its plain-Python reference; and, as a same-run "
                       "reference for this machine's speed, the simulator's physics real-time factor.")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    from discretizer.bench import REPEATS

    p.add_argument("--repeats", type=argtypes.bench_repeats, default=REPEATS,
                   help=f"timed runs, best kept (default {REPEATS})")
    p.add_argument("--seconds", type=argtypes.positive(float, 3600.0, "simulated seconds of the physics reference"),
                   default=60.0, help="simulated seconds of the physics reference run (default 60)")
    p.set_defaults(handler=_bench)


def _bench(args) -> int:
    from discretizer.bench import primitive_figures
    from robotsim.bench import bench_room, time_physics

    figures = primitive_figures(repeats=args.repeats)
    physics_wall, _ = time_physics(bench_room(), args.seconds, args.repeats)
    figures.update({"physics_reference_sim_s": args.seconds, "physics_reference_wall_s": physics_wall,
                    "physics_reference_realtime_factor": args.seconds / physics_wall})
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    print(f"bridge:    {figures['primitive_episode_steps']} motion primitives ({figures['primitive_sim_s']:.0f} "
          f"simulated s) in {figures['primitive_episode_cpu_s']:.3f} CPU s -> primitives_per_s "
          f"{figures['primitives_per_s']:.0f} (oracle)")
    same = figures["lidar_vs_oracle_same_noise"]
    print(f"           the lidar vacuum (realistic noise, MCL, own dirt belief): primitives_per_s_lidar "
          f"{figures['primitives_per_s_lidar']:.0f} -> {figures['lidar_vs_oracle']:.2f}x the oracle; at equal "
          f"noise {same['none']:.2f}x (none), {same['realistic']:.2f}x (realistic)")
    print(f"localiser: {figures['localiser_particles']} particles x {figures['localiser_beams']} beams, "
          f"localiser_updates_per_s {figures['localiser_updates_per_s']:.0f} against the plain-Python "
          f"reference's {figures['localiser_reference_updates_per_s']:.1f} -> {figures['localiser_speedup']:.0f}x")
    print(f"physics reference (same run): {args.seconds:g} simulated s with the bounce controller in "
          f"{physics_wall:.3f} s -> realtime_factor {figures['physics_reference_realtime_factor']:.0f}x")
    return 0
