"""The simulator side of the hardware seam: ray caster, sensor models, systematic odometry errors, SimDriver."""

import glob
import json
import math
import os

import numpy as np
import pytest

from basekit.errors import InputError
from robotsim.driver import SimDriver, make_sim_driver
from robotsim.hardware import ROBOT_PRESETS, robot_preset
from robotsim.interface import RobotDriver
from robotsim.motion import drive_straight, turn_in_place
from robotsim.noise import NOISE_PRESETS, SYSTEMATIC_FIELDS, NoiseConfig
from robotsim.raycast import RayCaster
from robotsim.room import OBSTACLE_FILTER, Pose, Room, load_room
from robotsim.sensors import GyroError
from robotsim.config import SimConfig
from robotsim.sim import Simulation
from tests.support import MAPS

SHIPPED = sorted(glob.glob(os.path.join(MAPS, "*.yaml"))) + [os.path.join(MAPS, "ros", "room.yaml")]
EMPTY = Room(cell_size=0.4)


def _pymunk_ranges(room, x, y, theta, angles, range_max):
    out = []
    for a in angles:
        end = (x + range_max * math.cos(theta + a), y + range_max * math.sin(theta + a))
        hit = room.space.segment_query_first((x, y), end, 0.0, OBSTACLE_FILTER)
        out.append(range_max if hit is None else hit.alpha * range_max)
    return np.array(out)


@pytest.mark.parametrize("path", SHIPPED, ids=os.path.basename)
def test_ray_caster_agrees_with_pymunk_on_every_shipped_map(path):
    room = load_room(path)
    caster = RayCaster(room)
    rng = np.random.default_rng(len(path))
    poses = 0
    while poses < 15:
        x, y = rng.uniform(0.0, room.size, 2)
        if not room.point_clear(x, y, 0.0):
            continue
        poses += 1
        theta = rng.uniform(-math.pi, math.pi)
        angles = rng.uniform(-math.pi, math.pi, 48)
        for range_max in (0.5, 6.0):
            got = caster.cast(x, y, theta, angles, range_max)
            assert np.abs(got - _pymunk_ranges(room, x, y, theta, angles, range_max)).max() < 1e-6


def _brute_force(segs, discs, x, y, theta, angles, range_max):
    """Every segment and disc, no culling, no ordering: the obvious version of the kernel."""
    out = []
    for a in angles:
        dx, dy = math.cos(theta + a), math.sin(theta + a)
        best = range_max
        for x0, y0, x1, y1 in segs:
            ex, ey = x1 - x0, y1 - y0
            den = dx * ey - dy * ex
            if den != 0.0:
                t = ((x0 - x) * ey - (y0 - y) * ex) / den
                u = ((x0 - x) * dy - (y0 - y) * dx) / den
                if 0.0 <= t < best and 0.0 <= u <= 1.0:
                    best = t
        for cx, cy, r in discs:
            b = (x - cx) * dx + (y - cy) * dy
            d = b * b - ((x - cx) ** 2 + (y - cy) ** 2 - r * r)
            if d >= 0.0 and 0.0 <= -b - math.sqrt(d) < best:
                best = -b - math.sqrt(d)
        out.append(best)
    return np.array(out)


def test_ray_caster_kernel_matches_the_brute_force_reference():
    room = load_room(os.path.join(MAPS, "furnished.yaml"))
    caster = RayCaster(room)
    rng = np.random.default_rng(1)
    angles = np.radians(np.arange(0.0, 360.0, 7.5))
    for _ in range(30):
        x, y = rng.uniform(0.0, room.size, 2)
        if room.point_clear(x, y, 0.0):
            theta = rng.uniform(-math.pi, math.pi)
            ref = _brute_force(caster.segments, caster.discs, x, y, theta, angles, 3.0)
            assert np.array_equal(caster.cast(x, y, theta, angles, 3.0), ref)


def test_ray_caster_refuses_bad_input():
    caster = RayCaster(EMPTY)
    with pytest.raises(ValueError):
        caster.cast(1.0, 1.0, 0.0, np.zeros((2, 2)), 1.0)
    with pytest.raises(ValueError):
        caster.cast(math.nan, 1.0, 0.0, np.zeros(2), 1.0)
    with pytest.raises(ValueError):
        caster.cast(1.0, 1.0, 0.0, np.zeros(2), 0.0)


CENTRE = Pose(2.0, 2.0, 0.0)


def _driver(preset="lidar", noise=None, seed=0, start=CENTRE, room=EMPTY):
    cfg = SimConfig(noise=noise or NoiseConfig())
    sim = Simulation(room, cfg, seed=seed, start=start)
    return SimDriver(sim, robot_preset(preset, cfg)), sim


@pytest.mark.parametrize("theta", [0.0, math.pi / 2, math.pi, -math.pi / 2, 0.4])
def test_a_beam_at_plus_90_degrees_hits_the_wall_on_the_robots_left(theta):
    x, y = 1.2, 0.9
    driver, _ = _driver(start=Pose(x, y, theta))
    scan = driver.scan("lidar")
    left = dict(zip(np.round(np.degrees(scan.angles)).astype(int), scan.ranges))[90]
    # The left of a robot heading theta is the world direction theta + 90 degrees.
    direction = theta + math.pi / 2
    c, s = math.cos(direction), math.sin(direction)
    to_wall = min(t for t in ((4.0 - x) / c if c > 1e-9 else math.inf, -x / c if c < -1e-9 else math.inf,
                              (4.0 - y) / s if s > 1e-9 else math.inf, -y / s if s < -1e-9 else math.inf))
    assert left == pytest.approx(to_wall, abs=1e-9)


def test_ir_sensors_report_inf_outside_their_window():
    # The wall sensor looks right; 0.30 m from the wall is inside its 0.18-0.42 m window.
    driver, _ = _driver("ir", start=Pose(2.0, 0.30, 0.0))
    assert driver.scan("wall").ranges[0] == pytest.approx(0.30)
    far, _ = _driver("ir", start=Pose(2.0, 2.0, 0.0))
    # In the middle of the room, 2 m from every wall: beyond both sensors' reach.
    assert np.isinf(far.scan("ir_fan").ranges).all() and np.isinf(far.scan("wall").ranges).all()
    # Nearer than range_min (a wall 0.175 m ahead of the centre, 5 mm from the rim): no echo either.
    near, _ = _driver("ir", start=Pose(3.825, 2.0, 0.0))
    front = near.scan("ir_fan")
    assert np.isinf(front.ranges[3]) and front.range_min > 0.175
    with pytest.raises(KeyError):
        near.scan("lidar")


def _drive_and_collect(driver, ticks, ask_every):
    scans = []
    for t in range(ticks):
        driver.command(0.25, 0.18 if (t // 90) % 2 else 0.25)
        driver.wait(1)
        if ask_every and (t + 1) % ask_every == 0:
            s = driver.scan("lidar")
            if s is not None:
                scans.append(s)
    return scans


def test_scans_are_the_same_whatever_the_asking_pattern():
    noisy = NOISE_PRESETS["realistic"]
    every, _ = _driver(noise=noisy, seed=5, start=Pose(1.0, 1.0, 0.3))
    sparse, _ = _driver(noise=noisy, seed=5, start=Pose(1.0, 1.0, 0.3))
    once, _ = _driver(noise=noisy, seed=5, start=Pose(1.0, 1.0, 0.3))
    a = _drive_and_collect(every, 300, 1)
    b = _drive_and_collect(sparse, 300, 7)
    _drive_and_collect(once, 300, 0)
    last = once.scan("lidar")
    assert len(a) == 300 // 12 + 1 and a[-1].stamp == pytest.approx(300 / 60)  # scan 0 is taken at t = 0
    by_stamp = {s.stamp: s for s in a}
    for s in b + [last]:
        ref = by_stamp[s.stamp]
        assert np.array_equal(s.ranges, ref.ranges) and s.odometry == ref.odometry
    assert once.scan("lidar") is None  # nothing new since


def test_scan_stamps_follow_the_rate_and_carry_the_odometry_at_that_tick():
    driver, sim = _driver(start=Pose(1.0, 2.0, 0.0))
    first = driver.scan("lidar")
    assert first.stamp == 0.0 and first.odometry == (0.0, 0.0, 0.0, 0.0, 0.0)
    driver.command(0.2, 0.2)
    got = []
    for _ in range(40):
        driver.wait(1)
        s = driver.scan("lidar")
        if s is not None:
            assert s.stamp == driver.time and s.odometry == driver.odometry()  # taken at this very tick
            got.append(round(s.stamp * 60))
    assert got == [12, 24, 36]


def test_range_noise_is_off_by_default_and_seeded_when_on():
    clean, sim = _driver(start=Pose(1.0, 1.5, 0.2))
    scan = clean.scan("lidar")
    exact = sim.world.ray_caster.cast(1.0, 1.5, 0.2, scan.angles, 6.0)
    assert np.array_equal(scan.ranges, exact)  # every beam of a 4 m room echoes within 6 m
    noise = NoiseConfig(range_sigma=0.02, range_dropout=0.2)
    a, _ = _driver(noise=noise, seed=1, start=Pose(1.0, 1.5, 0.2))
    b, _ = _driver(noise=noise, seed=1, start=Pose(1.0, 1.5, 0.2))
    c, _ = _driver(noise=noise, seed=2, start=Pose(1.0, 1.5, 0.2))
    ra, rb, rc = (d.scan("lidar").ranges for d in (a, b, c))
    assert np.array_equal(ra, rb) and not np.array_equal(ra, rc)
    dropped = np.isinf(ra)
    assert 0.12 < dropped.mean() < 0.28
    err = ra[~dropped] - exact[~dropped]
    assert abs(err.mean()) < 0.006 and 0.014 < err.std() < 0.026


def _readings_reference(distances, normals, uniforms, sigma, dropout, range_min, range_max):
    """REP 117 by hand: no hit, a dropout or a noisy reading outside the sensor's interval reads inf."""
    out = []
    for d, e, u in zip(distances, normals, uniforms):
        v = d + e * sigma
        out.append(math.inf if d >= range_max or u < dropout or not range_min <= v <= range_max else v)
    return out


@pytest.mark.parametrize("sigma, dropout", [(0.0, 0.0), (0.05, 0.0), (0.0, 0.3), (0.2, 0.1)])
def test_range_reading_kernel_equals_reference(sigma, dropout):
    from robotsim.sensors import _read_ranges

    rng = np.random.default_rng(np.random.SeedSequence(13))
    d = rng.uniform(0.0, 6.5, 500)
    d[::7] = 6.0  # nothing hit
    e, u = rng.standard_normal(500), rng.random(500)
    want = _readings_reference(d.tolist(), e.tolist(), u.tolist(), sigma, dropout, 0.15, 6.0)
    r = d.copy()
    _read_ranges(r, e, u, sigma, dropout, 0.15, 6.0)
    assert r.tolist() == want
    assert np.isinf(r).mean() > (1 / 7 + dropout) * 0.8


def test_consecutive_scans_from_one_pose_draw_fresh_noise():
    driver, sim = _driver(noise=NoiseConfig(range_sigma=0.02, range_dropout=0.1), seed=3, start=Pose(1.0, 1.5, 0.2))
    first = driver.scan("lidar").ranges
    driver.wait(12)
    second = driver.scan("lidar").ranges
    both = np.isfinite(first) & np.isfinite(second)
    assert both.mean() > 0.7 and not np.array_equal(np.isinf(first), np.isinf(second))
    assert 0.02 < np.std(first[both] - second[both]) < 0.04  # two independent draws: sqrt(2) sigma


def test_gyro_is_exact_without_noise_and_its_bias_drifts_reproducibly():
    driver, sim = _driver(start=Pose(2.0, 2.0, 0.0))
    driver.command(-0.1, 0.1)
    driver.wait(120)
    driver.yaw_rate()  # the mean since the start, over the spin-up
    driver.wait(3)
    assert driver.yaw_rate() == pytest.approx(0.2 / 0.235, rel=1e-6)
    walk = NoiseConfig(gyro_sigma=0.005, gyro_bias_sigma=0.01, gyro_bias_walk=0.01)
    runs = []
    for ask in (1, 600):
        d, s = _driver(noise=walk, seed=3)
        biases, rates = [], []
        for _ in range(6000 // ask):
            d.wait(ask)
            rates.append(d.yaw_rate())
            biases.append(s.gyro.bias(s.tick))
        runs.append((biases, rates))
    (b1, r1), (b600, r600) = runs
    assert b1[599::600] == b600  # tick k reads the same however it is polled
    # A caller every 600 ticks reads the mean of the 600 per-tick readings, summed in the same order.
    assert r600 == [sum(r1[600 * j:600 * (j + 1)]) / 600 for j in range(len(r600))]
    assert b1[0] != b1[-1] and abs(np.mean(r1) - np.mean(b1)) < 0.001  # standing still: reads the bias
    other, so = _driver(noise=walk, seed=4)
    other.wait(600)
    assert so.gyro.bias(so.tick) != b600[0]


def _gyro_errors_reference(noise, dt, seed, blocks):
    """The gyro's error over ticks 1, 2, ... (``blocks`` blocks of them), the slow obvious way: per block, the bias
    walked from the previous block's last one by a running sum of its walk draws, plus each tick's white noise."""
    start_ss, stream_ss = seed.spawn(2)
    carry = float(np.random.default_rng(start_ss).standard_normal()) * noise.gyro_bias_sigma
    rng = np.random.default_rng(stream_ss)
    step = noise.gyro_bias_walk * math.sqrt(dt)
    errors = []
    for _ in range(blocks):
        white, walk = rng.standard_normal((2, GyroError.BLOCK))
        run, bias = 0.0, carry
        for w, z in zip(white.tolist(), walk.tolist()):
            run += z
            bias = carry + run * step
            errors.append(bias + w * noise.gyro_sigma)
        carry = bias
    return errors


def test_the_gyros_error_is_its_walked_bias_plus_white_noise_whatever_the_order_ticks_are_asked_in():
    noise = NOISE_PRESETS["realistic"]
    want = _gyro_errors_reference(noise, 1 / 60, np.random.SeedSequence(7), 3)
    error = GyroError(noise, 1 / 60, np.random.SeedSequence(7))  # spawning moves a SeedSequence on: a fresh one
    ticks = [1, 2, 3, 4096, 4097, 9000, 5, 12288, 8192, 8193, *range(4090, 4110), 1]
    assert [error.error(k) for k in ticks] == [want[k - 1] for k in ticks]
    assert [error.error(k) for k in range(1, 3 * GyroError.BLOCK + 1)] == want
    assert error.error(0) == error.bias(0) == error.initial_bias
    assert GyroError(NOISE_PRESETS["none"], 1 / 60, np.random.SeedSequence(7)).error(5) == 0.0


def test_switching_a_new_noise_source_on_leaves_the_others_streams_alone():
    base = NOISE_PRESETS["realistic"]
    from dataclasses import replace

    quiet = replace(base, gyro_sigma=0.0, gyro_bias_sigma=0.0, gyro_bias_walk=0.0, dirt_miss=0.0,
                    dirt_false_alarm=0.0)
    poses = []
    for cfg in (base, quiet):
        d, s = _driver(noise=cfg, seed=9, start=Pose(1.0, 1.0, 0.0))
        d.command(0.3, 0.25)
        d.wait(400)
        poses.append((s.pose(), d.odometry(), d.scan("lidar").ranges.tolist()))
    assert poses[0] == poses[1]


def test_dirt_sensor_reports_what_the_brush_picked_up_then_zero_on_clean_floor():
    driver, truth = make_sim_driver(EMPTY, "lidar", "none", seed=0, start=Pose(1.0, 2.0, 0.0))
    area = 0.02 * 0.02
    before = truth.dirt_raster().sum()
    driver.command(0.3, 0.3)
    total = 0.0
    for _ in range(60):
        driver.wait(3)
        total += driver.dirt()
    assert total > 0.1
    assert total == pytest.approx((before - truth.dirt_raster().sum()) * area, rel=1e-12)
    driver.command(-0.3, -0.3)  # back over the path just cleaned
    driver.wait(60)
    driver.dirt()
    driver.wait(60)
    assert driver.dirt() == 0.0
    blind, _ = _driver(noise=NoiseConfig(dirt_miss=1.0))
    blind.command(0.3, 0.3)
    blind.wait(120)
    assert blind.dirt() == 0.0
    jumpy, _ = _driver(noise=NoiseConfig(dirt_false_alarm=1.0))
    jumpy.wait(60)  # standing still on clean floor: 20 false alarms of at most one pixel each
    assert 0.0 < jumpy.dirt() <= 20 * area


def test_a_wheel_scale_error_bends_a_straight_drive_by_the_predicted_amount():
    e = 0.01
    sim = Simulation(EMPTY, SimConfig(noise=NoiseConfig(wheel_scale_right=e)), start=Pose(1.0, 2.0, 0.0))
    drive_straight(sim, 1.0)
    # The encoders count 1 m on each wheel; the right one truly rolls 1 + e metres.
    phi = e * 1.0 / 0.235
    arc = 1.0 + e / 2
    p, o = sim.pose(), sim.drive.odometry()
    assert p.theta == pytest.approx(phi, rel=1e-6)
    # The body moves along its heading of the tick before: a lag of a tick or so of turn, 1 % of the bend.
    assert p.x - 1.0 == pytest.approx(arc / phi * math.sin(phi), abs=1e-5)
    assert p.y - 2.0 == pytest.approx(arc / phi * (1 - math.cos(phi)), rel=0.02)
    assert o == pytest.approx((2.0, 2.0, 0.0), abs=1e-12)  # the encoders see a straight line


def test_wheel_base_error_and_carpet_drift_turn_the_robot_unseen():
    sim = Simulation(EMPTY, SimConfig(noise=NoiseConfig(wheel_base_error=0.02)), start=Pose(2.0, 2.0, 0.0))
    turn_in_place(sim, math.pi / 2)
    assert sim.pose().theta == pytest.approx(math.pi / 2 / 1.02, rel=1e-6)
    assert sim.drive.odometry().theta == pytest.approx(math.pi / 2, rel=1e-9)
    sim = Simulation(EMPTY, SimConfig(noise=NoiseConfig(carpet_drift=0.03)), start=Pose(1.0, 2.0, 0.0))
    drive_straight(sim, 1.0)
    assert sim.pose().theta == pytest.approx(0.03, rel=1e-3) and sim.drive.odometry().theta == 0.0


def test_systematic_errors_leave_the_encoders_alone_and_zero_leaves_truth_on_odometry():
    systematic = NoiseConfig(wheel_scale_left=-0.05, wheel_scale_right=0.02, wheel_base_error=0.03,
                             carpet_drift=0.02)
    out = []
    for noise in (NoiseConfig(), systematic):
        sim = Simulation(EMPTY, SimConfig(noise=noise), start=Pose(1.0, 1.0, 0.0))
        for _ in range(3):
            drive_straight(sim, 1.0)
            turn_in_place(sim, math.pi / 2)
        out.append((sim.pose(), sim.drive.odometry(), sim.drive.encoder_distances()))
    (p0, o0, c0), (p1, o1, c1) = out
    assert o0 == o1 and c0 == c1  # the encoders count the same wheel travel
    assert p0 == pytest.approx(o0, abs=1e-9)  # no error: the truth is where odometry says
    assert math.hypot(p1.x - o1.x, p1.y - o1.y) > 0.05


def test_noise_config_refuses_bad_systematic_and_sensor_values():
    for bad, field in (({"wheel_scale_left": -1.0}, "wheel_scale_left"), ({"dirt_miss": 1.5}, "dirt_miss"),
                       ({"gyro_sigma": -0.1}, "gyro_sigma"), ({"carpet_drift": math.inf}, "carpet_drift")):
        with pytest.raises(InputError, match=field):
            NoiseConfig(**bad).validate()
    NoiseConfig(carpet_drift=-0.02, wheel_base_error=-0.01).validate()  # signed errors are fine
    for name in ("mild", "realistic"):
        p = NOISE_PRESETS[name]
        assert p.systematic and p.gyro_sigma > 0 and p.dirt_miss > 0
    assert not NOISE_PRESETS["none"].enabled and all(getattr(NoiseConfig(), f) == 0 for f in SYSTEMATIC_FIELDS)


def test_sim_driver_satisfies_the_protocol_and_exposes_no_truth():
    driver, truth = make_sim_driver(EMPTY, "ir", "mild", seed=1, start=Pose(2.0, 2.0, 1.0))
    assert isinstance(driver, RobotDriver)
    public = {n for n in dir(driver) if not n.startswith("_")}
    protocol = {n for n in dir(RobotDriver) if not n.startswith("_")} | {"spec"}
    assert public == protocol
    assert driver.odometry() == (0.0, 0.0, 0.0, 0.0, 0.0)  # the odometry frame starts here
    driver.command(0.2, 0.2)
    driver.wait(60)
    o, p = driver.odometry(), truth.pose()
    # In the odometry frame the robot drove along +x; in the room it drove along heading 1.0.
    assert o.x > 0.15 and abs(o.y) < 0.02 and math.hypot(p.x - 2.0, p.y - 2.0) == pytest.approx(o.x, rel=0.05)
    with pytest.raises(ValueError):
        driver.command(math.nan, 0.0)
    with pytest.raises(ValueError):
        driver.wait(-1)


def test_bumpers_are_latched_until_read():
    driver, sim = _driver(start=Pose(2.0, 3.5, math.pi / 2))
    driver.command(0.2, 0.2)
    driver.wait(200)
    driver.command(-0.2, -0.2)
    driver.wait(60)  # backed off: no contact now
    assert sim.bumpers.reported() == (False, False)
    assert driver.bumpers() == (True, True)
    assert driver.bumpers() == (False, False)


def test_robot_presets_derive_the_body_from_the_config():
    lidar, ir = ROBOT_PRESETS["lidar"], ROBOT_PRESETS["ir"]
    (laser,) = lidar.rangers
    assert len(laser.angles) == 360 and laser.rate_hz == 5.0 and (laser.range_min, laser.range_max) == (0.15, 6.0)
    assert {r.name for r in ir.rangers} == {"ir_fan", "wall"} and ir.ranger("wall").angles == (-math.pi / 2,)
    from dataclasses import replace

    cfg = SimConfig(robot=replace(SimConfig().robot, radius=0.2, wheel_base=0.25), dt=1 / 120)
    spec = robot_preset("lidar", cfg)
    assert (spec.radius, spec.wheel_base, spec.dt) == (0.2, 0.25, 1 / 120)
    with pytest.raises(InputError, match="robot"):
        robot_preset("sonar")
    with pytest.raises(InputError, match="spec.radius"):
        SimDriver(Simulation(EMPTY, start=Pose(2, 2, 0)), spec)


def test_drift_command_reports_json_and_refuses_bad_flags(capsys):
    from robotsim.cli import main

    assert main(["drift", "--noise", "none,realistic", "--runs", "1", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    none, real = rec["presets"]["none"], rec["presets"]["realistic"]
    assert none["umbmark"]["e_max_syst_m"] < 1e-6 and none["straight"]["position_error_per_m_mean"] < 1e-9
    assert real["straight"]["position_error_per_m_mean"] > 0.05  # carpet: the encoders over-read
    assert rec["seeds"] == [0] and real["noise"]["wheel_scale_left"] < 0
    for flags, field in ((["--noise", "loud"], "--noise"), (["--side", "3.9"], "--side"), (["--runs", "0"], "--runs")):
        assert main(["drift", *flags]) == 2
        err = capsys.readouterr().err
        assert field in err and err.count("\n") == 1


def test_moving_geometry_is_cast_beside_the_room_where_it_stood_when_the_scan_was_taken():
    room = load_room(os.path.join(MAPS, "furnished.yaml"))
    caster = RayCaster(room)
    person = np.array([[2.0, 1.0, 0.2]])
    box = np.array([[3.0, 0.5, 3.0, 0.2]])  # the west face of a box: heading south, the floor on its right
    angles = np.radians(np.arange(0.0, 360.0, 5.0))
    x, y, theta = 2.0, 0.6, 0.3
    got = caster.cast(x, y, theta, angles, 3.0, moving=(box, person))
    ref = _brute_force(np.vstack([caster.segments, box]), np.vstack([caster.discs, person]), x, y, theta, angles, 3.0)
    assert np.array_equal(got, ref)
    assert not np.array_equal(got, caster.cast(x, y, theta, angles, 3.0))

    driver, truth = make_sim_driver(room, "lidar", "none", seed=0, start=Pose(2.0, 0.6, math.pi / 2))
    where = {"y": 1.0}
    driver._sim.rays.add_moving_geometry(lambda: (np.zeros((0, 4)), np.array([[2.0, where["y"], 0.2]])))
    driver.scan("lidar")  # scan 0 was taken at tick 0, before the person came
    driver.wait(15)
    where["y"] = 3.0  # the person walks off after scan 1 was taken, before it is read: it still sees them
    first = driver.scan("lidar")
    ahead = int(np.argmin(np.abs(first.angles)))
    assert first.ranges[ahead] == pytest.approx(1.0 - 0.2 - 0.6, abs=1e-9)


def test_a_driver_knows_its_control_period_and_the_simulated_one_must_match_its_robots():
    from dataclasses import asdict, replace

    from robotsim.loop import DriverLoop
    from robotsim.sensorlog import spec_from_dict

    room = load_room(MAPS / "empty.yaml")
    spec = robot_preset("lidar", SimConfig(control_hz=10.0))
    assert spec.control_hz == 10.0 and spec.control_every == 6 and ROBOT_PRESETS["lidar"].control_every == 3
    sim = Simulation(room, SimConfig(control_hz=10.0), seed=0)
    assert DriverLoop(SimDriver(sim, spec), (0.0,), 1.0).control_every == 6  # the driver's own period
    with pytest.raises(InputError, match="control period of 3 ticks, the simulated robot's is 6") as err:
        SimDriver(sim, ROBOT_PRESETS["lidar"])
    assert err.value.field == "spec.control_hz"
    def as_json(s):
        return json.loads(json.dumps(asdict(s)))

    old = as_json(ROBOT_PRESETS["lidar"])
    del old["control_hz"]  # a log written before the field: the default rate
    assert spec_from_dict(old) == ROBOT_PRESETS["lidar"] and spec_from_dict(as_json(spec)) == spec
    with pytest.raises(InputError, match="control_hz must be in"):
        spec_from_dict(as_json(replace(spec, control_hz=0.0)))
