"""Command line: ``python -m neuromod`` / ``neuromod``.

Every handler validates its input before it writes anything; an InputError
becomes one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from basekit.interrupt import exit_status, sigterm_raises
from neuromod import __version__
from neuromod.argtypes import non_negative, positive, unit_float
from neuromod.errors import InputError


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line instead of usage + message
        raise InputError(message, self.prog)


def add_world_args(p: argparse.ArgumentParser, obstacles_choices=None) -> None:
    """--map FILE or --obstacles N [--map-seed K] [--walled] [--placement]."""
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--map", type=Path, help="map YAML file (assets/maps/*.yaml)")
    g.add_argument("--obstacles", type=non_negative("--obstacles"), choices=obstacles_choices, metavar="N",
                   help="draw a random map with N obstacle cells" +
                   (f" ({', '.join(map(str, obstacles_choices))})" if obstacles_choices else ""))
    p.add_argument("--map-seed", type=non_negative("--map-seed"), default=None,
                   help="seed of the random map (default: the run seed)")
    p.add_argument("--walled", action="store_true",
                   help="random maps as a walled room instead of the paper's torus")
    p.add_argument("--placement", choices=("uniform", "connected"), default="uniform",
                   help="random obstacles anywhere, or only layouts whose free cells all connect")


def add_train_config_args(p: argparse.ArgumentParser) -> None:
    from neuromod.training import DENOMINATORS, STARTS, TrainConfig

    d = TrainConfig()
    p.add_argument("--episodes", type=positive("--episodes"), default=d.episodes)
    p.add_argument("--steps", type=positive("--steps"), default=d.steps, help="steps per episode")
    p.add_argument("--epsilon", type=unit_float("--epsilon"), default=d.epsilon)
    p.add_argument("--q-init", type=float, default=d.q_init, help="uniform initial Q value")
    p.add_argument("--dirt", type=unit_float("--dirt"), default=d.dirt_density, dest="dirt_density",
                   help="probability that a free cell starts an episode dirty")
    p.add_argument("--start", choices=STARTS, default=d.start, help="start cell per episode")
    p.add_argument("--denominator", choices=DENOMINATORS, default=d.denominator,
                   help="dirt counted in 'fraction cleaned'")
    p.add_argument("--scenarios", choices=("shared", "matched"), default=d.scenarios,
                   help="generalisation set: the one shared by all agents, or matched to the map's obstacles")


def train_config_from(args):
    from neuromod.training import TrainConfig

    return TrainConfig(episodes=args.episodes, steps=args.steps, epsilon=args.epsilon, q_init=args.q_init,
                       dirt_density=args.dirt_density, start=args.start,
                       denominator=args.denominator,
                       scenarios=args.scenarios).validate("command line")


def world_from(args, seed: int):
    """(GridMap, description) for --map or --obstacles."""
    from neuromod.maps import load_map, random_map

    if args.map is not None:
        grid_map = load_map(args.map)
        return grid_map, {"map": str(args.map), "wrap": grid_map.wrap}
    map_seed = seed if args.map_seed is None else args.map_seed
    grid_map = random_map(args.obstacles, map_seed, wrap=not args.walled, placement=args.placement)
    return grid_map, {"obstacles": args.obstacles, "map_seed": map_seed, "wrap": grid_map.wrap,
                      "placement": args.placement}


def _prepare_out(path: Path) -> Path:
    if path.exists() and not path.is_dir():
        raise InputError("exists and is not a folder", str(path), "--out")
    path.mkdir(parents=True, exist_ok=True)
    return path


def cmd_train(args) -> int:
    import numpy as np

    from basekit.atomic import write_json
    from neuromod.io import save_npz
    from neuromod.scenarios import scenarios_for, test_score
    from neuromod.training import check_params, train_agent

    cfg = train_config_from(args)
    params = tuple(float(v) for v in check_params(args.alpha, args.gamma, args.lam, "command line"))
    grid_map, world = world_from(args, args.seed)
    out = _prepare_out(args.out)
    t0 = time.perf_counter()
    result = train_agent(grid_map, cfg, args.seed, params)
    scenarios = scenarios_for(int(grid_map.obstacles.sum()), cfg.scenarios)
    score = test_score(result.Q, scenarios, cfg.epsilon)
    wall = time.perf_counter() - t0
    record = {
        "version": __version__, "seed": args.seed, "command": sys.argv[1:] if args.argv is None else args.argv,
        "config": {**cfg.to_dict(), **world, "alpha": params[0], "gamma": params[1], "lam": params[2]},
        "scenarios": scenarios.describe(), "train_score": result.train_score, "test_score": score,
        "fitness": result.fitness, "per_episode": [float(x) for x in result.per_episode], "wall_s": wall,
    }
    save_npz(out / "q_table.npz", Q=result.Q)
    write_json(out / "result.json", record)
    pe = result.per_episode
    print(f"map {grid_map.name} ({'torus' if grid_map.wrap else 'walled'}, {int(grid_map.obstacles.sum())} "
          f"obstacles), alpha={params[0]:g} gamma={params[1]:g} lambda={params[2]:g}, seed {args.seed}")
    print(f"  train score {result.train_score:.4f}   test score {score:.4f}   fitness {result.fitness:.3f}")
    print(f"  fraction cleaned: first episode {pe[0]:.3f}, last 10 mean {np.mean(pe[-10:]):.3f}")
    print(f"  {cfg.episodes} episodes x {cfg.steps} steps in {wall:.3f} s -> {out}/result.json, q_table.npz")
    return 0


def cmd_sweep(args) -> int:
    from basekit.atomic import write_atomic, write_json
    from neuromod.parallel import executor
    from neuromod.sweep import World, best_summary, parse_values, rows_to_csv, run_sweep

    cfg = train_config_from(args)
    values = parse_values(args.values) if args.values else None
    if values is None:
        from neuromod.sweep import DEFAULT_VALUES
        values = DEFAULT_VALUES
    world = World(n_obstacles=args.obstacles, wrap=not args.walled, placement=args.placement)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    out = _prepare_out(args.out)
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
    write_json(out / "sweep.json", {
        "version": __version__, "seeds": seeds, "values": list(values),
        "config": {**cfg.to_dict(), "obstacles": args.obstacles, "wrap": world.wrap,
                   "placement": world.placement},
        "workers": args.workers, "scheduler": args.scheduler, "runs": len(rows), "wall_s": wall, **summary})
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
    from neuromod.bench import collect

    results = collect(quick=args.quick)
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
    out = _prepare_out(args.out)
    t0 = time.perf_counter()
    with executor(args.workers, args.scheduler) as pool:
        rows = run_choices(cfg, seeds, pool, progress=not args.quiet)
    table = choices_markdown(rows)
    write_json(out / "choices.json", {"version": __version__, "seeds": seeds, "base": cfg.to_dict(),
                                      "wall_s": time.perf_counter() - t0, "rows": rows})
    write_atomic(out / "choices.md", table)
    print(table)
    print(f"{time.perf_counter() - t0:.0f} s -> {out}/choices.md")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="neuromod", description="The paper's grid model: SARSA(lambda) coverage agents, "
                     "their parameter sweep and evolved neuromodulation.")
    parser.add_argument("--version", action="version", version=__version__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("train", help="train one fixed-parameter SARSA(lambda) agent and score it")
    add_world_args(p)
    p.add_argument("--alpha", type=unit_float("--alpha"), required=True, help="learning rate in [0, 1]")
    p.add_argument("--gamma", type=unit_float("--gamma"), required=True, help="discount in [0, 1]")
    p.add_argument("--lam", type=unit_float("--lam"), required=True, help="trace decay in [0, 1]")
    add_train_config_args(p)
    p.add_argument("--seed", type=non_negative("--seed"), required=True)
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("sweep", help="the paper's uniform sweep of alpha, gamma, lambda (Figs. 3-5)")
    p.add_argument("--obstacles", type=non_negative("--obstacles"), choices=(0, 30), required=True, metavar="0|30")
    p.add_argument("--seeds", type=positive("--seeds"), required=True, help="seeds per triple")
    p.add_argument("--first-seed", type=non_negative("--first-seed"), default=0)
    p.add_argument("--values", default=None, help="comma-separated values (default 0.1,0.2,...,1.0)")
    p.add_argument("--walled", action="store_true", help="walled rooms instead of the paper's torus")
    p.add_argument("--placement", choices=("uniform", "connected"), default="uniform")
    add_train_config_args(p)
    p.add_argument("--workers", type=positive("--workers"), default=None, help="local processes")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (needs neuromod[cluster])")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("choices", help="rerun the sweep under each open choice of the paper (REPRODUCTION.md)")
    p.add_argument("--seeds", type=positive("--seeds"), default=5)
    add_train_config_args(p)
    p.add_argument("--workers", type=positive("--workers"), default=None)
    p.add_argument("--scheduler", default=None)
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--out", type=Path, required=True)
    p.set_defaults(func=cmd_choices)

    p = sub.add_parser("bench", help="kernel speed against the plain-Python reference, measured now")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument("--quick", action="store_true", help="shorter measurements")
    p.set_defaults(func=cmd_bench)

    try:
        from neuromod import cli_evolution
    except ImportError:
        cli_evolution = None
    if cli_evolution is not None:
        cli_evolution.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        with sigterm_raises():
            args = build_parser().parse_args(argv)
            args.argv = argv
            return int(args.func(args) or 0)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        print(str(err) or "interrupted", file=sys.stderr)
        return exit_status(err)
