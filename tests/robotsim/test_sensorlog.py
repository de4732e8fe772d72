"""Sensor logs: record -> replay gives the consumer the same readings; malformed logs are refused in one line."""

import dataclasses
import json
import math
import os
import time
import zipfile

import numpy as np
import pytest

from basekit.errors import InputError
from robotsim.interface import HardwareSpec, Odometry, RangeSensorSpec, RobotDriver, Scan
from robotsim.sensorlog import (
    FORMAT,
    VERSION,
    EndOfLog,
    LogDivergence,
    LogDriver,
    RecordingDriver,
    load_log,
    write_log,
)

DT = 0.05
SPEC = HardwareSpec(
    name="fake", radius=0.17, wheel_base=0.23, max_wheel_speed=0.5, max_wheel_accel=2.0, brush_radius=0.12, dt=DT,
    rangers=(
        RangeSensorSpec("lidar", tuple(np.linspace(0.0, 2 * np.pi, 8, endpoint=False)), 0.15, 6.0, 5.0, 0.01),
        RangeSensorSpec("ir", (0.0, 0.6), 0.02, 0.3, 10.0),
    ),
)
LIDAR_EVERY, IR_EVERY = 4, 2  # ticks per scan: 5 Hz and 10 Hz at dt = 0.05


def bumper_schedule(tick):
    """(left, right) pressed during ``tick`` (1-based; tick 0 is the state before the first)."""
    return tick % 7 == 3, tick % 11 == 5


def dirt_schedule(tick):
    return 0.001 * ((tick * 37) % 5) / 4


class FakeDriver:
    """A deterministic RobotDriver: diff-drive odometry from the commands, scripted bumpers, dirt and scans."""

    def __init__(self, spec=SPEC):
        self.spec = spec
        self.tick = 0
        self._cmd = (0.0, 0.0)
        self._odo = [0.0] * 5
        self._yaw = 0.0
        self._yaw_sum, self._yaw_n = 0.0, 0
        self._bumped = [False, False]
        self._dirt = 0.0
        self._pending = {r.name: None for r in spec.rangers}
        self._take_scans()

    @property
    def time(self):
        return self.tick * DT

    def command(self, left, right):
        for v in (left, right):
            if not (math.isfinite(v) and abs(v) <= self.spec.max_wheel_speed):
                raise ValueError(f"wheel speed {v!r} out of range")
        self._cmd = (float(left), float(right))

    def wait(self, ticks=1):
        for _ in range(ticks):
            self.tick += 1
            x, y, th, el, er = self._odo
            dl, dr = self._cmd[0] * DT, self._cmd[1] * DT
            dth = (dr - dl) / self.spec.wheel_base
            mid = th + dth / 2
            self._odo = [x + (dl + dr) / 2 * math.cos(mid), y + (dl + dr) / 2 * math.sin(mid), th + dth,
                         el + dl, er + dr]
            self._yaw = dth / DT
            self._yaw_sum += self._yaw
            self._yaw_n += 1
            left, right = bumper_schedule(self.tick)
            self._bumped = [self._bumped[0] or left, self._bumped[1] or right]
            self._dirt += dirt_schedule(self.tick)
            self._take_scans()

    def _take_scans(self):
        x, y, th = self._odo[:3]
        names = {r.name for r in self.spec.rangers}
        if self.tick % LIDAR_EVERY == 0 and "lidar" in names:
            r = self.spec.ranger("lidar")
            ranges = 1.0 + 0.5 * np.cos(np.asarray(r.angles) + th) + 0.1 * x - 0.05 * y + 0.001 * self.tick
            if (self.tick // LIDAR_EVERY) % 2:
                ranges[3] = np.inf
            self._pending["lidar"] = Scan("lidar", self.time, np.asarray(r.angles, dtype=float), ranges,
                                          r.range_min, r.range_max, self.odometry())
        if self.tick % IR_EVERY == 0 and "ir" in names:
            r = self.spec.ranger("ir")
            ranges = np.array([0.1 + 0.01 * (self.tick % 9), np.inf if self.tick % 3 else 0.25])
            self._pending["ir"] = Scan("ir", self.time, np.asarray(r.angles, dtype=float), ranges,
                                       r.range_min, r.range_max, None)

    def odometry(self):
        return Odometry(*self._odo)

    def yaw_rate(self):
        # The mean since the previous call, summed tick by tick, as the interface asks.
        rate = self._yaw if self._yaw_n == 0 else self._yaw_sum / self._yaw_n
        self._yaw_sum, self._yaw_n = 0.0, 0
        return rate if self.spec.has_gyro else math.nan

    def bumpers(self):
        out, self._bumped = tuple(self._bumped), [False, False]
        return out

    def dirt(self):
        out, self._dirt = self._dirt, 0.0
        return out

    def scan(self, sensor):
        self.spec.ranger(sensor)
        out, self._pending[sensor] = self._pending[sensor], None
        return out


WAITS = [1, 3, 1, 7, 2, 10, 1, 1, 4, 5, 9, 2, 3, 1, 6, 8, 2, 4]


def scan_value(scan):
    if scan is None:
        return None
    return (scan.sensor, scan.stamp, tuple(scan.angles), tuple(scan.ranges), scan.range_min, scan.range_max,
            scan.odometry)


def open_loop_command(step):
    return 0.1 + 0.02 * (step % 4), 0.1 - 0.03 * (step % 3)


def drive(driver, read_every=1, closed_loop=True, commands=open_loop_command):
    """A consumer: reads on some steps (the lidar twice, to see the queue empty), commands, waits."""
    trace = []
    for step, ticks in enumerate(WAITS):
        left, right = commands(step)
        if step % read_every == 0:
            obs = (driver.time, driver.odometry(), driver.yaw_rate(), driver.bumpers(), driver.dirt(),
                   scan_value(driver.scan("lidar")), scan_value(driver.scan("lidar")), scan_value(driver.scan("ir")))
            trace.append(obs)
            if closed_loop:
                lidar = obs[5]
                if any(obs[3]):
                    left, right = -0.1, 0.1
                elif lidar is not None:
                    left = right = min(0.4, 0.2 * min(lidar[3]))
        driver.command(left, right)
        driver.wait(ticks)
    trace.append((driver.time, driver.odometry(), driver.bumpers(), driver.dirt(), scan_value(driver.scan("lidar"))))
    return trace


def record(path, consumer=None, **kwargs):
    """Record a fake run driven by ``consumer`` (default: the open-loop consumer that reads nothing)."""
    with RecordingDriver(FakeDriver(), path, **kwargs) as rec:
        out = consumer(rec) if consumer else drive(rec, read_every=len(WAITS) + 1, closed_loop=False)
    return out


@pytest.fixture(scope="module")
def log_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "run.npz"
    record(path, meta={"seed": 7, "map": "fake.yaml"})
    return path


# ---------------------------------------------------------------- record and replay


@pytest.mark.parametrize("read_every", [1, 3])
def test_a_consumer_sees_the_same_through_the_recorder_as_on_the_bare_driver(tmp_path, read_every):
    bare = drive(FakeDriver(), read_every)
    recorded = record(tmp_path / "a.npz", lambda rec: drive(rec, read_every))
    assert recorded == bare
    # The pattern exercises the latches and the queue: a bumper seen, a scan read, then none left.
    assert any(any(obs[3]) for obs in bare[:-1]) and any(obs[5] is not None for obs in bare[:-1])
    assert all(obs[6] is None for obs in bare[:-1])


def test_a_strict_replay_of_a_closed_loop_run_gives_the_same_readings_and_actions(tmp_path):
    path = tmp_path / "closed.npz"
    recorded = record(path, lambda rec: drive(rec))
    assert drive(LogDriver(path)) == recorded


@pytest.mark.parametrize("read_every", [1, 2, 5])
def test_a_log_recorded_without_reading_serves_any_read_pattern_as_the_bare_driver(log_path, read_every):
    # The recorder read nothing; every consumer pattern still gets what the bare driver would give it.
    bare = drive(FakeDriver(), read_every, closed_loop=False)
    assert drive(LogDriver(log_path), read_every, closed_loop=False) == bare


def test_bumpers_latch_dirt_sums_and_the_scan_queue_keeps_only_the_newest(log_path):
    log = LogDriver(log_path)
    log.command(*open_loop_command(0))
    log.wait(1)
    log.bumpers()
    log.dirt()
    log.command(*open_loop_command(1))
    log.wait(3)  # ticks 2..4; the left bumper is pressed during tick 3 only
    assert log.bumpers() == (True, False)
    assert log.bumpers() == (False, False)
    assert log.dirt() == sum(dirt_schedule(t) for t in (2, 3, 4)) and log.dirt() == 0.0
    # Lidar scans arrived at ticks 0 and 4, none returned yet: only the newest is served, then nothing.
    assert log.scan("lidar").stamp == pytest.approx(4 * DT)
    assert log.scan("lidar") is None
    ir = log.scan("ir")
    assert ir.stamp == pytest.approx(4 * DT) and ir.odometry is None and np.isinf(ir.ranges[1])
    with pytest.raises(KeyError):
        log.scan("sonar")


def test_the_log_holds_every_tick_and_scan_with_its_spec_and_meta(log_path):
    log = load_log(log_path)
    n = sum(WAITS)
    assert log.ticks == n and log.spec == SPEC
    assert log.meta["format"] == FORMAT and log.meta["version"] == VERSION
    assert log.meta["seed"] == 7 and log.meta["map"] == "fake.yaml" and "created" in log.meta
    np.testing.assert_array_equal(log.arrays["scan/lidar/tick"], np.arange(0, n + 1, LIDAR_EVERY))
    np.testing.assert_array_equal(log.arrays["bumpers"][1:], [bumper_schedule(t) for t in range(1, n + 1)])
    assert np.isinf(log.arrays["scan/lidar/ranges"]).any()  # inf (no echo) is allowed, NaN is not
    assert np.isnan(log.arrays["scan/ir/odometry"]).all()  # the IR scans came without odometry
    assert isinstance(LogDriver(log_path), RobotDriver) and isinstance(RecordingDriver(FakeDriver(), log_path),
                                                                      RobotDriver)


def test_a_robot_without_gyro_or_rangers_records_and_replays(tmp_path):
    bare_spec = dataclasses.replace(SPEC, has_gyro=False, rangers=())
    path = tmp_path / "bare.npz"
    with RecordingDriver(FakeDriver(bare_spec), path) as rec:
        rec.command(0.2, 0.1)
        rec.wait(9)
    log = LogDriver(path)
    assert log.spec == bare_spec and not any(k.startswith("scan/") for k in log.log.arrays)
    log.command(0.2, 0.1)
    log.wait(9)
    assert math.isnan(log.yaw_rate()) and log.bumpers() == (True, True)
    assert log.odometry() == rec.odometry() and log.odometry().x > 0


def test_strict_replay_names_the_tick_where_the_consumer_diverges(log_path):
    def changed(step):
        return (0.3, 0.3) if step == 5 else open_loop_command(step)

    with pytest.raises(LogDivergence) as err:
        drive(LogDriver(log_path), closed_loop=False, commands=changed)
    tick = sum(WAITS[:5]) + 1
    recorded = open_loop_command(5)
    assert isinstance(err.value, InputError) and err.value.source == str(log_path) and err.value.field == "command"
    assert f"tick {tick} " in str(err.value) and str(recorded) in str(err.value) and "(0.3, 0.3)" in str(err.value)


def test_strict_replay_checks_the_command_in_force_when_the_tick_passes(log_path):
    log = LogDriver(log_path)
    log.command(0.5, -0.5)  # superseded before any tick passes: not a divergence
    log.command(*open_loop_command(0))
    log.wait(1)
    log.command(*open_loop_command(0))
    with pytest.raises(LogDivergence):
        log.wait(WAITS[1])  # the recording commanded open_loop_command(1) here
    assert log.tick == 1


def test_open_loop_replay_ignores_commands(log_path):
    def other(step):
        return -0.2, 0.4

    readings = drive(LogDriver(log_path, strict=False), closed_loop=False, commands=other)
    assert readings == drive(FakeDriver(), closed_loop=False)


def test_running_past_the_end_of_the_log_raises_end_of_log_and_stays_put(log_path):
    log = LogDriver(log_path, strict=False)
    log.wait(sum(WAITS) - 1)
    t = log.time
    with pytest.raises(EndOfLog) as err:
        log.wait(2)
    assert isinstance(err.value, EOFError) and isinstance(err.value, InputError) and "end of log" in str(err.value)
    assert log.time == t
    log.wait(1)
    log.wait(0)
    with pytest.raises(EndOfLog):
        log.wait()


def test_two_recordings_of_one_run_are_byte_identical_without_the_creation_time(tmp_path, monkeypatch):
    a, b, c = tmp_path / "a.npz", tmp_path / "b.npz", tmp_path / "c.npz"
    record(a, meta={"seed": 3}, stamp_created=False)
    now = time.time()
    monkeypatch.setattr(time, "time", lambda: now + 86400.5)  # a day later: nothing may depend on the clock
    record(b, meta={"seed": 3}, stamp_created=False)
    monkeypatch.undo()
    record(c, meta={"seed": 3})
    assert a.read_bytes() == b.read_bytes()
    la, lc = load_log(a), load_log(c)
    assert "created" not in la.meta and {k: v for k, v in lc.meta.items() if k != "created"} == la.meta
    assert la.arrays.keys() == lc.arrays.keys()
    for name in la.arrays:
        np.testing.assert_array_equal(la.arrays[name], lc.arrays[name])


def test_a_log_written_with_plain_numpy_is_read(tmp_path, log_path):
    # What docs/SENSORLOG.md tells people converting their own robot's recording to do.
    with np.load(log_path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    path = tmp_path / "plain.npz"
    np.savez_compressed(path, **arrays)
    assert drive(LogDriver(path), closed_loop=False) == drive(FakeDriver(), closed_loop=False)


def test_a_sensor_name_may_hold_a_slash(tmp_path, log_path):
    spec = dataclasses.replace(SPEC, rangers=(dataclasses.replace(SPEC.ranger("ir"), name="front/ir"),))
    arrays = {k.replace("scan/ir/", "scan/front/ir/"): v for k, v in load_log(log_path).arrays.items()
              if not k.startswith("scan/lidar/")}
    write_log(tmp_path / "slash.npz", spec, arrays)
    log = LogDriver(tmp_path / "slash.npz", strict=False)
    log.wait(4)
    assert log.spec == spec and log.scan("front/ir").stamp == pytest.approx(4 * DT)


def test_write_log_refuses_what_load_log_would_refuse(tmp_path, log_path):
    arrays = dict(load_log(log_path).arrays)
    arrays["dirt"] = -arrays["dirt"] - 1
    with pytest.raises(InputError) as err:
        write_log(tmp_path / "x.npz", SPEC, arrays)
    assert err.value.field == "dirt" and os.listdir(tmp_path) == []


# ---------------------------------------------------------------- malformed logs


def _arrays(log_path):
    with np.load(log_path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _meta_bytes(doc):
    return np.frombuffer(json.dumps(doc).encode(), dtype=np.uint8)


def _meta(arrays):
    return json.loads(arrays["meta"].tobytes())


def _with_meta(**changes):
    def mutate(a):
        doc = _meta(a)
        for key, value in changes.items():
            if value is None:
                doc.pop(key)
            else:
                doc[key] = value
        a["meta"] = _meta_bytes(doc)
    return mutate


def _with_spec(**changes):
    def mutate(a):
        doc = _meta(a)
        doc["spec"].update(changes)
        a["meta"] = _meta_bytes(doc)
    return mutate


def _set(name, fn):
    def mutate(a):
        a[name] = fn(a[name].copy())
    return mutate


def _delete(name):
    def mutate(a):
        del a[name]
    return mutate


def _put(array, index, value):
    array[index] = value
    return array


ARRAY_CASES = [
    ("missing-array", _delete("odometry"), "odometry", "missing"),
    ("missing-scan-channel", _delete("scan/lidar/ranges"), "scan/lidar/ranges", "missing"),
    ("missing-meta", _delete("meta"), "meta", "missing"),
    ("unknown-array", lambda a: a.update({"scan/sonar/stamp": np.zeros(0)}), "scan/sonar/stamp", "unexpected"),
    ("string-dtype", _set("odometry", lambda o: o.astype(str)), "odometry", "dtype"),
    ("float-bumpers", _set("bumpers", lambda b: b.astype(float)), "bumpers", "dtype"),
    ("float-scan-tick", _set("scan/lidar/tick", lambda t: t.astype(float)), "scan/lidar/tick", "dtype"),
    ("wrong-columns", _set("odometry", lambda o: o[:, :4]), "odometry", "shape"),
    ("wrong-beams", _set("scan/lidar/ranges", lambda r: r[:, :7]), "scan/lidar/ranges", "shape"),
    ("short-channel", _set("command", lambda c: c[:-1]), "command", "rows"),
    ("short-scan-channel", _set("scan/lidar/odometry", lambda o: o[:-1]), "scan/lidar/odometry", "rows"),
    ("nan-odometry", _set("odometry", lambda o: _put(o, (5, 2), np.nan)), "odometry", "not finite"),
    ("nan-range", _set("scan/lidar/ranges", lambda r: _put(r, (2, 1), np.nan)), "scan/lidar/ranges", "NaN"),
    ("negative-range", _set("scan/lidar/ranges", lambda r: _put(r, (2, 1), -1.0)), "scan/lidar/ranges", "negative"),
    ("inf-dirt", _set("dirt", lambda d: _put(d, 4, np.inf)), "dirt", "not finite"),
    ("nan-yaw-with-gyro", _set("yaw_rate", lambda y: _put(y, 4, np.nan)), "yaw_rate", "gyro"),
    ("half-nan-scan-odometry", _set("scan/lidar/odometry", lambda o: _put(o, (1, 0), np.nan)),
     "scan/lidar/odometry", "whole row NaN"),
    ("time-backwards", _set("tick_time", lambda t: _put(t, 6, t[4])), "tick_time", "row 6"),
    ("time-repeated", _set("tick_time", lambda t: _put(t, 6, t[5])), "tick_time", "row 6"),
    ("scan-stamp-backwards", _set("scan/lidar/stamp", lambda s: _put(s, 3, 0.0)), "scan/lidar/stamp", "row 3"),
    ("scan-tick-outside-log", _set("scan/lidar/tick", lambda t: _put(t, -1, 10**6)), "scan/lidar/tick", "not a row"),
    ("scan-before-its-stamp", _set("scan/lidar/tick", lambda t: _put(t, 1, 1)), "scan/lidar/stamp", "after the tick"),
    ("meta-not-json", lambda a: a.update(meta=np.frombuffer(b"{not json", dtype=np.uint8)), "meta", "JSON"),
    ("meta-not-utf8", lambda a: a.update(meta=np.frombuffer(b"\xff\xfe{}", dtype=np.uint8)), "meta", "UTF-8"),
    ("meta-nan", lambda a: a.update(meta=np.frombuffer(b'{"format": NaN}', dtype=np.uint8)), "meta.format", "finite"),
    ("meta-duplicate-key", lambda a: a.update(meta=np.frombuffer(b'{"a": 1, "a": 2}', dtype=np.uint8)), "meta",
     "duplicate"),
    ("meta-not-object", lambda a: a.update(meta=_meta_bytes([FORMAT, VERSION])), "meta", "object"),
    ("meta-float-array", lambda a: a.update(meta=a["meta"].astype(float)), "meta", "uint8"),
    ("meta-other-format", _with_meta(format="rosbag"), "meta.format", "not a robotsim sensor log"),
    ("meta-version-2", _with_meta(version=2), "meta.version", "written by version 2, this reads version 1"),
    ("meta-version-text", _with_meta(version="1"), "meta.version", "integer"),
    ("meta-no-spec", _with_meta(spec=None), "meta.spec", "missing"),
    ("spec-mistyped", _with_spec(dt="fast"), "meta.spec.dt", "number"),
    ("spec-unknown-field", _with_spec(colour="red"), "meta.spec.colour", "unknown"),
    ("spec-invalid", _with_spec(dt=-1.0), "meta.spec", "dt"),
    ("spec-bad-ranger", _with_spec(rangers=[{"name": "lidar"}]), "meta.spec.rangers[0].angles", "missing"),
]


@pytest.mark.parametrize("mutate, field, words", [c[1:] for c in ARRAY_CASES], ids=[c[0] for c in ARRAY_CASES])
def test_a_malformed_log_is_refused_naming_the_file_and_field(tmp_path, log_path, mutate, field, words):
    arrays = _arrays(log_path)
    mutate(arrays)
    path = tmp_path / "bad.npz"
    np.savez_compressed(path, **arrays)
    with pytest.raises(InputError) as err:
        LogDriver(path)
    assert (err.value.source, err.value.field) == (str(path), field)
    assert words in str(err.value) and "\n" not in str(err.value)
    assert str(err.value).startswith(f"{path}: {field}: ")


def _member_with_header(path, log_path, name, shape, data):
    """A copy of the log whose member ``name`` declares ``shape`` but holds ``data`` bytes."""
    with zipfile.ZipFile(log_path) as src, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename != name + ".npy":
                dst.writestr(info, src.read(info))
                continue
            with dst.open(name + ".npy", "w") as fp:
                np.lib.format.write_array_header_1_0(fp, {"descr": "<f8", "fortran_order": False, "shape": shape})
                fp.write(data)


@pytest.mark.parametrize("shape, words", [((10**9, 5), "byte limit"), ((1000, 5), "holds only")],
                         ids=["absurd-size", "member-shorter-than-header"])
def test_declared_sizes_are_checked_before_reading(tmp_path, log_path, shape, words):
    path = tmp_path / "big.npz"
    _member_with_header(path, log_path, "odometry", shape, b"\0" * 80)
    with pytest.raises(InputError) as err:
        load_log(path)
    assert (err.value.source, err.value.field) == (str(path), "odometry") and words in str(err.value)


def _file_case(name):
    def make(path, log_path):
        good = log_path.read_bytes()
        data = {
            "empty": b"",
            "random-bytes": np.random.default_rng(1).bytes(4000),
            "text-file": b"# a map\nname: not a log\n",
            "truncated-half": good[: len(good) // 2],
            "truncated-end": good[:-1],
            "zip-header-only": good[:30],
            "corrupted-middle": good[: len(good) // 2] + bytes(b ^ 0x5A for b in good[len(good) // 2:][:64])
            + good[len(good) // 2 + 64:],
        }.get(name)
        if data is not None:
            path.write_bytes(data)
        elif name == "single-npy":
            np.save(path.with_suffix(".npy"), np.zeros(3))
            os.replace(path.with_suffix(".npy"), path)
        elif name == "directory":
            path.mkdir()
        return name != "missing"
    return make


FILE_CASES = ["empty", "random-bytes", "text-file", "truncated-half", "truncated-end", "zip-header-only",
              "corrupted-middle", "single-npy", "directory", "missing"]


@pytest.mark.parametrize("case", FILE_CASES)
def test_a_file_that_is_not_a_readable_log_is_refused_in_one_line(tmp_path, log_path, case):
    path = tmp_path / "log.npz"
    _file_case(case)(path, log_path)
    with pytest.raises(InputError) as err:
        load_log(path)
    assert err.value.source == str(path) and "\n" not in str(err.value)
    assert str(err.value).startswith(f"{path}: ")


# ---------------------------------------------------------------- atomic writing


@pytest.mark.parametrize("where", ["no-such-folder/run.npz", "a-file/run.npz"])
def test_a_log_cannot_be_written_into_a_folder_that_is_not_there(tmp_path, log_path, where):
    (tmp_path / "a-file").write_text("x")
    with pytest.raises(InputError) as err:
        RecordingDriver(FakeDriver(), tmp_path / where)  # refused before the run, not after it
    assert err.value.source == str(tmp_path / where)
    with pytest.raises(InputError) as err:
        write_log(tmp_path / where, SPEC, load_log(log_path).arrays)
    assert err.value.source == str(tmp_path / where) and os.listdir(tmp_path) == ["a-file"]


def test_a_failed_write_leaves_the_old_log_and_no_temporary_file(tmp_path, monkeypatch):
    path = tmp_path / "run.npz"
    path.write_bytes(b"previous")
    rec = RecordingDriver(FakeDriver(), path)
    rec.wait(9)
    calls = []
    real = np.lib.format.write_array

    def failing(fp, array, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        real(fp, array, **kwargs)

    monkeypatch.setattr(np.lib.format, "write_array", failing)
    with pytest.raises(InputError) as err:
        rec.close()
    assert "No space left" in str(err.value) and err.value.source == str(path)
    assert os.listdir(tmp_path) == ["run.npz"] and path.read_bytes() == b"previous"
    monkeypatch.setattr(np.lib.format, "write_array", real)
    rec.close()
    assert load_log(path).ticks == 9


def test_a_recording_interrupted_by_an_exception_writes_nothing(tmp_path):
    with pytest.raises(ValueError):
        with RecordingDriver(FakeDriver(), tmp_path / "run.npz") as rec:
            rec.wait(3)
            rec.command(99.0, 0.0)  # the fake driver refuses it
    assert os.listdir(tmp_path) == []


def test_the_recorder_refuses_meta_that_is_not_json_or_clobbers_its_own_fields(tmp_path):
    with pytest.raises(ValueError):
        RecordingDriver(FakeDriver(), tmp_path / "a.npz", meta={"seed": object()})
    with pytest.raises(ValueError):
        RecordingDriver(FakeDriver(), tmp_path / "a.npz", meta={"version": 5})
