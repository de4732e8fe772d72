"""Command line of the application layer: ``python -m discretizer`` / ``discretizer``.

It hosts the commands that need both the paper's model and the simulator:
``transfer``, ``transfer-table``, ``kidnap-table``, ``replay``, ``demo`` and
``bench`` (the bridge's speed). Building the parser imports only argparse and
the kit; the work imports neuromod, robotsim and the discretizer when a
command runs. Every input is checked before anything is written; bad input
becomes one line on stderr and exit code 2 (basekit.cli_kit.run).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

from basekit import argtypes
from basekit.assets import shown
from basekit.cli_kit import build, result_record, run
from basekit.errors import InputError
from basekit.flags import add_config_args, add_out_arg, add_pool_args, add_quiet_arg, add_seed_arg, config_from_args
from discretizer.app.bag_cli import add_bag_command, add_record_bag_flag, add_replay_bag_flags, bag_recorder
from discretizer.app.report import (
    MAPS_DIR,
    TABLE_KEYS,
    format_table,
    kidnap_markdown,
    same_time_markdown,
    score_text,
    standing_text,
    table_markdown,
)
from discretizer.transfer_config import (
    AGENT_FIELDS,
    ESTIMATORS,
    HONEST_SENSINGS,
    NOISES,
    SENSINGS,
    TransferConfig,
    choice_of,
    episodes_type,
    flag_help,
    names_from,
    names_of,
    preset,
    robot_count,
    step_type,
    steps_type,
)

TABLE_ROOMS = ("empty_room", "room30_a", "room30_b", "room30_c", "furnished", "ros/room")
MAX_TRIALS = 10_000  # kidnap trials per room
AGENT_FLAGS = AGENT_FIELDS  # one of them names the agent
# The transfer flags demo leaves to their preset values.
ONE_ROBOT_DEMO = ("alpha", "gamma", "lam", "q_table", "team_q_tables", "kidnap_at", "record", "robots", "starts",
                  "share_dirt_map", "share_q", "share_targets", "train_together")


def build_parser():
    parser, sub = build("discretizer", "The application layer: a grid-trained SARSA(lambda) agent driving the "
                        "simulated robot vacuum on what a real one senses.", _version())
    add_commands(sub)
    return parser


def _version() -> str:
    from basekit.version import __version__

    return __version__


def main(argv: list[str] | None = None) -> int:
    return run(build_parser, argv)


def add_commands(sub) -> None:
    p = sub.add_parser("transfer", help="train on the grid version of a room, then run the agent on the grid "
                       "and in physics, beside the classic controllers",
                       description="Grid-to-physics transfer of a SARSA(lambda) agent (fixed or GRN-modulated). "
                       "Its flags are the fields of discretizer.transfer_config.TransferConfig.")
    agent = p.add_mutually_exclusive_group(required=True)
    add_config_args(p, TransferConfig, required=("map",), groups={name: agent for name in AGENT_FLAGS})
    add_record_bag_flag(p)
    add_out_arg(p, "output folder (result.json, coverage.png)")
    p.set_defaults(handler=_run)

    demo = preset("demo")
    p = sub.add_parser("demo", help="the main job: a shipped evolved GRN trained on the grid version of the "
                       "furnished room, run on the lidar vacuum with realistic noise (on video), beside the "
                       "classic controllers and the oracle upper bound",
                       description="The transfer preset 'demo' (discretizer.transfer_config.preset), then the same "
                       "agent with the oracle's true pose and dirt, as the upper bound.")
    add_config_args(p, TransferConfig, defaults=vars(demo), skip=ONE_ROBOT_DEMO)
    add_out_arg(p, "output folder (default runs/demo)", default="runs/demo")
    p.set_defaults(handler=_demo, preset=demo)
    add_record_bag_flag(p)

    _add_table(sub)
    _add_kidnap_table(sub)
    _add_replay(sub)
    add_bag_command(sub)
    _add_bench(sub)
    from discretizer.app.cli_study import add_study

    add_study(sub)


def _add_kidnap_table(sub) -> None:
    p = sub.add_parser("kidnap-table", help="kidnapped-robot trials: how many primitives each room's localiser "
                       "needs to find the robot again (docs/BRIDGE.md)")
    _maps_arg(p)
    p.add_argument("--trials", type=argtypes.positive(int, MAX_TRIALS, "trials per room"), default=10,
                   help="seeded trials per room (seeds 0..N-1)")
    p.add_argument("--noise", type=choice_of(NOISES), default="realistic", help="physics noise preset")
    p.add_argument("--sensing", type=choice_of(HONEST_SENSINGS), default="lidar")
    p.add_argument("--steps", type=steps_type, default=30, help="primitives per trial")
    p.add_argument("--kidnap-at", type=step_type, default=8, metavar="STEP")
    p.add_argument("--within", type=steps_type, default=10,
                   help="a trial succeeds when the estimate is back within 5 cm after at most this many primitives")
    for name in KIDNAP_FEATURES:  # the localiser's and the loop's switches, as transfer has them
        p.add_argument("--" + name.replace("_", "-"), action="store_true", help=flag_help(name))
    add_quiet_arg(p)
    add_out_arg(p, "writes kidnap.md and kidnap.json")
    p.set_defaults(handler=_kidnap_table)


def _maps_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--maps", type=argtypes.name_list(),
                   default=[shown(MAPS_DIR / f"{m}.yaml") for m in TABLE_ROOMS],
                   help="comma-separated room files (default: the six rooms of the transfer table in docs/BRIDGE.md)")


KIDNAP_AGENT = {"alpha": 1.0, "gamma": 0.1, "lam": 1.0, "episodes": 3}  # the agent only has to keep the robot moving
KIDNAP_FEATURES = ("beam_skip", "short_readings", "live_obstacles", "recentre")


def _kidnap_table(args) -> int:
    from basekit.atomic import write_atomic, write_json
    from basekit.progress import progress
    from discretizer.app.transfer import transfer
    from discretizer.prepare import PrepareCache, prepare

    maps = args.maps
    cache = PrepareCache()  # each room loaded and rasterised once; each trial's seed trains its own agent
    for m in maps:
        _setting(m, cache)
    if args.kidnap_at >= args.steps:
        raise InputError(f"step {args.kidnap_at} is outside the run's {args.steps} steps", field="--kidnap-at")
    out = args.out
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    base = TransferConfig(**KIDNAP_AGENT, steps=args.steps, noise=args.noise, sensing=args.sensing, controllers=(),
                          kidnap_at=args.kidnap_at, **{name: getattr(args, name) for name in KIDNAP_FEATURES})
    rows = []
    for m in progress(maps, desc="rooms", unit="room", quiet=args.quiet):
        trials = []
        for seed in range(args.trials):
            config = replace(base, map=m, seed=seed)
            r = transfer(config, prepare(config, cache=cache))
            trials.append(r["kidnap"] | {"seed": seed, "recoveries": r["recoveries"]})
        back = [t["recovered_after_primitives"] for t in trials]
        rows.append({"map": m, "trials": trials, "recovered": sum(1 for b in back if b is not None and
                                                                   b <= args.within),
                     "primitives_to_recover": back})
    table = kidnap_markdown(rows, args.within, args.trials)
    config = {"maps": maps, "trials": args.trials, "noise": args.noise, "sensing": args.sensing, "steps": args.steps,
              "kidnap_at": args.kidnap_at, "within": args.within,
              **{name: getattr(args, name) for name in KIDNAP_FEATURES}}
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
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--log", type=argtypes.in_file, metavar="NPZ", help="a sensor log written by transfer --record")
    src.add_argument("--bag", type=argtypes.in_file, metavar="DIR_OR_FILE",
                     help="a ROS 2 bag (rosbag2 folder, .mcap or .db3 file; ROS 1 .bag too): the localiser runs open "
                     "loop over its LaserScan and Odometry (+ Imu), on --map; implies --localiser-only")
    p.add_argument("--q-table", type=argtypes.in_file, metavar="NPZ", default=None,
                   help="the Q-table, if the run was recorded with one")
    p.add_argument("--localiser-only", action="store_true", help="run only the localiser, open loop")
    p.add_argument("--estimator", type=choice_of(ESTIMATORS), default="mcl",
                   help="with --localiser-only: which localiser (mcl, odometry)")
    add_replay_bag_flags(p)
    add_out_arg(p, "writes replay.json (and track.csv)")
    p.set_defaults(handler=_replay)


def _replay(args) -> int:
    from basekit.atomic import write_atomic, write_json
    from discretizer.app.replay import replay_agent, replay_localiser
    from robotsim.sensorlog import load_log

    if args.bag is not None:
        from discretizer.app.bag_cli import replay_bag_command

        return replay_bag_command(args, _version())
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
                       "online: one Markdown table (docs/BRIDGE.md)",
                       description="Every room x noise x sensing, frozen and learning online; each room's agent is "
                       "trained once and every run in the room reuses it. The rows are identical for any --workers "
                       "or --scheduler.")
    _maps_arg(p)
    p.add_argument("--genome", type=argtypes.in_file, default=shown(preset("demo").genome), metavar="FILE")
    p.add_argument("--noises", type=names_from(NOISES), default=None,
                   help="comma-separated noise presets (default: all of robotsim.noise.NOISE_PRESETS)")
    p.add_argument("--sensings", type=names_from(SENSINGS), default=None,
                   help="comma-separated sensing modes (default: all of oracle, lidar, ir; see transfer --help)")
    p.add_argument("--estimator", type=choice_of(ESTIMATORS), default="mcl",
                   help="how the honest robots localise (mcl, odometry)")
    p.add_argument("--episodes", type=episodes_type, default=50, help="grid training episodes (default 50)")
    p.add_argument("--steps", type=steps_type, default=200, help="agent steps (primitives) per run (default 200)")
    add_seed_arg(p)
    p.add_argument("--robots", type=argtypes.number_list(robot_count), default=(1,), metavar="N,..",
                   help="room sizes (1-4 robots) to compare in the same time as the lone frozen agent, dirt maps "
                   "apart and shared: rows of a second table (default 1: none)")
    p.add_argument("--share-targets", action="store_true",
                   help="the fleet rows also with shared targets: " + flag_help("share_targets"))
    add_pool_args(p)
    add_out_arg(p, "writes table.md and table.json")
    p.set_defaults(handler=_table)


def table_jobs(maps, noises, sensings, base: TransferConfig) -> list[TransferConfig]:
    """transfer-table's runs in table order: room x noise x sensing x (frozen, learning online). The classic
    controllers do not depend on the agent's sensing: they run once per room and noise, beside its first frozen run."""
    from discretizer.controller_registry import classic_names

    jobs, controllers_done = [], set()
    for m in maps:
        for n in noises:
            for sn in sensings:
                for online in (False, True):
                    run_ctrl = not online and (m, n) not in controllers_done
                    controllers_done.add((m, n)) if run_ctrl else None
                    jobs.append(replace(base, map=m, noise=n, sensing=sn, learn_online=online,
                                        controllers=classic_names() if run_ctrl else ()))
    return jobs


def table_row(task) -> tuple[dict, list[dict]]:
    """One transfer-table run (a worker's job): ``(config, prepared, counts, share_targets)`` -> its row and its
    fleet rows."""
    from discretizer.app.fleet_transfer import same_time_rows
    from discretizer.app.transfer import transfer

    config, prepared, counts, share_targets = task
    r = transfer(config, prepared)
    fleet_rows = (same_time_rows(r, config, counts, prepared, share_targets)
                  if not config.learn_online and counts != [1] else [])
    row = {k: r[k] for k in TABLE_KEYS} | {
        "grid_cell_coverage": r["grid"]["cell_coverage"], "physics_cell_coverage": r["physics"]["cell_coverage"],
        "grid_dynamic_cell_coverage": (r["grid_dynamic"] or {}).get("cell_coverage"), "time_s": r["physics"]["time_s"],
        "controllers_cell_coverage": {k: v["cell_coverage"] for k, v in r["controllers"].items()}}
    return row, fleet_rows


def _table(args) -> int:
    from basekit.atomic import write_atomic, write_json
    from discretizer.prepare import PrepareCache, prepare
    from neuromod.parallel import executor, run_ordered

    maps = args.maps
    noises, sensings = _noises_of(args), _sensings_of(args)
    base = TransferConfig(genome=str(args.genome), episodes=args.episodes, steps=args.steps, seed=args.seed,
                          estimator=args.estimator)
    cache = PrepareCache()
    for m in maps:
        replace(base, map=m).validate()
        _check_fit(_setting(m, cache), max(args.robots))
    if args.share_targets and max(args.robots) < 2:  # they are shared over the fleet rows' shared dirt map
        raise InputError("teammates' targets are shared in the fleet rows; add --robots N (N >= 2)", "command line",
                         "--share-targets")
    spec = base.agent_spec()
    out = args.out
    t0 = time.perf_counter()
    counts = sorted(set(args.robots))
    # Each room's agent trained once, here; every run in the room (and its fleet rows) is handed it.
    prepared = {m: prepare(replace(base, map=m), spec=spec, cache=cache) for m in maps}
    jobs = table_jobs(maps, noises, sensings, base)
    with executor(args.workers, args.scheduler) as pool:
        out.mkdir(parents=True, exist_ok=True)
        results = run_ordered(pool, table_row, [(job, prepared[job.map], counts, args.share_targets) for job in jobs],
                              desc="transfer",
                              chunksize=1, progress=not args.quiet)
    rows = [row for row, _ in results]
    fleet_rows = [f for _, fleet in results for f in fleet]
    table = table_markdown(rows)
    if fleet_rows:
        table += "\nSeveral vacuums, in the lone frozen agent's time:\n\n" + same_time_markdown(fleet_rows)
    config = {"maps": maps, "genome": str(args.genome), "noises": noises, "sensings": sensings,
              "estimator": args.estimator, "episodes": args.episodes, "steps": args.steps, "robots": counts,
              "share_targets": args.share_targets}
    write_json(out / "table.json", result_record(args, version=_version(), config=config, seed=args.seed,
                                                 wall_s=time.perf_counter() - t0, genome=str(args.genome),
                                                 estimator=args.estimator, rows=rows, fleet_rows=fleet_rows))
    write_atomic(out / "table.md", table)
    print(table)
    return 0


def _noises_of(args) -> list[str]:
    """transfer-table's noise presets: the ones asked for, or every preset robotsim registers."""
    return list(args.noises) if args.noises is not None else list(names_of(NOISES))


def _sensings_of(args) -> list[str]:
    return list(args.sensings) if args.sensings is not None else list(names_of(SENSINGS))


def _load_q(path):
    from neuromod.io import load_q_table

    return load_q_table(path, "--q-table")


def _config_of(args, cache) -> TransferConfig:
    """The command's resolved, checked TransferConfig, its room made ready in ``cache`` (a bad one fails here)."""
    config = config_from_args(TransferConfig, args, base=getattr(args, "preset", None)).resolved()
    config.validate()
    _check_fit(_setting(config.map, cache), config.n_robots, config.starts)
    return config


def _setting(room_path: str, cache):
    try:
        return cache.setting(room_path)
    except ValueError as err:  # a room with no cell for the robot
        raise InputError(str(err)) from None


def _record_of(args, config: TransferConfig, result: dict, **extra) -> dict:
    rest = {k: v for k, v in result.items() if k not in ("seed", "wall_s")}
    return result_record(args, version=_version(), config=config.to_record(), seed=result["seed"],
                         wall_s=result["wall_s"], **rest, **extra)


def _run(args, config: TransferConfig | None = None, cache=None, pool=None) -> int:
    from basekit.atomic import write_json
    from discretizer.app.agent_video import AgentVideo
    from discretizer.app.transfer import transfer
    from discretizer.app.transfer_plots import coverage_figure
    from discretizer.prepare import PrepareCache, prepare

    t0 = time.perf_counter()
    cache = cache if cache is not None else PrepareCache()
    config = config if config is not None else _config_of(args, cache)
    run = prepare(config, cache=cache)  # the agent's files are read here, before anything is written
    out = args.out
    if config.fleet:
        return _run_fleet(args, config, run, t0)
    bag = bag_recorder(args, {"map": config.map, "seed": config.seed, "noise": config.noise,
                              "sensing": config.sensing, "estimator": config.estimator})
    out.mkdir(parents=True, exist_ok=True)
    video = AgentVideo(config.video, speedup=config.speedup) if config.video else None
    if bag is not None:
        from discretizer.app.bag import Recordings

        video = Recordings(video, bag)
    try:
        result = transfer(config, run, video=video, robot_factory=None if bag is None else bag.robot_factory(),
                          pool=pool)
    except ValueError as err:  # a start cell that is obstructed
        raise InputError(str(err)) from None
    if bag is not None:
        bag.write()
    record = _record_of(args, config, result, video=config.video)
    write_json(out / "result.json", record)
    coverage_figure(record, out / "coverage.png")
    print(format_table(record))
    print(standing_text(record))
    where = f"{out}/result.json, {out}/coverage.png" + (f", {config.video}" if config.video else "")
    print(f"{time.perf_counter() - t0:.1f} s wall -> {where}")
    return 0


def _check_fit(setting, robots: int = 1, starts=None) -> None:
    """Before anything runs (the room itself and its start were checked by ``discretizer.prepare.room_setting``):
    the ``starts`` cells are free for the robot, or else ``robots`` robots fit by the start rule."""
    from discretizer.physics_fleet import fleet_start_cells
    from robotsim import RobotConfig
    from robotsim.living import check_movers_clear

    radius = RobotConfig().radius
    if starts is not None:
        for i, cell in enumerate(starts):
            if setting.obstacles[tuple(cell)]:
                raise InputError(f"robot {i}'s start cell {tuple(cell)} is obstructed for the robot in "
                                 f"{setting.room.source}", field="--starts")
    elif robots > 1:
        starts = fleet_start_cells(setting.room, setting.obstacles, radius, robots, setting.start)
    if starts is not None:  # the teammates' starts too (room_setting checked the first robot's)
        check_movers_clear(setting.room, [setting.room.cell_center(*c) for c in starts], radius)


def _run_fleet(args, config: TransferConfig, run, t0) -> int:
    """``transfer`` with several robots in the room (discretizer.app.fleet_transfer)."""
    from basekit.atomic import write_json
    from discretizer.app.agent_video import FleetVideo
    from discretizer.app.fleet_transfer import fleet_transfer

    if getattr(args, "record_bag", None) is not None:
        raise InputError("is for one robot; leave it out with --robots", field="--record-bag")
    args.out.mkdir(parents=True, exist_ok=True)
    video = FleetVideo(config.video, speedup=config.speedup) if config.video else None
    try:
        result = fleet_transfer(config, run, video=video)
    except ValueError as err:  # a start cell that is obstructed
        raise InputError(str(err)) from None
    rest = {k: v for k, v in result.items() if k not in ("seed", "wall_s")}
    write_json(args.out / "result.json", result_record(args, version=_version(), config=config.to_record(),
                                                       seed=config.seed, wall_s=result["wall_s"], **rest))
    robots = ", ".join(f"robot {i} ({r['kind']}) {r['floor_coverage']:.3f}" for i, r in enumerate(result["robots"]))
    print(f"{config.n_robots} robots, {result['time_s']:.0f} s: floor covered {result['floor_coverage']:.3f} ({robots}); "
          f"cells cleaned {result['cell_coverage']:.3f}; redundancy {result['redundancy']:.3f}; "
          f"robot collisions {result['collisions']}")
    where = f"{args.out}/result.json" + (f", {config.video}" if config.video else "")
    print(f"{time.perf_counter() - t0:.1f} s wall -> {where}")
    return 0


def _demo(args) -> int:
    """The preset ``demo``, and the oracle upper bound beside it: the same prepared agent, true pose and dirt. The
    oracle run and the planner run in worker processes (two, or as many cores as there are) while the agent drives
    and is filmed here; each run has its own seeds, so the results are those of one process."""
    from basekit.atomic import write_json
    from discretizer.app.transfer import transfer
    from discretizer.prepare import PrepareCache, prepare
    from neuromod.parallel import default_workers, executor

    cache = PrepareCache()  # the room loaded, rasterised and the agent trained once for both runs
    config = _config_of(args, cache)
    if config.sensing == "oracle":
        return _run(args, config, cache)
    oracle_config = replace(config, sensing="oracle", controllers=(), video=None)
    oracle_run = prepare(oracle_config, cache=cache)
    with executor(min(2, default_workers())) as pool:
        oracle_future = pool.submit(transfer, oracle_config, oracle_run)
        code = _run(args, config, cache, pool=pool)
        oracle = oracle_future.result()
    write_json(args.out / "oracle.json", _record_of(args, oracle_config, oracle,
                                                    upper_bound="oracle: true pose and dirt"))
    print(f"oracle upper bound (true pose and dirt, same seed): physics cells cleaned "
          f"{oracle['physics']['cell_coverage']:.3f}, transfer ratio {score_text(oracle['transfer_ratio'])}, "
          f"primitive success {oracle['primitive_success_rate']:.3f} -> {args.out}/oracle.json")
    from discretizer.app.study import small_study_pointer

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
    from discretizer.app.bench_bridge import REPEATS

    p.add_argument("--repeats", type=argtypes.bench_repeats, default=REPEATS,
                   help=f"timed runs, best kept (default {REPEATS})")
    p.add_argument("--seconds", type=argtypes.positive(float, 3600.0, "simulated seconds of the physics reference"),
                   default=60.0, help="simulated seconds of the physics reference run (default 60)")
    p.set_defaults(handler=_bench)


def _bench(args) -> int:
    from discretizer.app.bench_bridge import primitive_figures
    from robotsim.bench_sim import bench_room, time_physics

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
