"""Validated fields of a map YAML that the room parser and the living-room schema (``robotsim.movers``) read."""

from __future__ import annotations

import math
from typing import Any

from basekit.errors import InputError


def number(value: Any, source: str, fld: str, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite real number from YAML (bools are refused: ``yes`` is not a size)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"must be a number, got {value!r}", source, fld)
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"must be finite, got {value!r}", source, fld)
    if positive and v <= 0:
        raise InputError(f"must be > 0, got {value!r}", source, fld)
    if nonneg and v < 0:
        raise InputError(f"must be >= 0, got {value!r}", source, fld)
    return v
