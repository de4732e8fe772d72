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
