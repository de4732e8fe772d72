"""ROS 2 bags: a run written as a bag replays as its .npz does; a TurtleBot3-shaped bag is tracked; bad bags are
refused in one line. Nothing from ROS is installed: the bags are rosbags' (and read back by mcap's reader too)."""

import json
import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from discretizer.app.bag import log_to_bag, replay_bag
from discretizer.app.cli import main
from discretizer.app.replay import default_start, localise_open_loop, replay_localiser
from robotsim import load_room
from robotsim.driver import make_sim_driver
from robotsim.ros_bag import quaternion_yaw, read_bag, write_log_bag, yaw_quaternion
from robotsim.sensorlog import LogDriver, RecordingDriver, SensorLog, load_log

from tests.discretizer import tb3_bag
from tests.discretizer.tb3_bag import Oddities
from tests.support import map_path, refused

ROOM = map_path("room30_a")
TB3_TRUTH = "/ground_truth/odom"


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory):
    """A simulated lidar vacuum's 25 s in room30_a with mild noise, recorded as a sensor log: forward, a turn, an
    arc, a rest (the gyro's bias is learnt at rest), over and over."""
    folder = tmp_path_factory.mktemp("sim")
    room = load_room(ROOM)
    driver, _ = make_sim_driver(room, "lidar", "mild", seed=3, start=default_start(room))
    path = folder / "run.npz"
    plan = [(0.2, 0.2)] * 4 + [(-0.1, 0.1)] * 2 + [(0.2, 0.14)] * 3 + [(0.0, 0.0)] * 2
    with RecordingDriver(driver, path, meta={"map": ROOM, "seed": 3}, stamp_created=False) as rec:
        for tick in range(25 * 60):
            rec.command(*plan[(tick // 60) % len(plan)])
            rec.wait(1)
    return path


@pytest.fixture(scope="module")
def sim_bag(sim_log, tmp_path_factory):
    bag = tmp_path_factory.mktemp("simbag") / "run"
    log_to_bag(str(sim_log), bag)
    return bag


@pytest.fixture(scope="module")
def tb3(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tb3")
    yaml = tb3_bag.write_map(folder)
    return folder, yaml, tb3_bag.write_bag(folder / "tb3")


# ---------------------------------------------------------------- round trip


def test_a_log_written_as_a_bag_reads_back_channel_by_channel_within_the_messages_precision(sim_log, sim_bag):
    log, got = load_log(sim_log), read_bag(sim_bag)
    a, b = log.arrays, got.log.arrays
    assert got.log.spec == log.spec and sorted(a) == sorted(b)
    for name in ("bumpers", "dirt", "yaw_rate", "scan/lidar/tick"):
        assert np.array_equal(a[name], b[name]), name
    # The encoders go out as wheel angles of a power-of-two radius: back to the bit.
    assert np.array_equal(a["odometry"][:, 3:], b["odometry"][:, 3:])
    assert np.array_equal(a["odometry"][:, :2], b["odometry"][:, :2])
    # Headings go through a quaternion and come back unwrapped.
    assert np.abs(a["odometry"][:, 2] - b["odometry"][:, 2]).max() < 1e-12
    # Stamps are integer nanoseconds; LaserScan ranges are float32.
    for name in ("tick_time", "scan/lidar/stamp"):
        assert np.abs(a[name] - b[name]).max() <= 0.5e-9, name
    assert np.array_equal(b["scan/lidar/ranges"], a["scan/lidar/ranges"].astype(np.float32).astype(np.float64))
    assert np.isinf(a["scan/lidar/ranges"]).any()
    # Wheel commands go out as /cmd_vel (v, omega) and back through the wheel base.
    assert np.abs(a["command"] - b["command"]).max() < 1e-12 and np.abs(a["command"]).max() > 0
    assert got.mounts["lidar"].identity and got.report["clock_jumps_s"] == []


def test_the_bag_replay_is_the_npz_replay_of_the_same_readings_to_the_bit(sim_log, sim_bag):
    """The bag replay gives the .npz replay's track bit for bit once the log holds what the messages can carry
    (ranges as float32, times as nanoseconds, headings through a quaternion); against the original log the
    tracks differ by under a micrometre."""
    log = load_log(sim_log)
    bag = replay_bag(str(sim_bag), ROOM)["track"]
    a = dict(log.arrays)
    a["scan/lidar/ranges"] = a["scan/lidar/ranges"].astype(np.float32).astype(np.float64)
    for name in ("tick_time", "scan/lidar/stamp"):
        a[name] = np.array([int(round(t * 1e9)) / 1e9 for t in a[name]])
    odo = a["odometry"].copy()
    odo[:, 2] = np.unwrap([quaternion_yaw(*yaw_quaternion(t)) for t in odo[:, 2]])
    a["odometry"] = odo
    quantised = SensorLog(log.path, log.spec, log.meta, a)
    room = load_room(ROOM)
    assert np.array_equal(localise_open_loop(LogDriver(quantised, strict=False), room), bag)
    npz = replay_localiser(str(sim_log))
    assert npz.shape == bag.shape
    gap = np.hypot(npz[:, 1] - bag[:, 1], npz[:, 2] - bag[:, 2])
    assert gap.max() < 1e-5, gap.max()
    assert np.abs(np.angle(np.exp(1j * (npz[:, 3] - bag[:, 3])))).max() < 1e-5


def test_the_sqlite3_storage_reads_back_as_the_mcap_one(sim_log, sim_bag, tmp_path):
    db = write_log_bag(tmp_path / "db", load_log(sim_log), storage="sqlite3")
    assert list(db.glob("*.db3"))
    a, b = read_bag(db).log.arrays, read_bag(sim_bag).log.arrays
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_the_mcap_file_opens_in_the_mcap_reader_with_its_own_schemas(sim_bag):
    """What a viewer does: read the MCAP with CRC checks and decode every message from the schemas it embeds."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap_file,) = sim_bag.glob("*.mcap")
    counts, seen = {}, {}
    with open(mcap_file, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for schema, channel, _, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            seen.setdefault(channel.topic, (schema.name, schema.encoding, channel.message_encoding, decoded))
    assert summary.statistics.message_count == sum(counts.values())
    expected = {"/scan": "sensor_msgs/msg/LaserScan", "/odom": "nav_msgs/msg/Odometry", "/imu": "sensor_msgs/msg/Imu",
                "/tf": "tf2_msgs/msg/TFMessage", "/tf_static": "tf2_msgs/msg/TFMessage",
                "/map": "nav_msgs/msg/OccupancyGrid", "/amcl_pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
                "/particlecloud": "geometry_msgs/msg/PoseArray", "/joint_states": "sensor_msgs/msg/JointState"}
    for topic, msgtype in expected.items():
        assert seen[topic][:3] == (msgtype, "ros2msg", "cdr"), topic
    scan = seen["/scan"][3]
    assert scan.header.frame_id == "base_scan" and len(scan.ranges) == 360 and scan.range_max == pytest.approx(6.0)
    odom = seen["/odom"][3]
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_link")
    grid = seen["/map"][3]
    assert grid.header.frame_id == "map" and grid.info.width * grid.info.height == len(grid.data)
    frames = set()
    with open(mcap_file, "rb") as fh:
        for _, _, _, decoded in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/tf"]):
            frames.update((t.header.frame_id, t.child_frame_id) for t in decoded.transforms)
    assert frames == {("map", "odom"), ("odom", "base_link")}
    static = seen["/tf_static"][3].transforms
    assert [(t.header.frame_id, t.child_frame_id) for t in static] == [("base_link", "base_scan")]
    assert seen["/amcl_pose"][3].header.frame_id == seen["/particlecloud"][3].header.frame_id == "map"
    # Latched topics are offered transient local, as ros2 bag and viewers expect of /tf_static and /map.
    with open(mcap_file, "rb") as fh:
        channels = make_reader(fh).get_summary().channels.values()
    qos = {c.topic: c.metadata.get("offered_qos_profiles", "") for c in channels}
    assert "transient_local" in qos["/tf_static"] and "transient_local" in qos["/map"]
    assert "transient_local" not in qos["/scan"]


# ---------------------------------------------------------------- a TurtleBot3's bag


def test_a_turtlebot3_shaped_bag_is_tracked_within_3_cm(tb3):
    folder, yaml, bag = tb3
    r = replay_bag(str(bag), str(yaml), reference_topic=TB3_TRUTH, radius=tb3_bag.RADIUS)["result"]
    assert r["spec"]["beams"] == 360 and (r["spec"]["range_min"], r["spec"]["range_max"]) == (0.12, 3.5)
    assert r["spec"]["scan_rate_hz"] == pytest.approx(5.0, rel=1e-6)
    assert r["spec"]["tick_s"] == pytest.approx(1 / 30, rel=1e-6)
    assert r["start"] == "/initialpose" and r["base_frame"] == "base_footprint"
    assert r["mount"]["offset"] == pytest.approx([-0.032, 0.0])
    assert r["repairs"]["ranges_zero"] > 0  # LDS-01's "no return"
    assert r["reference"]["poses"] > 1000 and r["reference"]["mean_m"] < 0.03, r["reference"]


def test_the_laser_mount_matters(tb3, tmp_path):
    """The same bag with /tf_static claiming the laser sits at base_link's origin: a 3 cm bias."""
    folder, yaml, _ = tb3
    bag = tb3_bag.write_bag(tmp_path / "claimed", Oddities(claimed_mount_xy=(0.0, 0.0)))
    err = replay_bag(str(bag), str(yaml), reference_topic=TB3_TRUTH, radius=tb3_bag.RADIUS)["result"]["reference"]
    assert err["mean_m"] > 0.02


def test_real_bag_oddities_are_repaired_and_the_robot_still_tracked(tb3, tmp_path):
    folder, yaml, _ = tb3
    odd = Oddities(nan_fraction=0.05, inf_fraction=0.02, scan_latency_s=0.25, swap_odom_every=50,
                   duplicate_odom=True, clock_jump=(20.0, 100.0), mount_rpy=(math.pi, 0.0, math.pi / 2),
                   mount_xy=(-0.05, 0.03))
    bag = tb3_bag.write_bag(tmp_path / "odd", odd)
    r = replay_bag(str(bag), str(yaml), reference_topic=TB3_TRUTH, radius=tb3_bag.RADIUS)["result"]
    rep = r["repairs"]
    assert rep["clock_jumps_s"] == [pytest.approx(100.0)]
    assert rep["odom_out_of_order"] > 0 and rep["odom_duplicates_dropped"] == 1
    assert rep["ranges_nan"] > 0 and rep["ranges_inf"] > 0 and rep["ranges_zero"] > 0
    # Upside down and turned a quarter: the projected rotation is a mirror.
    assert r["mount"]["matrix"] == [[0.0, 1.0], [1.0, 0.0]] and r["mount"]["offset"] == pytest.approx([-0.05, 0.03])
    assert r["reference"]["mean_m"] < 0.03, r["reference"]
    # The same scans from a laser /tf_static does not say is upside down cannot be placed.
    blind = tb3_bag.write_bag(tmp_path / "blind", Oddities(mount_rpy=(math.pi, 0.0, math.pi / 2),
                                                            mount_xy=(-0.05, 0.03), claimed_mount_rpy=(0.0, 0.0, 0.0)))
    lost = replay_bag(str(blind), str(yaml), reference_topic=TB3_TRUTH, radius=tb3_bag.RADIUS)["result"]
    assert lost["reference"]["mean_m"] > 0.2


def test_a_ros1_bag_converted_by_rosbags_gives_the_same_track(tb3, tmp_path):
    from rosbags.convert.converter import convert
    from rosbags.typesys import Stores, get_typestore

    folder, yaml, bag = tb3
    ros1 = tmp_path / "tb3.bag"
    convert([bag], ros1, "sqlite3", 2, None, "file", None, get_typestore(Stores.ROS1_NOETIC), [], [], [], [])
    kw = dict(reference_topic=TB3_TRUTH, radius=tb3_bag.RADIUS)
    a, b = replay_bag(str(bag), str(yaml), **kw), replay_bag(str(ros1), str(yaml), **kw)
    assert np.array_equal(a["track"], b["track"]) and a["result"]["reference"] == b["result"]["reference"]


def test_a_clock_that_jumps_back_is_put_on_one_timeline(tb3, tmp_path):
    folder, yaml, _ = tb3
    bag = tb3_bag.write_bag(tmp_path / "back", Oddities(clock_jump=(15.0, -8.0)))
    run = read_bag(bag, reference_topic=TB3_TRUTH)
    assert run.report["clock_jumps_s"] == [pytest.approx(-8.0)]
    t = run.log.arrays["tick_time"]
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(43.0, abs=0.05)
    assert len(t) == run.report["odom_messages"] == 1291


def test_cli_replay_bag_writes_the_track_and_the_error(tb3, tmp_path, capsys):
    folder, yaml, bag = tb3
    out = tmp_path / "out"
    assert main(["replay", "--bag", str(bag), "--map", str(yaml), "--reference-topic", TB3_TRUTH,
                 "--robot-radius", "0.105", "--out", str(out)]) == 0
    assert "error against /ground_truth/odom" in capsys.readouterr().out
    record = json.loads((out / "replay.json").read_text())
    assert record["reference"]["mean_m"] < 0.03 and record["config"]["topics"]["scan"] == "/scan"
    rows = (out / "track.csv").read_text().splitlines()
    assert rows[0] == "t,x,y,theta" and len(rows) == record["ticks"] + 2
    # The track is in the map frame (origin -2, -2): the start is where /initialpose put it.
    x, y = (float(v) for v in rows[1].split(",")[1:3])
    assert math.hypot(x - tb3_bag.START[0], y - tb3_bag.START[1]) < 0.05


@pytest.mark.slow
def test_cli_bag_and_transfer_record_bag(tmp_path, capsys):
    """A live run's bag holds the true pose on its own topic; replaying it scores the localiser against it."""
    bag, out = tmp_path / "live", tmp_path / "run"
    assert main(["transfer", "--map", ROOM, "--alpha", "1", "--gamma", "0.1", "--lam", "1", "--episodes", "3",
                 "--steps", "8", "--noise", "mild", "--controllers", "none", "--record-bag", str(bag),
                 "--out", str(out)]) == 0
    run = read_bag(bag)
    assert run.reference_topic == "/ground_truth/pose"
    for topic in ("/map", "/amcl_pose", "/particlecloud", "/ground_truth/pose", "/joint_states"):
        assert topic in run.topics, topic
    rep = tmp_path / "replayed"
    assert main(["replay", "--bag", str(bag), "--map", ROOM, "--out", str(rep)]) == 0
    record = json.loads((rep / "replay.json").read_text())
    assert record["reference"]["topic"] == "/ground_truth/pose" and record["reference"]["mean_m"] < 0.1


# ---------------------------------------------------------------- bad input


def _refused(capsys, args, words, out):
    refused(main, args, capsys, *words, out=out)


def _bad_bag(tmp_path, tb3, case):
    folder, yaml, bag = tb3
    if case == "text file":
        p = tmp_path / "notes.mcap"
        p.write_text("this is not a bag\n")
        return p, yaml
    if case == "wrong suffix":
        p = tmp_path / "run.txt"
        p.write_text("x")
        return p, yaml
    if case == "folder":
        (tmp_path / "empty").mkdir()
        return tmp_path / "empty", yaml
    if case == "truncated mcap":
        p = tmp_path / "cut"
        shutil.copytree(bag, p)
        (f,) = p.glob("*.mcap")
        f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
        return p, yaml
    if case == "truncated mcap file":
        (f,) = bag.glob("*.mcap")
        p = tmp_path / "cut.mcap"
        p.write_bytes(f.read_bytes()[: f.stat().st_size // 3])
        return p, yaml
    if case == "no /scan":
        return tb3_bag.write_bag(tmp_path / "b", Oddities(omit=("/scan",)), seconds=3), yaml
    if case == "no /odom":
        return tb3_bag.write_bag(tmp_path / "b", Oddities(omit=("/odom",)), seconds=3), yaml
    if case == "wrong type":
        return tb3_bag.write_bag(tmp_path / "b", Oddities(types={"/odom": "std_msgs/msg/String"}), seconds=3), yaml
    if case == "fifo":  # would wait for a writer for ever
        p = tmp_path / "pipe.mcap"
        os.mkfifo(p)
        return p, yaml
    if case == "oversized":  # sparse: the size is refused before a byte is read
        p = tmp_path / "huge"
        shutil.copytree(bag, p)
        (f,) = p.glob("*.mcap")
        with open(f, "r+b") as fh:
            fh.truncate(3 * 1024**3)
        return p, yaml
    if case == "metadata alias":
        p = tmp_path / "alias"
        shutil.copytree(bag, p)
        (p / "metadata.yaml").write_text("a: &a [1, 2]\nrosbag2_bagfile_information: *a\n")
        return p, yaml
    raise AssertionError(case)


@pytest.mark.parametrize("case, words", [
    ("text file", ["notes.mcap", "cannot read the bag"]),
    ("wrong suffix", ["run.txt", "not a bag"]),
    ("folder", ["empty", "metadata.yaml"]),
    ("truncated mcap", ["cut", "cannot read the bag"]),
    ("truncated mcap file", ["cut.mcap", "cannot read the bag"]),
    ("no /scan", ["/scan", "missing"]),
    ("no /odom", ["/odom", "missing"]),
    ("wrong type", ["/odom", "std_msgs/msg/String", "nav_msgs/msg/Odometry"]),
    ("fifo", ["pipe.mcap", "not a regular file"]),
    ("oversized", ["huge", "3 GiB", "limit"]),
    ("metadata alias", ["metadata.yaml", "aliases"]),
])
def test_a_bad_bag_is_refused_in_one_line_naming_the_file_and_topic(tmp_path, tb3, capsys, case, words):
    bag, yaml = _bad_bag(tmp_path, tb3, case)
    out = tmp_path / "out"
    _refused(capsys, ["replay", "--bag", str(bag), "--map", str(yaml), "--out", str(out)], [str(bag), *words], out)


@pytest.mark.parametrize("change, words", [
    ({"resolution": 0.025}, ["resolution", "info.resolution"]),
    ({"origin": (-1.0, -2.0)}, ["origin", "info.origin"]),
])
def test_a_map_that_is_not_the_bags_is_refused(tmp_path, sim_bag, tb3, capsys, change, words):
    folder, _, _ = tb3
    # A TurtleBot3 bag that carries its /map, replayed on a map_server YAML that disagrees with it.
    bag = tmp_path / "with_map"
    shutil.copytree(tb3[2], bag)
    _add_map_topic(bag, tmp_path)
    yaml = tb3_bag.write_map(tmp_path, **change)
    out = tmp_path / "out"
    _refused(capsys, ["replay", "--bag", str(bag), "--map", str(yaml), "--out", str(out)], [str(yaml), *words], out)
    # The map it was recorded in passes.
    good = tb3_bag.write_map(tmp_path)
    assert main(["replay", "--bag", str(bag), "--map", str(good), "--robot-radius", "0.105", "--out", str(out)]) == 0


def _add_map_topic(bag: Path, tmp_path: Path) -> None:
    """Rewrite ``bag`` with a /map (the room's OccupancyGrid as map_server publishes it), with rosbags alone."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    src = tmp_path / "src"
    bag.rename(src)
    tb3_bag.write_map(tmp_path)
    raw = np.frombuffer((tmp_path / "tb3_map.pgm").read_bytes()[-tb3_bag.SIZE_PX ** 2:], np.uint8)
    cells = np.where(raw.reshape(tb3_bag.SIZE_PX, -1)[::-1] < 128, 100, 0).astype(np.int8).ravel()
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    with AnyReader([src], default_typestore=ts) as reader:
        conns = {c.topic: writer.add_connection(c.topic, c.msgtype, typestore=ts) for c in reader.connections}
        first = None
        for conn, t, data in reader.messages():
            first = t if first is None else first
            writer.write(conns[conn.topic], t, data)
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=first // 10**9,
                                                                             nanosec=first % 10**9), frame_id="map")
    origin = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=-2.0, y=-2.0, z=0.0),
                                         orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
    info = T["nav_msgs/msg/MapMetaData"](map_load_time=header.stamp, resolution=0.05, width=tb3_bag.SIZE_PX,
                                         height=tb3_bag.SIZE_PX, origin=origin)
    grid = T["nav_msgs/msg/OccupancyGrid"](header=header, info=info, data=cells)
    conn = writer.add_connection("/map", "nav_msgs/msg/OccupancyGrid", typestore=ts)
    writer.write(conn, first, ts.serialize_cdr(grid, "nav_msgs/msg/OccupancyGrid"))
    writer.close()
    shutil.rmtree(src)


def test_a_map_with_other_walls_is_refused(sim_bag, tmp_path, capsys):
    out = tmp_path / "out"
    _refused(capsys, ["replay", "--bag", str(sim_bag), "--map", map_path("room30_b"), "--out", str(out)],
             ["room30_b.yaml", "obstacles", "/map"], out)


def test_replay_bag_needs_a_map_and_bag_refuses_an_existing_folder(sim_bag, sim_log, tmp_path, capsys):
    out = tmp_path / "out"
    _refused(capsys, ["replay", "--bag", str(sim_bag), "--out", str(out)], ["--map"], out)
    assert main(["bag", "--log", str(sim_log), "--out", str(sim_bag)]) == 2
    assert "already exists" in capsys.readouterr().err


def test_a_bag_that_fails_while_being_written_leaves_nothing(sim_log, tmp_path, monkeypatch):
    from rosbags.rosbag2 import Writer

    from basekit.errors import InputError
    from robotsim.ros_bag import BagWriter, write_sensor_stream

    bag = BagWriter(tmp_path / "bag")
    write_sensor_stream(bag, load_log(sim_log))
    calls = []

    def failing(self, connection, timestamp, data):
        calls.append(timestamp)
        if len(calls) > 100:
            raise OSError(28, "No space left on device")
        return original(self, connection, timestamp, data)

    original = Writer.write
    monkeypatch.setattr(Writer, "write", failing)
    with pytest.raises(InputError, match="cannot write the bag: No space left on device"):
        bag.write()
    assert list(tmp_path.iterdir()) == []


def test_bag_writes_nothing_when_the_log_is_bad(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 not really")
    out = tmp_path / "bag"
    _refused(capsys, ["bag", "--log", str(bad), "--out", str(out)], [str(bad)], out)
    assert list(tmp_path.iterdir()) == [bad]
