"""Flags generated from config dataclasses: each field is declared once, its metadata is the flag's help.

A config module marks a field ``field(default=..., metadata=config_flag("help", type=...))``;
a command line calls :func:`add_config_args` and :func:`config_from_args`. Light
(argparse only), so library modules that own a config may import it.
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Callable


def config_flag(help: str, type: Callable | None = None, choices=None, flag: str | None = None,
                metavar: str | None = None) -> dict:
    """Field metadata that makes a dataclass field a flag (``field(default=..., metadata=config_flag(...))``).

    ``flag`` defaults to ``--`` + the field name with dashes; the value lands in ``args.<field name>``.
    """
    return {"cli": {"help": help, "type": type, "choices": choices, "flag": flag, "metavar": metavar}}


def add_config_args(parser: argparse.ArgumentParser, cls, defaults: dict | None = None,
                    skip: tuple[str, ...] = ()) -> None:
    """One flag per field of dataclass ``cls`` that carries :func:`config_flag` metadata.

    ``defaults`` overrides a field's default for this command (shown in the help unless None: "not set").
    """
    base = cls()
    for f in dataclasses.fields(cls):
        meta = f.metadata.get("cli")
        if meta is None or f.name in skip:
            continue
        default = (defaults or {}).get(f.name, getattr(base, f.name))
        flag = meta["flag"] or "--" + f.name.replace("_", "-")
        kwargs = {k: meta[k] for k in ("type", "choices", "metavar") if meta[k] is not None}
        shown = "" if default is None else f" (default {default})"
        parser.add_argument(flag, dest=f.name, default=default, help=meta["help"] + shown, **kwargs)


def config_from_args(cls, args, **overrides):
    """An instance of dataclass ``cls`` from the flags :func:`add_config_args` added (others keep their defaults)."""
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(cls)
              if "cli" in f.metadata and hasattr(args, f.name)}
    return cls(**{**values, **overrides})
