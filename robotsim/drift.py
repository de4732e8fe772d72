"""Odometry drift of a noise config, measured the way robotics people measure it.

- UMBmark (Borenstein & Feng, 1996): drive a square of side L clockwise and
  counter-clockwise, n runs each; for each run the return-position error is
  true minus dead-reckoned position at the end; the centroid of each
  direction's errors is its systematic part and ``E_max,syst`` is the larger
  of the two centroids' distances from the origin. UMBmark's square is 4 m;
  a 4 m room fits at most a ~2.4 m one (the robot is 0.34 m across), and
  systematic errors grow about linearly with L, so figures are given for the
  square driven.
- Straight runs: the dead-reckoning position error per metre driven.
- In-place 90-degree turns: the heading error (true minus dead-reckoned) per turn.

The moves are the open-loop primitives of :mod:`robotsim.motion` (per-tick
wheel profiles), so what is measured is the odometry, not a controller.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from basekit.errors import InputError
from robotsim.motion import drive_straight, turn_in_place
from robotsim.noise import NoiseConfig, wrap_angle
from robotsim.room import Pose, Room
from robotsim.config import SimConfig
from robotsim.sim import Simulation


def _sim(room: Room, noise: NoiseConfig, seed: int, start: Pose, base: SimConfig | None) -> Simulation:
    from dataclasses import replace

    cfg = replace(base if base is not None else SimConfig(), noise=noise)
    return Simulation(room, cfg, seed=seed, start=start)


def square_start(room: Room, side: float, radius: float) -> Pose:
    """South-west corner of the centred square of ``side``; InputError (field ``side``) if it does not fit."""
    m = 0.5 * (room.size - side)
    corners = ((m, m), (m + side, m), (m + side, m + side), (m, m + side))
    if side <= 0 or not all(room.point_clear(x, y, radius + 0.1) for x, y in corners):
        raise InputError(f"a {side:g} m square does not fit in {room.name or 'the room'} with 10 cm to spare",
                        room.source, "side")
    return Pose(m, m, 0.0)


def umbmark_run(room: Room, noise: NoiseConfig, seed: int, side: float, clockwise: bool,
                config: SimConfig | None = None) -> dict:
    """One UMBmark square: returns the return-position error (true - odometry) and the run's bumps."""
    x0, y0, _ = square_start(room, side, (config or SimConfig()).robot.radius)
    # Counter-clockwise: east first, turning left; clockwise: north first, turning right.
    sim = _sim(room, noise, seed, Pose(x0, y0, math.pi / 2 if clockwise else 0.0), config)
    turn = -math.pi / 2 if clockwise else math.pi / 2
    for _ in range(4):
        drive_straight(sim, side)
        turn_in_place(sim, turn)
    p, o = sim.pose(), sim.drive.odometry()
    return {"error": [p.x - o.x, p.y - o.y], "heading_error": wrap_angle(p.theta - o.theta),
            "bumps": sim.bumpers.bump_count}


def umbmark(room: Room, noise: NoiseConfig, seeds: list[int], side: float, config: SimConfig | None = None) -> dict:
    """Both directions over ``seeds``: per-direction centroids, their distances and E_max,syst (m)."""
    out: dict = {}
    for name, cw in (("cw", True), ("ccw", False)):
        runs = [umbmark_run(room, noise, s, side, cw, config) for s in seeds]
        err = np.array([r["error"] for r in runs])
        c = err.mean(axis=0)
        out[name] = {"centroid_m": [float(c[0]), float(c[1])], "r_cg_m": float(math.hypot(*c)),
                     "spread_m": float(np.linalg.norm(err - c, axis=1).mean()),
                     "errors_m": err.tolist(), "bumps": sum(r["bumps"] for r in runs)}
    out["e_max_syst_m"] = max(out["cw"]["r_cg_m"], out["ccw"]["r_cg_m"])
    out["side_m"] = side
    return out


def straight_runs(room: Room, noise: NoiseConfig, seeds: list[int], distance: float = 1.0,
                  config: SimConfig | None = None) -> dict:
    """Drive ``distance`` east from the room's centre: position error per metre and heading error per metre."""
    c = 0.5 * room.size
    pos, head = [], []
    for s in seeds:
        sim = _sim(room, noise, s, Pose(c - 0.5 * distance, c, 0.0), config)
        drive_straight(sim, distance)
        p, o = sim.pose(), sim.drive.odometry()
        pos.append(math.hypot(p.x - o.x, p.y - o.y) / distance)
        head.append(wrap_angle(p.theta - o.theta) / distance)
    return {"distance_m": distance, "position_error_per_m_mean": float(np.mean(pos)),
            "position_error_per_m_std": float(np.std(pos)), "heading_error_deg_per_m_mean": math.degrees(np.mean(head)),
            "heading_error_deg_per_m_std": math.degrees(np.std(head))}


def turn_runs(room: Room, noise: NoiseConfig, seeds: list[int], config: SimConfig | None = None) -> dict:
    """Turn 90 degrees in place at the room's centre, left and right alternately: heading error per turn."""
    c = 0.5 * room.size
    errs = []
    for s in seeds:
        for sign in (1.0, -1.0):
            sim = _sim(room, noise, s, Pose(c, c, 0.0), config)
            turn_in_place(sim, sign * math.pi / 2)
            p, o = sim.pose(), sim.drive.odometry()
            errs.append(sign * wrap_angle(p.theta - o.theta))  # positive: turned further than odometry says
    e = np.degrees(errs)
    return {"heading_error_deg_per_turn_mean": float(e.mean()), "heading_error_deg_per_turn_std": float(e.std()),
            "heading_error_deg_per_turn_abs_mean": float(np.abs(e).mean())}


def measure_drift(room: Room, noise: NoiseConfig, seeds: list[int], side: float,
                  config: SimConfig | None = None) -> dict:
    """All three measurements of one noise config, with the config."""
    return {"noise": asdict(noise), "umbmark": umbmark(room, noise, seeds, side, config),
            "straight": straight_runs(room, noise, seeds, config=config),
            "turn": turn_runs(room, noise, seeds, config=config)}
