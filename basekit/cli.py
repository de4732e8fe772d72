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
import io
import os
import signal
import sys
from contextlib import contextmanager
from typing import Any, Callable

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


# Python callbacks that C code calls through cffi print and drop any exception raised in them, so a
# stop signal that lands inside one is tried again a millisecond later, outside it.
SWALLOWING_CALLBACKS = ("pymunk._callbacks",)


def _in_swallowing_callback(frame) -> bool:
    while frame is not None:
        if frame.f_globals.get("__name__") in SWALLOWING_CALLBACKS:
            return True
        frame = frame.f_back
    return False


@contextmanager
def _stop_signals():
    """SIGINT raises KeyboardInterrupt and SIGTERM :class:`Terminated`, in this process only.

    A forked worker inherits the handlers; there the signal does what it did before (the default action).
    """
    owner = os.getpid()
    pending: list[int] = []

    def stop(signum, frame):
        if signum == signal.SIGALRM:
            if not pending:
                return
            signum = pending.pop()
        if os.getpid() != owner:
            signal.signal(signum, signal.default_int_handler if signum == signal.SIGINT else signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        if _in_swallowing_callback(frame):
            pending.append(signum)
            signal.setitimer(signal.ITIMER_REAL, 0.001)
            return
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    try:
        previous = {s: signal.signal(s, stop) for s in (signal.SIGTERM, signal.SIGINT, signal.SIGALRM)}
    except ValueError:  # not the main thread: leave signals to whoever owns it
        yield
        return
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        for s, handler in previous.items():
            signal.signal(s, handler)


def interrupt_line(exc: KeyboardInterrupt) -> str:
    """What stopped the run: the handler's own words (how to resume, say) or "terminated" / "interrupted"."""
    return str(exc) or ("terminated" if isinstance(exc, Terminated) else "interrupted")


def run(build_parser: Callable[[], argparse.ArgumentParser], argv: list[str] | None = None) -> int:
    """Parse ``argv`` and call the chosen command's ``handler(args)``; returns the exit code.

    The handler finds the command line as typed in ``args.command_line``
    (``[prog, *argv]``, the ``command`` of its result record).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    with _stop_signals():
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            args.command_line = [parser.prog, *argv]
            return int(args.handler(args) or 0)
        except (InputError, OSError, UnicodeDecodeError) as exc:
            print(f"error: {error_line(exc)}", file=sys.stderr)
            return EXIT_INPUT
        except KeyboardInterrupt as exc:
            print(f"error: {interrupt_line(exc)}", file=sys.stderr)
            return EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED


def result_record(args, *, version: str, config: dict | None, seed: int | list | None, wall_s: float,
                  **results) -> dict:
    """The shape of every result JSON: ``version``, ``command``, ``config``, ``seed``, ``wall_s``, then the results."""
    clash = set(results) & {"version", "command", "config", "seed", "wall_s"}
    if clash:
        raise ValueError(f"results may not redefine the record's own keys {sorted(clash)}")
    return {"version": version, "command": list(args.command_line), "config": config, "seed": seed,
            "wall_s": float(wall_s), **results}
