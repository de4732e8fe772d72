"""``neuromod evolve``, ``table2`` and ``train-grn``: registered into the main parser by ``neuromod.cli``.

Handlers validate every flag and any resume folder before they write
anything; problems are InputErrors (one line, exit code 2).
"""

from __future__ import annotations

import shlex
import time

from basekit import argtypes
from basekit.cli_kit import interrupt_line
from basekit.errors import InputError
from basekit.flags import add_config_args, add_out_arg, add_pool_args, add_seed_arg, config_from_args
from neuromod.cli_args import (
    add_epsilon_arg,
    add_train_config_args,
    add_world_args,
    obstacle_count,
    placement_type,
    prepare_out,
    train_config_from,
    world_from,
)

MAX_RUNS = 1000  # independent evolution runs (the paper: 25)
MAX_TASKS_PER_EVAL = 100  # maps and agent streams per genome and generation
MAX_BOOTSTRAP = 1_000_000  # resamples per interval

runs_count = argtypes.positive(int, MAX_RUNS, "independent runs")


def _baselines() -> tuple[str, ...]:
    """Table II's baselines (``--baseline``), read when the flag is parsed (neuromod.table2 is heavy)."""
    from neuromod.table2 import BASELINES

    return BASELINES


def add_commands(sub) -> None:
    from neuromod.evolution import StrategyParams

    p = sub.add_parser("evolve", help="evolve neuromodulatory GRNs (section VII), checkpointed and resumable",
                       description="Evolve GRNs that set SARSA(lambda)'s alpha, gamma, lambda. Run r trains on "
                       "env seed r (its random map and agent stream); --map-seed pins one map for all runs.")
    add_world_args(p, obstacles_choices=(0, 30))
    p.add_argument("--runs", type=runs_count, default=25, help="independent runs (default 25)")
    add_config_args(p, StrategyParams)
    p.add_argument("--tasks-per-eval", type=argtypes.positive(int, MAX_TASKS_PER_EVAL, "tasks per genome"), default=1,
                   metavar="K",
                   help="score every genome on K maps and agent streams, the same K for a whole generation "
                   "and redrawn each generation from --seed (parents re-scored beside their children), so "
                   "selection rewards what carries over; 1 (default) is the paper's one task per run")
    add_epsilon_arg(p, "evolve")
    add_train_config_args(p)
    add_seed_arg(p, "evolution seed")
    add_pool_args(p)
    add_out_arg(p, "output folder (new, or holding no run)", required=False)
    p.add_argument("--resume", type=argtypes.out_dir, default=None, metavar="DIR",
                   help="continue the killed run in DIR (same configuration required)")
    p.set_defaults(handler=cmd_evolve)

    p = sub.add_parser("table2", help="Table II, Figs. 6-8 and fitness curves: RL sweep vs evolved GRN",
                       description="For 0 and 30 obstacles: the best fixed parameters of the sweep (RL rows) "
                       "and evolved GRNs (GRN rows), scored on training and on the test scenarios, with a "
                       "Mann-Whitney U test per column. Resumes its own evolutions when re-run into DIR.")
    add_out_arg(p, "output folder (re-run into it to continue)")
    p.add_argument("--quick", action="store_true", help="small budget for smoke tests (< 2 minutes)")
    p.add_argument("--baseline", type=argtypes.choice(_baselines), default="paper", metavar="BASELINE",
                   help="'paper' (neuromod.table2.BASELINES; the default) or 'extended': add an RL row whose triple is the best on the grid with 0 added "
                   "({0, 0.1, ..., 1}, 1331 triples), beside the paper's RL row")
    add_seed_arg(p, "evolution seed")
    p.add_argument("--runs", type=runs_count, default=None, help="seeds per setting (default 25)")
    # The same flags as evolve's; left unset they keep the budget's values (the paper's, or --quick's).
    add_config_args(p, StrategyParams, defaults={"population": None, "generations": None})
    add_pool_args(p)
    p.set_defaults(handler=cmd_table2)

    p = sub.add_parser("train-grn", help="train one agent under a GRN genome file and score it",
                       description="Train a fresh SARSA(lambda) agent whose alpha, gamma, lambda are set by the "
                       "GRN in --genome (e.g. assets/genomes/best_obstacles30.json); no evolution.")
    p.add_argument("--genome", type=argtypes.in_file, required=True, help="genome JSON (docs/GRN.md)")
    add_epsilon_arg(p, "--genome is a")
    add_world_args(p)
    add_train_config_args(p)
    add_seed_arg(p, "env seed: map and agent stream")
    add_out_arg(p)
    p.set_defaults(handler=cmd_train_grn)

    p = sub.add_parser("ablation", help="does dynamic modulation matter? each GRN against its ablations and "
                       "the best fixed parameters, on held-out seeds",
                       description="For each genome and setting, train on evaluation seeds no genome or "
                       "baseline was selected on: the GRN as evolved; frozen at its own mean alpha, gamma, "
                       "lambda; frozen at its mean per input state; its parameters shuffled in time; the best "
                       "fixed triple on the paper's grid {0.1..1} and on the extended grid {0..1} (both chosen "
                       "on separate selection seeds). Paired Wilcoxon tests with Holm's correction. Writes "
                       "ablation.csv, ablation.md, ablation.json and ablation_{train,test}.png.")
    p.add_argument("--genome", type=argtypes.in_file, action="append", default=None, metavar="FILE",
                   help="genome JSON, repeatable (default: the three-output files in assets/genomes/, or with "
                   "--modulate-epsilon the four-output ones in assets/genomes/epsilon/)")
    add_epsilon_arg(p, "ablate", ", with two more ablations: the GRN's epsilon replaced by --epsilon (Table I's "
                    "0.1), and frozen at its own mean")
    add_held_out_args(p)
    add_seed_arg(p, "seed of the shuffles and bootstraps")
    p.add_argument("--bootstrap", type=argtypes.positive(int, MAX_BOOTSTRAP, "resamples"), default=10_000, metavar="B",
                   help="bootstrap resamples per interval (default 10000)")
    add_train_config_args(p)
    add_pool_args(p)
    add_out_arg(p)
    p.set_defaults(handler=cmd_ablation)


def add_held_out_args(p) -> None:
    """The settings and seeds of a paired comparison on held-out seeds (ablation, nearest-dirt)."""
    p.add_argument("--obstacles", type=argtypes.number_list(obstacle_count), default=None, metavar="N[,N...]",
                   help="random maps with these obstacle counts (default 0,15,30,45; none with --map alone)")
    room = p.add_mutually_exclusive_group()
    room.add_argument("--walled", action="store_true", help="walled rooms only (default: torus and walled)")
    room.add_argument("--torus", action="store_true", help="the paper's torus only")
    p.add_argument("--map", type=argtypes.in_file, action="append", default=None, metavar="FILE",
                   help="a map file as a setting of its own, repeatable")
    p.add_argument("--placement", type=placement_type, default="uniform", metavar="PLACEMENT",
                   help="random obstacles (neuromod.maps.PLACEMENTS; default uniform)")
    p.add_argument("--seeds", type=argtypes.seed_count, default=25, metavar="N",
                   help="evaluation seeds (default 25)")
    p.add_argument("--first-seed", type=argtypes.seed, default=None, metavar="S",
                   help="first evaluation seed (default 5000)")
    p.add_argument("--selection-seeds", type=argtypes.seed_count, default=5, metavar="N",
                   help="seeds the fixed baselines are chosen on (default 5)")
    p.add_argument("--first-selection-seed", type=argtypes.seed, default=None, metavar="S",
                   help="first selection seed (default 6000)")


def held_out_from(args):
    """(settings, evaluation seeds, selection seeds) from :func:`add_held_out_args`' flags, all checked."""
    from neuromod.ablation import (
        DEFAULT_OBSTACLES,
        FIRST_EVAL_SEED,
        FIRST_SELECTION_SEED,
        Setting,
        check_seeds,
        default_settings,
    )
    from neuromod.maps import load_map
    from neuromod.sweep import World

    rooms = ("walled",) if args.walled else ("torus",) if args.torus else ("torus", "walled")
    settings = []
    if args.obstacles is not None or not args.map:
        obstacles = args.obstacles if args.obstacles is not None else DEFAULT_OBSTACLES
        if len(set(obstacles)) != len(obstacles):
            raise InputError(f"must be distinct obstacle counts, got {obstacles}", None, "--obstacles")
        settings += default_settings(obstacles, rooms, args.placement)
    for path in args.map or []:
        load_map(path)  # fail now on a bad file, not in a worker
        settings.append(Setting(World(map_file=str(path))))
    if len({s.key for s in settings}) != len(settings):
        raise InputError("two settings share a name (map files with the same stem?)", None, "--map")
    first = FIRST_EVAL_SEED if args.first_seed is None else args.first_seed
    first_sel = FIRST_SELECTION_SEED if args.first_selection_seed is None else args.first_selection_seed
    eval_seeds = list(range(first, first + args.seeds))
    selection_seeds = list(range(first_sel, first_sel + args.selection_seeds))
    check_seeds(eval_seeds, selection_seeds)
    return settings, eval_seeds, selection_seeds


def resume_command(command_line: list[str], out) -> str:
    """The command line that continues an interrupted ``evolve``: the same flags, ``--resume OUT`` for ``--out``."""
    kept, skip = [], False
    for a in command_line:
        if skip:
            skip = False
        elif a in ("--out", "--resume"):
            skip = True
        elif not a.startswith(("--out=", "--resume=")):
            kept.append(a)
    return shlex.join([*kept, "--resume", str(out)])


def cmd_evolve(args) -> int:
    from neuromod.evolve_run import EvolveSpec, run_evolution
    from neuromod.parallel import executor
    from neuromod.sweep import World

    if args.out is None and args.resume is None:
        raise InputError("give --out DIR for a new run or --resume DIR to continue one", "evolve", "--out")
    if args.out is not None and args.resume is not None and args.out.resolve() != args.resume.resolve():
        raise InputError("--out and --resume name different folders; --resume DIR continues in DIR",
                         "evolve", "--out")
    out = args.resume if args.resume is not None else args.out
    cfg = train_config_from(args)
    if args.map is not None:
        from neuromod.maps import load_map
        load_map(args.map)  # fail now on a bad file, not in a worker
        world = World(map_file=str(args.map))
    else:
        world = World(n_obstacles=args.obstacles, wrap=not args.walled, placement=args.placement)
    from neuromod.evolution import StrategyParams

    strategy = config_from_args(StrategyParams, args).validate("command line")
    spec = EvolveSpec(world=world, seed=args.seed, runs=args.runs, map_seed=args.map_seed,
                      strategy=strategy, cfg=cfg, tasks_per_eval=args.tasks_per_eval,
                      epsilon=args.modulate_epsilon).validate()
    t0 = time.perf_counter()
    try:
        with executor(args.workers, args.scheduler) as pool:
            record = run_evolution(spec, out, pool, resume=args.resume is not None, progress=not args.quiet,
                                   command=args.command_line)
    except KeyboardInterrupt as err:
        raise type(err)(f"{interrupt_line(err)}: {out} holds the last complete generation; continue with: "
                        f"{resume_command(args.command_line, out)}") from None
    s = record["summary"]
    print(f"{spec.runs} runs x {strategy.generations} generations x {strategy.population} in "
          f"{time.perf_counter() - t0:.1f} s -> {out}/result.json")
    print(f"best GRN per run: train {s['train_mean']:.4f} (sd {s['train_std']:.4f}), "
          f"test {s['test_mean']:.4f} (sd {s['test_std']:.4f}), mean best fitness {s['best_fitness_mean']:.3f}")
    return 0


def cmd_table2(args) -> int:
    from neuromod.table2 import Budget, run_table2

    budget = Budget.smoke() if args.quick else Budget()
    budget = budget.override(runs=args.runs, generations=args.generations, population=args.population)
    try:
        result = run_table2(args.out, budget, seed=args.seed, workers=args.workers, scheduler=args.scheduler,
                            progress=not args.quiet, command=args.command_line, baseline=args.baseline)
    except KeyboardInterrupt as err:
        raise type(err)(f"{interrupt_line(err)}: {args.out} keeps its complete outputs and checkpoints; "
                        f"continue by running the same command again: {shlex.join(args.command_line)}") from None
    print(result["markdown"])
    print(f"-> {args.out}/table2.md, table2.csv, table2.json and figures in {result['wall_s']:.0f} s")
    return 0


def cmd_train_grn(args) -> int:

    from basekit.atomic import write_json
    from basekit.cli_kit import result_record
    from neuromod import __version__
    from neuromod.evolution import modulation_of
    from neuromod.grn import Genome
    from neuromod.io import save_npz
    from neuromod.scenarios import scenarios_for, test_score
    from neuromod.training import train_agent

    genome = Genome.from_json(args.genome, epsilon=args.modulate_epsilon)
    cfg = train_config_from(args)
    grid_map, world = world_from(args, args.seed)
    out = prepare_out(args.out)
    t0 = time.perf_counter()
    result = train_agent(grid_map, cfg, args.seed, modulation=modulation_of(genome), record_params=True)
    score = test_score(result.Q, scenarios_for(int(grid_map.obstacles.sum()), cfg.scenarios), cfg.epsilon)
    log = result.params_log
    names = ("alpha", "gamma", "lam", "epsilon")[:log.shape[-1]]
    m = log.reshape(-1, log.shape[-1]).mean(axis=0)
    save_npz(out / "q_table.npz", Q=result.Q)
    save_npz(out / "params_log.npz", params_log=log)
    extra = {"modulated": list(genome.modulated), "label": "beyond the paper"} if genome.modulates_epsilon else {}
    write_json(out / "result.json", result_record(
        args, version=__version__, seed=args.seed, wall_s=time.perf_counter() - t0,
        config={**cfg.to_dict(), **world}, genome=str(args.genome), train_score=result.train_score,
        test_score=score, fitness=result.fitness, per_episode=[float(x) for x in result.per_episode],
        params_mean=dict(zip(names, map(float, m))), **extra))
    print(f"{args.genome}: {genome.size} proteins on map {grid_map.name}, seed {args.seed}")
    print(f"  train score {result.train_score:.4f}   test score {score:.4f}   fitness {result.fitness:.3f}")
    print(f"  mean {', '.join(f'{n} {v:.3f}' for n, v in zip(('alpha', 'gamma', 'lambda', 'epsilon'), m))}"
          f" -> {out}/result.json")
    return 0


def cmd_ablation(args) -> int:
    from neuromod.ablation import default_genomes, load_genomes, run_ablation
    from neuromod.parallel import executor

    cfg = train_config_from(args)
    epsilon = args.modulate_epsilon
    genomes = load_genomes(args.genome if args.genome else default_genomes(epsilon), epsilon)
    settings, eval_seeds, selection_seeds = held_out_from(args)
    out = prepare_out(args.out)
    with executor(args.workers, args.scheduler) as pool:
        result = run_ablation(genomes, settings, cfg, eval_seeds, selection_seeds, out, pool, seed=args.seed,
                              n_boot=args.bootstrap, progress=not args.quiet, command=args.command_line,
                              workers=args.workers, scheduler=args.scheduler)
    print(result["markdown"])
    print(f"{len(result['rows'])} runs in {result['wall_s']:.1f} s -> {out}/ablation.md, ablation.csv, "
          "ablation.json, ablation_train.png, ablation_test.png")
    return 0
