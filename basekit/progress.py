"""The one progress bar of every command line (tqdm on stderr, gone when done, off with --quiet)."""

from __future__ import annotations


def progress(iterable=None, *, desc: str, total: int | None = None, initial: int = 0, unit: str = "run",
             quiet: bool = False):
    """A progress bar over ``iterable`` (or one updated by hand, of ``total`` items); nothing when ``quiet``."""
    from tqdm import tqdm

    return tqdm(iterable, total=total, initial=initial, desc=desc, unit=unit, disable=quiet, leave=False)
