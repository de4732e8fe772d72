"""The dirt raster: the numba stamping kernel against a plain reference, and dirt accounting."""

import math

import numpy as np
import pytest

from robotsim.dirt import DirtConfig, DirtField, _stamp_capsule
from robotsim.motion import drive_straight, turn_in_place
from robotsim.room import Pose, Room
from robotsim.shapes import Rect
from robotsim.config import SimConfig
from robotsim.sim import Simulation


def stamp_reference(dirt, visited, owners, sweeps, bit, free, reach, res, x0, y0, x1, y1, r, efficiency, first):
    """The obvious version: every pixel, plain Python, distance to the segment."""
    new = new_reach = own = own_reach = swept = twice = 0
    removed = 0.0
    n_y, n_x = dirt.shape
    for iy in range(n_y):
        for ix in range(n_x):
            if not free[iy, ix]:
                continue
            px, py = (ix + 0.5) * res, (iy + 0.5) * res
            dx, dy = x1 - x0, y1 - y0
            ll = dx * dx + dy * dy
            t = 0.0 if ll == 0 else min(1.0, max(0.0, ((px - x0) * dx + (py - y0) * dy) / ll))
            if math.hypot(px - (x0 + t * dx), py - (y0 + t * dy)) ** 2 <= r * r:
                if first or (px - x0) ** 2 + (py - y0) ** 2 > r * r:
                    swept += 1
                    sweeps[iy, ix] += 1
                    twice += sweeps[iy, ix] == 2
                if not visited[iy, ix]:
                    visited[iy, ix] = True
                    new += 1
                    new_reach += bool(reach[iy, ix])
                if not owners[iy, ix] & bit:
                    owners[iy, ix] |= bit
                    own += 1
                    own_reach += bool(reach[iy, ix])
                take = dirt[iy, ix] * efficiency
                dirt[iy, ix] -= take
                removed += take
    return new, new_reach, own, own_reach, swept, removed, twice


def test_kernel_matches_reference():
    rng = np.random.default_rng(1)
    n, res = 40, 0.05
    free = rng.random((n, n)) > 0.2
    reach = free & (rng.random((n, n)) > 0.3)
    dirt_a = rng.random((n, n)) * free
    vis_a = rng.random((n, n)) > 0.7
    own_a = rng.integers(0, 16, (n, n)).astype(np.uint8)
    sw_a = rng.integers(0, 3, (n, n)).astype(np.uint16)
    dirt_b, vis_b, own_b, sw_b = dirt_a.copy(), vis_a.copy(), own_a.copy(), sw_a.copy()
    for k in range(60):
        x0, y0 = rng.uniform(-0.2, 2.2, 2)
        x1, y1 = (x0, y0) if k % 7 == 0 else tuple(rng.uniform(-0.2, 2.2, 2))
        r = rng.uniform(0.02, 0.3)
        eff = 1.0 if k % 2 else 0.6
        first = k % 5 == 0
        bit = 1 << (k % 4)  # robot k % 4 of a shared room
        a = _stamp_capsule(dirt_a, vis_a, own_a, sw_a, bit, free, reach, res, x0, y0, x1, y1, r, eff, first)
        b = stamp_reference(dirt_b, vis_b, own_b, sw_b, bit, free, reach, res, x0, y0, x1, y1, r, eff, first)
        assert a[:5] == b[:5] and a[6] == b[6]
        assert a[5] == pytest.approx(b[5])
    assert np.allclose(dirt_a, dirt_b) and np.array_equal(vis_a, vis_b) and np.array_equal(own_a, own_b)
    assert np.array_equal(sw_a, sw_b)


def test_dirt_accounting_along_a_real_path():
    room = Room(cell_size=0.4, shapes=(Rect(2.0, 2.0, 0.8, 0.4, 0.4),))
    sim = Simulation(room, seed=2, start=Pose(0.5, 0.5, 0.3))
    drive_straight(sim, 1.0)
    turn_in_place(sim, 1.2)
    drive_straight(sim, 1.2)
    for _ in range(100):
        sim.drive.set_wheel_speeds(0.3, 0.2)
        sim.step(3)
    sim.coverage()  # flushes the last stamp
    d = sim.world.dirt
    removed_area = d.removed * d.pixel_area
    unique = d.visited_count * d.pixel_area
    swept = d.swept_count * d.pixel_area
    assert 0 < removed_area <= unique <= swept
    # Nothing removed farther than the brush radius from the path the brush took.
    r = sim.config.robot.brush_radius
    path = np.array(sim.brush.trail + [tuple(sim.pose()[:2])])
    cleaned = np.argwhere((d.dirt < 1.0) & d.free)
    pts = (cleaned[:, ::-1] + 0.5) * d.res
    a, b = path[:-1], path[1:]
    ab = b - a
    ll = np.maximum((ab**2).sum(1), 1e-12)
    t = np.clip(((pts[:, None, :] - a[None]) * ab[None]).sum(2) / ll[None], 0, 1)
    dist = np.linalg.norm(pts[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=2).min(1)
    assert dist.max() <= r + 1e-9
    # Swept area is close to brush width times path length (plus the first disc).
    expect = 2 * r * sim.brush.path_length + math.pi * r * r
    assert swept == pytest.approx(expect, rel=0.05)
    assert np.all(np.isfinite(d.dirt)) and d.dirt.min() >= 0


def test_cell_dirt_is_north_up_and_repopulates():
    room = Room(cell_size=0.4)
    sim = Simulation(room, seed=0, start=Pose(0.2, 0.2, 0.0))
    cd = sim.cell_dirt()
    assert cd.shape == (10, 10)
    # Only the south-west cell (row 9, col 0) has been brushed at the start.
    assert cd[9, 0] < 0.7 and np.all(cd[:9] == 1.0)
    drive_straight(sim, 1.0)
    assert sim.cell_dirt()[9, 1] < 0.5
    sim.reset(1)
    assert sim.coverage() < 0.05 and sim.cell_dirt()[9, 1] == 1.0


def test_initial_layouts_and_accumulation():
    free = np.ones((200, 200), bool)
    rng = np.random.default_rng(0)
    f = DirtField(free, 0.02, 10, DirtConfig(initial="cells", initial_fraction=0.3))
    f.reset(rng)
    per_cell = f.cell_dirt()
    assert set(np.unique(per_cell)) <= {0.0, 1.0} and 0 < per_cell.mean() < 1
    f = DirtField(free, 0.02, 10, DirtConfig(initial="speckle", initial_fraction=0.25))
    f.reset(rng)
    assert f.dirt.mean() == pytest.approx(0.25, abs=0.02)
    cfg = SimConfig(dirt=DirtConfig(accumulate_per_s=0.01))
    sim = Simulation(Room(cell_size=0.4), cfg, seed=0, start=Pose(2, 2, 0))
    sim.world.dirt.dirt[:] = 0.0
    sim.step(duration=10.0)
    assert sim.world.dirt.dirt.mean() == pytest.approx(1 - 0.99**10, rel=0.2)


def test_cell_dirt_kept_between_stamps_is_never_stale():
    # cell_dirt is summed once per state of the raster and kept through stamps that removed nothing; after any
    # mix of stamps over dirty and already clean floor (efficiency 1 and 0.5), and dirt written from outside, it
    # is the sum a fresh computation from the raster gives, bit for bit.
    rng = np.random.default_rng(3)
    free = np.ones((100, 100), dtype=bool)
    free[40:60, 10:30] = False
    for efficiency in (1.0, 0.5):
        f = DirtField(free, 0.02, 10, DirtConfig(initial="cells", initial_fraction=0.4, efficiency=efficiency))
        f.reset(rng)
        kept = 0
        for k in range(300):
            x0, y0 = rng.uniform(0.0, 2.0, 2)
            x1, y1 = np.clip((x0, y0) + rng.normal(0.0, 0.05, 2), 0.0, 2.0)
            if k == 150:  # dirt written from outside, as the belief's correction writes it
                f.dirt[f.free & (rng.random(f.dirt.shape) < 0.01)] = 1.0
                f.dirt_changed()
            before = f.cell_dirt()
            removed = f.stamp(x0, y0, x1, y1, 0.15).removed
            kept += removed == 0.0
            fresh = DirtField(free, 0.02, 10, f.config)
            fresh.dirt[:] = f.dirt
            fresh.dirt_changed()
            assert f.cell_dirt().tobytes() == fresh.cell_dirt().tobytes()
            if removed == 0.0:
                assert f.cell_dirt().tobytes() == before.tobytes()
        assert kept > 0  # the case the cache keeps was met
