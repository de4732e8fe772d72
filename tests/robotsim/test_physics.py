"""Physical correctness of the robot: distances, turns, walls, bumpers, determinism."""

import math

import numpy as np
import pytest

from robotsim.motion import drive_straight, turn_in_place
from robotsim.room import Pose, Room
from robotsim.shapes import Circle, Rect
from robotsim.config import SimConfig
from robotsim.sim import Simulation
from tests.support import map_path

EMPTY = Room(cell_size=0.4, name="empty-test")


def test_drive_straight_two_metres_within_one_percent():
    sim = Simulation(EMPTY, seed=0, start=Pose(0.6, 2.0, 0.0))
    drive_straight(sim, 2.0)
    p = sim.pose()
    travelled = math.hypot(p.x - 0.6, p.y - 2.0)
    assert abs(travelled - 2.0) < 0.02
    assert abs(p.y - 2.0) < 0.005  # no sideways drift


def test_drive_backwards_and_diagonal():
    sim = Simulation(EMPTY, seed=0, start=Pose(3.0, 3.0, math.radians(-135)))
    drive_straight(sim, 1.5)
    p = sim.pose()
    assert math.hypot(p.x - 3.0, p.y - 3.0) == pytest.approx(1.5, rel=0.01)
    drive_straight(sim, -1.0)
    q = sim.pose()
    assert math.hypot(q.x - 3.0, q.y - 3.0) == pytest.approx(0.5, rel=0.02)


@pytest.mark.parametrize("deg", [90, -90, 180])
def test_turn_in_place_within_one_degree(deg):
    sim = Simulation(EMPTY, seed=0, start=Pose(2.0, 2.0, 0.3))
    turn_in_place(sim, math.radians(deg))
    p = sim.pose()
    assert abs(math.degrees(p.theta - 0.3) - deg) < 1.0
    assert math.hypot(p.x - 2.0, p.y - 2.0) < 0.005


def _ram(sim, ticks, turn_every=0):
    """Full speed ahead; optionally swerve now and then so the robot works along walls into corners."""
    worst = 0.0
    vmax = sim.config.robot.max_wheel_speed
    sim.drive.set_wheel_speeds(vmax, vmax)
    for i in range(ticks):
        if turn_every and i % turn_every == 0:
            k = (i // turn_every) % 3
            sim.drive.set_wheel_speeds(vmax, vmax * (0.2 if k == 0 else 1.0 if k == 1 else -0.5))
        sim.step(1)
        worst = max(worst, sim.penetration())
        p = sim.pose()
        assert math.isfinite(p.x) and math.isfinite(p.y) and math.isfinite(p.theta)
    return worst


@pytest.mark.parametrize("heading", [45, 135, -45, -135])
def test_full_speed_into_corners_never_overlaps_5mm(heading):
    sim = Simulation(EMPTY, seed=0, start=Pose(2.0, 2.0, math.radians(heading)))
    worst = _ram(sim, 3000)
    r = sim.config.robot.radius
    p = sim.pose()
    assert worst < 0.005
    assert r - 0.005 < p.x < EMPTY.size - r + 0.005
    assert r - 0.005 < p.y < EMPTY.size - r + 0.005


def test_obstacles_never_passed_through():
    room = Room(cell_size=0.4, shapes=(Rect(2.0, 2.0, 0.4, 0.4, 0.3), Circle(3.0, 1.0, 0.02),
                                       Rect(1.0, 3.0, 0.05, 1.2)))
    sim = Simulation(room, seed=0, start=Pose(0.5, 0.5, 0.6))
    worst = _ram(sim, 4000, turn_every=90)
    assert worst < 0.005


def test_bumpers_fire_on_the_correct_side():
    # A wall to the north; heading slightly left of it presses the left switch first.
    for heading, expect in ((60, (True, False)), (120, (False, True)), (90, (True, True))):
        th = math.radians(heading)
        sim = Simulation(EMPTY, seed=0, start=Pose(2.0, 3.5, th))
        sim.drive.set_wheel_speeds(0.2, 0.2)
        seen = None
        for _ in range(300):
            sim.step(1)
            if any(sim.bumpers.reported()):
                seen = sim.bumpers.reported()
                break
        assert seen == expect, (heading, seen)


def test_same_seed_same_trajectory_with_noise():
    from robotsim.noise import noise_preset

    cfg = SimConfig(noise=noise_preset("realistic"))

    def roll(seed):
        sim = Simulation(EMPTY, cfg, seed=seed, start=Pose(1.0, 1.0, 0.2))
        out = []
        for i in range(200):
            sim.drive.set_wheel_speeds(0.3, 0.25 if i % 40 < 20 else 0.3)
            sim.step(3)
            out.append((*sim.pose(), *sim.drive.odometry(), *sim.rays.ranges().world))
        return np.array(out)

    a, b, c = roll(5), roll(5), roll(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.all(np.isfinite(a))


def test_odometry_is_exact_without_noise_and_drifts_with_it():
    from robotsim.noise import noise_preset

    for preset, exact in (("none", True), ("realistic", False)):
        sim = Simulation(EMPTY, SimConfig(noise=noise_preset(preset)), seed=3, start=Pose(1.0, 1.0, 0.0))
        drive_straight(sim, 1.5)
        turn_in_place(sim, 1.0)
        p, o = sim.pose(), sim.drive.odometry()
        err = math.hypot(p.x - o.x, p.y - o.y) + abs(p.theta - o.theta)
        assert (err < 1e-6) == exact, (preset, err)


def test_physics_holds_at_other_rates():
    cfg = SimConfig(dt=1 / 120, substeps=1, control_hz=10)
    sim = Simulation(EMPTY, cfg, seed=0, start=Pose(0.6, 2.0, 0.0))
    drive_straight(sim, 2.0)
    turn_in_place(sim, math.pi / 2)
    p = sim.pose()
    assert abs(p.x - 2.6) < 0.02 and abs(math.degrees(p.theta) - 90) < 1
    assert _ram(sim, 2000) < 0.005


def _max_penetration(tmp_path, controller: str, room: str, seconds: float, noise: str) -> float:
    import json

    from robotsim.cli import main

    out = tmp_path / f"{controller}-{noise}"
    assert main(["run", "--map", map_path(room), "--controller", controller, "--seconds",
                 str(seconds), "--noise", noise, "--out", str(out)]) == 0
    metrics = json.loads((out / "result.json").read_text())["metrics"]
    assert all(math.isfinite(metrics[k]) for k in ("floor_coverage", "path_length_m", "max_penetration_m"))
    return metrics["max_penetration_m"]


@pytest.mark.parametrize("controller", ["bounce", "spiral", "wall", "boustrophedon"])
def test_run_reports_its_maximum_penetration_under_3mm(tmp_path, controller):
    assert 0.0 <= _max_penetration(tmp_path, controller, "furnished", 60, "realistic") < 0.003


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["bounce", "spiral", "wall", "boustrophedon"])
def test_600_s_runs_stay_under_3mm_with_every_controller(tmp_path, controller):
    # The furnished room (chair and table legs, a concave sofa) is where overlaps get deepest.
    assert _max_penetration(tmp_path, controller, "furnished", 600, "realistic") < 0.003
