"""Summary statistics of scores, in one copy for every table the package writes."""

from __future__ import annotations

import numpy as np


def sample_std(values) -> float:
    """The sample standard deviation (ddof 1) of ``values``; 0 for fewer than two."""
    return float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


def bootstrap_mean_ci(values, rng: np.random.Generator, n_boot: int = 10_000,
                      level: float = 0.95) -> tuple[float, float]:
    """The percentile-bootstrap interval of the mean of ``values`` at ``level`` (a seeded ``rng``, so reproducible).

    One value gives the interval (v, v): there is nothing to resample.
    """
    x = np.asarray(values, dtype=np.float64)
    if len(x) == 0:
        return float("nan"), float("nan")
    means = x[rng.integers(0, len(x), size=(n_boot, len(x)))].mean(axis=1)
    tail = 100 * (1 - level) / 2
    lo, hi = np.percentile(means, [tail, 100 - tail])
    return float(lo), float(hi)
