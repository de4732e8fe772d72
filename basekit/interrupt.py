"""Interrupts outside the command-line wrapper: while a command line starts, and in pool workers.

:func:`stop_early` covers a command line's first moments: a package's
``__init__`` calls it before its heavy imports, so a Ctrl-C or SIGTERM that
arrives while Python is still importing (numpy, gymnasium, numba...) is one
line and exit 130 or 143, as later in the run, instead of a traceback or a
silent death. Pool workers leave interrupts to their parent and die with it.

The parent's side (SIGINT and SIGTERM raised as exceptions, exit 130 and
143) is ``basekit.cli_kit``. A pool worker runs :func:`worker_ignores_interrupts`
first: a Ctrl-C or SIGTERM sent to the whole process group then reaches only
the parent, which stops its workers itself (so no worker prints a
traceback), and a worker whose parent dies without cleaning up (SIGKILL) is
killed by the kernel instead of living on as an orphan.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def started_as(prog: str) -> bool:
    """True while ``python -m PROG`` imports its package, or when ``PROG`` is the console script running."""
    return sys.argv[:1] == ["-m"] or os.path.basename(sys.argv[0] if sys.argv else "") == prog


def stop_early(prog: str) -> None:
    """If a command line ``prog`` is starting: SIGINT and SIGTERM print one line and exit 130 or 143 at once.

    Nothing has been written yet, so there is nothing to clean up; ``basekit.cli_kit.run`` installs the
    handlers that stop a running command once the imports are done. A library import (tests, a
    notebook) or a process whose signals someone else already handles is left alone.
    """
    if not started_as(prog) or threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler or \
            signal.getsignal(signal.SIGTERM) != signal.SIG_DFL:
        return

    def stop(signum, frame):
        term = signum == signal.SIGTERM
        os.write(2, b"error: terminated\n" if term else b"error: interrupted\n")
        os._exit(143 if term else 130)

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)


STOPS = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def interrupts_held() -> Iterator[None]:
    """A SIGINT or SIGTERM that arrives while the block runs is kept, and delivered to the usual handler as it ends.

    For a step that must not be cut in two: starting a child process whose output file it will write
    (``subprocess.Popen`` raising mid-way leaves a child running that nobody can stop or clean up after).
    The handlers are swapped rather than the signals blocked: the process's other threads (NumPy's BLAS
    pool) would take a blocked signal for the main thread and Python would run its handler all the same,
    and a child started inside would inherit a blocked mask. Outside the main thread (where handlers
    cannot be set) the block runs as is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    kept: list[int] = []
    before = {sig: signal.signal(sig, lambda signum, frame: kept.append(signum)) for sig in STOPS}
    try:
        yield
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)
        if kept:
            signal.raise_signal(kept[0])


def worker_ignores_interrupts() -> None:
    """Pool-worker initializer: ignore SIGINT and SIGTERM (the parent stops its workers) and die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes
        import ctypes.util

        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
