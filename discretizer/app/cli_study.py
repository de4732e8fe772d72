"""``python -m discretizer study``: the coverage study's command line (discretizer.app.study).

Flags left out take the study's defaults, or with ``--resume DIR`` the
folder's own; flags given with ``--resume`` must agree with the folder.
Everything is checked before the folder is made: bad input is one line,
exit 2, nothing written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from basekit import argtypes
from basekit.errors import InputError

S = argparse.SUPPRESS


def _names(text: str) -> tuple[str, ...]:
    return tuple(argtypes.name_list()(text))


def _counts(text: str) -> tuple[int, ...]:
    return tuple(argtypes.number_list(argtypes.positive(int, 4, "robots a room holds"))(text))


def add_study(sub) -> None:
    from basekit.flags import add_pool_args
    from discretizer.pace import DEFAULT_PACE
    from discretizer.transfer_config import ESTIMATORS, NOISES, PACES, choice_of, flag_help

    p = sub.add_parser(
        "study", help="the coverage study: rooms x controllers x seeds x sensing x robots, each a physics run of a "
        "fixed time; CSV, summary with intervals, paired comparisons, plots and report.html (docs/COVERAGE.md)",
        description="Rooms x controllers x seeds x sensing x robots, every run a physics run of a fixed simulated "
        "time per room (a multiple of its T_min). Writes study.csv, summary.md/json, a coverage plot per room and "
        "report.html with one seed per room on video. Interrupted, --resume DIR finishes it.")
    p.add_argument("--rooms", type=_names, default=S, metavar="NAMES",
                   help="comma-separated rooms: shipped names (furnished, ros/room, ...) or map files "
                   "(default: the six rooms of the transfer table)")
    p.add_argument("--controllers", type=_names, default=S, metavar="NAMES",
                   help="comma-separated controllers: the shipped genomes by name, 'fixed' (alpha=1, gamma=0, "
                   "lambda=0), NAME+online for an agent learning in physics, the classic controllers, 'planner' "
                   "(coverage planned on the known map) (default: every agent frozen, every classic controller "
                   "and the planner)")
    p.add_argument("--seeds", type=argtypes.seed_count, default=S, help="seeds per room and controller (default 10)")
    p.add_argument("--first-seed", type=argtypes.seed, default=S, help="first seed (default 0)")
    p.add_argument("--sensing", dest="sensings", type=_names, default=S, metavar="MODES",
                   help="comma-separated sensing: lidar, ir, oracle (default lidar)")
    p.add_argument("--robots", type=_counts, default=S, metavar="N,..", help="robots per room: 1, 2 or 4 (default 1)")
    p.add_argument("--noise", type=choice_of(NOISES), default=S,
                   help="noise preset (robotsim.noise.NOISE_PRESETS; default realistic)")
    p.add_argument("--estimator", type=choice_of(ESTIMATORS), default=S,
                   help="how honest robots localise (discretizer.localisation.ESTIMATORS: mcl, odometry; default mcl)")
    p.add_argument("--time-factor", type=argtypes.positive(float, 50.0, "multiples of T_min"), default=S,
                   help="each room runs for this many times its T_min, rounded up to a second (default 3)")
    p.add_argument("--seconds", type=argtypes.positive(float, 7200.0, "simulated seconds per run"), default=S,
                   help="instead of --time-factor: every room runs for this many simulated seconds")
    p.add_argument("--episodes", type=argtypes.positive(int, 100_000, "training episodes"), default=S,
                   help="grid training episodes of each agent (default 50)")
    p.add_argument("--steps", type=argtypes.positive(int, 100_000, "steps per episode"), default=S,
                   help="steps per grid training episode (default 200)")
    p.add_argument("--no-videos", dest="videos", action="store_false", default=S,
                   help="no videos (default: the first seed of every room and controller on video)")
    p.add_argument("--bootstrap", type=argtypes.positive(int, 1_000_000, "resamples"), default=S,
                   help="bootstrap resamples per interval (default 10000)")
    p.add_argument("--seed", type=argtypes.seed, default=S, help="seed of the bootstraps (default 0)")
    p.add_argument("--compare", type=_names, default=S, metavar="A:B,..",
                   help="pairs to compare (default: every agent against every classic controller and the "
                   "planner)")
    p.add_argument("--metrics", type=_names, default=S, metavar="NAMES",
                   help="columns the comparisons test: floor, cells, auc (default floor,auc)")
    p.add_argument("--pace", type=choice_of(PACES), default=S,
                   help=f"{flag_help('pace')} (default {DEFAULT_PACE}; recorded in the CSV when not the default)")
    p.add_argument("--preset", type=choice_of("discretizer.app.study:PRESETS"), default=None, metavar="NAME",
                   help="'learning': issue 19's learning on the robot (living rooms; the GRN learning online "
                   "against itself frozen and the fixed triple learning online); 'small': two rooms, every "
                   "controller, three seeds (make study)")
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument("--out", type=argtypes.out_dir, metavar="DIR", help="a new study folder")
    out.add_argument("--resume", type=argtypes.out_dir, metavar="DIR",
                     help="finish the study in this folder without redoing its finished runs")
    add_pool_args(p)
    p.set_defaults(handler=_study)


FIELDS = ("rooms", "controllers", "seeds", "first_seed", "sensings", "robots", "noise", "estimator", "time_factor",
          "seconds", "episodes", "steps", "videos", "bootstrap", "seed", "compare", "metrics", "pace")


def _study(args) -> int:
    from discretizer.app.study import PRESETS, StudyConfig, check_same, read_study, resumed_config, run_study
    from neuromod.parallel import executor

    asked = {f: getattr(args, f) for f in FIELDS if hasattr(args, f)}
    if args.resume is not None:
        folder = Path(args.resume)
        if args.preset is not None:
            raise InputError("a resumed study keeps its own config", None, "--preset")
        meta = read_study(folder)
        cfg = resumed_config(folder, meta)
        check_same(cfg, asked, str(folder / "study.json"))
    else:
        folder = Path(args.out)
        if folder.exists() and any(folder.iterdir()):
            hint = " (a study: finish it with --resume)" if (folder / "study.json").is_file() else ""
            raise InputError(f"exists and is not empty{hint}", str(folder), "--out")
        base = PRESETS[args.preset]() if args.preset else StudyConfig()
        cfg = StudyConfig(**{**base.__dict__, **asked})
    cfg.validate()
    with executor(args.workers, args.scheduler) as pool:
        result = run_study(cfg, folder, pool, args.command_line, resume=args.resume is not None,
                           progress=not args.quiet, workers=args.workers, scheduler=args.scheduler)
    print(result["markdown"].split("\n## ", 2)[1].split("\n", 1)[1].strip())
    print(f"{result['timing']['text']} Trained {result['trained']} grid agents.")
    print(f"-> {folder}/report.html, {folder}/study.csv, {folder}/summary.md")
    return 0
