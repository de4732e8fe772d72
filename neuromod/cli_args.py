"""The flags several ``neuromod`` commands share, and the objects they build (world, training config).

Shared by ``neuromod.cli`` and ``neuromod.cli_evolution``; kept apart from both so
neither imports the other.
"""

from __future__ import annotations

import argparse

from basekit import argtypes
from basekit.flags import add_config_args, config_from_args

MAX_OBSTACLES = 99  # a 10x10 grid needs one free cell for the robot
obstacle_count = argtypes.non_negative(int, MAX_OBSTACLES, "obstacle cells on the 10x10 grid")


def add_world_args(p: argparse.ArgumentParser, obstacles_choices=None) -> None:
    """--map FILE or --obstacles N [--map-seed K] [--walled] [--placement]."""
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--map", type=argtypes.in_file, help="map YAML file (assets/maps/*.yaml)")
    g.add_argument("--obstacles", type=obstacle_count, choices=obstacles_choices, metavar="N",
                   help="draw a random map with N obstacle cells" +
                   (f" ({', '.join(map(str, obstacles_choices))})" if obstacles_choices else ""))
    p.add_argument("--map-seed", type=argtypes.seed, default=None,
                   help="seed of the random map (default: the run seed)")
    add_room_args(p)


def placement_type(text: str) -> str:
    """``--placement``: one of ``neuromod.maps.PLACEMENTS`` (read when the flag is parsed: neuromod.maps is heavy)."""
    def placements():
        from neuromod.maps import PLACEMENTS

        return PLACEMENTS

    return argtypes.choice(placements)(text)


def add_room_args(p: argparse.ArgumentParser) -> None:
    """--walled and --placement: how random maps are drawn."""
    p.add_argument("--walled", action="store_true",
                   help="random maps as a walled room instead of the paper's torus")
    p.add_argument("--placement", type=placement_type, default="uniform", metavar="PLACEMENT",
                   help="'uniform': random obstacles anywhere, or 'connected': only layouts whose free cells all "
                   "connect (neuromod.maps.PLACEMENTS; default uniform)")


def add_train_config_args(p: argparse.ArgumentParser) -> None:
    """One flag per field of TrainConfig (its metadata is the help)."""
    from neuromod.training import TrainConfig

    add_config_args(p, TrainConfig)


def train_config_from(args):
    from neuromod.training import TrainConfig

    return config_from_args(TrainConfig, args).validate("command line")


def add_epsilon_arg(p: argparse.ArgumentParser, what: str, tail: str = "") -> None:
    """--modulate-epsilon: four-output genomes, whose fourth output sets the exploration rate (beyond the paper)."""
    from neuromod.grn import EPSILON_FLAG

    p.add_argument(EPSILON_FLAG, dest="modulate_epsilon", action="store_true",
                   help=f"beyond the paper: {what} four-output genome(s) (alpha, gamma, lambda, epsilon, then the "
                   "threshold protein), whose epsilon replaces --epsilon step by step (Doya 2002's fourth "
                   f"neuromodulator; docs/GRN.md){tail}; without it genomes are the paper's three-output ones")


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


def prepare_out(path):
    """Create the output folder (its place was checked when the flag was parsed)."""
    path.mkdir(parents=True, exist_ok=True)
    return path
