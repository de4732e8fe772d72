"""The bridge's reports: the one-run table a transfer prints and the Markdown tables of transfer-table.

Plain text from result records; nothing here runs anything.
"""

from __future__ import annotations

from pathlib import Path

from basekit.assets import MAPS as MAPS_DIR


def room_name(path: str) -> str:
    """A shipped room by its place under assets/maps (ros/room), any other by its file name."""
    p = Path(path).resolve()
    return p.relative_to(MAPS_DIR).with_suffix("").as_posix() if p.is_relative_to(MAPS_DIR) else p.stem


TABLE_KEYS = ("map", "noise", "sensing", "estimator", "learn_online", "transfer_ratio", "primitive_success_rate",
              "blocked", "mean_position_error_m", "localisation_error_mean_m", "localisation_error_p95_m",
              "belief_accuracy", "recoveries", "steps_in_wrong_cell", "returns_to_grid", "wall_s")


def table_markdown(rows) -> str:
    """transfer-table's Markdown: one line per room, noise, sensing and agent, the controllers' cells cleaned beside (a
    column each, in the order they ran: the registry's, ``discretizer.controller_registry.classic_names``)."""
    names = list(dict.fromkeys(k for r in rows for k in r["controllers_cell_coverage"]))
    columns = ["room", "noise", "sensing", "agent", "grid cells cleaned", "physics cells cleaned", "transfer ratio",
               "primitive success", "localisation error mean / p95", "belief accuracy", "recoveries",
               "steps in wrong cell", "back to grid", *(f"{k} cells cleaned" for k in names)]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    ctrl_of = {(r["map"], r["noise"]): r["controllers_cell_coverage"] for r in rows if r["controllers_cell_coverage"]}
    for r in rows:
        c = ctrl_of.get((r["map"], r["noise"]), {})
        ratio = "n/a" if r["transfer_ratio"] is None else f"{r['transfer_ratio']:.3f}"
        ctrl = "".join(f" {c[k]:.3f} |" if k in c else "  |" for k in names)
        sensing = r["sensing"] if r["sensing"] == "oracle" else f"{r['sensing']} ({r['estimator']})"
        lines.append(f"| {room_name(r['map'])} | {r['noise']} | {sensing} | "
                     f"{'learning' if r['learn_online'] else 'frozen'} | "
                     f"{r['grid_cell_coverage']:.3f} | {r['physics_cell_coverage']:.3f} | {ratio} | "
                     f"{r['primitive_success_rate']:.3f} | "
                     f"{100 * r['localisation_error_mean_m']:.1f} / {100 * r['localisation_error_p95_m']:.1f} cm | "
                     f"{r['belief_accuracy']:.3f} | {r['recoveries']} | {r['steps_in_wrong_cell']} | "
                     f"{r['returns_to_grid']} |{ctrl}")
    return "\n".join(lines) + "\n"


def same_time_markdown(rows) -> str:
    """transfer-table's second Markdown table: several robots against the lone one in its time (discretizer.physics_fleet)."""
    lines = ["| room | noise | sensing | robots | dirt map | cells cleaned | floor covered | redundancy "
             "| robot collisions | primitives | primitive success | localisation error mean | time |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        sensing = r["sensing"] if r["sensing"] == "oracle" else f"{r['sensing']} ({r['estimator']})"
        dirt_map = "-" if r["robots"] == 1 else (("shared, targets too" if r.get("share_targets") else "shared")
                                                 if r["share_dirt_map"] else "own")
        lines.append(f"| {room_name(r['map'])} | {r['noise']} | {sensing} | {r['robots']} | {dirt_map} | "
                     f"{r['cell_coverage']:.3f} | {r['floor_coverage']:.3f} | {r['redundancy']:.3f} | {r['collisions']} | "
                     f"{r['primitives']} | {r['primitive_success_rate']:.3f} | "
                     f"{100 * r['localisation_error_mean_m']:.1f} cm | {r['time_s']:.0f} s |")
    return "\n".join(lines) + "\n"


def score_text(value) -> str:
    """A score to three decimals, or n/a when undefined."""
    return "n/a" if value is None else f"{value:.3f}"


def format_table(r: dict) -> str:
    """The table one transfer prints: grid against physics, the controllers, the primitives and the localiser."""
    a = r["agent"]
    who = "GRN-modulated" if a["type"] == "grn" else (
        "Q-table" if a["type"] == "q_table" else f"fixed a={a['alpha']:g} g={a['gamma']:g} l={a['lam']:g}")
    trained = "from a Q-table" if a["type"] == "q_table" else f"trained {r['episodes']} grid episodes"
    lines = [f"{r['map']}: SARSA(lambda) agent ({who}), {trained} "
             f"(train score {score_text(r['train_score'])}), {r['steps']} steps, noise {r['noise']}, "
             f"sensing {sensing_text(r)}, seed {r['seed']}",
             f"{'':24s}{'cells cleaned':>14s}{'floor covered':>15s}{'sim time':>10s}",
             f"{'agent on the grid':24s}{r['grid']['cell_coverage']:14.3f}{'':>15s}{'':>10s}",
             f"{'agent in physics':24s}{r['physics']['cell_coverage']:14.3f}{r['physics']['floor_coverage']:15.3f}"
             f"{r['physics']['time_s']:9.0f}s"]
    for name, c in r.get("controllers", {}).items():
        lines.append(f"{name + ' controller':24s}{c['cell_coverage']:14.3f}{c['floor_coverage']:15.3f}"
                     f"{r['physics']['time_s']:9.0f}s")
    ratio = r["transfer_ratio"]
    lines.append(f"transfer ratio {ratio:.3f}" if ratio is not None else "transfer ratio undefined (grid cleaned 0)")
    held = (f" ({r['primitive_success_dynamic']:.3f} against the dynamic grid: {r['moves_into_held_cells']} moves "
            f"into cells a mover or robot held)" if r.get("moves_into_held_cells") else "")
    lines.append(f"primitives: {r['primitives']}, success rate {r['primitive_success_rate']:.3f}{held}, blocked "
                 f"{r['blocked']}, mean position error {100 * r['mean_position_error_m']:.1f} cm (true), "
                 f"steps in the wrong cell {r['steps_in_wrong_cell']}, outcomes {r['reasons']}, "
                 f"back to the grid {r['returns_to_grid']} times")
    if r["sensing"] != "oracle":
        lines.append(f"localisation error {100 * r['localisation_error_mean_m']:.1f} cm mean, "
                     f"{100 * r['localisation_error_p95_m']:.1f} cm 95th percentile; belief accuracy "
                     f"{r['belief_accuracy']:.3f}; recoveries {r['recoveries']}; localiser updates "
                     f"{r['localiser_updates']}")
    k = r.get("kidnap")
    if k:
        back = k["recovered_after_primitives"]
        lines.append(f"kidnapped before step {k['step']}: " + (
            f"estimate back within {100 * k['within_m']:.0f} cm after {back} primitives" if back is not None
            else "the estimate never came back"))
    return "\n".join(lines)


def standing_text(r: dict) -> str:
    """Where the agent stands, in plain words: its floor against each controller's, the planner's and the limit's."""
    floor = r["physics"]["floor_coverage"]
    rec = r["physics"].get("record") or {}
    controllers = r.get("controllers", {})
    parts = [f"the agent covered {floor:.3f} of the reachable floor in {r['physics']['time_s']:.0f} s"]
    if controllers:
        best_name, best = max(controllers.items(), key=lambda kv: kv[1]["floor_coverage"])
        beaten = [n for n, c in controllers.items() if c["floor_coverage"] < floor]
        parts.append(f"it beats {', '.join(beaten) if beaten else 'none'} of the {len(controllers)} controllers; "
                     f"the best, {best_name}, covered {best['floor_coverage']:.3f} "
                     f"({'+' if floor >= best['floor_coverage'] else ''}{floor - best['floor_coverage']:.3f} for the "
                     "agent)")
    ceiling = r["physics"].get("grid_ceiling")
    if ceiling is not None:
        parts.append(f"every N/E/S/W move between the {ceiling['component_cells']} free cells of the grid an agent "
                     f"can reach here (of {ceiling['free_cells']}) sweeps {ceiling['floor']:.3f} of this floor, so no "
                     "agent on the paper's grid gets much beyond that, however it learns and however long it runs")
    if rec.get("t_min_s"):
        parts.append(f"the physical limit (brush width x top speed, turns ignored) covers all of it by T_min = "
                     f"{rec['t_min_s']:.0f} s (the run lasted {r['physics']['time_s'] / rec['t_min_s']:.1f} T_min)")
    return "where it stands (one seed; `discretizer study` gives intervals over many): " + "; ".join(parts)


def sensing_text(r: dict) -> str:
    """What the robot sensed, in words."""
    return "oracle (true pose and dirt: upper bound)" if r["sensing"] == "oracle" else (
        f"{r['sensing']} vacuum, {r['estimator']} localisation, own dirt belief")


def kidnap_markdown(rows, within: int, trials: int) -> str:
    """kidnap-table's Markdown: per room, how many trials found the robot again and after how many primitives."""
    lines = [f"| room | recovered within {within} primitives | primitives to recover, per seed |", "|---|---|---|"]
    for r in rows:
        per_seed = ", ".join("never" if b is None else str(b) for b in r["primitives_to_recover"])
        lines.append(f"| {room_name(r['map'])} | {r['recovered']} / {trials} | {per_seed} |")
    return "\n".join(lines) + "\n"
