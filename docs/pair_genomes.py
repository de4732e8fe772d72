"""Paired comparison of two genomes' dynamic GRN agents from the rows of one or more ``ablation.csv`` files.

Run from the repository root::

    python docs/pair_genomes.py --csv runs/abl_long30/ablation.csv --pair long30_g50_run00,long30_g200_run00

Every ablation trains each genome on the same evaluation seeds (map and agent stream), so two genomes'
``dynamic`` rows of one setting and seed are a pair, also across files of the same seeds. For each pair
of genomes, setting and score column: the median of (second − first) per seed, its bootstrap 95 %
interval and a two-sided Wilcoxon test (``neuromod.ablation.paired_stats``), Holm-adjusted over every
line printed. Prints a markdown table; writes nothing.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys

import numpy as np

sys.path.insert(0, os.getcwd())

from neuromod.ablation import ALPHA, COLUMNS, holm, paired_stats  # noqa: E402


def dynamic_scores(paths) -> dict:
    """(genome, setting, seed) -> {column: score} of every dynamic row; a key met twice must agree."""
    out = {}
    for path in paths:
        with open(path, newline="") as f:
            rows = csv.DictReader(line for line in f if not line.startswith("#"))
            for r in rows:
                if r["agent"] != "dynamic":
                    continue
                key = (r["genome"], r["setting"], int(r["seed"]))
                scores = {c: float(r[c]) for c in COLUMNS}
                if out.setdefault(key, scores) != scores:
                    raise SystemExit(f"error: {path}: genome {key[0]}, setting {key[1]}, seed {key[2]}: "
                                     "two files disagree")
    return out


def compare(scores: dict, pairs, seed: int = 0, n_boot: int = 10_000) -> list[dict]:
    lines = []
    for pi, (a, b) in enumerate(pairs):
        settings = list(dict.fromkeys(k[1] for k in scores if k[0] == a))
        if not settings:
            raise SystemExit(f"error: --pair: no dynamic rows of genome {a}")
        for si, s in enumerate(settings):
            seeds = sorted(k[2] for k in scores if k[:2] == (a, s))
            if sorted(k[2] for k in scores if k[:2] == (b, s)) != seeds:
                raise SystemExit(f"error: --pair: genomes {a} and {b} were not run on the same seeds of {s}")
            for ci, c in enumerate(COLUMNS):
                first = np.array([scores[(a, s, x)][c] for x in seeds])
                second = np.array([scores[(b, s, x)][c] for x in seeds])
                rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(pi, si, ci)))
                lines.append({"first": a, "second": b, "setting": s, "column": c, "first_mean": float(first.mean()),
                              "second_mean": float(second.mean()), **paired_stats(second - first, rng, n_boot)})
    for line, p in zip(lines, holm([x["p"] for x in lines])):
        line["p_holm"] = float(p)
    return lines


def markdown(lines: list[dict]) -> str:
    out = ["| first | second | setting | score | first (mean) | second (mean) | second − first, median [95 %] |",
           "|---|---|---|---|---|---|---|"]
    for x in lines:
        mark = "**" if x["p_holm"] < ALPHA else ""
        out.append(f"| {x['first']} | {x['second']} | {x['setting']} | {x['column'].split('_')[0]} | "
                   f"{x['first_mean']:.3f} | {x['second_mean']:.3f} | {mark}{x['median_diff']:+.3f}{mark} "
                   f"[{x['ci_low']:+.3f}, {x['ci_high']:+.3f}] p={x['p_holm']:.2g} |")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--csv", action="append", required=True, help="an ablation.csv, repeatable")
    p.add_argument("--pair", action="append", required=True, help="FIRST,SECOND genome names, repeatable")
    args = p.parse_args(argv)
    pairs = [tuple(x.split(",")) for x in args.pair]
    if any(len(x) != 2 for x in pairs):
        raise SystemExit("error: --pair: expected FIRST,SECOND")
    print(markdown(compare(dynamic_scores(args.csv), pairs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
