"""Pool workers that leave interrupts to their parent and die with it.

The parent's side (SIGINT and SIGTERM raised as exceptions, exit 130 and
143) is ``basekit.cli``. A pool worker runs :func:`worker_ignores_interrupts`
first: a Ctrl-C or SIGTERM sent to the whole process group then reaches only
the parent, which stops its workers itself (so no worker prints a
traceback), and a worker whose parent dies without cleaning up (SIGKILL) is
killed by the kernel instead of living on as an orphan.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import signal
import sys

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def worker_ignores_interrupts() -> None:
    """Pool-worker initializer: ignore SIGINT and SIGTERM (the parent stops its workers) and die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
