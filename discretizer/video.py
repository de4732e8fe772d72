"""Video of a learned agent driving the physical robot: its modulation, its localiser and its beliefs.

The room view is robotsim's renderer (the true robot, its trail, the true
dirt) with the cells the robot *believes* marked on the grid; over it the
particle cloud and the estimated pose (a ring and a heading line, orange)
beside the true one. A side panel shows the grid the robot believes next to
the true grid, in the paper's ternary cells, with the HUD text below.
"""

from __future__ import annotations

import math
from contextlib import contextmanager

import cv2
import numpy as np

from basekit.cells import DIRECTION_NAMES, MOVES

LOST_ERROR_M = 0.10
"""The HUD calls the robot lost when its estimate is farther than this from the truth (a quarter of a 0.4 m cell)."""
PARTICLE = (250, 120, 20)  # RGB
ESTIMATE = (255, 140, 0)
PANEL_BG = (250, 250, 250)


def is_lost(error_m: float, believed, start, target) -> bool:
    """The HUD's rule: lost when the estimate is more than LOST_ERROR_M from the truth, or the cell the estimate is
    in is neither the step's start cell nor its target (between the two, mid-move, is where a robot should be)."""
    return error_m > LOST_ERROR_M or tuple(believed) not in {tuple(start), tuple(target)}


class AgentVideo:
    """Records the physics run of a transfer: one frame every ``speedup / fps`` simulated seconds."""

    def __init__(self, path, fps: float = 30.0, speedup: float = 8.0, size: int = 640):
        if not (math.isfinite(fps) and math.isfinite(speedup) and fps > 0 and speedup > 0):
            raise ValueError("fps and speedup must be positive and finite")
        self.path, self.fps, self.speedup, self.size = str(path), float(fps), float(speedup), int(size)
        self.frames = 0

    @contextmanager
    def recording(self, env):
        """Yields (reset options, on_step callback) for ``run_agent``; the MP4 appears only if all went well."""
        from robotsim import RenderConfig, Renderer
        from robotsim.render import CELL_COLOURS
        from robotsim.video import VideoWriter

        n = self.size
        renderer = Renderer(env.room, RenderConfig(size=n, show_hud=False))
        panel_w = (n // 2) & ~1
        frame_dt = self.speedup / self.fps
        state = {"next": 0.0, "hud": {"agent": "SARSA(λ)"}, "action": None}

        def to_px(x, y):
            return renderer.to_pixel(x, y)

        def draw_grid(img, cells, x0, y0, side, title):
            k = cells.shape[0]
            c = side / k
            for r in range(k):
                for q in range(k):
                    p0 = (int(x0 + q * c), int(y0 + r * c))
                    p1 = (int(x0 + (q + 1) * c) - 1, int(y0 + (r + 1) * c) - 1)
                    cv2.rectangle(img, p0, p1, CELL_COLOURS.get(int(cells[r, q]), (255, 0, 255)), -1)
            cv2.putText(img, title, (x0, y0 - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (20, 20, 20), 1, cv2.LINE_AA)

        def frame():
            sim = env.truth.sim_view()
            img = renderer.frame(sim, cell_states=env.percept.cells)
            loc = getattr(env.est, "loc", None)
            if loc is not None:
                pts = loc.particles
                step = max(1, len(pts) // 400)
                for x, y, _ in pts[::step]:
                    cv2.circle(img, to_px(x, y), 1, PARTICLE, -1)
            ex, ey, eth = env.est.pose()
            c = to_px(ex, ey)
            radius = env.hardware_spec.radius
            cv2.circle(img, c, max(3, int(round(radius * renderer.scale))), ESTIMATE, 2, cv2.LINE_AA)
            tip = to_px(ex + radius * math.cos(eth), ey + radius * math.sin(eth))
            cv2.line(img, c, tip, ESTIMATE, 2, cv2.LINE_AA)
            panel = np.full((n, panel_w, 3), PANEL_BG, dtype=np.uint8)
            side = min(panel_w - 24, (n - 230) // 2)  # two grids, and room for the HUD below them
            draw_grid(panel, env.percept.cells, 12, 24, side, "believed cells")
            true = env._true_cells()
            draw_grid(panel, true, 12, 48 + side, side, "true cells")
            p = env.truth.pose()
            true_cell = env.room.cell_of(p[0], p[1])
            believed = env.room.cell_of(ex, ey)
            start = env.percept.cell
            act = state["action"]
            target = start if act is None else (start[0] + MOVES[act][0], start[1] + MOVES[act][1])
            error = math.hypot(p[0] - ex, p[1] - ey)
            lost = is_lost(error, believed, start, target)
            hud = {"t": f"{env.driver.time:.1f} s", "sensing": env.sensing.mode,
                   "cell (believed)": f"{believed[0]},{believed[1]}",
                   "cell (true)": f"{true_cell[0]},{true_cell[1]}",
                   "estimate error": f"{100 * error:.1f} cm" + (f"  LOST (> {100 * LOST_ERROR_M:.0f} cm or off "
                                                                 "the step's cells)" if lost else ""),
                   **state["hud"]}
            y = 70 + 2 * side
            for key, value in hud.items():
                if y > n - 6:
                    break
                cv2.putText(panel, f"{key} {value}", (12, y), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (20, 20, 20), 1,
                            cv2.LINE_AA)
                y += 15
            return np.concatenate([img, panel], axis=1)

        with VideoWriter(self.path, (n + panel_w, n), self.fps) as writer:
            def on_tick(env_):
                if env.driver.time + 1e-9 >= state["next"]:
                    writer.write(frame())
                    state["next"] += frame_dt

            def on_step(t, reward, action, values):
                state["action"] = int(action)
                state["hud"] = {"step": t + 1, "next": DIRECTION_NAMES[action], "reward": f"{reward:g}",
                                "alpha": f"{values[0]:.3f}", "gamma": f"{values[1]:.3f}",
                                "lambda": f"{values[2]:.3f}"}

            yield {"on_tick": on_tick}, on_step
            self.frames = writer.frames


class FleetVideo(AgentVideo):
    """Records a room of several robots (``discretizer.fleet.PhysicsFleet``): every robot in its own colour with
    its trail, the true dirt and cells, each agent's pose estimate as a ring of its colour; a frame every
    ``speedup / fps`` simulated seconds."""

    @contextmanager
    def recording(self, fleet):
        """Yields the ``on_tick`` callback for ``fleet.run_agents``; the MP4 appears only if all went well."""
        from basekit.fleet import ROBOT_COLOURS
        from robotsim import RenderConfig, Renderer
        from robotsim.video import VideoWriter

        renderer = Renderer(fleet.room, RenderConfig(size=self.size))
        frame_dt = self.speedup / self.fps
        state = {"next": 0.0}
        with VideoWriter(self.path, (self.size, self.size), self.fps) as writer:
            def on_tick():
                world = fleet.world
                if world.time + 1e-9 < state["next"]:
                    return
                state["next"] += frame_dt
                img = renderer.frame(world.robots[0])
                for i, env in fleet.envs.items():
                    ex, ey, eth = env.est.pose()
                    c = renderer.to_pixel(ex, ey)
                    radius = env.hardware_spec.radius
                    cv2.circle(img, c, max(3, int(round(radius * renderer.scale))), ROBOT_COLOURS[i], 2, cv2.LINE_AA)
                    cv2.line(img, c, renderer.to_pixel(ex + radius * math.cos(eth), ey + radius * math.sin(eth)),
                             ROBOT_COLOURS[i], 2, cv2.LINE_AA)
                writer.write(img)

            yield on_tick
            self.frames = writer.frames
