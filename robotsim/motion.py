"""Open-loop motion primitives: drive a distance, turn an angle.

The wheel commands follow a trapezoidal speed profile computed per tick, so
the commanded wheel travel is exactly the requested distance and the motors'
slew limit is never hit (the robot does what it is told, up to physics).
They are what ``robotsim drift`` measures odometry error with (UMBmark-style
squares and turns) and what the physics tests drive the body with; they stop
early when a bumper fires if asked to. The bridge's N/E/S/W moves are closed
loop instead (``discretizer.primitives``), fed the pose estimate every tick.
"""

from __future__ import annotations

import math

import numpy as np

from robotsim.sim import Simulation


def trapezoid(distance: float, vmax: float, amax: float, dt: float) -> np.ndarray:
    """Per-tick speeds (>= 0) whose sum times dt is exactly ``distance``.

    Speeds change by at most ``amax * dt`` between ticks (including from and
    to rest), so the motor slew limiter passes them through unchanged.
    """
    distance = abs(distance)
    if distance == 0:
        return np.zeros(0)
    dv = amax * dt
    # Ramp up by dv per tick to a plateau, then down; pick the number of
    # ramp ticks k and plateau ticks m so k*(k+1)*dv*dt + m*v_top*dt >= d.
    k_full = max(1, int(math.floor(vmax / dv)))
    k = k_full
    while k > 1 and k * (k + 1) * dv * dt > distance:
        k -= 1
    ramp = dv * np.arange(1, k + 1)
    ramp_dist = 2 * ramp.sum() * dt
    top = ramp[-1]
    m = max(0, int(math.ceil((distance - ramp_dist) / (top * dt) - 1e-9)))
    speeds = np.concatenate([ramp, np.full(m, top), ramp[::-1]])
    # Scale down so the total is exact; scaling down keeps every step <= dv.
    return speeds * (distance / (speeds.sum() * dt))


def _execute(sim: Simulation, left: np.ndarray, right: np.ndarray, stop_on_bump: bool) -> bool:
    """Run per-tick wheel commands; returns False if stopped early by a bumper."""
    for vl, vr in zip(left, right):
        sim.drive.set_wheel_speeds(float(vl), float(vr))
        sim.step(1)
        if stop_on_bump and any(sim.bumpers.reported()):
            sim.drive.set_wheel_speeds(0.0, 0.0)
            return False
    sim.drive.set_wheel_speeds(0.0, 0.0)
    # Let the last command take effect (the profile ends at rest already).
    sim.step(1)
    return True


def drive_straight(sim: Simulation, distance: float, speed: float | None = None, stop_on_bump: bool = False) -> bool:
    """Drive ``distance`` metres (negative: backwards) along the current heading."""
    rc = sim.config.robot
    v = np.sign(distance) * trapezoid(distance, speed or rc.max_wheel_speed, rc.max_wheel_accel, sim.config.dt)
    return _execute(sim, v, v, stop_on_bump)


def turn_in_place(sim: Simulation, angle: float, speed: float | None = None, stop_on_bump: bool = False) -> bool:
    """Turn by ``angle`` radians (positive: counter-clockwise) about the body centre."""
    rc = sim.config.robot
    arc = angle * rc.wheel_base / 2  # each wheel's travel
    v = np.sign(arc) * trapezoid(arc, speed or rc.max_wheel_speed, rc.max_wheel_accel, sim.config.dt)
    return _execute(sim, -v, v, stop_on_bump)
