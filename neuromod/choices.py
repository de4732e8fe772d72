"""How the paper's open choices move the sweep's Table II numbers (docs/REPRODUCTION.md).

Each variant changes one choice of the baseline and reruns the full sweep
for 0 and 30 obstacles; the table reports the best fixed triple and its
training and test scores next to the paper's RL rows.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from neuromod.sweep import DEFAULT_VALUES, World, best_summary, run_sweep
from neuromod.training import TrainConfig

PAPER_RL = {0: (0.99006, 0.50496), 30: (0.43441, 0.49056)}
# Captions of Figs. 3-5 read as one value per setting: alpha 0.1 / 0.7, gamma 0.1 / 0.3, lambda 0.7 / 0.5.
PAPER_MODAL = {0: {"alpha": 0.1, "gamma": 0.1, "lam": 0.7}, 30: {"alpha": 0.7, "gamma": 0.3, "lam": 0.5}}


@dataclass(frozen=True)
class Variant:
    name: str
    cfg: TrainConfig
    wrap: bool = True
    placement: str = "uniform"


def variants(base: TrainConfig) -> list[Variant]:
    v = [Variant("baseline (defaults)", base)]
    for q in (0.0, 1.0, 5.0):
        if q != base.q_init:
            v.append(Variant(f"q_init = {q:g}", replace(base, q_init=q)))
    v.append(Variant("dirt density 0.5", replace(base, dirt_density=0.5)))
    v.append(Variant("start: fixed per run" if base.start == "random" else "start: random",
                     replace(base, start="fixed" if base.start == "random" else "random")))
    v.append(Variant("denominator: reachable dirt" if base.denominator == "all" else "denominator: all",
                     replace(base, denominator="reachable" if base.denominator == "all" else "all")))
    v.append(Variant("obstacles: connected layouts only", base, placement="connected"))
    v.append(Variant("scenarios matched to the map", replace(base, scenarios="matched")))
    v.append(Variant("walled room instead of torus", base, wrap=False))
    return v


def run_choices(base: TrainConfig, seeds, pool, values=DEFAULT_VALUES, progress: bool = True) -> list[dict]:
    rows = []
    for variant in variants(base):
        for n_obstacles in (0, 30):
            world = World(n_obstacles=n_obstacles, wrap=variant.wrap, placement=variant.placement)
            summary = best_summary(run_sweep(world, seeds, values, variant.cfg, pool, progress=progress))
            rows.append({"variant": variant.name, "obstacles": n_obstacles, **summary})
    return rows


def choices_markdown(rows: list[dict]) -> str:
    lines = ["| choice | obstacles | best (α, γ, λ) | train | test | paper train / test | modal α, γ, λ "
             "| paper modal |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        b, m = r["best"], r["modal_best"]
        paper = PAPER_RL[r["obstacles"]]
        pm = PAPER_MODAL[r["obstacles"]]
        lines.append(
            f"| {r['variant']} | {r['obstacles']} | ({b['alpha']:g}, {b['gamma']:g}, {b['lam']:g}) | "
            f"{r['train_mean']:.3f} ({r['train_std']:.3f}) | {r['test_mean']:.3f} ({r['test_std']:.3f}) | "
            f"{paper[0]:.3f} / {paper[1]:.3f} | {m['alpha']:g}, {m['gamma']:g}, {m['lam']:g} | "
            f"{pm['alpha']:g}, {pm['gamma']:g}, {pm['lam']:g} |")
    return "\n".join(lines) + "\n"
