"""Figures of the parameter analysis (Figs. 3-5): heatmaps of a score over two parameters."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from basekit.atomic import save_figure  # noqa: E402
from neuromod.sweep import Slice  # noqa: E402

LABELS = {"alpha": "α", "gamma": "γ", "lam": "λ"}


def heatmaps(slices: list[Slice], title: str, path: Path, score_label: str = "generalisation score") -> None:
    """One panel per slice, side by side, with a shared colour scale (bigger is better)."""
    fig, axes = plt.subplots(1, len(slices), figsize=(4.2 * len(slices), 3.8), squeeze=False)
    finite = [s.grid[~(s.grid != s.grid)] for s in slices]
    lo = min((f.min() for f in finite if f.size), default=0.0)
    hi = max((f.max() for f in finite if f.size), default=1.0)
    for ax, s in zip(axes[0], slices):
        im = ax.imshow(s.grid, origin="lower", cmap="viridis", vmin=lo, vmax=hi, aspect="auto")
        ax.set_xticks(range(len(s.xs)), [f"{v:g}" for v in s.xs], fontsize=7)
        ax.set_yticks(range(len(s.ys)), [f"{v:g}" for v in s.ys], fontsize=7)
        ax.set_xlabel(LABELS[s.x])
        ax.set_ylabel(LABELS[s.y])
        ax.set_title(f"{LABELS[s.fixed]} = {s.value:g}")
    fig.colorbar(im, ax=axes[0].tolist(), shrink=0.85, label=score_label)
    fig.suptitle(title)
    save_figure(fig, path, dpi=110, bbox_inches="tight")
