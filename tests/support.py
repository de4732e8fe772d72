"""What many tests share: where the checkout's files are, the check that bad input is refused cleanly, and the
check that a record names which coverage it holds.

Paths come from this file's place in the checkout, never from the working directory, so any test runs
from anywhere (``pytest /path/to/tests/...``). A refusal is the project's promise for bad input: exit
status 2, one line on stderr starting ``error: `` that names the file or flag and field, no traceback,
and nothing written where the output was asked for.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from basekit import assets
from basekit.assets import GENOMES, MAPS

ROOT = assets.ASSETS.parent
PINS = Path(__file__).resolve().parent / "pins"
__all__ = ["GENOMES", "MAPS", "PINS", "ROOT", "assert_refused", "error_line", "genome_path", "map_path", "refusal_line",
           "refused", "refused_run", "unnamed_coverage_keys"]


def map_path(name: str) -> str:
    """A shipped map by its name under assets/maps (``"room30_b"``, ``"ros/room"``), as a string path."""
    return str(assets.map_path(f"{name}.yaml"))


def genome_path(name: str) -> str:
    """A shipped genome by its name under assets/genomes (``"best_obstacles30"``), as a string path."""
    return str(assets.genome_path(f"{name}.json"))


def error_line(err: str) -> str:
    """The one ``error: `` line of a refusal's stderr (asserting there is exactly one and no traceback)."""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def assert_refused(code: int, err: str, *words: str, out: Path | str | None = None) -> str:
    """Exit 2, one error line holding every word, and ``out`` (if given) not created; returns the line."""
    assert code == 2, (code, err)
    line = error_line(err)
    assert all(w in line for w in words), (words, line)
    if out is not None:
        assert not Path(out).exists(), f"{out} was left behind by a refusal"
    return line


def refused(main, args: list[str], capsys, *words: str, out: Path | str | None = None) -> str:
    """Run a command line's ``main(args)`` in-process and check that it refuses cleanly."""
    code = main([str(a) for a in args])
    return assert_refused(code, capsys.readouterr().err, *words, out=out)


def refused_run(cmd: list[str], *words: str, out: Path | str | None = None, timeout: float = 120) -> str:
    """Run ``python -m ...`` (``cmd`` without the interpreter) in a subprocess and check that it refuses cleanly."""
    p = subprocess.run([sys.executable, *map(str, cmd)], capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    return assert_refused(p.returncode, p.stderr, *words, out=out)


def refusal_line(capsys) -> str:
    """The one ``error: `` line an in-process command wrote to stderr (read from pytest's ``capsys``)."""
    return error_line(capsys.readouterr().err)


def unnamed_coverage_keys(record, where: str = "") -> list[str]:
    """Where ``record`` (nested dicts and lists, as written to JSON) has a key with "coverage" in it that does not say
    whether it counts cells (``basekit.cells.CELL_COVERAGE``) or reachable floor (``robotsim.metrics.FLOOR_COVERAGE``),
    or a bare ``curve`` of one series (a coverage record's ``curve`` names each of its series): the paths of such
    keys, empty when every score and curve names its kind."""
    from basekit.cells import CELL_COVERAGE
    from robotsim.metrics import FLOOR_COVERAGE

    found = []
    if isinstance(record, dict):
        for key, value in record.items():
            path = f"{where}.{key}" if where else str(key)
            if isinstance(key, str) and "coverage" in key and CELL_COVERAGE not in key and FLOOR_COVERAGE not in key:
                found.append(path)
            elif key == "curve" and isinstance(value, (list, tuple)):
                found.append(path)
            found += unnamed_coverage_keys(value, path)
    elif isinstance(record, (list, tuple)):
        for k, value in enumerate(record):
            found += unnamed_coverage_keys(value, f"{where}[{k}]")
    return found
