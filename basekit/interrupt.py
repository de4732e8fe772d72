"""Interrupted runs: SIGTERM handled like Ctrl-C, the conventional exit status, and workers that die with the run.

A command line wraps its work in :func:`sigterm_raises`, so SIGTERM unwinds
the stack like SIGINT does (``finally`` blocks and the atomic writers run,
temporary files go) and the command exits with :func:`exit_status`: 130
after SIGINT, 143 after SIGTERM. Pool workers run :func:`worker_ignores_interrupts`
first: a Ctrl-C or SIGTERM sent to the whole process group then reaches only
the parent, which stops its workers itself (no worker tracebacks), and a
worker whose parent dies without cleaning up is killed by the kernel.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager

EXIT_SIGINT = 128 + signal.SIGINT
EXIT_SIGTERM = 128 + signal.SIGTERM
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that cleanup runs as it does for Ctrl-C."""


def _raise_terminated(signum, frame) -> None:
    raise Terminated("terminated")


@contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` (main thread only; elsewhere a no-op)."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread: signals cannot be handled here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def exit_status(interrupt: KeyboardInterrupt) -> int:
    """128 + the signal number: 143 for SIGTERM, 130 for SIGINT (Ctrl-C)."""
    return EXIT_SIGTERM if isinstance(interrupt, Terminated) else EXIT_SIGINT


def worker_ignores_interrupts() -> None:
    """Pool-worker initializer: ignore SIGINT and SIGTERM (the parent stops its workers) and die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
