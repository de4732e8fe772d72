"""What a finished study writes: the CSV, the summary with intervals, the paired comparisons, the plots, the page.

- Summary, per room x sensing x robots x controller: the mean over seeds and
  its percentile-bootstrap 95 % interval (``neuromod.stats.bootstrap_mean_ci``)
  of the floor covered at T_min, at 2 T_min and at the end of the run, of the
  cells cleaned and the area under the curve at the end, and of the time to
  90 % of the floor (over the seeds that got there, also as a multiple of T_min).
- Paired comparisons on the same seeds (``neuromod.ablation.paired_stats`` and
  ``holm``, the ablation's statistics): every agent against every classic
  controller (or the pairs ``--compare`` names), per metric, the median of
  (agent - other) with its bootstrap interval and a two-sided Wilcoxon test;
  Holm's correction within each family: one agent in one room (sensing,
  robots), over its opponents and metrics. A family per agent and room keeps
  the question "does this agent beat these controllers here?" testable with
  ten seeds (the smallest two-sided Wilcoxon p with 10 seeds is 0.002).
- Per room, a coverage-vs-time plot: each controller's mean floor curve with
  a pointwise bootstrap 95 % band, and the physical limit min(1, t / T_min).
- ``report.html``: all of it, and one seed per room on video, every
  controller side by side (relative links: zip the folder and share it).
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

from basekit.atomic import save_figure, write_atomic, write_json
from discretizer.app.study_runs import AGENT, CLASSIC
from discretizer.pace import DEFAULT_PACE

CSV_FIELDS = ("room", "controller", "kind", "seed", "sensing", "robots", "noise", "seconds", "t_min_s",
              "floor", "cells", "distance_m", "bumps", "overlap", "time_to_50_s", "time_to_80_s", "time_to_90_s",
              "time_to_95_s", "time_to_90_over_t_min", "auc", "train_score", "primitives", "curve")
ALPHA = 0.05
PLOT_BOOTSTRAP = 2000  # resamples per point of a plotted band (the tables use the study's --bootstrap)


def _groups(rows: list[dict]) -> dict[tuple, list[dict]]:
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault((r["room"], r["sensing"], r["robots"]), []).append(r)
    return out


def _floor_at(row: dict, t: float) -> float:
    """The floor fraction at time ``t`` (the last 1 s sample at or before it)."""
    curve = row["curve"]
    return float(curve[min(len(curve) - 1, int(np.floor(t + 1e-9)))])


def _rng(seed: int, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def _stat(values, rng, n_boot) -> dict:
    from neuromod.stats import bootstrap_mean_ci

    if not len(values):
        return {"mean": None, "ci_low": None, "ci_high": None, "n": 0}
    lo, hi = bootstrap_mean_ci(values, rng, n_boot)
    return {"mean": float(np.mean(values)), "ci_low": lo, "ci_high": hi, "n": len(values)}


def summarise(rows: list[dict], controllers: list[str], seed: int, n_boot: int) -> list[dict]:
    """One entry per room, sensing, robots and controller: means with bootstrap 95 % intervals (module docstring)."""
    out = []
    for gi, (group, part) in enumerate(_groups(rows).items()):
        room, sensing, robots = group
        for ci, c in enumerate(controllers):
            runs = [r for r in part if r["controller"] == c]
            if not runs:
                continue
            t_min, seconds = runs[0]["t_min_s"], runs[0]["seconds"]
            times = {"t_min": t_min, "2_t_min": 2 * t_min, "end": seconds}
            entry = {"room": room, "sensing": sensing, "robots": robots, "controller": c, "kind": runs[0]["kind"],
                     "seeds": len(runs), "t_min_s": t_min, "seconds": seconds}
            for k, (name, t) in enumerate(times.items()):
                if t <= seconds + 1e-9:
                    entry[f"floor_at_{name}"] = _stat([_floor_at(r, t) for r in runs], _rng(seed, gi, ci, k), n_boot)
            for k, col in enumerate(("cells", "auc", "distance_m", "bumps"), start=10):
                entry[col] = _stat([float(r[col]) for r in runs], _rng(seed, gi, ci, k), n_boot)
            reached = [r["time_to_90_s"] for r in runs if r["time_to_90_s"] is not None]
            entry["time_to_90_s"] = _stat(reached, _rng(seed, gi, ci, 20), n_boot)
            entry["time_to_90_over_t_min"] = _stat([t / t_min for t in reached], _rng(seed, gi, ci, 21), n_boot)
            out.append(entry)
    return out


def default_pairs(controllers: list[str], kinds: dict[str, str]) -> list[tuple[str, str]]:
    """Every agent against every controller that is not an agent."""
    agents = [c for c in controllers if kinds[c] == AGENT]
    others = [c for c in controllers if kinds[c] != AGENT]
    return [(a, b) for a in agents for b in others]


def compare(rows: list[dict], pairs: list[tuple[str, str]], metrics: list[str], seed: int, n_boot: int) -> list[dict]:
    """Paired comparisons (module docstring): per group, pair and metric, agent - other on the same seeds."""
    from neuromod.ablation import holm, paired_stats

    out = []
    for gi, (group, part) in enumerate(_groups(rows).items()):
        room, sensing, robots = group
        by = {(r["controller"], r["seed"]): r for r in part}
        means = {}
        for (c, _), r in by.items():
            means.setdefault(c, []).append(r)
        for pi, (a, b) in enumerate(pairs):
            seeds = sorted(s for (c, s) in by if c == a and (b, s) in by)
            if not seeds:
                continue
            for mi, m in enumerate(metrics):
                va = np.array([float(by[(a, s)][m]) for s in seeds])
                vb = np.array([float(by[(b, s)][m]) for s in seeds])
                st = paired_stats(vb - va, _rng(seed, 1000 + gi, pi, mi), n_boot)  # wins: seeds where a is higher
                out.append({"room": room, "sensing": sensing, "robots": robots, "agent": a, "other": b, "metric": m,
                            "agent_mean": float(va.mean()), "other_mean": float(vb.mean()),
                            "median_diff": -st["median_diff"], "mean_diff": -st["mean_diff"],
                            "ci_low": -st["ci_high"], "ci_high": -st["ci_low"], "p": st["p"], "n": st["n"],
                            "wilcoxon_W": st["wilcoxon_W"], "agent_wins": st["wins"], "agent_losses": st["losses"]})
    families: dict[tuple, list[int]] = {}
    for i, c in enumerate(out):
        families.setdefault((c["room"], c["sensing"], c["robots"], c["agent"]), []).append(i)
    for idx in families.values():
        for i, p in zip(idx, holm([out[i]["p"] for i in idx])):
            c = out[i]
            c["p_holm"] = float(p)
            c["family_size"] = len(idx)
            c["agent_better"] = bool(p < ALPHA and c["median_diff"] > 0)
            c["agent_worse"] = bool(p < ALPHA and c["median_diff"] < 0)
    return out


def best_classic(summary: list[dict], group: tuple, metric: str = "floor_at_end") -> str | None:
    """The classic controller with the highest mean ``metric`` in ``group`` (None if the study has none)."""
    cands = [s for s in summary if (s["room"], s["sensing"], s["robots"]) == group and s["kind"] == CLASSIC]
    if not cands:
        return None
    return max(cands, key=lambda s: (s[metric]["mean"], s["controller"]))["controller"]


# ---------------------------------------------------------------- text

def _ci(s: dict | None, digits: int = 3, scale: float = 1.0) -> str:
    if not s or s.get("mean") is None:
        return "–"
    return (f"{scale * s['mean']:.{digits}f} [{scale * s['ci_low']:.{digits}f}, {scale * s['ci_high']:.{digits}f}]")


def _cmp_cell(c: dict | None) -> str:
    if c is None:
        return "–"
    mark = "**" if c["p_holm"] < ALPHA else ""
    return (f"{mark}{c['median_diff']:+.3f}{mark} [{c['ci_low']:+.3f}, {c['ci_high']:+.3f}] "
            f"p={c['p_holm']:.2g} ({c['agent_wins']}/{c['n']})")


def _group_label(group: tuple, multi: dict) -> str:
    room, sensing, robots = group
    parts = [room]
    if multi["sensing"]:
        parts.append(sensing)
    if multi["robots"]:
        parts.append(f"{robots} robot{'s' if robots > 1 else ''}")
    return ", ".join(parts)


def summary_tables(summary: list[dict], groups: list[tuple], multi: dict, labels: dict) -> list[tuple[str, list, list]]:
    """(title, header, rows) per group: the summary table as cells of text."""
    out = []
    for g in groups:
        part = [s for s in summary if (s["room"], s["sensing"], s["robots"]) == g]
        if not part:
            continue
        t_min, seconds = part[0]["t_min_s"], part[0]["seconds"]
        header = ["controller", f"floor at T_min ({t_min:.0f} s)", f"floor at 2 T_min ({2 * t_min:.0f} s)",
                  f"floor at the end ({seconds:.0f} s)", "cells cleaned", "AUC", "time to 90 % (s)",
                  "time to 90 % / T_min", "reached 90 %"]
        rows = []
        for s in part:
            rows.append([labels.get(s["controller"], s["controller"]), _ci(s.get("floor_at_t_min")),
                         _ci(s.get("floor_at_2_t_min")), _ci(s.get("floor_at_end")), _ci(s["cells"]), _ci(s["auc"]),
                         _ci(s["time_to_90_s"], 0), _ci(s["time_to_90_over_t_min"], 2),
                         f"{s['time_to_90_s']['n']}/{s['seeds']}"])
        out.append((f"{_group_label(g, multi)}: T_min {t_min:.0f} s, run {seconds:.0f} s", header, rows))
    return out


def comparison_tables(comparisons: list[dict], summary: list[dict], groups: list[tuple], metrics: list[str],
                      multi: dict, labels: dict) -> list[tuple[str, list, list]]:
    """(title, header, rows) per group and metric: each agent against each other controller."""
    out = []
    for g in groups:
        part = [c for c in comparisons if (c["room"], c["sensing"], c["robots"]) == g]
        if not part:
            continue
        best = best_classic(summary, g)
        agents = list(dict.fromkeys(c["agent"] for c in part))
        others = list(dict.fromkeys(c["other"] for c in part))
        for m in metrics:
            header = ["agent"] + [labels.get(o, o) + (" (best classic)" if o == best else "") for o in others]
            rows = []
            for a in agents:
                cells = {c["other"]: c for c in part if c["agent"] == a and c["metric"] == m}
                rows.append([labels.get(a, a)] + [_cmp_cell(cells.get(o)) for o in others])
            out.append((f"{_group_label(g, multi)}: {m}, agent − other", header, rows))
    return out


def _markdown_table(header, rows) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def standings(summary: list[dict], comparisons: list[dict], groups: list[tuple], multi: dict,
              labels: dict, rooms: dict | None = None) -> list[str]:
    """One plain sentence per group and agent: where it stands against the best classic controller and the limit;
    and, per one-robot group with an agent, the grid agents' ceiling there (``rooms``: the study's rooms,
    ``room_limit``)."""
    lines = []
    for g in groups:
        part = {s["controller"]: s for s in summary if (s["room"], s["sensing"], s["robots"]) == g}
        best = best_classic(summary, g)
        limit = (rooms or {}).get(g[0], {})
        # One robot: a fleet's other robots start elsewhere, maybe in another part of the grid.
        if "grid_floor_ceiling" in limit and g[2] == 1 and any(s["kind"] == AGENT for s in part.values()):
            text = (f"{_group_label(g, multi)}: every N/E/S/W move between the free cells of the grid an agent can "
                    f"reach here sweeps {limit['grid_floor_ceiling']:.2f} of the floor, and those cells are "
                    f"{limit['grid_cell_ceiling']:.2f} of the cells, so no agent on the paper's grid gets much beyond "
                    "that, however it learns and however long it runs")
            if best is not None:
                b = part[best]
                text += (f"; the best classic controller, {best}, covers {b['floor_at_end']['mean']:.2f} in "
                         f"{b['seconds']:.0f} s")
            lines.append(text + ".")
        for c, s in part.items():
            if s["kind"] != AGENT:
                continue
            end = s["floor_at_end"]["mean"]
            text = f"{_group_label(g, multi)}: {labels.get(c, c)} covers {end:.2f} of the floor in {s['seconds']:.0f} s"
            if best is not None:
                b = part[best]
                cmp = next((x for x in comparisons if (x["room"], x["sensing"], x["robots"]) == g and x["agent"] == c
                            and x["other"] == best and x["metric"] == "floor"), None)
                verdict = ""
                if cmp is not None:
                    verdict = (" (significantly more)" if cmp["agent_better"] else " (significantly less)"
                               if cmp["agent_worse"] else " (no significant difference)")
                    verdict += f", Holm p={cmp['p_holm']:.2g}"
                text += f"; the best classic controller, {best}, {b['floor_at_end']['mean']:.2f}{verdict}"
            t90 = s["time_to_90_over_t_min"]
            text += ("; it never reaches 90 %" if t90["n"] == 0 else
                     f"; it reaches 90 % in {t90['n']}/{s['seeds']} seeds, at {t90['mean']:.1f} x T_min")
            text += f"; the limit covers it all at T_min = {s['t_min_s']:.0f} s."
            lines.append(text)
    return lines


def _pace_text(cfg) -> str:
    """The planner's pace for the page's and summary's first line, when not the default."""
    return "" if cfg.pace == DEFAULT_PACE else f"; planner pace {cfg.pace}"


def summary_markdown(cfg, meta: dict, summary: list[dict], comparisons: list[dict], groups: list[tuple],
                     multi: dict, labels: dict, timing: dict) -> str:
    lines = ["# Coverage study (discretizer study)", "",
             f"{len(cfg.rooms)} rooms × {len(cfg.controllers)} controllers × {cfg.seeds} seeds "
             f"({cfg.seed_list[0]}-{cfg.seed_list[-1]}) × sensing {', '.join(cfg.sensings)} × robots "
             f"{', '.join(map(str, cfg.robots))}; noise {cfg.noise}{_pace_text(cfg)}; each room run for "
             + (f"{cfg.seconds:g} s" if cfg.seconds is not None else f"{cfg.time_factor:g} × T_min")
             + f"; agents trained {cfg.episodes} grid episodes of {cfg.steps} steps. neuromod {meta['version']}. "
             f"{timing['text']}", "",
             "Coverage is the fraction of the reachable floor the brush has passed over (ground truth); "
             "T_min = reachable area / (brush width × top speed), the time no robot can beat. Each cell: mean over "
             "seeds [bootstrap 95 % interval]; time to 90 % over the seeds that reached it.", ""]
    lines += ["## Where the agents stand", ""] + [f"- {s}" for s in standings(summary, comparisons, groups, multi,
                                                                               labels, meta.get("rooms"))] + [""]
    for title, header, rows in summary_tables(summary, groups, multi, labels):
        lines += [f"## {title}", ""] + _markdown_table(header, rows) + [""]
    if comparisons:
        lines += ["## Paired comparisons", "",
                  "Each cell: median over seeds of (agent − other) [bootstrap 95 % interval], Holm-adjusted p of a "
                  "two-sided Wilcoxon signed-rank test (family: one agent in one room, over its opponents and "
                  "metrics), (seeds the agent scored higher / seeds); **bold** when p < 0.05.", ""]
        for title, header, rows in comparison_tables(comparisons, summary, groups, list(cfg.metrics), multi, labels):
            lines += [f"### {title}", ""] + _markdown_table(header, rows) + [""]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- figures

def curves_figure(rows: list[dict], group: tuple, controllers: list[str], labels: dict, path: Path, seed: int,
                  ceiling: float | None = None) -> None:
    """Mean floor curve per controller with its pointwise bootstrap 95 % band, the limit min(1, t / T_min) and,
    given, the grid agents' ceiling (``discretizer.raster.grid_ceiling``)."""
    from neuromod.plots import plt

    part = [r for r in rows if (r["room"], r["sensing"], r["robots"]) == group]
    t_min, seconds = part[0]["t_min_s"], part[0]["seconds"]
    fig, ax = plt.subplots(figsize=(10, 4.6))
    t = np.arange(int(np.floor(seconds + 1e-9)) + 1, dtype=float)
    ax.plot(t, np.minimum(1.0, t / t_min), color="black", ls="--", lw=1.5,
            label=f"physical limit min(1, t / T_min), T_min = {t_min:.0f} s")
    if ceiling is not None:
        ax.axhline(ceiling, color="grey", ls=":", lw=1.5, label=f"every move of the grid agents swept ({ceiling:.2f})")
    cmap = plt.get_cmap("tab20")
    for k, c in enumerate(controllers):
        curves = [r["curve"] for r in part if r["controller"] == c]
        if not curves:
            continue
        n = min(len(x) for x in curves)
        y = np.array([x[:n] for x in curves], dtype=float)
        rng = _rng(seed, 2000, k)
        boot = y[rng.integers(0, len(y), size=(PLOT_BOOTSTRAP, len(y)))].mean(axis=1)
        lo, hi = np.percentile(boot, [2.5, 97.5], axis=0)
        colour = cmap(k % 20)
        ax.fill_between(t[:n], lo, hi, color=colour, alpha=0.2, lw=0)
        ax.plot(t[:n], y.mean(axis=0), color=colour, lw=1.6, label=labels.get(c, c))
    ax.set_xlim(0, seconds)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("simulated seconds")
    ax.set_ylabel("fraction of the reachable floor covered")
    ax.set_title(f"{group[0]} ({group[1]}, {group[2]} robot{'s' if group[2] > 1 else ''}): mean of "
                 f"{len(set(r['seed'] for r in part))} seeds, 95 % bootstrap bands")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout()
    save_figure(fig, path, dpi=90)


def plot_name(group: tuple, multi: dict) -> str:
    room, sensing, robots = group
    name = "coverage_" + room.replace("/", "_")
    if multi["sensing"]:
        name += f"_{sensing}"
    if multi["robots"]:
        name += f"_{robots}robots"
    return name + ".png"


# ---------------------------------------------------------------- the page

PAGE_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1400px; color: #222; padding: 0 1em; }
table { border-collapse: collapse; margin: 0.5em 0 1.2em; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 3px 7px; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f2f2f2; }
.videos { display: flex; flex-wrap: wrap; gap: 10px; }
figure { margin: 0; }
figcaption { font-size: 12px; text-align: center; }
img.plot { max-width: 100%; }
.note { color: #555; font-size: 13px; }
"""


def _html_table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_cell_html(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _cell_html(text: str) -> str:
    s = html.escape(text)
    while "**" in s:
        s = s.replace("**", "<b>", 1).replace("**", "</b>", 1)
    return s


def report_html(cfg, meta: dict, summary: list[dict], comparisons: list[dict], groups: list[tuple], multi: dict,
                labels: dict, videos: dict, timing: dict) -> str:
    """The page: for each room its plot, summary table, comparisons and (one seed) every controller on video."""
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
             "<title>Coverage study</title>", f"<style>{PAGE_STYLE}</style></head><body>",
             "<h1>Coverage study</h1>",
             f"<p class='note'>{len(cfg.rooms)} rooms × {len(cfg.controllers)} controllers × {cfg.seeds} seeds, "
             f"sensing {html.escape(', '.join(cfg.sensings))}, robots {', '.join(map(str, cfg.robots))}, noise "
             f"{html.escape(cfg.noise + _pace_text(cfg))}; neuromod {html.escape(meta['version'])}. "
             f"{html.escape(timing['text'])} "
             f"Command: <code>{html.escape(' '.join(meta['command']))}</code></p>",
             "<p class='note'>Coverage: the fraction of the reachable floor the brush has passed over (ground truth). "
             "T_min = reachable area / (brush width × top speed): no robot covers the floor faster. Cells: mean "
             "over seeds [bootstrap 95 % interval].</p>",
             "<h2>Where the agents stand</h2><ul>"]
    parts += [f"<li>{html.escape(s)}</li>" for s in standings(summary, comparisons, groups, multi, labels,
                                                               meta.get("rooms"))]
    parts.append("</ul>")
    tables = {t[0].split(":")[0]: t for t in summary_tables(summary, groups, multi, labels)}
    cmp_tables = comparison_tables(comparisons, summary, groups, list(cfg.metrics), multi, labels)
    for g in groups:
        label = _group_label(g, multi)
        parts.append(f"<h2>{html.escape(label)}</h2>")
        parts.append(f"<img class='plot' src='{plot_name(g, multi)}' alt='coverage over time in {html.escape(label)}'>")
        if label in tables:
            title, header, rows = tables[label]
            parts.append(f"<h3>{html.escape(title)}</h3>" + _html_table(header, rows))
        for title, header, rows in cmp_tables:
            if title.split(":")[0] == label:
                parts.append(f"<h3>{html.escape(title)}</h3>" + _html_table(header, rows))
        vids = videos.get(g, [])
        if vids:
            parts.append(f"<h3>Seed {cfg.seed_list[0]} on video, every controller side by side</h3>"
                         "<div class='videos'>")
            for c, src in vids:
                parts.append(f"<figure><video src='{html.escape(src)}' width='320' height='320' muted loop autoplay "
                             f"playsinline controls preload='auto'></video><figcaption>{html.escape(labels.get(c, c))}"
                             "</figcaption></figure>")
            parts.append("</div>")
    if comparisons:
        parts.append("<p class='note'>Comparisons: median over seeds of (agent − other) [bootstrap 95 % interval], "
                     "Holm-adjusted p of a two-sided Wilcoxon signed-rank test (family: one agent in one room), "
                     "(seeds the agent scored higher / seeds); bold when p &lt; 0.05.</p>")
    parts.append("<p class='note'>Files: <a href='study.csv'>study.csv</a> (one row per run, with its curve), "
                 "<a href='summary.md'>summary.md</a>, <a href='summary.json'>summary.json</a>.</p></body></html>")
    return "\n".join(parts) + "\n"


# ---------------------------------------------------------------- everything

def timing_of(runs_cost: list[tuple[str, float, float | None]], wall: float, workers, scheduler, ran: int) -> dict:
    """Wall times: the study's, and per kind of run the mean wall and CPU time per run (CPU time is what a quiet
    core needs: on a shared machine a run's wall time is its CPU time stretched by the load)."""
    per: dict[str, list[tuple[float, float | None]]] = {}
    for kind, w, c in runs_cost:
        per.setdefault(kind, []).append((w, c))
    where = "a Dask cluster" if scheduler else f"{workers or 'all'} worker(s)"
    cpu = {k: float(np.mean([c for _, c in v])) for k, v in per.items() if all(c is not None for _, c in v)}
    total_cpu = sum(c for v in per.values() for _, c in v if c is not None)
    text = (f"Wall time {wall:.0f} s with {where} ({ran} runs this invocation); per run, mean wall / CPU time: "
            + ", ".join(f"{k} {np.mean([w for w, _ in v]):.1f} / "
                        + (f"{cpu[k]:.1f} s" if k in cpu else "n/a") for k, v in per.items())
            + f"; CPU time of all runs {total_cpu:.0f} s.")
    return {"wall_s": wall, "workers": workers, "scheduler": scheduler, "ran": ran,
            "mean_run_wall_s": {k: float(np.mean([w for w, _ in v])) for k, v in per.items()},
            "mean_run_cpu_s": cpu, "runs_cpu_s": total_cpu, "text": text}


def write_outputs(out: Path, cfg, meta: dict, plan, rows: list[dict], catalog: dict, wall: float, workers=None,
                  scheduler=None, trained: int = 0, ran: int = 0) -> dict:
    """study.csv, summary.md/json, one plot per room, report.html (and study.json marked complete); ``catalog``:
    the study's controllers by name (``discretizer.app.study.catalogue``)."""
    labels = {c: catalog[c].label or c for c in cfg.controllers}
    kinds = {c: catalog[c].kind for c in cfg.controllers}
    groups = list(_groups(rows))
    multi = {"sensing": len(cfg.sensings) > 1, "robots": len(cfg.robots) > 1}
    pairs = [tuple(p.split(":")) for p in cfg.compare] or default_pairs(list(cfg.controllers), kinds)
    summary = summarise(rows, list(cfg.controllers), cfg.seed, cfg.bootstrap)
    comparisons = compare(rows, pairs, list(cfg.metrics), cfg.seed, cfg.bootstrap)
    runs_cost = []
    from basekit.errors import InputError
    from basekit.userfiles import read_json

    for p in plan:
        data = read_json(out / "runs" / f"{p.index:05d}.json", error=InputError)
        runs_cost.append((kinds[p.controller], float(data["wall_s"]), data.get("cpu_s")))
    timing = timing_of(runs_cost, wall, workers, scheduler, ran)
    header = {"version": meta["version"], "command": meta["command"], "seed": cfg.seed, "seeds": cfg.seed_list,
              "digest": meta["digest"], "started": meta["started"]}
    fields = CSV_FIELDS
    if cfg.pace != DEFAULT_PACE:  # the planner's pace: in the header and a column, only when not the default
        header["pace"] = cfg.pace
        fields = (*CSV_FIELDS[:CSV_FIELDS.index("noise") + 1], "pace", *CSV_FIELDS[CSV_FIELDS.index("noise") + 1:])
    write_atomic(out / "study.csv", csv_text(rows, header, fields))
    has_agent = any(kinds[c] == AGENT for c in cfg.controllers)
    for g in groups:
        ceiling = meta.get("rooms", {}).get(g[0], {}).get("grid_floor_ceiling")
        curves_figure(rows, g, list(cfg.controllers), labels, out / plot_name(g, multi), cfg.seed,
                      ceiling if has_agent and g[2] == 1 else None)
    videos: dict[tuple, list] = {}
    for p in plan:
        if p.video is not None and (out / p.video).is_file():
            videos.setdefault((p.room, p.sensing, p.robots), []).append((p.controller, p.video))
    md = summary_markdown(cfg, meta, summary, comparisons, groups, multi, labels, timing)
    write_atomic(out / "summary.md", md)
    write_json(out / "summary.json", {"version": meta["version"], "command": meta["command"], "config": cfg.to_dict(),
                                      "seed": cfg.seed, "wall_s": wall, "timing": timing, "trained": trained,
                                      "rooms": meta["rooms"], "summary": summary, "comparisons": comparisons})
    write_atomic(out / "report.html", report_html(cfg, meta, summary, comparisons, groups, multi, labels, videos,
                                                  timing))
    write_json(out / "study.json", {**meta, "complete": True, "timing": timing})
    return {"summary": summary, "comparisons": comparisons, "markdown": md, "timing": timing,
            "standings": standings(summary, comparisons, groups, multi, labels, meta.get("rooms"))}


def csv_text(rows: list[dict], header: dict, fields: tuple[str, ...] = CSV_FIELDS) -> str:
    """The study's CSV: a JSON header line (``# {...}``), the column names (``fields``), one line per run (curve as
    JSON)."""
    import csv
    import io

    buf = io.StringIO()
    buf.write("# " + json.dumps(header, sort_keys=True) + "\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(fields)
    for r in rows:
        w.writerow(["" if r[f] is None else json.dumps(r[f], separators=(",", ":")) if f == "curve"
                    else f"{r[f]:.10g}" if isinstance(r[f], float) else str(r[f]) for f in fields])
    return buf.getvalue()

