"""The command-line kit shared by ``neuromod``, ``robotsim`` and ``discretizer``.

- :func:`run`: the one ``main`` wrapper. Bad input (an :class:`InputError`, a
  bad flag, an ``OSError`` with its file, a file that is not UTF-8 text)
  becomes one ``error: ...`` line on stderr and exit code 2; Ctrl-C exits 130
  and SIGTERM 143, each with one line.
- :class:`Parser`: argparse with one-line errors and ``--version``.
- :func:`result_record`: the one shape of every result JSON.
"""

from __future__ import annotations

import argparse
import atexit
import io
import os
import signal
import sys
from contextlib import contextmanager
from typing import Any, Callable, NoReturn

from basekit.errors import InputError

EXIT_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 143  # 128 + SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so the clean-up paths of Ctrl-C run for it too."""


class Parser(argparse.ArgumentParser):
    """argparse whose errors are one line (an InputError naming the command and flag)."""

    def error(self, message):
        raise InputError(message, self.prog)


def build(prog: str, description: str, version: str) -> tuple[Parser, Any]:
    """A top-level parser with ``--version`` and its required subcommand group."""
    parser = Parser(prog=prog, description=description)
    parser.add_argument("--version", action="version", version=f"{prog} {version}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    return parser, sub


def _undecodable_file(exc: BaseException) -> str | None:
    """The name of the text file being read when ``exc`` was raised, found in the traceback's frames."""
    tb = exc.__traceback__
    name = None
    while tb is not None:
        for value in tb.tb_frame.f_locals.values():
            stream = getattr(value, "stream", value)  # a YAML reader holds its file as .stream
            if isinstance(stream, io.TextIOBase) and isinstance(getattr(stream, "name", None), str):
                name = stream.name
        tb = tb.tb_next
    return name


def error_line(exc: BaseException) -> str:
    """The one line a user sees for ``exc`` (without the ``error:`` prefix)."""
    if isinstance(exc, UnicodeDecodeError):
        name = _undecodable_file(exc)
        return f"{name + ': ' if name else ''}file is not UTF-8 text (byte {exc.start})"
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        return f"{where}{exc.strerror or exc}"
    return str(exc)


# Python callbacks that C code calls (through cffi or ctypes) print and drop any exception raised in them, so a
# stop signal that lands inside one is tried again a millisecond later, outside it: pymunk's collision
# callbacks, and llvmlite's object-cache callbacks, which numba's compiler runs (the frames under them count).
SWALLOWING_CALLBACKS = ("pymunk._callbacks", "llvmlite.binding.executionengine")
RETRY_S = 0.001


def _in_swallowing_callback(frame) -> bool:
    while frame is not None:
        if frame.f_globals.get("__name__") in SWALLOWING_CALLBACKS:
            return True
        frame = frame.f_back
    return False


class _Stops:
    """The stop signals this run has received (the last one decides the exit status)."""

    def __init__(self):
        self.received: list[int] = []
        self.pending: list[int] = []

    def retry(self, signum: int) -> None:
        self.pending.append(signum)
        signal.setitimer(signal.ITIMER_REAL, RETRY_S)


@contextmanager
def _stop_signals():
    """SIGINT raises KeyboardInterrupt and SIGTERM :class:`Terminated`, in this process only; yields the
    :class:`_Stops` received.

    A forked worker inherits the handlers; there the signal does what it did before (the default action).
    A stop raised where C code drops exceptions (a known callback, or any other one: ``sys.unraisablehook``
    sees it dropped) is raised again a millisecond later.
    """
    owner = os.getpid()
    stops = _Stops()

    def stop(signum, frame):
        if signum == signal.SIGALRM:
            if not stops.pending:
                return
            signum = stops.pending.pop()
        if os.getpid() != owner:
            signal.signal(signum, signal.default_int_handler if signum == signal.SIGINT else signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        if _in_swallowing_callback(frame):
            stops.retry(signum)
            return
        stops.received.append(signum)
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    previous_hook = sys.unraisablehook

    def unraisable(info):
        if isinstance(info.exc_value, KeyboardInterrupt) and stops.received and os.getpid() == owner:
            stops.retry(stops.received.pop())  # dropped by a C callback: raise it again outside
            return
        previous_hook(info)

    try:
        previous = {s: signal.signal(s, stop) for s in (signal.SIGTERM, signal.SIGINT, signal.SIGALRM)}
    except ValueError:  # not the main thread: leave signals to whoever owns it
        yield stops
        return
    sys.unraisablehook = unraisable
    try:
        yield stops
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        for s, handler in previous.items():
            signal.signal(s, handler)
        sys.unraisablehook = previous_hook


def interrupt_line(exc: KeyboardInterrupt) -> str:
    """What stopped the run: the handler's own words (how to resume, say) or "terminated" / "interrupted"."""
    return str(exc) or ("terminated" if isinstance(exc, Terminated) else "interrupted")


def _stopped(signum: int) -> tuple[str, int]:
    return ("terminated", EXIT_TERMINATED) if signum == signal.SIGTERM else ("interrupted", EXIT_INTERRUPTED)


def remove_created_folders(folders) -> None:
    """Remove each of ``folders`` (deepest last) that exists and holds nothing but empty folders.

    The folders an output flag named that did not exist when it was parsed: a command that fails leaves
    none of them behind empty, and never removes a file (an interrupted evolution keeps its checkpoint).
    """
    for folder in sorted(set(folders), key=lambda p: len(p.parts), reverse=True):
        if os.path.islink(folder) or not os.path.isdir(folder):
            continue
        empty = []
        for root, dirs, files in os.walk(folder, topdown=False):
            if files or any(os.path.islink(os.path.join(root, d)) for d in dirs):
                break
            empty.append(root)
        else:
            for root in empty:
                try:
                    os.rmdir(root)
                except OSError:
                    break


def _finished(signum, frame) -> None:
    """A stop that arrives after the command has finished: nothing is left to stop."""


def leave(code: int) -> NoReturn:
    """End the program with ``code``: the command has finished, its outputs are in place and its status decided.

    CPython's own exit resets the stop handlers to the default action before
    it tears its modules down (about 0.7 s once numba, matplotlib and a
    fleet's video are loaded), so a SIGTERM landing then would kill the
    process by the signal (status -15) after a complete run. Here a stop is caught
    and dropped (a handler that does nothing, not ``SIG_IGN``: one already
    pending would be reported as a race), the exit callbacks run
    (``atexit``: pools, Dask clients, logging) and the process leaves without
    the teardown.
    """
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, _finished)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a reader that went away (``| head``), a stream already closed
            pass
    os._exit(code)


def run(build_parser: Callable[[], argparse.ArgumentParser], argv: list[str] | None = None) -> int:
    """Parse ``argv`` and call the chosen command's ``handler(args)``; returns the exit code.

    The handler finds the command line as typed in ``args.command_line``
    (``[prog, *argv]``, the ``command`` of its result record). Output folders
    the flags name that did not exist are removed again if the command fails
    while they are still empty (``basekit.argtypes.out_dir``). Without
    ``argv`` it is the program itself (``sys.argv``), and it ends the process
    through :func:`leave` instead of returning.
    """
    from basekit import argtypes

    program = argv is None
    argv = list(sys.argv[1:] if argv is None else argv)
    code = EXIT_INPUT
    argtypes.forget_planned_folders()
    with _stop_signals() as stops:
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            args.command_line = [parser.prog, *argv]
            code = int(args.handler(args) or 0)
            if stops.received:  # the stop was raised where something swallowed it: the run did not stop
                line, code = _stopped(stops.received[-1])
                print(f"error: {line}", file=sys.stderr)
        except (InputError, OSError, UnicodeDecodeError) as exc:
            if stops.received and not isinstance(exc, InputError):
                line, code = _stopped(stops.received[-1])
            else:
                line, code = error_line(exc), EXIT_INPUT
            print(f"error: {line}", file=sys.stderr)
        except KeyboardInterrupt as exc:
            print(f"error: {interrupt_line(exc)}", file=sys.stderr)
            code = EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED
        except BaseException:
            if not stops.received:
                raise
            # The stop came through C code that turned it into another error (a SystemError, say).
            line, code = _stopped(stops.received[-1])
            print(f"error: {line}", file=sys.stderr)
        finally:
            if code != 0:
                remove_created_folders(argtypes.planned_folders())
            argtypes.forget_planned_folders()
    if program:
        leave(code)
    return code


def result_record(args, *, version: str, config: dict | None, seed: int | list | None, wall_s: float,
                  **results) -> dict:
    """The shape of every result JSON: ``version``, ``command``, ``config``, ``seed``, ``wall_s``, then the results."""
    clash = set(results) & {"version", "command", "config", "seed", "wall_s"}
    if clash:
        raise ValueError(f"results may not redefine the record's own keys {sorted(clash)}")
    return {"version": version, "command": list(args.command_line), "config": config, "seed": seed,
            "wall_s": float(wall_s), **results}
