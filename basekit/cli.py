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


@contextmanager
def _sigterm_raises():
    def on_term(signum, frame):
        raise Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, on_term)
    except ValueError:  # not the main thread: leave signals to whoever owns it
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(build_parser: Callable[[], argparse.ArgumentParser], argv: list[str] | None = None) -> int:
    """Parse ``argv`` and call the chosen command's ``handler(args)``; returns the exit code.

    The handler finds the command line as typed in ``args.command_line``
    (``[prog, *argv]``, the ``command`` of its result record).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    with _sigterm_raises():
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            args.command_line = [parser.prog, *argv]
            return int(args.handler(args) or 0)
        except (InputError, OSError, UnicodeDecodeError) as exc:
            print(f"error: {error_line(exc)}", file=sys.stderr)
            return EXIT_INPUT
        except Terminated:
            print("error: terminated", file=sys.stderr)
            return EXIT_TERMINATED
        except KeyboardInterrupt:
            print("error: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED


def result_record(args, *, version: str, config: dict | None, seed: int | list | None, wall_s: float,
                  **results) -> dict:
    """The shape of every result JSON: ``version``, ``command``, ``config``, ``seed``, ``wall_s``, then the results."""
    clash = set(results) & {"version", "command", "config", "seed", "wall_s"}
    if clash:
        raise ValueError(f"results may not redefine the record's own keys {sorted(clash)}")
    return {"version": version, "command": list(args.command_line), "config": config, "seed": seed,
            "wall_s": float(wall_s), **results}
