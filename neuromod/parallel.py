"""Fanning independent runs out through any concurrent.futures.Executor.

Results are always returned in the order of the items, so a CSV written from
them is byte-identical for any number of workers or on a cluster.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager

from basekit.errors import InputError
from basekit.interrupt import worker_ignores_interrupts
from basekit.progress import progress as progress_bar


class InlineExecutor(Executor):
    """Runs each call at once in this process: --workers 1 without a pool."""

    def submit(self, fn, /, *args, **kwargs):
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:  # handed to the caller through the future, as a pool would
            future.set_exception(err)
        return future


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


@contextmanager
def executor(workers: int | None = None, scheduler: str | None = None) -> Iterator[Executor]:
    """A local process pool of ``workers`` (default: all cores), or a Dask cluster at ``scheduler``."""
    if workers is not None and workers < 1:
        raise InputError(f"must be at least 1, got {workers}", None, "--workers")
    if scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise InputError('needs the cluster extra: pip install "neuromod[cluster]"', None,
                             "--scheduler") from None
        probe_scheduler(scheduler)
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as err:
            raise InputError(f"cannot reach a Dask scheduler at {scheduler} ({err})", None,
                             "--scheduler") from None
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    n = workers or default_workers()
    if n == 1:
        yield InlineExecutor()
        return
    pool = ProcessPoolExecutor(max_workers=n, initializer=worker_ignores_interrupts)
    try:
        yield pool
    except BaseException:
        stop_workers(pool)
        raise
    pool.shutdown()


PROBE_TIMEOUT_S = 1.0
"""How long a scheduler has to accept a connection and say hello (s): a Dask scheduler answers in milliseconds."""
MAX_HANDSHAKE_BYTES = 64 * 1024
"""Largest first message read from a scheduler: Dask's handshake is about 60 bytes."""
_MAX_FRAMES = 64


def _resolve(host: str, port: int, deadline: float):
    """getaddrinfo within the deadline (it has no timeout of its own; a stuck DNS query is left behind)."""
    import socket
    import threading

    found: list = []

    def look_up():
        try:
            found.append(socket.getaddrinfo(host, port, type=socket.SOCK_STREAM))
        except OSError as err:
            found.append(err)

    thread = threading.Thread(target=look_up, daemon=True)
    thread.start()
    thread.join(max(0.0, deadline - time.monotonic()))
    if not found:
        raise TimeoutError(f"looking up {host} took more than {PROBE_TIMEOUT_S:g} s")
    if isinstance(found[0], OSError):
        raise found[0]
    return found[0]


def _read_exactly(sock, n: int, deadline: float) -> bytes:
    data = b""
    while len(data) < n:
        sock.settimeout(max(0.01, deadline - time.monotonic()))
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise ConnectionError("it closed the connection")
        data += chunk
    return data


def probe_scheduler(address: str) -> None:
    """Refuse, in one line naming ``--scheduler`` and within :data:`PROBE_TIMEOUT_S`, an address that is malformed,
    does not resolve, does not accept a connection, or answers otherwise than a Dask scheduler does.

    A Dask scheduler greets every connection with its handshake: an 8-byte length, then that many bytes of
    frames (a frame count, the frames' lengths, a msgpack mapping). At most :data:`MAX_HANDSHAKE_BYTES` are read,
    so a service that speaks another protocol (HTTP, SSH) cannot make the client allocate what its first bytes
    would claim (``HTTP/1.0`` read as a length is 3 EiB). A TLS address is only connected to: its greeting is
    encrypted. Only then does ``distributed.Client`` connect.
    """
    import argparse
    import socket
    import struct

    from basekit.argtypes import parse_scheduler

    try:
        scheme, host, port = parse_scheduler(address)
    except argparse.ArgumentTypeError as err:
        raise InputError(str(err), None, "--scheduler") from None
    deadline = time.monotonic() + PROBE_TIMEOUT_S
    try:
        family, kind, proto, _, where = _resolve(host, port, deadline)[0]
        with socket.socket(family, kind, proto) as sock:
            sock.settimeout(max(0.01, deadline - time.monotonic()))
            sock.connect(where)
            if scheme != "tcp":
                return
            (size,) = struct.unpack("<Q", _read_exactly(sock, 8, deadline))
            if not 16 <= size <= MAX_HANDSHAKE_BYTES:
                raise ValueError(f"its first message claims {size} bytes; a Dask handshake holds "
                                 f"16..{MAX_HANDSHAKE_BYTES}")
            body = _read_exactly(sock, size, deadline)
    except TimeoutError:
        raise InputError(f"no Dask scheduler answered at {address} within {PROBE_TIMEOUT_S:g} s", None,
                         "--scheduler") from None
    except ValueError as err:
        raise InputError(f"{address} does not answer as a Dask scheduler: {err}", None, "--scheduler") from None
    except OSError as err:
        raise InputError(f"cannot reach a Dask scheduler at {address} ({err.strerror or err})", None,
                         "--scheduler") from None
    if not _is_handshake(body):
        raise InputError(f"{address} does not answer as a Dask scheduler (its greeting is not Dask's handshake)",
                         None, "--scheduler")


def _is_handshake(body: bytes) -> bool:
    """Frames as Dask packs them (a count, each frame's length, the frames), the first a msgpack mapping."""
    import struct

    (n_frames,) = struct.unpack_from("<Q", body)
    start = 8 + 8 * n_frames
    if not 1 <= n_frames <= _MAX_FRAMES or start >= len(body):
        return False
    lengths = struct.unpack_from(f"<{n_frames}Q", body, 8)
    first = body[start]
    return start + sum(lengths) == len(body) and lengths[0] > 0 and (0x80 <= first <= 0x8F or first in (0xDE, 0xDF))


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Kill ``pool``'s workers now and drop its queued work: an interrupted run must not wait for them.

    The workers ignore SIGTERM (``basekit.interrupt``), so they are killed.
    """
    # Python 3.14 has pool.kill_workers(); before it the process table is only reachable privately.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        proc.kill()
    for proc in processes:
        proc.join()
    # The pool's manager thread closes its wake-up pipe once it sees the workers gone; if the interpreter
    # exits first, its exit hook writes to that pipe as it closes (OSError: Bad file descriptor).
    if manager is not None:
        manager.join(timeout=10)


def _apply_chunk(fn: Callable, chunk: Sequence) -> list:
    return [fn(item) for item in chunk]


def run_ordered(pool: Executor, fn: Callable, items: Sequence, desc: str = "runs",
                chunksize: int | None = None, progress: bool = True,
                on_result: Callable[[int, object], None] | None = None) -> list:
    """fn(item) for every item through ``pool``, with a progress bar; results in item order.

    Items are sent in chunks so that short runs are not dominated by the cost
    of shipping each one to a worker. ``on_result(i, result)`` is called in
    this process as soon as item i's result is back (in completion order), so
    a caller can keep finished work when the rest is interrupted.
    """
    items = list(items)
    if chunksize is None:
        chunksize = max(1, len(items) // 200)
    chunks = [items[i:i + chunksize] for i in range(0, len(items), chunksize)]
    results: list = [None] * len(chunks)

    def finished(i: int, chunk_results: list, bar) -> None:
        results[i] = chunk_results
        if on_result is not None:
            for k, r in enumerate(chunk_results):
                on_result(i * chunksize + k, r)
        bar.update(len(chunks[i]))

    with progress_bar(total=len(items), desc=desc, quiet=not progress) as bar:
        if isinstance(pool, InlineExecutor):
            # In this process, one chunk at a time, so the bar moves and on_result sees each as it ends.
            for i, chunk in enumerate(chunks):
                finished(i, _apply_chunk(fn, chunk), bar)
        else:
            futures = {pool.submit(_apply_chunk, fn, chunk): i for i, chunk in enumerate(chunks)}
            for future in as_completed(futures):
                finished(futures[future], future.result(), bar)
    return [r for chunk in results for r in chunk]
