"""The video's drawing in one indexing step paints exactly the pixels the per-item OpenCV calls paint."""

import cv2
import numpy as np
import pytest

from discretizer.app.agent_video import cell_spans, draw_dots, upscale
from robotsim import load_room
from robotsim.render import CELL_COLOURS, RenderConfig, Renderer
from tests.support import map_path


def test_dots_are_radius_one_filled_circles():
    rng = np.random.default_rng(0)
    cols, rows = rng.integers(-3, 83, 500), rng.integers(-3, 63, 500)  # some off the frame's edges
    fast, slow = np.zeros((60, 80, 3), np.uint8), np.zeros((60, 80, 3), np.uint8)
    draw_dots(fast, cols, rows, (250, 120, 20))
    for c, r in zip(cols, rows):
        cv2.circle(slow, (int(c), int(r)), 1, (250, 120, 20), -1)
    assert np.array_equal(fast, slow) and fast.any()


@pytest.mark.parametrize("side, k", [(200, 10), (207, 10), (99, 7), (10, 10)])
def test_the_grid_index_is_the_rectangles_filled_one_by_one(side, k):
    cells = np.random.default_rng(side).integers(0, 3, (k, k))
    slow = np.zeros((side + 2, side + 2, 3), np.uint8)
    c = side / k
    for r in range(k):
        for q in range(k):
            cv2.rectangle(slow, (int(q * c), int(r * c)), (int((q + 1) * c) - 1, int((r + 1) * c) - 1),
                          CELL_COLOURS[int(cells[r, q])], -1)
    palette = np.array([CELL_COLOURS[s] for s in range(3)], np.uint8)
    pixels = upscale(palette[cells], cell_spans(side, k))
    fast = np.zeros_like(slow)
    fast[:pixels.shape[0], :pixels.shape[1]] = pixels
    assert np.array_equal(fast, slow)


def test_pixels_of_many_points_are_the_pixels_of_each():
    renderer = Renderer(load_room(map_path("furnished")), RenderConfig(size=640))
    xy = np.random.default_rng(1).uniform(-0.1, 4.1, (300, 2))
    xy[:4] = [[0.5 / renderer.scale, 1.5 / renderer.scale], [2.5 / renderer.scale, 0.0], [0, 0], [4, 4]]  # halves
    cols, rows = renderer.to_pixels(xy[:, 0], xy[:, 1])
    assert [(int(c), int(r)) for c, r in zip(cols, rows)] == [renderer.to_pixel(x, y) for x, y in xy]


def _loop_cells(renderer, img, states):  # the per-cell drawing, as the renderer does it when marks would touch
    k, n = renderer.room.n_cells, renderer.config.size
    m = max(4, n // (k * 8))
    for r in range(k):
        y0 = (r * n) // k + 3
        for c in range(k):
            x0 = (c * n) // k + 3
            img[y0 - 1:y0 + m + 1, x0 - 1:x0 + m + 1] = (255, 255, 255)
            img[y0:y0 + m, x0:x0 + m] = CELL_COLOURS.get(int(states[r, c]), (255, 0, 255))


@pytest.mark.parametrize("size", [640, 334, 64])
def test_the_cell_marks_are_the_per_cell_drawing(size):
    renderer = Renderer(load_room(map_path("furnished")), RenderConfig(size=size))
    states = np.random.default_rng(size).integers(0, 4, (10, 10))  # 3 is no cell state: magenta
    fast = np.zeros((size, size, 3), np.uint8)
    slow = fast.copy()
    renderer._draw_cells(fast, states)
    _loop_cells(renderer, slow, states)
    assert np.array_equal(fast, slow)
