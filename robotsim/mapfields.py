"""Validated fields of a map YAML that both room formats (``robotsim.room``, ``robotsim.ros_map``) read."""

from __future__ import annotations

import math
from typing import Any

from basekit.errors import InputError

CELL_SIZE_RANGE = (0.05, 10.0)
"""Metres per cell a map may ask for: from a toy robot's room to a 100 m hall (docs/LIMITS.md)."""


def number(value: Any, source: str, fld: str, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite real number from YAML (bools are refused: ``yes`` is not a size)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"must be a number, got {value!r}", source, fld)
    try:
        v = float(value)
    except OverflowError:  # an integer beyond any float
        v = math.inf
    if not math.isfinite(v):
        raise InputError(f"must be finite, got {value!r}", source, fld)
    if positive and v <= 0:
        raise InputError(f"must be > 0, got {value!r}", source, fld)
    if nonneg and v < 0:
        raise InputError(f"must be >= 0, got {value!r}", source, fld)
    return v


def parse_cell_size(value: Any, source: str) -> float:
    """``cell_size`` from a map, within :data:`CELL_SIZE_RANGE`."""
    v = number(value, source, "cell_size", positive=True)
    lo, hi = CELL_SIZE_RANGE
    if not lo <= v <= hi:
        raise InputError(f"must be in [{lo:g}, {hi:g}] metres, got {value!r}", source, "cell_size")
    return v
