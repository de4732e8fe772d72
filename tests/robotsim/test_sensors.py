"""Range rays, noise sources and their presets, and the renderer's overlays."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from basekit.errors import InputError
from robotsim.noise import (
    NOISE_PRESETS,
    BlockDraws,
    NoiseConfig,
    PoseFrame,
    compose_pose,
    noise_preset,
    odometry_increment,
    perturb_odometry,
    relative_pose,
    sample_odometry,
)
from robotsim.room import Pose, Room
from robotsim.shapes import Rect
from robotsim.config import SimConfig
from robotsim.driver import fan_driver
from robotsim.sim import Simulation
from tests.support import map_path


def test_world_rays_read_distances_to_walls_and_obstacles():
    room = Room(cell_size=0.4, shapes=(Rect(2.9, 2.0, 0.2, 0.4),))
    sim = Simulation(room, seed=0, start=Pose(2.3, 3.5, 0.7))
    n, e, s, w = sim.rays.ranges().world
    assert n == pytest.approx(0.5)  # north wall at 4.0
    assert e == pytest.approx(0.8)  # the east wall is 1.7 m away: reads the 2-cell cap
    assert s == pytest.approx(0.8) and w == pytest.approx(0.8)


def test_world_ray_cap_and_fan():
    room = Room(cell_size=0.4, shapes=(Rect(2.9, 2.0, 0.2, 0.4),))
    sim = Simulation(room, seed=0, start=Pose(2.3, 2.0, math.pi / 2))
    r = sim.rays.ranges()
    assert r.world[1] == pytest.approx(0.5)  # the box's west face at x = 2.8
    assert r.world[0] == pytest.approx(0.8)  # capped at 2 cells
    fan = dict(zip(sim.config.robot.fan_angles_deg, r.fan))
    assert fan[-90.0] == pytest.approx(0.5)  # heading north, the box is to the right
    assert fan[0.0] == pytest.approx(1.0)


def test_range_noise_and_dropouts():
    cfg = SimConfig(noise=NoiseConfig(range_sigma=0.01, range_dropout=0.3))
    sim = Simulation(Room(cell_size=0.4), cfg, seed=0, start=Pose(2.0, 3.6, 0.0))
    north = np.array([sim.rays.ranges().world[0] for _ in range(400)])
    dropped = np.isclose(north, 0.8)
    assert 0.2 < dropped.mean() < 0.4
    assert abs(north[~dropped].mean() - 0.4) < 0.005 and north[~dropped].std() > 0.005


def test_missed_bumps_hide_contacts_but_metrics_count_them():
    cfg = SimConfig(noise=NoiseConfig(bump_miss=1.0))
    sim = Simulation(Room(cell_size=0.4), cfg, seed=0, start=Pose(2.0, 3.5, math.pi / 2))
    driver, _ = fan_driver(sim)
    sim.drive.set_wheel_speeds(0.2, 0.2)
    sim.step(300)
    assert sim.bumpers.contact() == (True, True)
    assert sim.bumpers.reported() == (False, False) and driver.bumpers() == (False, False)
    assert sim.bumpers.bump_count >= 1


def test_wheel_noise_and_slip_bend_the_path_but_not_the_encoders():
    from robotsim.motion import drive_straight

    cfg = SimConfig(noise=NoiseConfig(wheel_speed_sigma=0.05, slip_sigma=0.05))
    sim = Simulation(Room(cell_size=0.4), cfg, seed=1, start=Pose(0.5, 2.0, 0.0))
    drive_straight(sim, 2.0)
    p, o = sim.pose(), sim.drive.odometry()
    assert abs(p.x - 2.5) > 0.01 or abs(p.y - 2.0) > 0.01
    assert math.hypot(p.x - o.x, p.y - o.y) > 0.005  # slip is invisible to the encoders


@pytest.mark.parametrize("kind", ["normal", "uniform"])
def test_block_draws_hand_out_the_stream_one_call_at_a_time_would(kind):
    one_by_one = np.random.default_rng(4)
    draw = one_by_one.standard_normal if kind == "normal" else one_by_one.random
    blocks = BlockDraws(np.random.default_rng(4), kind)
    # Takes of mixed sizes across several block boundaries.
    for k in [2, 3, 1] * 900 + [BlockDraws.BLOCK + 5, 2]:
        got = blocks.take(k)
        assert got == draw(k).tolist() and all(type(v) is float for v in got)
    with pytest.raises(ValueError, match="kind"):
        BlockDraws(one_by_one, "gauss")


def test_odometry_model_is_unbiased_and_spreads_with_alpha():
    rng = np.random.default_rng(0)
    inc = odometry_increment((0, 0, 0), (0.1, 0.02, 0.3))
    samples = np.array([sample_odometry((0, 0, 0), inc, (0.05, 0.05, 0.05, 0.05), rng) for _ in range(4000)])
    assert samples.mean(axis=0) == pytest.approx([0.1, 0.02, 0.3], abs=0.005)
    assert samples.std(axis=0).min() > 1e-3
    exact = sample_odometry((0, 0, 0), inc, (0, 0, 0, 0), rng)
    assert exact == pytest.approx((0.1, 0.02, 0.3))
    # Backing up reads as negative translation, not a half turn.
    r1, tr, r2 = odometry_increment((0, 0, 0), (-0.05, 0, 0))
    assert tr == pytest.approx(-0.05) and abs(r1) < 1e-9 and abs(r2) < 1e-9


def test_perturbing_with_given_normals_is_sampling_with_those_draws():
    inc = odometry_increment((0.1, -0.2, 0.3), (0.25, 0.02, -0.4))
    alpha = (0.02, 0.01, 0.02, 0.01)
    for seed in range(5):
        e = np.random.default_rng(seed).standard_normal(3).tolist()
        assert perturb_odometry((0.1, -0.2, 0.3), inc, alpha, e) == sample_odometry(
            (0.1, -0.2, 0.3), inc, alpha, np.random.default_rng(seed))


@pytest.mark.parametrize("noise", ["none", "realistic"])
@pytest.mark.parametrize("in_room", [False, True])
def test_a_drivers_readings_are_the_robots_odometry_and_counts_to_the_last_bit(noise, in_room):
    """The drive's one-tuple reading and the driver's odometry are the frames' arithmetic written out: they must
    equal the robot's odometry and encoder counts through the driver's origin frame exactly, tick by tick."""
    from robotsim.driver import SimDriver
    from robotsim.hardware import robot_preset
    from robotsim.room import load_room

    cfg = SimConfig(noise=noise_preset(noise))
    sim = Simulation(load_room(map_path("furnished")), cfg, seed=3)
    driver = SimDriver(sim, robot_preset("lidar", cfg), odometry_in_room=in_room)
    origin = PoseFrame((0.0, 0.0, 0.0) if in_room else sim.drive.odometry())
    c0 = sim.drive.encoder_distances()
    rng = np.random.default_rng(1)
    for tick in range(400):
        if tick % 40 == 0:
            driver.command(*rng.uniform(-0.3, 0.3, 2))
        driver.wait(1)
        pose, counts = sim.drive.odometry(), sim.drive.encoder_distances()
        assert sim.drive.reading() == (*pose, *counts)
        want = (*origin.relative(*pose), counts[0] - c0[0], counts[1] - c0[1])
        assert tuple(driver.odometry()) == want
        assert driver.time == sim.time


def test_presets():
    assert not NOISE_PRESETS["none"].enabled
    assert NOISE_PRESETS["mild"].enabled and NOISE_PRESETS["realistic"].enabled
    assert NOISE_PRESETS["realistic"].slip_sigma > NOISE_PRESETS["mild"].slip_sigma
    with pytest.raises(InputError, match="unknown noise preset"):
        noise_preset("loud")
    with pytest.raises(InputError, match="bump_miss"):
        Simulation(Room(cell_size=0.4), SimConfig(noise=NoiseConfig(bump_miss=1.5)))


def test_renderer_overlays_and_frame_format():
    from robotsim.render import Renderer

    room = Room(cell_size=0.4, shapes=(Rect(1.0, 1.0, 0.4, 0.4, 0.3),))
    sim = Simulation(room, seed=0, start=Pose(2.0, 2.0, 0.0))
    sim.drive.set_wheel_speeds(0.3, 0.2)
    sim.step(120)
    r = Renderer(room)
    plain = r.frame(sim)
    assert plain.shape == (640, 640, 3) and plain.dtype == np.uint8
    states = np.zeros((10, 10), np.int8)
    states[0, :] = 2
    with_overlay = r.frame(sim, cell_states=states, hud={"alpha": 0.12, "gamma": 0.9, "lambda": 0.7,
                                                          "reward": 1.0, "action": "N"})
    assert not np.array_equal(plain, with_overlay)
    # Drawing a frame is side-effect free on the simulation.
    assert sim.time == pytest.approx(2.0)
    with pytest.raises(ValueError):
        r.frame(sim, cell_states=np.zeros((3, 3)))


def test_sim_config_round_trips_and_refuses_bad_fields():
    cfg = SimConfig(noise=noise_preset("mild"))
    assert SimConfig.from_dict(cfg.to_dict()) == cfg
    for bad, field in (({"robot": {"mass": 0}}, "robot.mass"), ({"noise": {"odom_alpha": [0.1]}}, "noise.odom_alpha"),
                       ({"dt": "fast"}, "dt"), ({"colour": 1}, "colour"), ({"control_hz": 7}, "control_hz")):
        with pytest.raises(InputError, match=field):
            SimConfig.from_dict(bad, "c.yaml")


def test_the_simulated_driver_satisfies_the_robot_driver_and_package_exports():
    import robotsim
    from robotsim.driver import SimDriver
    from robotsim.hardware import robot_preset
    from robotsim.interface import RobotDriver

    sim = Simulation(Room(cell_size=0.4), seed=0, start=Pose(2, 2, 0))
    assert isinstance(SimDriver(sim, robot_preset("lidar")), RobotDriver)
    for name in robotsim.__all__:
        assert getattr(robotsim, name) is not None


def test_incremental_floor_redraw_matches_a_full_redraw():
    import os

    from robotsim.controllers import make_controller
    from robotsim.episode import run_episode
    from robotsim.render import Renderer
    from robotsim.room import load_room

    room = load_room(map_path("furnished"))
    r = Renderer(room)
    sim = Simulation(room, seed=0)
    run_episode(room, make_controller("bounce"), 30.0, seed=0, sim=sim,
                on_frame=lambda truth: r.frame(truth.sim_view()), frame_every_s=0.5)
    assert np.array_equal(r.frame(sim), Renderer(room).frame(sim))


_coord = st.floats(-50.0, 50.0, allow_nan=False)
_angle = st.floats(-20.0, 20.0, allow_nan=False)


@given(a=st.tuples(_coord, _coord, _angle), b=st.tuples(_coord, _coord, _angle))
def test_a_pose_frame_composes_and_relates_to_the_last_bit_as_the_functions_do(a, b):
    frame = PoseFrame(a)
    assert frame.relative(*b) == relative_pose(a, b)
    assert frame.compose(*b) == compose_pose(a, b)
    back = compose_pose(a, relative_pose(a, b))
    assert back == pytest.approx(b, abs=1e-9)
