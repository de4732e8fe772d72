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


def _dot_offsets() -> tuple[np.ndarray, np.ndarray]:
    canvas = np.zeros((7, 7), np.uint8)
    cv2.circle(canvas, (3, 3), 1, 255, -1)
    dy, dx = np.nonzero(canvas)
    return dy - 3, dx - 3


DOT_DY, DOT_DX = _dot_offsets()


def draw_dots(img: np.ndarray, cols: np.ndarray, rows: np.ndarray, colour) -> None:
    """``cv2.circle(img, (col, row), 1, colour, -1)`` at every point, in one indexing step (the particle cloud)."""
    r = np.asarray(rows)[:, None] + DOT_DY[None, :]
    c = np.asarray(cols)[:, None] + DOT_DX[None, :]
    inside = (r >= 0) & (r < img.shape[0]) & (c >= 0) & (c < img.shape[1])
    img[r[inside], c[inside]] = colour


def cell_spans(side: int, k: int) -> np.ndarray:
    """How many of ``side`` pixels each of ``k`` cells covers when cell q spans pixels int(q * side / k) up to
    int((q + 1) * side / k) - 1, as ``cv2.rectangle`` fills them one by one."""
    c = side / k
    return np.diff([int(q * c) for q in range(k + 1)])


def upscale(colours: np.ndarray, spans: np.ndarray) -> np.ndarray:
    """A (k, k, 3) image of cell colours as pixels, cell (r, q) filling ``spans[r]`` rows and ``spans[q]`` columns."""
    return np.repeat(np.repeat(colours, spans, axis=0), spans, axis=1)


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
        from robotsim.render import cell_colours
        from robotsim.video import VideoWriter

        n = self.size
        renderer = Renderer(env.room, RenderConfig(size=n, show_hud=False))
        panel_w = (n // 2) & ~1
        frame_dt = self.speedup / self.fps
        state = {"next": 0.0, "hud": {"agent": "SARSA(λ)"}, "action": None}
        blank_panel = np.full((n, panel_w, 3), PANEL_BG, dtype=np.uint8)

        def to_px(x, y):
            return renderer.to_pixel(x, y)

        spans = {}

        def draw_grid(img, cells, x0, y0, side, title):
            k = cells.shape[0]
            if (side, k) not in spans:
                spans[side, k] = cell_spans(side, k)
            pixels = upscale(cell_colours(cells), spans[side, k])
            img[y0:y0 + pixels.shape[0], x0:x0 + pixels.shape[1]] = pixels
            cv2.putText(img, title, (x0, y0 - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (20, 20, 20), 1, cv2.LINE_AA)

        def frame():
            sim = env.truth.sim_view()
            img = renderer.frame(sim, cell_states=env.percept.cells)
            loc = getattr(env.est, "loc", None)
            if loc is not None:
                pts = loc.particles
                pts = pts[::max(1, len(pts) // 400)]
                draw_dots(img, *renderer.to_pixels(pts[:, 0], pts[:, 1]), PARTICLE)
            ex, ey, eth = env.est.pose()
            c = to_px(ex, ey)
            radius = env.hardware_spec.radius
            cv2.circle(img, c, max(3, int(round(radius * renderer.scale))), ESTIMATE, 2, cv2.LINE_AA)
            tip = to_px(ex + radius * math.cos(eth), ey + radius * math.sin(eth))
            cv2.line(img, c, tip, ESTIMATE, 2, cv2.LINE_AA)
            panel = blank_panel.copy()
            side = min(panel_w - 24, (n - 230) // 2)  # two grids, and room for the HUD below them
            draw_grid(panel, env.percept.cells, 12, 24, side, "believed cells")
            true = env.score.true_cells()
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
    """Records a room of several robots (``discretizer.physics_fleet.PhysicsFleet``): every robot in its own colour with
    its trail, the true dirt and cells, each agent's pose estimate as a ring of its colour; a frame every
    ``speedup / fps`` simulated seconds."""

    @contextmanager
    def recording(self, fleet):
        """Yields the ``on_tick`` callback for ``fleet.run_agents``; the MP4 appears only if all went well."""
        from basekit.team import ROBOT_COLOURS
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
