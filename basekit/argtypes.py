"""argparse types shared by every command line: one definition of each kind of flag value.

argparse prefixes a type's complaint with the flag (``argument --steps: ...``)
and the command lines turn it into one line and exit code 2. Numbers must be
finite and no larger than a documented limit (docs/LIMITS.md), so a
value legal in form but absurd in size is refused before anything is
allocated; lists must not be empty; output paths are checked for
writability before any work starts.
"""

from __future__ import annotations

import argparse
import errno
import ipaddress
import math
import os
import re
from pathlib import Path
from typing import Callable, Sequence

LIMITS_DOC = "docs/LIMITS.md"
MAX_SEED = 2**32 - 1  # numpy's legacy seed range, so a seed means the same to every tool that reads it
MAX_SEEDS = 10_000  # seeds per run of a sweep or table (the paper's budgets use 25-50)
MAX_WORKERS = 512  # local processes; more only adds start-up cost on any machine we know
MAX_COUNT = 10**6  # any other count (runs, trials, resamples...) unless a flag says less
MAX_NUMBER = 1e9  # any other magnitude (seconds, metres, rates...) unless a flag says less
MAX_REPEATS = 100  # timed runs of a benchmark, the best kept
MAX_VIDEO_SPEEDUP = 10_000.0  # simulated seconds per video second (a day in under 9 s of video)
REFUSED_ROOTS = ("/proc", "/sys", "/dev")  # kernel file systems: nothing a run writes belongs there


def _shown(value: float) -> str:
    return str(value) if isinstance(value, int) else f"{value:g}"


def _fail(message: str):
    raise argparse.ArgumentTypeError(message)


def _parse(text: str, kind):
    try:
        value = kind(text)
    except (ValueError, OverflowError):
        _fail(f"must be {'an integer' if kind is int else 'a number'}, got {text!r}")
    if kind is float and not math.isfinite(value):
        _fail(f"must be a finite number, got {text!r}")
    return value


def number(kind=float, *, low: float | None = None, low_open: bool = False, high: float | None = None,
           limit_reason: str = "") -> Callable[[str], float]:
    """A finite ``kind`` in [low, high] (``low`` excluded when ``low_open``); the limit is said in the error."""
    high = (MAX_COUNT if kind is int else MAX_NUMBER) if high is None else high

    def parse(text: str):
        value = _parse(text, kind)
        if low is not None and (value <= low if low_open else value < low):
            _fail(f"must be {'>' if low_open else '>='} {_shown(low)}, got {text}")
        if value > high:
            why = f" ({limit_reason})" if limit_reason else ""
            _fail(f"must be at most {_shown(high)}{why}; the limits are listed in {LIMITS_DOC}, got {text}")
        return value

    parse.__name__ = "integer" if kind is int else "number"
    return parse


def positive(kind=int, high: float | None = None, limit_reason: str = "") -> Callable[[str], float]:
    """A finite ``kind`` > 0, at most ``high``."""
    return number(kind, low=0, low_open=True, high=high, limit_reason=limit_reason)


def non_negative(kind=int, high: float | None = None, limit_reason: str = "") -> Callable[[str], float]:
    """A finite ``kind`` >= 0, at most ``high``."""
    return number(kind, low=0, high=high, limit_reason=limit_reason)


unit_float = number(float, low=0.0, high=1.0)
unit_float.__doc__ = "A float in [0, 1]."
seed = non_negative(int, MAX_SEED, "seeds are 32-bit")
seed_count = positive(int, MAX_SEEDS, "seeds per run")
workers = positive(int, MAX_WORKERS, "local processes")
bench_repeats = positive(int, MAX_REPEATS, "timed runs")
video_speedup = positive(float, MAX_VIDEO_SPEEDUP, "simulated seconds per video second")


def name_list(known: Sequence[str] | Callable[[], Sequence[str]] | None = None,
              none_word: str | None = None) -> Callable[[str], list[str]]:
    """A comma-separated, non-empty list of names (from ``known`` when given; a callable is asked lazily).

    ``none_word`` (e.g. ``"none"``) is the one way to ask for an empty list.
    """
    def parse(text: str) -> list[str]:
        if none_word is not None and text.strip().lower() == none_word:
            return []
        names = [n.strip() for n in text.split(",") if n.strip()]
        allowed = tuple(known() if callable(known) else known) if known is not None else None
        if not names:
            of = f" of {', '.join(allowed)}" if allowed else ""
            _fail(f"needs at least one value{of}, got {text!r}")
        for n in names:
            if allowed is not None and n not in allowed:
                _fail(f"unknown value {n!r} (choose from {', '.join(allowed)})")
        return names

    parse.__name__ = "list"
    return parse


def number_list(item: Callable[[str], float]) -> Callable[[str], tuple]:
    """A comma-separated, non-empty list of numbers, each checked by ``item``."""
    def parse(text: str) -> tuple:
        parts = [p.strip() for p in text.split(",") if p.strip()]
        if not parts:
            _fail(f"needs at least one value, got {text!r}")
        return tuple(item(p) for p in parts)

    parse.__name__ = "list"
    return parse


def choice(known: Callable[[], Sequence[str]]) -> Callable[[str], str]:
    """One name from ``known()``, asked only when the flag is parsed (so registering a command stays light)."""
    def parse(text: str) -> str:
        names = tuple(known())
        if text not in names:
            _fail(f"unknown value {text!r} (choose from {', '.join(names)})")
        return text

    parse.__name__ = "choice"
    return parse


# Folders an output flag names that do not exist yet: the command creates them, and basekit.cli_kit.run removes
# the ones still empty if the command fails (so a refusal leaves no folder behind).
_planned: list[Path] = []

FS_IOC_GETFLAGS = 0x80086601  # linux/fs.h: the inode flags (chattr)
_UNREPLACEABLE = 0x10 | 0x20  # FS_IMMUTABLE_FL, FS_APPEND_FL: rename cannot replace such a file
MAX_CHECKED_ENTRIES = 10_000  # files of an existing output folder checked for replaceability


def planned_folders() -> list[Path]:
    """The folders output flags parsed so far would create (deepest last), for basekit.cli_kit.run's clean-up."""
    return list(_planned)


def forget_planned_folders() -> None:
    _planned.clear()


def _existing_ancestor(text: str, full: Path) -> tuple[Path, list[Path]]:
    """The deepest part of ``full`` that exists (links followed) and the missing folders below it.

    A symbolic link that loops or points nowhere, a part that is a file and a folder that cannot be
    looked into are refused here, with the part named, before anything runs.
    """
    missing: list[Path] = []
    part = full

    def where(what: str) -> str:
        return f"{text} is {what}" if part == full else f"{text} is under {part}, {what}"

    while True:
        try:
            os.stat(part)
            return part, missing[::-1]
        except FileNotFoundError:
            if os.path.islink(part):
                _fail(where(f"a symbolic link to {os.readlink(part)}, which does not exist"))
        except OSError as err:
            if err.errno == errno.ELOOP:
                while part.parent != part and _loops(part.parent):
                    part = part.parent
                _fail(where("a symbolic link loop"))
            if err.errno != errno.ENOTDIR:  # a part above is a file: found below as the deepest existing part
                _fail(f"{text}: cannot look at {part} ({err.strerror})")
        missing.append(part)
        part = part.parent


def _loops(path: Path) -> bool:
    try:
        os.stat(path)
    except OSError as err:
        return err.errno == errno.ELOOP
    return False


def _unreplaceable(path: str) -> bool:
    """True for a file the kernel will not let a rename replace (chattr +i or +a)."""
    try:
        import fcntl
        import struct

        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
    except (ImportError, OSError):
        return False
    try:
        flags = struct.unpack("l", fcntl.ioctl(fd, FS_IOC_GETFLAGS, struct.pack("l", 0)))[0]
    except OSError:  # a file system without inode flags
        return False
    finally:
        os.close(fd)
    return bool(flags & _UNREPLACEABLE)


def _check_replaceable(text: str, path: Path) -> None:
    """An existing output (or the files of an existing output folder) must be replaceable by a rename."""
    if path.is_dir():
        with os.scandir(path) as entries:
            for i, entry in enumerate(entries):
                if i >= MAX_CHECKED_ENTRIES:
                    break
                if entry.is_file(follow_symlinks=False) and _unreplaceable(entry.path):
                    _fail(f"{text}: {entry.path} is immutable or append-only (chattr): it cannot be replaced")
    elif path.is_file() and _unreplaceable(str(path)):
        _fail(f"{text} is immutable or append-only (chattr): it cannot be replaced")


def _check_writable_place(text: str) -> tuple[Path, list[Path]]:
    """Refuse a path the OS would refuse late: empty, under a kernel file system, under a file, read-only,
    through a broken or looping symbolic link. Returns the path and the folders missing above it."""
    if not text.strip():
        _fail("must not be empty (say '.' for the current folder)")
    path = Path(text)
    full = Path(os.path.abspath(path))
    for root in REFUSED_ROOTS:
        if full == Path(root) or full.is_relative_to(root):
            _fail(f"{path} is under {root}, which holds no files a run can write")
    existing, missing = _existing_ancestor(text, full)
    if existing != full and not existing.is_dir():
        _fail(f"{path} is under {existing}, which is a file, not a folder")
    folder = existing if existing.is_dir() else existing.parent
    if not os.access(folder, os.W_OK | os.X_OK):
        _fail(f"{path}: cannot write in {folder}")
    return path, missing


def out_dir(text: str) -> Path:
    """An output folder: created later if missing, but writable, not a file, not under /proc, reached through
    no broken link, its files replaceable (checked now)."""
    path, missing = _check_writable_place(text)
    if path.exists() and not path.is_dir():
        _fail(f"{text} exists and is not a folder")
    if not missing:
        _check_replaceable(text, path)
    _planned.extend(missing)
    return path


out_dir.__name__ = "folder"


def out_file(suffix: str) -> Callable[[str], Path]:
    """An output file ending in ``suffix`` whose folder can be written and which can be replaced (checked now)."""
    def parse(text: str) -> Path:
        path, missing = _check_writable_place(text)
        if not text.lower().endswith(suffix):
            _fail(f"{text} must end in {suffix}")
        if path.is_dir():
            _fail(f"{text} is a folder")
        if not missing:
            _check_replaceable(text, path)
        _planned.extend(m for m in missing if m != Path(os.path.abspath(path)))
        return path

    parse.__name__ = "file"
    return parse


SCHEDULER_SCHEMES = ("tcp", "tls")
"""Dask scheduler addresses the project accepts: its TCP protocols (Dask's ``inproc``, ``ucx`` and websockets
are for other set-ups and need other packages)."""
DASK_PORT = 8786  # Dask's default scheduler port, when the address gives none
_HOST = re.compile(r"[A-Za-z0-9](?:[A-Za-z0-9.-]{0,251}[A-Za-z0-9])?")


def _clip(text: str, n: int = 60) -> str:
    return repr(text if len(text) <= n else text[:n] + "...")


def parse_scheduler(text: str) -> tuple[str, str, int]:
    """(scheme, host, port) of a Dask scheduler address (``tcp://host:port``, ``tls://...`` or ``host:port``).

    Anything else (another scheme, a malformed host or port) is ``argparse.ArgumentTypeError``, before any
    connection is tried."""
    value = text.strip()
    if not value:
        _fail("must not be empty")
    scheme, sep, rest = value.partition("://")
    if not sep:
        scheme, rest = "tcp", value
    if scheme not in SCHEDULER_SCHEMES:
        forms = " or ".join(f"{s}://HOST:PORT" for s in SCHEDULER_SCHEMES)
        _fail(f"unknown scheme {_clip(scheme)} in {_clip(text)} (use {forms})")
    if rest.startswith("["):
        host, bracket, tail = rest[1:].partition("]")
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            _fail(f"{_clip(host)} is not an IPv6 address, in {_clip(text)}")
        if not bracket or (tail and not tail.startswith(":")):
            _fail(f"malformed address {_clip(text)} (an IPv6 host goes in brackets: tcp://[::1]:8786)")
        port_text = tail[1:] if tail else ""
    else:
        host, _, port_text = rest.partition(":")
        if ":" in port_text:
            _fail(f"malformed address {_clip(text)} (an IPv6 host goes in brackets: tcp://[::1]:8786)")
        if not _HOST.fullmatch(host):
            _fail(f"malformed host {_clip(host)} in {_clip(text)}")
    if port_text == "" and ":" not in rest.rpartition("]")[2]:
        return scheme, host, DASK_PORT
    if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        _fail(f"port must be an integer in [1, 65535], got {_clip(port_text)} in {_clip(text)}")
    return scheme, host, int(port_text)


def scheduler_address(text: str) -> str:
    """A Dask scheduler address, checked in form (:func:`parse_scheduler`) and given back as ``scheme://host:port``."""
    scheme, host, port = parse_scheduler(text)
    return f"{scheme}://{'[' + host + ']' if ':' in host else host}:{port}"


scheduler_address.__name__ = "address"


def text(value: str) -> str:
    """A non-empty string (an address, a name)."""
    if not value.strip():
        _fail("must not be empty")
    return value


text.__name__ = "text"


def in_file(text: str) -> Path:
    """An input file path: not empty (whether it exists is the loader's to say, naming the file)."""
    if not text.strip():
        _fail("must not be empty")
    return Path(text)


in_file.__name__ = "file"
