"""Off-screen top-down frames with OpenCV (RGB uint8, H x W x 3).

Static layers (obstacles, walls, grid lines) are drawn once per arrangement
of the room (displaced furniture is drawn where it stands, with a thin
outline where the map says it is); each frame composes the dirt shading,
the cell-state markers, the recent trail, the moving obstacles, the robot
and the HUD. The caller may pass its own 10x10 ternary cell states
(0 clean, 1 dirty, 2 obstructed; row 0 north) and extra HUD fields (for a
learner: alpha, gamma, lambda, reward, action...), so the bridge can show
what its agent believes next to what the simulation knows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import cv2
import numpy as np

from basekit.cells import CLEAN, DIRTY, OBSTRUCTED
from basekit.team import ROBOT_COLOURS
from robotsim.room import Room
from robotsim.shapes import Circle, Polygon, Rect

# Colours (RGB).
FLOOR_CLEAN = np.array([236, 232, 222], dtype=np.float32)
FLOOR_DIRTY = np.array([150, 118, 82], dtype=np.float32)
OBSTACLE = (70, 74, 84)
WALL = (30, 30, 34)
GRID = (175, 175, 175)
TRAIL = (40, 120, 220)
ROBOT = (60, 60, 60)
ROBOT_RIM = (240, 240, 240)
BUMPER_IDLE = (120, 200, 120)
BUMPER_HIT = (230, 40, 40)
MOVER = (225, 120, 40)
MAP_GHOST = (150, 150, 150)
CELL_COLOURS = {CLEAN: (90, 190, 90), DIRTY: (170, 110, 40), OBSTRUCTED: (120, 40, 40)}
UNKNOWN_CELL = (255, 0, 255)  # a cell code with no colour: magenta, so it shows
_CELL_PALETTE = np.array([CELL_COLOURS.get(s, UNKNOWN_CELL) for s in range(max(CELL_COLOURS) + 2)], np.uint8)


def cell_colours(codes) -> np.ndarray:
    """The RGB colour of each cell code (an array of any shape, one more axis of 3 out), UNKNOWN_CELL if none."""
    codes = np.asarray(codes, dtype=np.int64)
    last = len(_CELL_PALETTE) - 1  # a code with no colour of its own
    return _CELL_PALETTE[np.where((codes >= 0) & (codes < last), codes, last)]
SHIFT = 4  # sub-pixel bits for cv2 drawing
ONE = 1 << SHIFT


@dataclass(frozen=True)
class RenderConfig:
    """How frames look."""

    size: int = 640
    """Frame width and height in pixels (must be even for yuv420p video)."""
    trail_s: float = 60.0
    """Seconds of recent path drawn as the trail."""
    show_grid: bool = True
    """Draw the 10x10 cell grid and each cell's ternary state marker."""
    show_hud: bool = True
    """Draw the text HUD."""


class Renderer:
    """Draws a :class:`robotsim.body.Robot` in its room, with every robot of its world (each in its
    own colour, ``basekit.team.ROBOT_COLOURS``, when there are several); call :meth:`frame` per video frame."""

    def __init__(self, room: Room, config: RenderConfig | None = None):
        self.room = room
        self.config = config = config if config is not None else RenderConfig()
        n = config.size
        if n < 64 or n % 2:
            raise ValueError(f"frame size must be an even number >= 64, got {n}")
        self.scale = n / room.size  # pixels per metre
        self._lut = np.clip(
            FLOOR_CLEAN[None, :] + np.linspace(0, 1, 256)[:, None] * (FLOOR_DIRTY - FLOOR_CLEAN)[None, :], 0, 255
        ).astype(np.uint8)
        self._build_static(room.shapes)

    def _build_static(self, shapes) -> None:
        """The overlay of the furniture as it stands (``shapes``), grid lines and wall rim, and the mask where it
        covers the floor; drawn once per arrangement of the room (displaced furniture moves it per episode)."""
        n, room = self.config.size, self.room
        self._shapes = shapes
        self._mask = np.zeros((n, n), dtype=np.uint8)
        for shape in shapes:
            self._fill_shape(self._mask, shape, 255)
        outlines = [self._px_poly(s) for s in shapes if not isinstance(s, Circle)]
        self._static = np.zeros((n, n, 3), dtype=np.uint8)
        self._static[self._mask > 0] = OBSTACLE
        cv2.polylines(self._static, outlines, True, WALL, 1, cv2.LINE_AA, SHIFT)
        cv2.polylines(self._mask, outlines, True, 255, 1, cv2.LINE_AA, SHIFT)
        if self.config.show_grid:
            k = room.n_cells
            for i in range(1, k):
                p = int(round(i * n / k))
                for img, colour in ((self._static, GRID), (self._mask, 255)):
                    cv2.line(img, (p, 0), (p, n - 1), colour, 1)
                    cv2.line(img, (0, p), (n - 1, p), colour, 1)
            self._static[self._mask_obstacle_only(shapes)] = OBSTACLE
        # Where the map says displaced furniture stands: a thin outline (the robot's map, not the room).
        moved = [s for s, m in zip(room.shapes, shapes) if s != m]
        for shape in moved:
            self._outline_shape(self._static, shape, MAP_GHOST)
            self._outline_shape(self._mask, shape, 255)
        for img, colour in ((self._static, WALL), (self._mask, 255)):
            cv2.rectangle(img, (0, 0), (n - 1, n - 1), colour, 3)
        self._base = np.zeros((n, n, 3), dtype=np.uint8)
        self._base_key = None
        self._cell_marks = None
        self._dirt_shape = None

    def _mask_obstacle_only(self, shapes) -> np.ndarray:
        # Grid lines are not drawn over obstacles.
        m = np.zeros(self._mask.shape, dtype=np.uint8)
        for shape in shapes:
            self._fill_shape(m, shape, 255)
        return m > 127

    def _pixel_maps(self, n_raster: int) -> None:
        n = self.config.size
        # Pixel j shows raster cell floor(j * n_raster / n) (row flipped: north up).
        cols = np.minimum(n_raster - 1, (np.arange(n) * n_raster) // n)
        self._col_map = cols
        self._row_map = (n_raster - 1 - cols)
        self._dirt_shape = n_raster

    # ---------------------------------------------------------------- geometry

    def _px(self, x: float, y: float) -> tuple[int, int]:
        """Room metres to fixed-point pixel coordinates (y flipped: north up)."""
        s = self.scale * ONE
        return int(round(x * s)), int(round((self.room.size - y) * s))

    def to_pixel(self, x: float, y: float) -> tuple[int, int]:
        """Room metres to whole frame pixels (column, row), north up: for drawing overlays on a frame."""
        return int(round(x * self.scale)), int(round((self.room.size - y) * self.scale))

    def to_pixels(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`to_pixel` of many points at once (the same rounding: half to even): columns, rows."""
        cols = np.rint(np.asarray(x, dtype=np.float64) * self.scale).astype(np.int64)
        rows = np.rint((self.room.size - np.asarray(y, dtype=np.float64)) * self.scale).astype(np.int64)
        return cols, rows

    def _px_poly(self, shape) -> np.ndarray:
        pts = shape.outline()
        return np.array([self._px(x, y) for x, y in pts], dtype=np.int32)

    def _outline_shape(self, img, shape, colour) -> None:
        if isinstance(shape, Circle):
            cx, cy = self._px(shape.x, shape.y)
            cv2.circle(img, (cx, cy), int(round(shape.r * self.scale * ONE)), colour, 1, cv2.LINE_AA, SHIFT)
        else:
            cv2.polylines(img, [self._px_poly(shape)], True, colour, 1, cv2.LINE_AA, SHIFT)

    def _fill_shape(self, img, shape, colour) -> None:
        if isinstance(shape, Circle):
            cx, cy = self._px(shape.x, shape.y)
            cv2.circle(img, (cx, cy), int(round(shape.r * self.scale * ONE)), colour, -1, cv2.LINE_AA, SHIFT)
        elif isinstance(shape, (Rect, Polygon)):
            cv2.fillPoly(img, [self._px_poly(shape)], colour, cv2.LINE_AA, SHIFT)

    # ---------------------------------------------------------------- frame

    def frame(
        self,
        sim,
        cell_states: np.ndarray | None = None,
        hud: Mapping[str, object] | None = None,
    ) -> np.ndarray:
        """One RGB frame of ``sim`` now.

        ``cell_states``: optional (10, 10) ternary array drawn on the grid
        (default: the simulation's ground truth, ``sim.cell_states()``).
        ``hud``: optional extra fields appended to the HUD, in order.
        """
        cfg = self.config
        if sim.world.arranged.shapes is not self._shapes:
            self._build_static(sim.world.arranged.shapes)
        self._update_base(sim.world.dirt)
        img = self._base.copy()
        if cfg.show_grid:
            self._draw_cells(img, sim.cell_states() if cell_states is None else np.asarray(cell_states))
        robots = sim.world.robots
        one = len(robots) == 1  # a lone robot in the usual colours; several, each in its own
        for robot in robots:  # trails under the movers and the bodies
            self._draw_trail(img, robot, TRAIL if one else ROBOT_COLOURS[robot.index])
        if sim.world.movers is not None:
            for shape in sim.world.movers.placed():
                self._fill_shape(img, shape, MOVER)
                self._outline_shape(img, shape, WALL)
        for robot in robots:
            self._draw_robot(img, robot, ROBOT if one else ROBOT_COLOURS[robot.index])
        if cfg.show_hud:
            self._draw_hud(img, sim, hud)
        return img

    def _update_base(self, dirt_field) -> None:
        """Redraw the floor shading where the dirt changed since the last frame."""
        dirt = dirt_field.dirt
        key = (id(dirt_field), dirt_field.generation)
        if key != self._base_key or self._dirt_shape != dirt.shape[0]:
            self._pixel_maps(dirt.shape[0])
            box = (0, 0, dirt.shape[0], dirt.shape[0])
            self._base_key = key
        else:
            box = dirt_field.changed
        dirt_field.changed = None
        if box is None:
            return
        iy0, ix0, iy1, ix1 = box
        n = self.config.size
        # Raster rows iy0..iy1 (south-up) cover pixel rows from the flipped map.
        py0 = int(np.searchsorted(-self._row_map, -(iy1 - 1), side="left")) if iy1 > 0 else n
        py1 = int(np.searchsorted(-self._row_map, -iy0, side="right"))
        px0 = int(np.searchsorted(self._col_map, ix0, side="left"))
        px1 = int(np.searchsorted(self._col_map, ix1 - 1, side="right"))
        if py0 >= py1 or px0 >= px1:
            return
        rows = self._row_map[py0:py1]
        cols = self._col_map[px0:px1]
        levels = np.clip(dirt[rows[:, None], cols[None, :]] * 255.0, 0, 255).astype(np.uint8)
        region = cv2.LUT(cv2.merge([levels, levels, levels]), self._lut.reshape(256, 1, 3))
        cv2.copyTo(self._static[py0:py1, px0:px1], self._mask[py0:py1, px0:px1], region)
        self._base[py0:py1, px0:px1] = region

    def _draw_cells(self, img, states) -> None:
        k = self.room.n_cells
        n = self.config.size
        if states.shape != (k, k):
            raise ValueError(f"cell_states must be {k}x{k}, got {states.shape}")
        m = max(4, n // (k * 8))
        if n // k >= m + 3:  # the marks do not touch: every pixel's colour is known without drawing in order
            if self._cell_marks is None:
                self._cell_marks = _cell_mark_pixels(n, k, m)
            border, inner, cell = self._cell_marks
            img[border] = (255, 255, 255)
            img[inner] = cell_colours(np.asarray(states).ravel()[cell])
            return
        for r in range(k):
            y0 = (r * n) // k + 3
            for c in range(k):
                x0 = (c * n) // k + 3
                s = int(states[r, c])
                img[y0 - 1 : y0 + m + 1, x0 - 1 : x0 + m + 1] = (255, 255, 255)
                img[y0 : y0 + m, x0 : x0 + m] = CELL_COLOURS.get(s, UNKNOWN_CELL)

    def _draw_trail(self, img, sim, colour) -> None:
        k = max(2, int(self.config.trail_s * sim.config.control_hz))
        pts = sim.brush.trail[-k:]
        p = sim.pose()
        if len(pts) > 1:
            s = self.scale * ONE
            arr = np.asarray(pts + [(p.x, p.y)], dtype=np.float64)
            px = np.empty(arr.shape, dtype=np.int32)
            px[:, 0] = np.rint(arr[:, 0] * s)
            px[:, 1] = np.rint((self.room.size - arr[:, 1]) * s)
            cv2.polylines(img, [px], False, colour, 2, cv2.LINE_8, SHIFT)

    def _draw_robot(self, img, sim, colour) -> None:
        rc = sim.config.robot
        p = sim.pose()
        c = self._px(p.x, p.y)
        r = int(round(rc.radius * self.scale * ONE))
        cv2.circle(img, c, r, colour, -1, cv2.LINE_AA, SHIFT)
        cv2.circle(img, c, r, ROBOT_RIM, 1, cv2.LINE_AA, SHIFT)
        tip = self._px(p.x + 0.9 * rc.radius * math.cos(p.theta), p.y + 0.9 * rc.radius * math.sin(p.theta))
        cv2.line(img, c, tip, ROBOT_RIM, 2, cv2.LINE_AA, SHIFT)
        # Bumper halves: image angles run clockwise (y down), so negate the heading.
        left, right = sim.bumpers.reported()
        half = rc.bumper_arc_deg / 2
        head = -math.degrees(p.theta)
        rb = int(round((rc.radius + rc.bumper_travel) * self.scale * ONE)) + ONE
        axes = (rb, rb)
        cv2.ellipse(img, c, axes, head, -half, 0, BUMPER_HIT if left else BUMPER_IDLE, 3, cv2.LINE_AA, SHIFT)
        cv2.ellipse(img, c, axes, head, 0, half, BUMPER_HIT if right else BUMPER_IDLE, 3, cv2.LINE_AA, SHIFT)

    def _draw_hud(self, img, sim, hud) -> None:
        t = sim.time
        lines = [
            f"t {int(t // 60):02d}:{t % 60:04.1f}",
            f"coverage {100 * sim.world.coverage():5.1f}%",
            f"bumps {' '.join(str(r.bumpers.bump_count) for r in sim.world.robots)}",
        ]
        if sim.world.n_robots > 1:
            lines.append(f"robot collisions {sim.world.collisions}")
        for key, value in (hud or {}).items():
            if isinstance(value, float):
                value = f"{value:.3g}"
            lines.append(f"{key} {value}")
        font, fs, th = cv2.FONT_HERSHEY_SIMPLEX, 0.45, 1
        h = 16
        w = max(cv2.getTextSize(s, font, fs, th)[0][0] for s in lines) + 10
        x0, y0 = 8, 8
        x1, y1 = min(img.shape[1], x0 + w), min(img.shape[0], y0 + h * len(lines) + 6)
        box = img[y0:y1, x0:x1]
        # Translucent, so the robot stays visible under it.
        cv2.addWeighted(box, 0.3, np.full_like(box, 255), 0.7, 0.0, dst=box)
        for i, s in enumerate(lines):
            cv2.putText(img, s, (x0 + 5, y0 + h * (i + 1)), font, fs, (20, 20, 20), th, cv2.LINE_AA)


def _cell_mark_pixels(n: int, k: int, m: int):
    """Where :meth:`Renderer._draw_cells` paints on an ``n``-pixel frame of ``k`` x ``k`` cells with ``m``-pixel
    marks: the white border pixels, the mark pixels, and for each mark pixel the index of its cell (row-major)."""
    border_r, border_c, inner_r, inner_c, cell = [], [], [], [], []
    for r in range(k):
        y0 = (r * n) // k + 3
        for c in range(k):
            x0 = (c * n) // k + 3
            yy, xx = np.mgrid[y0 - 1:min(n, y0 + m + 1), x0 - 1:min(n, x0 + m + 1)]
            edge = (yy < y0) | (yy >= y0 + m) | (xx < x0) | (xx >= x0 + m)
            border_r.append(yy[edge]), border_c.append(xx[edge])
            inner_r.append(yy[~edge]), inner_c.append(xx[~edge])
            cell.append(np.full(int((~edge).sum()), r * k + c))
    cat = np.concatenate
    return (cat(border_r), cat(border_c)), (cat(inner_r), cat(inner_c)), cat(cell)
