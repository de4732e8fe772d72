"""Command line: ``python -m neuromod`` / ``neuromod``.

Every handler validates its input before it writes anything; bad input
becomes one line on stderr and exit code 2 (basekit.cli_kit.run).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from basekit import argtypes
from basekit.cli_kit import build, result_record, run
from basekit.flags import add_out_arg, add_pool_args, add_seed_arg
from neuromod import __version__
from neuromod.cli_args import (
    add_room_args,
    add_train_config_args,
    add_world_args,
    obstacle_count,
    prepare_out,
    train_config_from,
    world_from,
)


def cmd_train(args) -> int:
    import numpy as np

    from basekit.atomic import write_json
    from neuromod.io import save_npz
    from neuromod.scenarios import scenarios_for, test_score
    from neuromod.training import check_params, train_agent

    cfg = train_config_from(args)
    params = tuple(float(v) for v in check_params(args.alpha, args.gamma, args.lam, "command line"))
    grid_map, world = world_from(args, args.seed)
    out = prepare_out(args.out)
    t0 = time.perf_counter()
    result = train_agent(grid_map, cfg, args.seed, params)
    scenarios = scenarios_for(int(grid_map.obstacles.sum()), cfg.scenarios)
    score = test_score(result.Q, scenarios, cfg.epsilon)
    wall = time.perf_counter() - t0
    record = result_record(
        args, version=__version__, seed=args.seed, wall_s=wall,
        config={**cfg.to_dict(), **world, "alpha": params[0], "gamma": params[1], "lam": params[2]},
        scenarios=scenarios.describe(), train_score=result.train_score, test_score=score,
        fitness=result.fitness, per_episode=[float(x) for x in result.per_episode])
    save_npz(out / "q_table.npz", Q=result.Q)
    write_json(out / "result.json", record)
    pe = result.per_episode
    print(f"map {grid_map.name} ({'torus' if grid_map.wrap else 'walled'}, {int(grid_map.obstacles.sum())} "
          f"obstacles), alpha={params[0]:g} gamma={params[1]:g} lambda={params[2]:g}, seed {args.seed}"
          + (f", state {cfg.state} ({cfg.to_dict()['state_label']})" if "state_label" in cfg.to_dict() else ""))
    print(f"  train score {result.train_score:.4f}   test score {score:.4f}   fitness {result.fitness:.3f}")
    print(f"  fraction cleaned: first episode {pe[0]:.3f}, last 10 mean {np.mean(pe[-10:]):.3f}")
    print(f"  {cfg.episodes} episodes x {cfg.steps} steps in {wall:.3f} s -> {out}/result.json, q_table.npz")
    return 0


def cmd_sweep(args) -> int:
    from basekit.atomic import write_atomic, write_json
    from neuromod.parallel import executor
    from neuromod.sweep import DEFAULT_VALUES, World, best_summary, rows_to_csv, run_sweep

    cfg = train_config_from(args)
    values = args.values if args.values is not None else DEFAULT_VALUES
    world = World(n_obstacles=args.obstacles, wrap=not args.walled, placement=args.placement)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    out = prepare_out(args.out)
    t0 = time.perf_counter()
    with executor(args.workers, args.scheduler) as pool:
        rows = run_sweep(world, seeds, values, cfg, pool, progress=not args.quiet)
    wall = time.perf_counter() - t0
    write_atomic(out / "sweep.csv", rows_to_csv(rows))
    summary = best_summary(rows)
    from neuromod.choices import PAPER_MODAL
    from neuromod.sweep import rank_of

    paper = PAPER_MODAL[args.obstacles]
    summary["paper_modal_triple"] = rank_of(rows, (paper["alpha"], paper["gamma"], paper["lam"]))
    write_json(out / "sweep.json", result_record(
        args, version=__version__, seed=args.first_seed, wall_s=wall,
        config={**cfg.to_dict(), "obstacles": args.obstacles, "wrap": world.wrap, "placement": world.placement},
        seeds=seeds, values=list(values), workers=args.workers, scheduler=args.scheduler, runs=len(rows),
        **summary))
    write_sweep_figures(rows, summary, out, f"{args.obstacles} obstacles")
    b = summary["best"]
    print(f"{len(rows)} runs in {wall:.1f} s -> {out}/sweep.csv")
    print(f"best (alpha, gamma, lambda) = ({b['alpha']:g}, {b['gamma']:g}, {b['lam']:g}): "
          f"train {summary['train_mean']:.4f} (sd {summary['train_std']:.4f}), "
          f"test {summary['test_mean']:.4f} (sd {summary['test_std']:.4f})")
    m = summary["modal_best"]
    print(f"modal best per seed: alpha {m['alpha']:g}, gamma {m['gamma']:g}, lambda {m['lam']:g}")
    p = summary["paper_modal_triple"]
    if p["rank"]:
        print(f"the paper's modal triple {tuple(p['triple'])} ranks {p['rank']} of {p['of']} "
              f"(train {p['mean']:.4f}); {p['within_one_sd_of_best']} triples lie within one stdev of the best")
    return 0


def write_sweep_figures(rows, summary, out: Path, label: str) -> None:
    """Figs. 3-5: the test score over two parameters at the modal best (and best) value of the third."""
    from neuromod.plots import heatmaps
    from neuromod.sweep import PARAMS, slice_at

    for name in PARAMS:
        values = sorted({summary["modal_best"][name], summary["best"][name]})
        slices = [slice_at(rows, name, v) for v in values]
        heatmaps(slices, f"{label}: generalisation score at fixed {name}", out / f"sweep_{name}.png")


def cmd_bench(args) -> int:
    from neuromod import bench_grn, bench_sarsa

    results = {**bench_sarsa.sarsa_figures(args.quick), **bench_grn.collect(quick=args.quick)}
    if args.json:
        print(json.dumps(results))
    else:
        for key, value in results.items():
            print(f"{key:32s} {value:,.1f}" if isinstance(value, float) else f"{key:32s} {value}")
    return 0


def cmd_choices(args) -> int:
    from basekit.atomic import write_atomic, write_json
    from neuromod.choices import choices_markdown, run_choices
    from neuromod.parallel import executor

    cfg = train_config_from(args)
    seeds = list(range(args.seeds))
    out = prepare_out(args.out)
    t0 = time.perf_counter()
    with executor(args.workers, args.scheduler) as pool:
        rows = run_choices(cfg, seeds, pool, progress=not args.quiet)
    table = choices_markdown(rows)
    write_json(out / "choices.json", result_record(args, version=__version__, config=cfg.to_dict(), seed=seeds,
                                                   wall_s=time.perf_counter() - t0, rows=rows))
    write_atomic(out / "choices.md", table)
    print(table)
    print(f"{time.perf_counter() - t0:.0f} s -> {out}/choices.md")
    return 0


def cmd_multi(args) -> int:
    import numpy as np

    from basekit.atomic import write_json
    from basekit.flags import config_from_args
    from neuromod.io import save_team_q_tables
    from neuromod.multi_train import MultiConfig, train_multi_tables
    from neuromod.training import check_params

    cfg = config_from_args(MultiConfig, args, share_q=args.share_q).validate("command line")
    params = tuple(float(v) for v in check_params(args.alpha, args.gamma, args.lam, "command line"))
    grid_map, world = world_from(args, args.seed)
    out = prepare_out(args.out)
    t0 = time.perf_counter()
    history, Q = train_multi_tables(grid_map, cfg, args.seed, params)
    wall = time.perf_counter() - t0
    last = history[-min(10, len(history)):]
    summary = {key: float(np.mean([h[key] for h in last])) for key in ("coverage", "redundancy")}
    summary["collisions"] = float(np.mean([sum(h["collisions"]) for h in last]))
    record = result_record(args, version=__version__, seed=args.seed, wall_s=wall,
                           config={**cfg.to_dict(), **world, "alpha": params[0], "gamma": params[1],
                                   "lam": params[2]},
                           last_10_mean=summary, per_episode=history)
    # The tables a fleet's agents can run (discretizer transfer --team-q-tables), with the record's provenance.
    save_team_q_tables(out / "q_tables.npz", Q, {"version": __version__, "seed": args.seed, "robots": cfg.n_robots,
                                                 "shared": cfg.share_q, "config": record["config"]})
    write_json(out / "result.json", record)
    print(f"{cfg.n_robots} robot(s) on {grid_map.name}, {'one shared' if cfg.share_q else 'own'} Q-table, "
          f"alpha={params[0]:g} gamma={params[1]:g} lambda={params[2]:g}, seed {args.seed}")
    print(f"  last 10 episodes: coverage {summary['coverage']:.3f}, redundancy {summary['redundancy']:.3f}, "
          f"robot-robot collisions {summary['collisions']:.1f} per episode")
    print(f"  {cfg.episodes} episodes x {cfg.steps} steps in {wall:.1f} s -> {out}/result.json, q_tables.npz")
    return 0


def build_parser():
    parser, sub = build("neuromod", "The paper's grid model: SARSA(lambda) coverage agents, their parameter sweep "
                        "and evolved neuromodulation.", __version__)

    p = sub.add_parser("train", help="train one fixed-parameter SARSA(lambda) agent and score it")
    add_world_args(p)
    p.add_argument("--alpha", type=argtypes.unit_float, required=True, help="learning rate in [0, 1]")
    p.add_argument("--gamma", type=argtypes.unit_float, required=True, help="discount in [0, 1]")
    p.add_argument("--lam", type=argtypes.unit_float, required=True, help="trace decay in [0, 1]")
    add_train_config_args(p)
    add_seed_arg(p, "env seed: map and agent stream")
    add_out_arg(p)
    p.set_defaults(handler=cmd_train)

    p = sub.add_parser("sweep", help="the paper's uniform sweep of alpha, gamma, lambda (Figs. 3-5)")
    p.add_argument("--obstacles", type=obstacle_count, choices=(0, 30), required=True, metavar="0|30")
    p.add_argument("--seeds", type=argtypes.seed_count, required=True, help="seeds per triple")
    p.add_argument("--first-seed", type=argtypes.seed, default=0)
    p.add_argument("--values", type=argtypes.number_list(argtypes.unit_float), default=None,
                   help="comma-separated values in [0, 1] (default 0.1,0.2,...,1.0)")
    add_room_args(p)
    add_train_config_args(p)
    add_pool_args(p)
    add_out_arg(p)
    p.set_defaults(handler=cmd_sweep)

    p = sub.add_parser("choices", help="rerun the sweep under each open choice of the paper (REPRODUCTION.md)")
    p.add_argument("--seeds", type=argtypes.seed_count, default=5)
    add_train_config_args(p)
    add_pool_args(p)
    add_out_arg(p)
    p.set_defaults(handler=cmd_choices)

    p = sub.add_parser("multi", help="1-4 robots learn together on one grid (independent SARSA(lambda) learners)")
    from basekit.flags import add_config_args
    from neuromod.multi_train import MultiConfig

    add_world_args(p)
    p.add_argument("--alpha", type=argtypes.unit_float, default=0.1, help="learning rate in [0, 1] (default 0.1)")
    p.add_argument("--gamma", type=argtypes.unit_float, default=0.9, help="discount in [0, 1] (default 0.9)")
    p.add_argument("--lam", type=argtypes.unit_float, default=0.7, help="trace decay in [0, 1] (default 0.7)")
    add_config_args(p, MultiConfig)
    p.add_argument("--share-q", action="store_true", help="all robots read and update one Q-table")
    add_seed_arg(p, "seed: the rooms' dirt and starts, and every robot's choices")
    add_out_arg(p)
    p.set_defaults(handler=cmd_multi)

    p = sub.add_parser("bench", help="kernel speed against the plain-Python reference, measured now")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument("--quick", action="store_true", help="shorter measurements")
    p.set_defaults(handler=cmd_bench)

    from neuromod import cli_agents, cli_evolution

    cli_evolution.add_commands(sub)
    cli_agents.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run(build_parser, argv)
