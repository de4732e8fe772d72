"""Where the shipped assets are: the maps and genomes of the checkout, found from this file, not the working folder.

Every default that names a shipped room or genome comes from here, so a
command works from any folder. :func:`shown` turns such a path into what a
user would type from the folder they are in (relative when it lies below it),
which is how result records name the room.
"""

from __future__ import annotations

import os
from pathlib import Path

ASSETS = Path(__file__).resolve().parent.parent / "assets"
MAPS = ASSETS / "maps"
GENOMES = ASSETS / "genomes"
# Genomes beyond the paper live in subfolders, out of the top-level glob that the ablation's, the study's and the
# demo's defaults take: each would add its runs (and the study's physics time) to every default command.
EPSILON_GENOMES = GENOMES / "epsilon"  # four-output genomes: the default of ``ablation --modulate-epsilon``
CHANGING_GENOMES = GENOMES / "changing"  # evolved in the changing worlds (regrowth, movers, a room that changes)
LONG_GENOMES = GENOMES / "long"  # the 200-generation evolution on the paper's 30-obstacle task


def map_path(name: str) -> Path:
    """A shipped map by its place under ``assets/maps`` (``"furnished.yaml"``, ``"ros/room.yaml"``)."""
    return MAPS / name


def genome_path(name: str) -> Path:
    """A shipped genome by its file name under ``assets/genomes``."""
    return GENOMES / name


def shown(path: Path) -> str:
    """``path`` as the user would type it from the working folder: relative below it, else absolute."""
    rel = os.path.relpath(path)
    return Path(path).as_posix() if rel.startswith("..") else rel
