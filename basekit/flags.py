"""Flags generated from config dataclasses: each field is declared once, its metadata is the flag's help.

A config module marks a field ``field(default=..., metadata=config_flag("help", type=...))``;
a command line calls :func:`add_config_args` and :func:`config_from_args`. The flags
every command line shares (``--seed``, ``--out``, ``--quiet``, ``--workers``) are here too.
Light (argparse and the flag types only), so library modules that own a config may import it.
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Callable

from basekit import argtypes


def config_flag(help: str, type: Callable | None = None, choices=None, flag: str | None = None,
                metavar: str | None = None) -> dict:
    """Field metadata that makes a dataclass field a flag (``field(default=..., metadata=config_flag(...))``).

    ``flag`` defaults to ``--`` + the field name with dashes; the value lands in ``args.<field name>``.
    """
    return {"cli": {"help": help, "type": type, "choices": choices, "flag": flag, "metavar": metavar}}


def add_config_args(parser: argparse.ArgumentParser, cls, defaults: dict | None = None,
                    skip: tuple[str, ...] = (), required: tuple[str, ...] = (), groups: dict | None = None) -> None:
    """One flag per field of dataclass ``cls`` that carries :func:`config_flag` metadata.

    ``defaults`` overrides a field's default for this command (shown in the help unless None: "not set");
    ``required`` names fields this command must be given; ``groups`` puts a field's flag into an argparse group
    (a mutually exclusive one, say) instead of ``parser``. A bool field that defaults to False is a switch.
    """
    base = cls()
    for f in dataclasses.fields(cls):
        meta = f.metadata.get("cli")
        if meta is None or f.name in skip:
            continue
        default = (defaults or {}).get(f.name, getattr(base, f.name))
        flag = meta["flag"] or "--" + f.name.replace("_", "-")
        target = (groups or {}).get(f.name, parser)
        if default is False and meta["type"] is None:
            target.add_argument(flag, dest=f.name, action="store_true", help=meta["help"])
            continue
        kwargs = {k: meta[k] for k in ("type", "choices", "metavar") if meta[k] is not None}
        if f.name in required:
            target.add_argument(flag, dest=f.name, required=True, help=meta["help"], **kwargs)
            continue
        shown = "" if default is None else f" (default {_shown(default)})"
        target.add_argument(flag, dest=f.name, default=default, help=meta["help"] + shown, **kwargs)


def _shown(value) -> str:
    return ",".join(map(str, value)) if isinstance(value, (tuple, list)) else str(value)


def config_from_args(cls, args, base=None, **overrides):
    """An instance of dataclass ``cls`` from the flags :func:`add_config_args` added; the fields without a flag
    here keep ``base``'s values (a preset) or the defaults."""
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(cls)
              if "cli" in f.metadata and hasattr(args, f.name)}
    if base is not None:
        return dataclasses.replace(base, **{**values, **overrides})
    return cls(**{**values, **overrides})


# ---------------------------------------------------------------- the flags every command line shares


def add_seed_arg(p: argparse.ArgumentParser, help: str = "random seed") -> None:
    """--seed: defaults to 0 in every command line; the seed used is recorded in every result."""
    p.add_argument("--seed", type=argtypes.seed, default=0, help=f"{help} (default 0)")


def add_out_arg(p: argparse.ArgumentParser, help: str = "output folder", required: bool = True,
                default: str | None = None) -> None:
    """--out DIR, checked for writability when parsed (before any work starts)."""
    p.add_argument("--out", type=argtypes.out_dir, required=required and default is None, default=default,
                   metavar="DIR", help=help)


def add_quiet_arg(p: argparse.ArgumentParser) -> None:
    """--quiet: no progress bar."""
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_pool_args(p: argparse.ArgumentParser) -> None:
    """--workers, --scheduler and --quiet: how a batch of runs is spread (neuromod.parallel) and reported."""
    p.add_argument("--workers", type=argtypes.workers, default=None, help="local processes (default: one per core)")
    p.add_argument("--scheduler", type=argtypes.scheduler_address, default=None,
                   help="Dask scheduler address (needs neuromod[cluster])")
    add_quiet_arg(p)
