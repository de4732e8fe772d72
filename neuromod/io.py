"""Q-table files: written atomically, read through the safe array reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from basekit.atomic import atomic_file
from basekit.errors import InputError
from basekit.userfiles import is_npy, load_array, open_arrays
from neuromod.grid import N_ACTIONS, N_STATES

Q_LIMIT = N_STATES * N_ACTIONS * 8
"""A Q-table file holds exactly one (states x actions) float64 table, so nothing larger is read."""


def save_npz(path: str | Path, **arrays: np.ndarray) -> None:
    """``arrays`` as one compressed ``.npz``, atomically."""
    with atomic_file(path) as fh:
        np.savez_compressed(fh, **arrays)


def load_q_table(path: str | Path, field: str | None = None) -> np.ndarray:
    """The finite real (states x actions) Q-table of a ``.npz`` (array ``Q``, as ``neuromod train`` writes) or ``.npy``.

    Headers are checked before any data is read, so a file claiming a huge,
    complex, string or object array is refused without allocating it.
    """
    source = str(path)

    def error(message, src=source, fld=None):
        return InputError(message, src, ".".join(p for p in (field, fld) if p) or None)

    if is_npy(path):
        q = load_array(path, error=error, limit=Q_LIMIT)
        if q.shape != (N_STATES, N_ACTIONS):
            raise error(f"has shape {q.shape}, the state space needs {(N_STATES, N_ACTIONS)}")
    else:
        q = _q_member(path, error)
    if not np.all(np.isfinite(q)):
        raise error("holds NaN or infinite values", fld="Q")
    return q.astype(np.float64)


def _q_member(path, error) -> np.ndarray:
    with open_arrays(path, error=error, limit=16 * Q_LIMIT) as z:
        shape, _ = z.headers.get("Q", (None, None))
        if shape is None:
            raise error(f"has no array 'Q' (found {', '.join(sorted(z.headers)) or 'none'})")
        if shape != (N_STATES, N_ACTIONS):
            raise error(f"has shape {shape}, the state space needs {(N_STATES, N_ACTIONS)}", fld="Q")
        return z.read("Q")


TEAM_FORMAT = "neuromod team Q-tables"
"""The ``header.format`` of the file ``neuromod multi`` writes (``q_tables.npz``)."""
MAX_HEADER_BYTES = 64 * 1024
"""A team file's JSON header (its config and provenance): a real one is under 1 kB."""


def save_team_q_tables(path: str | Path, Q: np.ndarray, header: dict) -> None:
    """A team's tables as one ``.npz``, atomically: ``Q`` (T, states, actions), one table per robot or T = 1 shared
    by all, and ``header``, UTF-8 JSON as a uint8 array (no pickles): ``format``, ``version``, ``seed``,
    ``robots`` (how many trained), ``shared`` and the session's ``config``."""
    import json

    Q = np.asarray(Q, dtype=np.float64)
    doc = {"format": TEAM_FORMAT, **header}
    raw = np.frombuffer(json.dumps(doc, allow_nan=False, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    save_npz(path, Q=Q, header=raw)


def load_team_q_tables(path: str | Path, field: str | None = None) -> tuple[np.ndarray, dict]:
    """The finite (T, states, actions) tables and the header of a :func:`save_team_q_tables` file.

    Refused, naming the file and the field: not a ``.npz``, no or a damaged ``header``, a header of another
    format, tables of the wrong shape or more than ``basekit.team.MAX_ROBOTS``, a count that disagrees with the
    header's ``robots`` and ``shared``, values that are not finite.
    """
    from basekit.team import MAX_ROBOTS
    from basekit.userfiles import decode_text, parse_json

    source = str(path)

    def error(message, src=source, fld=None):
        return InputError(message, src, ".".join(p for p in (field, fld) if p) or None)

    if is_npy(path):
        raise error("is a single .npy array; team Q-tables are the .npz that `neuromod multi` writes (q_tables.npz)")
    with open_arrays(path, error=error, limit=MAX_ROBOTS * Q_LIMIT + MAX_HEADER_BYTES) as z:
        shape, dtype = z.headers.get("header", (None, None))
        if shape is None:
            raise error("missing: not the team Q-tables `neuromod multi` writes", fld="header")
        if dtype != np.uint8 or len(shape) != 1 or shape[0] > MAX_HEADER_BYTES:
            raise error(f"must be a 1-D uint8 array of UTF-8 JSON of at most {MAX_HEADER_BYTES} bytes, got "
                        f"{dtype} {shape}", fld="header")
        text = decode_text(z.read("header").tobytes(), source, error=error, field="header")
        header = parse_json(text, source, error=error, field="header")
        if not isinstance(header, dict) or header.get("format") != TEAM_FORMAT:
            got = header.get("format") if isinstance(header, dict) else type(header).__name__
            raise error(f"is {got!r}, not {TEAM_FORMAT!r}", fld="header.format")
        robots, shared = header.get("robots"), header.get("shared")
        if isinstance(robots, bool) or not isinstance(robots, int) or not 1 <= robots <= MAX_ROBOTS:
            raise error(f"must be an integer in [1, {MAX_ROBOTS}], got {robots!r}", fld="header.robots")
        if not isinstance(shared, bool):
            raise error(f"must be true or false, got {shared!r}", fld="header.shared")
        shape, _ = z.headers.get("Q", (None, None))
        if shape is None:
            raise error(f"has no array 'Q' (found {', '.join(sorted(z.headers))})")
        tables = 1 if shared else robots
        if shape != (tables, N_STATES, N_ACTIONS):
            raise error(f"has shape {shape}; {robots} robot(s) with {'one shared table' if shared else 'a table each'}"
                        f" need {(tables, N_STATES, N_ACTIONS)}", fld="Q")
        q = z.read("Q")
    if not np.all(np.isfinite(q)):
        raise error("holds NaN or infinite values", fld="Q")
    return q.astype(np.float64), header
