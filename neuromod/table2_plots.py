"""Figures of Table II's experiment: per-seed bars (Figs. 6-7), modulation traces (Fig. 8), fitness curves.

Drawn off-screen (Agg) and written with temp file + rename like every output.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from basekit.atomic import save_figure  # noqa: E402
from neuromod.grn import N_MODULATED  # noqa: E402


def _save(fig, path: Path) -> None:
    save_figure(fig, path, dpi=120)


def per_seed_figure(rows: list[dict], n_obstacles: int, path: Path) -> None:
    """Training (top) and test (bottom) score per seed, RL and GRN side by side."""
    seeds = sorted({r["seed"] for r in rows})
    fig, axes = plt.subplots(2, 1, figsize=(max(6, 0.35 * len(seeds) + 2), 6), sharex=True)
    x = np.arange(len(seeds))
    for ax, column, label in zip(axes, ("train_score", "test_score"), ("training score", "test score")):
        for k, (kind, color) in enumerate((("RL", "tab:gray"), ("GRN", "tab:blue"))):
            by_seed = {r["seed"]: r[column] for r in rows if r["type"] == kind}
            ax.bar(x + (k - 0.5) * 0.4, [by_seed.get(s, np.nan) for s in seeds], 0.4, label=kind, color=color)
        values = [r[column] for r in rows]
        lo, hi = min(values), max(values)
        pad = max(0.01, 0.1 * (hi - lo))
        ax.set_ylim(max(0.0, lo - pad), min(1.0, hi + pad))
        ax.set_ylabel(label)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper right", ncol=2, fontsize=8)
    axes[1].set_xticks(x, [str(s) for s in seeds])
    axes[1].set_xlabel("seed")
    fig.suptitle(f"{n_obstacles} obstacles: RL (best fixed parameters) vs evolved GRN, per seed", x=0.4)
    fig.tight_layout()
    _save(fig, path)


def modulation_figure(params_log: np.ndarray, n_obstacles: int, run: int, path: Path) -> None:
    """alpha, gamma, lambda at every step of the first episodes (Fig. 8)."""
    log = np.asarray(params_log).reshape(-1, N_MODULATED)
    steps_per_episode = np.asarray(params_log).shape[1]
    fig, ax = plt.subplots(figsize=(10, 3.5))
    window = 20  # the raw values switch step by step; the moving average shows the trend
    kernel = np.ones(window) / window
    for i, (name, color) in enumerate((("α", "tab:red"), ("γ", "tab:green"), ("λ", "tab:blue"))):
        ax.plot(log[:, i], lw=0.4, color=color, alpha=0.3)
        ax.plot(np.arange(window - 1, len(log)), np.convolve(log[:, i], kernel, mode="valid"), lw=1.2,
                color=color, label=f"{name} ({window}-step mean)")
    for e in range(1, np.asarray(params_log).shape[0]):
        ax.axvline(e * steps_per_episode, color="0.85", lw=0.5, zorder=0)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("step (episode boundaries every %d steps)" % steps_per_episode)
    ax.set_ylabel("parameter value")
    ax.set_title(f"{n_obstacles} obstacles: neuromodulation by the best GRN (run {run}), "
                 f"first {np.asarray(params_log).shape[0]} training episodes")
    ax.legend(loc="upper right", ncol=3, fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def fitness_figure(curves: dict[int, np.ndarray], path: Path) -> None:
    """Best fitness per generation of every run (thin) and their mean (thick), per setting."""
    fig, axes = plt.subplots(1, len(curves), figsize=(5 * len(curves), 3.5))
    axes = np.atleast_1d(axes)
    for ax, (n, c) in zip(axes, sorted(curves.items())):
        gens = np.arange(c.shape[1])
        for row in c:
            ax.plot(gens, row, color="tab:blue", alpha=0.25, lw=0.8)
        ax.plot(gens, c.mean(axis=0), color="k", lw=2, label=f"mean of {len(c)} runs")
        ax.set_title(f"{n} obstacles")
        ax.set_xlabel("generation")
        ax.set_ylabel("best fitness (sum of 1 − fraction cleaned)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)
