"""The transfer comparison as a figure: coverage per step on the grid and in physics, and per second."""

from __future__ import annotations

from pathlib import Path


def coverage_figure(result: dict, path: Path) -> None:
    from basekit.atomic import save_figure
    from neuromod.plots import plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    left.plot(result["grid"]["cell_curve"], label="grid (neuromod)", lw=2)
    left.plot(result["physics"]["cell_curve"], label="physics (pymunk)", lw=2, ls="--")
    left.set_xlabel("agent step (one N/E/S/W move)")
    left.set_ylabel("fraction of dirty cells cleaned")
    ratio = result["transfer_ratio"]
    left.set_title(f"transfer ratio {ratio:.3f}" if ratio is not None else "transfer ratio undefined")
    left.legend()
    curve = result["physics"]["cell_curve"]
    dt = result["physics"]["time_s"] / max(1, len(curve) - 1)
    right.plot([i * dt for i in range(len(curve))], curve,
               label="learned agent (cells cleaned)", lw=2)
    for name, ctrl in result.get("controllers", {}).items():
        if ctrl["floor_curve"]:
            right.plot(*zip(*ctrl["floor_curve"]), lw=1,
                       label=f"{name}: floor covered (cells cleaned {ctrl['cell_coverage']:.2f} at the end)")
    right.set_xlabel("simulated seconds")
    right.set_ylabel("fraction: cells cleaned (agent), floor covered (controllers)")
    right.set_title("same room, same simulated time")
    right.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=110, bbox_inches="tight")
