"""Summary statistics of scores, in one copy for every table the package writes."""

from __future__ import annotations

import numpy as np


def sample_std(values) -> float:
    """The sample standard deviation (ddof 1) of ``values``; 0 for fewer than two."""
    return float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
