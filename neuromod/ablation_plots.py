"""The ablation figure: per setting, each ablation's paired difference from the dynamic GRN, seed by seed."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from basekit.atomic import save_figure
from neuromod.plots import plt


def ablation_figure(rows: list[dict], settings, column: str, path: Path, labels: dict[str, str]) -> None:
    """One panel per setting; per ablation a box of (ablation - dynamic) over seeds, one colour per genome.

    ``labels`` maps each ablation, in the order drawn, to its short name (the ablation module owns both).
    """
    ablations = list(labels)
    genomes = sorted({r["genome"] for r in rows if r["genome"]})
    by = {(r["genome"], r["setting"], r["agent"], r["seed"]): r[column] for r in rows}
    n = len(settings)
    cols = min(4, n)
    nrows = -(-n // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.6 * cols, 3.2 * nrows), sharey=True, squeeze=False)
    width = 0.8 / max(1, len(genomes))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, st in zip(axes.flat, settings):
        for gi, g in enumerate(genomes):
            seeds = sorted(k[3] for k in by if k[:3] == (g, st.key, "dynamic"))
            data = []
            for agent in ablations:
                owner = "" if agent.endswith("grid_best") else g
                # A three-output genome has no epsilon ablations: an empty box.
                data.append([by[(owner, st.key, agent, s)] - by[(g, st.key, "dynamic", s)] for s in seeds
                             if (owner, st.key, agent, s) in by])
            pos = np.arange(len(ablations)) + (gi - (len(genomes) - 1) / 2) * width
            ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True, showfliers=False,
                       boxprops={"facecolor": colors[gi % len(colors)], "alpha": 0.45},
                       medianprops={"color": "black"})
            for p, d in zip(pos, data):
                ax.plot(np.full(len(d), p), d, ".", color=colors[gi % len(colors)], ms=3)
        ax.axhline(0.0, color="gray", lw=0.8)
        ax.set_title(st.label, fontsize=9)
        ax.set_xticks(np.arange(len(ablations)), [labels[a] for a in ablations], rotation=40, ha="right",
                      fontsize=7)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel(f"{column.replace('_', ' ')}: ablation − dynamic")
    handles = [plt.Rectangle((0, 0), 1, 1, color=colors[i % len(colors)], alpha=0.45) for i in range(len(genomes))]
    fig.legend(handles, genomes, loc="lower center", ncol=max(1, len(genomes)), fontsize=8)
    fig.suptitle("Paired differences from the dynamic GRN, per seed (below 0: the dynamic GRN scores higher)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    save_figure(fig, path, dpi=110, bbox_inches="tight")
