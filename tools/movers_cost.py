"""The movers' per-tick update, flat against vectorised: ``PYTHONPATH=<checkout> python tools/movers_cost.py``.

Times ``MovingObstacles.advance`` (one flat pass over the movers, positions and velocities through chipmunk) in
the lived-in furnished room (a person and a cat, one robot) against the same update written with NumPy over
movers x robots (clearances, the waiting test and the velocities as arrays; each script's ``position(t)`` and
each body's velocity stay one call per mover, as they must), in CPU time, best of 5 x 20 000 ticks. The NumPy
form is a measurement only; the simulator uses the flat pass (docs/ROBOTSIM.md, "Where the time goes").
"""

from __future__ import annotations

import math
import time

import numpy as np

from basekit.assets import map_path
from robotsim.living import PATIENCE_S
from robotsim.pmfast import body_get_position, body_set_velocity
from robotsim.room import load_room
from robotsim.shapes import Circle
from robotsim.sim import Simulation

ROBOTS_XY = [(1.0, 1.0)]


def vectorised_advance(mv, dt: float, robots_xy):
    """A function doing ``mv.advance(dt, robots_xy)`` with the clearances and the waiting test over arrays (the
    movers' footprints as arrays once, beforehand)."""
    disc = np.array([isinstance(m.footprint, Circle) for m in mv.movers])
    r = np.array([getattr(m.footprint, "r", 0.0) for m in mv.movers])
    hw = np.array([0.0 if d else m.footprint.w / 2 for d, m in zip(disc, mv.movers)])
    hh = np.array([0.0 if d else m.footprint.h / 2 for d, m in zip(disc, mv.movers)])
    rx, ry = np.array([p[0] for p in robots_xy]), np.array([p[1] for p in robots_xy])

    def clearance(cx, cy):
        dx, dy = rx[None, :] - cx[:, None], ry[None, :] - cy[:, None]
        qx, qy = np.abs(dx) - hw[:, None], np.abs(dy) - hh[:, None]
        box = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0)) + np.minimum(np.maximum(qx, qy), 0.0)
        return np.where(disc[:, None], np.hypot(dx, dy) - r[:, None], box)

    bodies = [b._body for b in mv.bodies]
    positions = [p.position for p in mv.paths]
    clocks, directions, standing, waited = mv.clocks, mv.directions, mv._standing, mv.waited_ticks
    patience = int(round(PATIENCE_S / dt))

    def advance() -> None:
        here = np.array([(p.x, p.y) for p in map(body_get_position, bodies)])
        t = np.array(clocks) + np.array(directions) * dt
        for i in np.flatnonzero(t < 0.0):
            directions[i] = 1.0
            t[i] = clocks[i] + dt
        there = np.array([position(ti) for position, ti in zip(positions, t.tolist())])
        g_there = clearance(there[:, 0], there[:, 1])
        ok = ((g_there >= mv.reach) | (g_there > clearance(here[:, 0], here[:, 1]))).all(axis=1)
        velocity = np.where(ok[:, None], (there - here) / dt, 0.0).tolist()
        for i, body in enumerate(bodies):
            body_set_velocity(body, tuple(velocity[i]))
            if ok[i]:
                clocks[i], standing[i] = float(t[i]), 0
            else:
                waited[i] += 1
                standing[i] += 1
                if standing[i] >= patience:
                    directions[i], standing[i] = -directions[i], 0

    return advance


def best_us_per_tick(step, n: int = 20_000, rounds: int = 5) -> float:
    best = math.inf
    for _ in range(rounds):
        t0 = time.process_time()
        for _ in range(n):
            step()
        best = min(best, time.process_time() - t0)
    return best / n * 1e6


if __name__ == "__main__":
    sim = Simulation(load_room(map_path("furnished_living.yaml")), seed=0)
    mv, dt = sim.world.movers, sim.config.dt
    flat = best_us_per_tick(lambda: mv.advance(dt, ROBOTS_XY))
    vec = best_us_per_tick(vectorised_advance(mv, dt, ROBOTS_XY))
    print(f"{len(mv.movers)} movers, {len(ROBOTS_XY)} robot: flat pass {flat:.2f} us/tick, "
          f"NumPy over movers x robots {vec:.2f} us/tick ({vec / flat:.1f}x)")
