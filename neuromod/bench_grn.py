"""GRN figures for ``neuromod bench``: the kernel, the plain-Python reference, modulated SARSA.

All measured in this process on one core after the kernels are compiled (or
loaded from numba's cache). The GRN has 14 proteins (3 inputs, 4 outputs, 7
regulatory), the size the issue quotes for the authors' Java code (about
74,000 steps/s on this machine) and pyGRN's numpy code (about 136,000).
A modulated step is one agent step of SARSA(lambda) with its 5 GRN steps,
with the paper's budget (50 episodes x 200 steps) on the empty torus.
"""

from __future__ import annotations

import numpy as np

from neuromod.grn import GRN, ReferenceGRN, random_genome
from basekit.timing import best_rate

JAVA_STEPS_PER_S = 74_000
PYGRN_STEPS_PER_S = 136_000


def _genome(seed: int = 0):
    return random_genome(np.random.default_rng(seed), 7)


def collect(quick: bool = False) -> dict:
    from neuromod.evolution import CoverageTask, modulation_of, task_episodes
    from neuromod.sweep import World
    from neuromod.training import TrainConfig, train_agent

    genome = _genome()
    grn = GRN(genome)
    grn.step((0.0, 0.5, 0.25), 10)  # compile / load the cache
    n_kernel = 200_000 if quick else 1_000_000

    def kernel():
        grn.step((0.0, 0.5, 0.25), n_kernel)

    kernel_rate = best_rate(kernel, n_kernel, 0.3 if quick else 1.5)

    ref = ReferenceGRN(genome)
    n_ref = 1000

    def reference():
        ref.step((0.0, 0.5, 0.25), n_ref)

    ref_rate = best_rate(reference, n_ref, 0.3 if quick else 1.0)

    cfg = TrainConfig()
    task = CoverageTask(World(0), cfg, 0)
    grid_map, eps = task_episodes(task)
    # A few genomes, since the trace length (and so the cost) depends on the gamma and lambda they set.
    mods = [modulation_of(_genome(s)) for s in range(4)]
    train_agent(grid_map, cfg, 0, modulation=mods[0], episodes=eps)

    def modulated():
        for m in mods:
            train_agent(grid_map, cfg, 0, modulation=m, episodes=eps)

    mod_rate = best_rate(modulated, len(mods) * cfg.episodes * cfg.steps, 0.5 if quick else 2.0)
    return {"grn_steps_per_s": kernel_rate, "grn_reference_steps_per_s": ref_rate,
            "grn_speedup_vs_java": kernel_rate / JAVA_STEPS_PER_S,
            "grn_speedup_vs_pygrn": kernel_rate / PYGRN_STEPS_PER_S,
            "modulated_steps_per_s": mod_rate}
