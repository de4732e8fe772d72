"""Fanning independent runs out through any concurrent.futures.Executor.

Results are always returned in the order of the items, so a CSV written from
them is byte-identical for any number of workers or on a cluster.
"""

from __future__ import annotations

import os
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
