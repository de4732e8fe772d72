"""The one way the project writes an output file: a temporary file beside it, renamed into place when complete.

An interrupted or failed write (any exception, KeyboardInterrupt and the
SIGTERM of ``basekit.cli_kit`` included) removes the temporary file, so no
half-written output survives and an earlier complete one is left untouched.
The temporary name is hidden and ends in ``.tmp``, so nothing (a browser, a
video player, a glob for ``*.png``) takes it for a finished file.
"""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import IO, Any

TEMP_SUFFIX = ".tmp"


def _mode_of_new_file() -> int:
    """The permissions ``open()`` gives a new file under the current umask (mkstemp's are 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; on success it becomes ``path``, on any exception it is removed.

    For writers that want a file name (a video encoder, ``savefig``); they
    must not infer the format from the temporary name's extension.
    """
    path = Path(path)
    # The name is chosen before the file exists, so an interrupt at any point after it (even inside the
    # creating call) finds it to remove; mkstemp would only say the name once the file was there.
    tmp = path.parent / f".{path.name}.{secrets.token_hex(8)}{TEMP_SUFFIX}"
    try:
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        yield tmp
        os.chmod(tmp, _mode_of_new_file())
        os.replace(tmp, path)
    except BaseException:
        with suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextmanager
def atomic_file(path: str | os.PathLike, mode: str = "wb") -> Iterator[IO[Any]]:
    """An open file (``"wb"`` or ``"w"``, UTF-8) that becomes ``path`` when the block ends without an exception."""
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w', got {mode!r}")
    with atomic_path(path) as tmp:
        with open(tmp, mode, **({"encoding": "utf-8"} if mode == "w" else {})) as fh:
            yield fh


def write_atomic(path: str | os.PathLike, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` atomically."""
    with atomic_file(path) as fh:
        fh.write(data.encode("utf-8") if isinstance(data, str) else data)


def write_json(path: str | os.PathLike, obj: Any, *, allow_nan: bool = True) -> None:
    """``obj`` as indented JSON with a final newline, atomically (``allow_nan=False``: NaN is an error)."""
    write_atomic(path, json.dumps(obj, indent=2, allow_nan=allow_nan) + "\n")


def save_figure(fig, path: str | os.PathLike, **savefig: Any) -> None:
    """A matplotlib figure as PNG (or ``format=``), atomically; the figure is closed either way."""
    import matplotlib.pyplot as plt

    try:
        with atomic_file(path) as fh:
            fig.savefig(fh, **{"format": "png", **savefig})
    finally:
        plt.close(fig)
