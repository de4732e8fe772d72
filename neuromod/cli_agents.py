"""``neuromod nearest-dirt``: the nearest-dirt agent (beyond the paper) against the paper's; registered by ``neuromod.cli``.

The handler validates every flag and file before it writes anything; problems
are InputErrors (one line, exit code 2).
"""

from __future__ import annotations

from basekit import argtypes
from basekit.flags import add_config_args, add_out_arg, add_pool_args, add_seed_arg
from neuromod.cli_args import prepare_out, train_config_from
from neuromod.cli_evolution import MAX_BOOTSTRAP, add_held_out_args, held_out_from


def add_commands(sub) -> None:
    from neuromod.training import TrainConfig

    p = sub.add_parser("nearest-dirt", help="beyond the paper: the agent whose state adds the direction of the "
                       "nearest dirty cell outside its view, against the paper's agent, paired on held-out seeds",
                       description="Beyond the paper. For each setting, evaluation seed and parameter source "
                       "(each genome; the best fixed triple on the extended grid chosen for the paper's state, and "
                       "the one chosen for the nearest-dirt state), train the paper's agent and the nearest-dirt "
                       "agent on the same map and stream, and compare them: paired Wilcoxon tests with Holm's "
                       "correction and bootstrap intervals (the ablation's statistics). Writes nearest_dirt.csv, "
                       "nearest_dirt.md and nearest_dirt.json.")
    p.add_argument("--genome", type=argtypes.in_file, action="append", default=None, metavar="FILE",
                   help="three-output genome JSON, repeatable (default: every such file in assets/genomes/)")
    add_held_out_args(p)
    add_seed_arg(p, "seed of the bootstraps")
    p.add_argument("--bootstrap", type=argtypes.positive(int, MAX_BOOTSTRAP, "resamples"), default=10_000,
                   metavar="B", help="bootstrap resamples per interval (default 10000)")
    add_config_args(p, TrainConfig, skip=("state",))  # both states are run
    add_pool_args(p)
    add_out_arg(p)
    p.set_defaults(handler=cmd_nearest_dirt)


def cmd_nearest_dirt(args) -> int:
    from neuromod.ablation import default_genomes, load_genomes
    from neuromod.parallel import executor
    from neuromod.state_compare import run_compare

    cfg = train_config_from(args)
    genomes = load_genomes(args.genome if args.genome else default_genomes())
    settings, eval_seeds, selection_seeds = held_out_from(args)
    out = prepare_out(args.out)
    with executor(args.workers, args.scheduler) as pool:
        result = run_compare(genomes, settings, cfg, eval_seeds, selection_seeds, out, pool, seed=args.seed,
                             n_boot=args.bootstrap, progress=not args.quiet, command=args.command_line,
                             workers=args.workers, scheduler=args.scheduler)
    print(result["markdown"])
    print(f"{len(result['rows'])} runs in {result['wall_s']:.1f} s -> {out}/nearest_dirt.md, nearest_dirt.csv, "
          "nearest_dirt.json")
    return 0
