"""A recorded sensor log, the project's bag file: record any :class:`RobotDriver`, replay it offline.

:class:`RecordingDriver` wraps a driver and records everything it reports at
every tick, whatever its consumer asks for; :class:`LogDriver` replays such a
log through the same :class:`~robotsim.interface.RobotDriver` protocol, so a
localiser or an agent runs on a log exactly as it ran on the robot.
:func:`load_log` reads and validates a log, :func:`write_log` writes one.

The file is a ``.npz`` of plain numeric arrays (one per channel) plus a JSON
``meta`` document; it never holds pickles. docs/SENSORLOG.md describes the
format field by field, with its units, frames and versioning rule.
"""

from __future__ import annotations

import bisect
import contextlib
import dataclasses
import datetime
import json
import math
import os
import typing
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from basekit.atomic import atomic_file
from basekit.errors import InputError
from basekit.userfiles import MAX_YAML_BYTES, check_known_keys, decode_text, open_arrays, parse_json, read_bytes
from robotsim.interface import HardwareSpec, Odometry, Scan

FORMAT = "robotsim-sensor-log"
"""``meta["format"]`` of every sensor log."""
VERSION = 1
"""The format version this module writes and the only one it reads."""
MAX_LOG_BYTES = 2 * 1024**3
"""Largest total uncompressed size a log may declare; larger ones are refused before anything is allocated."""
MAX_META_BYTES = 16 * 1024**2
"""Largest ``meta`` document accepted."""
COMMAND_TOLERANCE = 1e-9
"""A strict replay's commands may differ from the recorded ones by this much (m/s) per wheel."""
SCAN_QUEUE_DEPTH = 1
"""Unreturned scans a driver keeps per sensor: a newer scan replaces an older one not yet read."""

# Channel name -> (dtype kinds accepted, shape after the first axis). "beams" is the sensor's beam count.
TICK_CHANNELS: dict[str, tuple[str, tuple]] = {
    "tick_time": ("f", ()),
    "command": ("f", (2,)),
    "odometry": ("f", (5,)),
    "yaw_rate": ("f", ()),
    "bumpers": ("b", (2,)),
    "dirt": ("f", ()),
}
SCAN_CHANNELS: dict[str, tuple[str, tuple]] = {
    "stamp": ("f", ()),
    "tick": ("iu", ()),
    "ranges": ("f", ("beams",)),
    "odometry": ("f", (5,)),
}
_RESERVED_META = ("format", "version", "spec", "created")


class LogDivergence(InputError):
    """A strict replay's consumer commanded the wheels otherwise than the recorded run did."""


class EndOfLog(InputError, EOFError):
    """A replay was asked to run past the last recorded tick."""


def scan_key(sensor: str, channel: str) -> str:
    """The array name of one channel of one range sensor, e.g. ``scan/lidar/ranges``."""
    return f"scan/{sensor}/{channel}"


@dataclass(frozen=True)
class SensorLog:
    """A validated log in memory: its hardware spec, its meta document and its arrays by name."""

    path: str
    spec: HardwareSpec
    meta: dict
    """The whole meta document (format, version, spec, created, and what the recorder's caller added)."""
    arrays: dict[str, np.ndarray]
    """Every channel, under the names docs/SENSORLOG.md gives (``meta`` excluded)."""

    @property
    def ticks(self) -> int:
        """Recorded ticks (the log holds one more row: the state at the start)."""
        return len(self.arrays["tick_time"]) - 1


# ---------------------------------------------------------------- serving recorded rows


class _ScanTrack:
    """One sensor's recorded scans: stamp, tick after which each arrived, ranges, odometry (NaN row: none)."""

    def __init__(self, stamp=None, tick=None, ranges=None, odometry=None):
        self.stamp = [] if stamp is None else stamp
        self.tick = [] if tick is None else tick
        self.ranges = [] if ranges is None else ranges
        self.odometry = [] if odometry is None else odometry


class _Tape:
    """Recorded rows served with the interface's semantics, one cursor per consumer.

    Row 0 is the state when recording began, row i the state after i ticks.
    The recorder and the replay both serve their consumer through this class,
    so the two cannot disagree about latching, summing or the scan queue.
    """

    def __init__(self, spec: HardwareSpec, rows: Mapping[str, typing.Sequence], scans: Mapping[str, _ScanTrack]):
        self.spec = spec
        self.rows = rows
        self.scans = scans
        self.row = 0
        self._bumpers_from = 0
        self._dirt_from = 0
        self._yaw_from = 1
        self._next_scan = {name: 0 for name in scans}
        self._angles = {r.name: np.asarray(r.angles, dtype=float) for r in spec.rangers}

    @property
    def time(self) -> float:
        return float(self.rows["tick_time"][self.row])

    def odometry(self) -> Odometry:
        return Odometry(*(float(v) for v in self.rows["odometry"][self.row]))

    def yaw_rate(self) -> float:
        # The mean of the ticks' rates since the previous call, summed in order as the driver's own
        # integrator adds them; the last tick's rate when no tick has passed.
        n = self.row + 1 - self._yaw_from
        if n <= 0:
            return float(self.rows["yaw_rate"][self.row])
        total = 0.0
        for k in range(self._yaw_from, self.row + 1):
            total += float(self.rows["yaw_rate"][k])
        self._yaw_from = self.row + 1
        return total / n

    def bumpers(self) -> tuple[bool, bool]:
        pressed = self.rows["bumpers"][self._bumpers_from:self.row + 1]
        self._bumpers_from = self.row + 1
        return any(bool(p[0]) for p in pressed), any(bool(p[1]) for p in pressed)

    def dirt(self) -> float:
        # Summed tick by tick, in order, as a driver's own accumulator adds it.
        total = 0.0
        for k in range(self._dirt_from, self.row + 1):
            total += float(self.rows["dirt"][k])
        self._dirt_from = self.row + 1
        return total

    def scan(self, sensor: str) -> Scan | None:
        spec = self.spec.ranger(sensor)
        track = self.scans[sensor]
        newest = bisect.bisect_right(track.tick, self.row) - 1
        if newest < self._next_scan[sensor]:
            return None
        self._next_scan[sensor] = newest + 1
        odo = [float(v) for v in track.odometry[newest]]
        return Scan(sensor=sensor, stamp=float(track.stamp[newest]), angles=self._angles[sensor].copy(),
                    ranges=np.array(track.ranges[newest], dtype=float), range_min=spec.range_min,
                    range_max=spec.range_max, odometry=None if math.isnan(odo[0]) else Odometry(*odo))


def _check_ticks(ticks) -> int:
    if isinstance(ticks, bool) or not isinstance(ticks, (int, np.integer)) or ticks < 0:
        raise ValueError(f"ticks must be a non-negative integer, got {ticks!r}")
    return int(ticks)


# ---------------------------------------------------------------- recording


class _TapeReadings:
    """The readings half of a driver, served from a ``_Tape`` (the recorder's and the replay's alike)."""

    _tape: _Tape

    def odometry(self) -> Odometry:
        return self._tape.odometry()

    def yaw_rate(self) -> float:
        return self._tape.yaw_rate()

    def bumpers(self) -> tuple[bool, bool]:
        return self._tape.bumpers()

    def scan(self, sensor: str) -> Scan | None:
        return self._tape.scan(sensor)

    def dirt(self) -> float:
        return self._tape.dirt()


class RecordingDriver(_TapeReadings):
    """A :class:`RobotDriver` that passes everything through to ``driver`` and records it to ``path``.

    After every tick it reads all the wrapped driver reports (odometry, yaw
    rate, bumpers and dirt of that tick, a new scan of every sensor in
    ``spec.rangers``), whether or not its consumer asks, and serves the
    consumer from that record with the interface's semantics: bumpers latched
    and dirt summed since the consumer's previous call, the newest scan not
    yet returned (older unreturned ones dropped, a queue of depth
    :data:`SCAN_QUEUE_DEPTH`). A consumer therefore sees what it would see on
    the bare driver, provided the driver's readings do not depend on how
    often it is asked (the simulator's do not) and it keeps one scan per
    sensor, as the interface says.

    The wheel command in force before the first ``command`` call is taken
    to be (0, 0). ``meta`` (JSON-serialisable: seed, map, command line ...)
    goes into the log's meta document; ``stamp_created=False`` leaves out the
    creation time, so that two recordings of the same run are byte-identical.
    ``close()`` (or leaving the ``with`` block without an exception) writes
    the log atomically; leaving the block on an exception writes nothing.
    """

    def __init__(self, driver, path: str | os.PathLike, meta: dict | None = None, *, stamp_created: bool = True):
        self.spec: HardwareSpec = driver.spec
        self.path = os.fspath(path)
        _check_output_path(self.path)
        self._meta = log_meta(self.spec, meta, stamp_created)
        self._driver = driver
        self._command = (0.0, 0.0)
        self._rows: dict[str, list] = {name: [] for name in TICK_CHANNELS}
        self._scans = {r.name: _ScanTrack() for r in self.spec.rangers}
        self._tape = _Tape(self.spec, self._rows, self._scans)
        self._closed = False
        self._record_row()

    @property
    def time(self) -> float:
        return self._tape.time

    @property
    def ticks(self) -> int:
        """Ticks recorded so far."""
        return len(self._rows["tick_time"]) - 1

    def command(self, left: float, right: float) -> None:
        self._driver.command(left, right)
        self._command = (float(left), float(right))

    def wait(self, ticks: int = 1) -> None:
        ticks = _check_ticks(ticks)
        if self._closed:
            raise ValueError(f"{self.path}: the recording is closed")
        # One tick at a time: the tick is the log's unit, and the interface makes n waits of 1 equal one of n.
        for _ in range(ticks):
            self._driver.wait(1)
            self._record_row()


    def close(self) -> None:
        """Write the log (once; later calls do nothing). Raises InputError if it cannot be written."""
        if self._closed:
            return
        _write_validated(self.path, self.spec, self.arrays(), self._meta)
        self._closed = True

    def arrays(self) -> dict[str, np.ndarray]:
        """The channels recorded so far, as they will be written."""
        rows = self._rows
        out = {
            "tick_time": np.array(rows["tick_time"], dtype=np.float64),
            "command": np.array(rows["command"], dtype=np.float64).reshape(-1, 2),
            "odometry": np.array(rows["odometry"], dtype=np.float64).reshape(-1, 5),
            "yaw_rate": np.array(rows["yaw_rate"], dtype=np.float64),
            "bumpers": np.array(rows["bumpers"], dtype=bool).reshape(-1, 2),
            "dirt": np.array(rows["dirt"], dtype=np.float64),
        }
        for r in self.spec.rangers:
            track = self._scans[r.name]
            out[scan_key(r.name, "stamp")] = np.array(track.stamp, dtype=np.float64)
            out[scan_key(r.name, "tick")] = np.array(track.tick, dtype=np.int64)
            out[scan_key(r.name, "ranges")] = np.array(track.ranges, dtype=np.float64).reshape(-1, len(r.angles))
            out[scan_key(r.name, "odometry")] = np.array(track.odometry, dtype=np.float64).reshape(-1, 5)
        return out

    def __enter__(self) -> RecordingDriver:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self._closed = True

    def _record_row(self) -> None:
        d, row = self._driver, len(self._rows["tick_time"])
        self._rows["tick_time"].append(float(d.time))
        self._rows["command"].append(self._command)
        self._rows["odometry"].append(tuple(float(v) for v in d.odometry()))
        self._rows["yaw_rate"].append(float(d.yaw_rate()))
        left, right = d.bumpers()
        self._rows["bumpers"].append((bool(left), bool(right)))
        self._rows["dirt"].append(float(d.dirt()))
        for r in self.spec.rangers:
            scan = d.scan(r.name)
            if scan is None:
                continue
            ranges = _checked_ranges(r, scan)
            track = self._scans[r.name]
            track.stamp.append(float(scan.stamp))
            track.tick.append(row)
            track.ranges.append(ranges)
            track.odometry.append((math.nan,) * 5 if scan.odometry is None else tuple(float(v) for v in scan.odometry))
        self._tape.row = row


def _checked_ranges(sensor, scan: Scan) -> np.ndarray:
    # The log keeps one set of beam angles and limits per sensor (the spec's): a scan must match them.
    angles = np.asarray(sensor.angles, dtype=float)
    ranges = np.array(scan.ranges, dtype=np.float64)
    if scan.sensor != sensor.name:
        raise ValueError(f"driver returned a scan of {scan.sensor!r} when asked for {sensor.name!r}")
    if ranges.shape != angles.shape or not np.array_equal(np.asarray(scan.angles, dtype=float), angles):
        raise ValueError(f"scan of {sensor.name!r}: its beam angles differ from the driver's spec")
    if (scan.range_min, scan.range_max) != (sensor.range_min, sensor.range_max):
        raise ValueError(f"scan of {sensor.name!r}: its range limits differ from the driver's spec")
    return ranges


# ---------------------------------------------------------------- writing


def log_meta(spec: HardwareSpec, meta: dict | None = None, stamp_created: bool = True) -> dict:
    """The meta document of a log of ``spec``, with the caller's ``meta`` fields added."""
    spec.validate()
    extra = dict(meta or {})
    clash = [key for key in _RESERVED_META if key in extra]
    if clash:
        raise ValueError(f"meta fields {clash} are the log's own")
    doc = {"format": FORMAT, "version": VERSION, "spec": dataclasses.asdict(spec)}
    if stamp_created:
        doc["created"] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    doc.update(extra)
    try:
        json.dumps(doc, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"meta must be plain JSON data: {exc}") from None
    return doc


def write_log(path: str | os.PathLike, spec: HardwareSpec, arrays: Mapping[str, np.ndarray],
              meta: dict | None = None, *, stamp_created: bool = True) -> None:
    """Validate ``arrays`` (named as docs/SENSORLOG.md says) and write them as a log of ``spec``, atomically.

    For converting another robot's recording; :class:`RecordingDriver` writes through it too.
    Raises InputError naming the path (and the field) if the data or the destination is bad.
    """
    path = os.fspath(path)
    _write_validated(path, spec, {k: np.asarray(v) for k, v in arrays.items()}, log_meta(spec, meta, stamp_created))


def _write_validated(path: str, spec: HardwareSpec, arrays: dict[str, np.ndarray], meta: dict) -> None:
    # The writer refuses what the reader would refuse, so no log it writes is unreadable.
    _check_names(arrays.keys(), spec, path)
    for name in sorted(arrays):
        _check_header(name, arrays[name].dtype, arrays[name].shape, spec, path)
    _check_lengths({k: a.shape for k, a in arrays.items()}, spec, path)
    _check_values(arrays, spec, path)
    members = dict(arrays)
    members["meta"] = np.frombuffer(json.dumps(meta, allow_nan=False).encode("utf-8"), dtype=np.uint8)
    # Sorted, so one run gives one byte sequence (numpy's zip members carry no clock time).
    ordered = {k: members[k] for k in sorted(members)}
    _replace_atomically(path, lambda fh: np.savez_compressed(fh, allow_pickle=False, **ordered))


def _check_output_path(path: str) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise InputError("the folder to write the log into does not exist", path)
    if os.path.isdir(path):
        raise InputError("is a directory, not a log file name", path)


def _replace_atomically(path: str, write) -> None:
    try:
        with atomic_file(path) as fh:
            write(fh)
    except OSError as exc:
        raise InputError(f"cannot write the log: {exc.strerror or exc}", path) from None


# ---------------------------------------------------------------- reading and validation


def load_log(path: str | os.PathLike) -> SensorLog:
    """Read and validate a sensor log; any fault raises InputError(message, path, field) with one line.

    Sizes, dtypes and shapes are checked from the ``.npy`` headers before any
    array is read (``basekit.userfiles.open_arrays``), so a damaged or hostile
    file cannot make it allocate more than :data:`MAX_LOG_BYTES`.
    """
    path = os.fspath(path)
    with open_arrays(path, error=InputError, limit=MAX_LOG_BYTES) as archive:
        return _load_archive(archive, path)


def _load_archive(archive, path: str) -> SensorLog:
    headers = dict(archive.headers)
    if "meta" not in headers:
        raise InputError("missing: not a robotsim sensor log", path, "meta")
    meta_shape, meta_dtype = headers.pop("meta")
    if meta_dtype != np.uint8 or len(meta_shape) != 1 or meta_shape[0] > MAX_META_BYTES:
        raise InputError(f"must be a 1-D uint8 array of UTF-8 JSON of at most {MAX_META_BYTES} bytes, got "
                        f"{meta_dtype} {meta_shape}", path, "meta")
    meta, spec = _parse_meta(archive.read("meta").tobytes(), path)
    _check_names(headers.keys(), spec, path)
    for name in sorted(headers):
        _check_header(name, headers[name][1], headers[name][0], spec, path)
    _check_lengths({name: shape for name, (shape, _) in headers.items()}, spec, path)
    arrays = {}
    for name in sorted(headers):
        kind = _channel(name)[0]
        arrays[name] = archive.read(name).astype(bool if kind == "b" else np.int64 if kind == "iu" else np.float64,
                                                 copy=False)
    _check_values(arrays, spec, path)
    return SensorLog(path=path, spec=spec, meta=meta, arrays=arrays)


def _parse_meta(raw: bytes, path: str) -> tuple[dict, HardwareSpec]:
    meta = parse_json(decode_text(raw, path, error=InputError, field="meta"), path, error=InputError, field="meta")
    if not isinstance(meta, dict):
        raise InputError(f"must be a JSON object, got {type(meta).__name__}", path, "meta")
    if meta.get("format") != FORMAT:
        raise InputError(f"is {meta.get('format')!r}, not {FORMAT!r}: not a robotsim sensor log", path, "meta.format")
    version = meta.get("version")
    if isinstance(version, bool) or not isinstance(version, int):
        raise InputError(f"must be an integer, got {version!r}", path, "meta.version")
    if version != VERSION:
        raise InputError(f"written by version {version}, this reads version {VERSION}", path, "meta.version")
    if "spec" not in meta:
        raise InputError("missing", path, "meta.spec")
    if "created" in meta and not isinstance(meta["created"], str):
        raise InputError(f"must be a time as text, got {meta['created']!r}", path, "meta.created")
    return meta, spec_from_dict(meta["spec"], path, "meta.spec")


def spec_from_dict(data, source: str | None = None, where: str = "spec") -> HardwareSpec:
    """A :class:`HardwareSpec` from the JSON form ``dataclasses.asdict`` gives, type-checked and validated."""
    spec = _dataclass_from_json(HardwareSpec, data, source, where)
    try:
        spec.validate()
    except ValueError as exc:
        raise InputError(str(exc), source, where) from None
    return spec


def _dataclass_from_json(cls, data, source, where: str):
    if not isinstance(data, dict):
        raise InputError(f"must be a JSON object, got {type(data).__name__}", source, where)
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in dataclasses.fields(cls)}
    check_known_keys(data, known, source, where, error=InputError)
    kwargs = {}
    for name, f in known.items():
        if name in data:
            kwargs[name] = _value_from_json(hints[name], data[name], source, f"{where}.{name}")
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise InputError("missing", source, f"{where}.{name}")
    return cls(**kwargs)


def _value_from_json(hint, value, source, where: str):
    if dataclasses.is_dataclass(hint):
        return _dataclass_from_json(hint, value, source, where)
    if typing.get_origin(hint) is tuple:
        if not isinstance(value, list):
            raise InputError(f"must be a list, got {value!r}", source, where)
        item = typing.get_args(hint)[0]
        return tuple(_value_from_json(item, v, source, f"{where}[{i}]") for i, v in enumerate(value))
    if hint is bool:
        if not isinstance(value, bool):
            raise InputError(f"must be true or false, got {value!r}", source, where)
        return value
    if hint is str:
        if not isinstance(value, str):
            raise InputError(f"must be a string, got {value!r}", source, where)
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"must be a number, got {value!r}", source, where)
    return float(value)


def _channel(name: str) -> tuple[str, tuple]:
    return TICK_CHANNELS[name] if name in TICK_CHANNELS else SCAN_CHANNELS[name.rsplit("/", 1)[1]]


def _check_names(names, spec: HardwareSpec, path: str) -> None:
    expected = list(TICK_CHANNELS) + [scan_key(r.name, ch) for r in spec.rangers for ch in SCAN_CHANNELS]
    present = set(names)
    for name in expected:
        if name not in present:
            raise InputError(f"missing (a version {VERSION} log holds every channel; see docs/SENSORLOG.md)",
                             path, name)
    for name in sorted(present - set(expected)):
        raise InputError(f"unexpected array: not part of a version {VERSION} log of meta.spec", path, name)


def _check_header(name: str, dtype: np.dtype, shape: tuple, spec: HardwareSpec, path: str) -> None:
    kinds, trailing = _channel(name)
    if dtype.kind not in kinds:
        wanted = {"f": "floating-point numbers", "b": "booleans", "iu": "integers"}[kinds]
        raise InputError(f"must hold {wanted}, got dtype {dtype}", path, name)
    if "beams" in trailing:
        trailing = (len(spec.ranger(name[len("scan/"):].rsplit("/", 1)[0]).angles),)
    if len(shape) != 1 + len(trailing) or tuple(shape[1:]) != trailing:
        want = "(n" + "".join(f", {t}" for t in trailing) + ")"
        raise InputError(f"must have shape {want}, got {tuple(shape)}", path, name)


def _check_lengths(shapes: Mapping[str, tuple], spec: HardwareSpec, path: str) -> None:
    n = shapes["tick_time"][0]
    if n < 1:
        raise InputError("is empty: a log holds at least the starting row", path, "tick_time")
    for name in TICK_CHANNELS:
        if shapes[name][0] != n:
            raise InputError(f"has {shapes[name][0]} rows, tick_time has {n}", path, name)
    for r in spec.rangers:
        k = shapes[scan_key(r.name, "stamp")][0]
        for ch in SCAN_CHANNELS:
            if shapes[scan_key(r.name, ch)][0] != k:
                raise InputError(f"has {shapes[scan_key(r.name, ch)][0]} rows, {scan_key(r.name, 'stamp')} has {k}",
                                path, scan_key(r.name, ch))


def _require(ok: np.ndarray, what: str, values: np.ndarray, path: str, name: str) -> None:
    if not ok.all():
        bad = tuple(int(i) for i in np.argwhere(~ok)[0])
        where = f"row {bad[0]}" + (f", column {bad[1]}" if len(bad) > 1 else "")
        raise InputError(f"{where} {what} (got {values[bad].item()!r})", path, name)


def _check_values(arrays: Mapping[str, np.ndarray], spec: HardwareSpec, path: str) -> None:
    t = arrays["tick_time"]
    _require(np.isfinite(t), "is not finite", t, path, "tick_time")
    _require(np.concatenate([[True], np.diff(t) > 0]), "does not come after the row before it", t, path, "tick_time")
    for name in ("command", "odometry", "dirt"):
        _require(np.isfinite(arrays[name]), "is not finite", arrays[name], path, name)
    _require(arrays["dirt"] >= 0, "is negative", arrays["dirt"], path, "dirt")
    yaw = arrays["yaw_rate"]
    if spec.has_gyro:
        _require(np.isfinite(yaw), "is not finite (the spec has a gyro)", yaw, path, "yaw_rate")
    else:
        _require(np.isnan(yaw), "is not NaN (the spec has no gyro)", yaw, path, "yaw_rate")
    for r in spec.rangers:
        stamp, tick = arrays[scan_key(r.name, "stamp")], arrays[scan_key(r.name, "tick")]
        ranges, odo = arrays[scan_key(r.name, "ranges")], arrays[scan_key(r.name, "odometry")]
        _require(np.isfinite(stamp), "is not finite", stamp, path, scan_key(r.name, "stamp"))
        _require(np.concatenate([[True], np.diff(stamp) > 0]), "does not come after the scan before it", stamp,
                 path, scan_key(r.name, "stamp"))
        _require((tick >= 0) & (tick < len(t)), f"is not a row of tick_time (0..{len(t) - 1})", tick, path,
                 scan_key(r.name, "tick"))
        _require(np.concatenate([[True], np.diff(tick) > 0]),
                 "does not come after the scan before it (at most one new scan per tick)", tick, path,
                 scan_key(r.name, "tick"))
        if len(stamp):
            _require(stamp <= t[tick] + 1e-9, "is stamped after the tick it arrived at", stamp, path,
                     scan_key(r.name, "stamp"))
        _require(~np.isnan(ranges) & (ranges >= 0), "holds NaN or a negative range (no echo is inf)", ranges, path,
                 scan_key(r.name, "ranges"))
        rows_ok = np.isfinite(odo).all(axis=1) | np.isnan(odo).all(axis=1)
        _require(np.repeat(rows_ok[:, None], 5, axis=1) | np.isfinite(odo),
                 "must be finite, or the whole row NaN for no odometry", odo, path, scan_key(r.name, "odometry"))


# ---------------------------------------------------------------- the room a log was recorded in

MAP_FIELDS = ("map", "map_sha256", "map_text")
"""The meta fields that name a log's room: the path as given, the sha256 of the file's bytes and, for a map
of this project's schema, its text, so that a log replays from anywhere (:func:`log_map`)."""


def map_meta(path: str | os.PathLike) -> dict:
    """The meta fields of the room file ``path``: its path, the sha256 of its bytes and its YAML text (a ROS map's
    image is not kept: its YAML names the image, so a ROS map is found by path and digest)."""
    import hashlib

    from basekit.mapfile import is_ros_map, read_yaml_mapping

    path = os.fspath(path)
    data = read_bytes(path, error=InputError, limit=MAX_YAML_BYTES)
    fields = {"map": path, "map_sha256": hashlib.sha256(data).hexdigest()}
    if not is_ros_map(read_yaml_mapping(path)):
        fields["map_text"] = decode_text(data, path, error=InputError)
    return fields


def _digest_of(path: str) -> str | None:
    import hashlib

    try:
        return hashlib.sha256(read_bytes(path, error=InputError, limit=MAX_YAML_BYTES)).hexdigest()
    except InputError:
        return None


def check_map_meta(meta: dict, path: str) -> None:
    """The room fields of a log's ``meta`` (``path``'s): types and sizes, before anything is looked for."""
    room = meta.get("map")
    if not isinstance(room, str) or not room.strip():
        raise InputError(f"must name the room file the log was recorded in, got {room!r}", path, "meta.map")
    digest = meta.get("map_sha256")
    if digest is not None and not (isinstance(digest, str) and len(digest) == 64
                                   and all(c in "0123456789abcdef" for c in digest)):
        raise InputError(f"must be a sha256 as 64 hexadecimal digits, got {digest!r}", path, "meta.map_sha256")
    text = meta.get("map_text")
    if text is not None and not (isinstance(text, str) and len(text.encode("utf-8")) <= MAX_YAML_BYTES):
        raise InputError(f"must be the map's YAML text (at most {MAX_YAML_BYTES} bytes)", path, "meta.map_text")
    if text is not None and digest is not None:
        import hashlib

        if hashlib.sha256(text.encode("utf-8")).hexdigest() != digest:
            raise InputError("does not match meta.map_sha256: the log was edited or damaged", path, "meta.map_text")


@contextlib.contextmanager
def log_map(log: SensorLog):
    """The path of the room ``log`` was recorded in, wherever the log is replayed from (a context manager).

    A log holding the map's text (``map_text``) gives it back through a private temporary file of the same
    name (removed afterwards); otherwise the file is looked for as recorded, relative to the working folder,
    then beside the log (as recorded, then by name), and must match the recorded digest when there is one.
    """
    import tempfile

    meta, path = log.meta, log.path
    check_map_meta(meta, path)
    room, digest, text = meta["map"], meta.get("map_sha256"), meta.get("map_text")
    if text is not None:
        with tempfile.TemporaryDirectory(prefix=".replay-map-") as folder:
            copy = os.path.join(folder, os.path.basename(room) or "map.yaml")
            with open(copy, "w", encoding="utf-8") as fh:
                fh.write(text)
            yield copy
        return
    beside = os.path.dirname(os.path.abspath(path))
    tried = []
    for candidate in (room, os.path.join(beside, room), os.path.join(beside, os.path.basename(room))):
        if candidate in tried:
            continue
        tried.append(candidate)
        if os.path.isfile(candidate) and (digest is None or _digest_of(candidate) == digest):
            yield candidate
            return
    what = "with the recorded sha256 " if digest else ""
    raise InputError(f"no room file {room!r} {what}here or beside the log (looked for {', '.join(tried)})", path,
                     "meta.map")


# ---------------------------------------------------------------- replay


class LogDriver(_TapeReadings):
    """A :class:`RobotDriver` that replays a sensor log (a path, or a :class:`SensorLog` already loaded).

    Readings are served with the semantics the recorder served them:
    bumpers latched and dirt summed since the previous call, the newest
    unreturned scan per sensor (queue depth :data:`SCAN_QUEUE_DEPTH`).
    ``wait`` advances through the recorded ticks; past the last one it raises
    :class:`EndOfLog` (a InputError and an EOFError) and does not move.

    With ``strict=True`` the wheel command in force at each tick (the last
    ``command`` given, (0, 0) before any) must equal the recorded one within
    :data:`COMMAND_TOLERANCE`: the check runs when ``wait`` lets the tick
    pass, and a mismatch raises :class:`LogDivergence` naming the tick, the
    recorded and the asked command, without moving. With ``strict=False``
    commands are ignored: an open-loop replay, e.g. to run another
    localiser on the same data.
    """

    def __init__(self, log: str | os.PathLike | SensorLog, *, strict: bool = True):
        self.log = log if isinstance(log, SensorLog) else load_log(log)
        self.spec: HardwareSpec = self.log.spec
        self.strict = strict
        a = self.log.arrays
        scans = {r.name: _ScanTrack(*(a[scan_key(r.name, ch)] for ch in SCAN_CHANNELS)) for r in self.spec.rangers}
        self._tape = _Tape(self.spec, {name: a[name] for name in TICK_CHANNELS}, scans)
        self._command = (0.0, 0.0)

    @property
    def meta(self) -> dict:
        """The log's meta document (seed, map, command line ... as the recorder's caller gave them)."""
        return self.log.meta

    @property
    def time(self) -> float:
        return self._tape.time

    @property
    def tick(self) -> int:
        """Ticks replayed so far."""
        return self._tape.row

    def command(self, left: float, right: float) -> None:
        self._command = (float(left), float(right))

    def wait(self, ticks: int = 1) -> None:
        ticks = _check_ticks(ticks)
        row, last = self._tape.row, self.log.ticks
        if row + ticks > last:
            raise EndOfLog(f"end of log: at tick {row} of {last}, asked to wait {ticks} more", self.log.path)
        if self.strict and ticks:
            recorded = self.log.arrays["command"][row + 1:row + ticks + 1]
            # "not <=" so that a NaN command counts as diverging.
            off = ~(np.abs(recorded - np.array(self._command)) <= COMMAND_TOLERANCE).all(axis=1)
            if off.any():
                j = int(np.argmax(off))
                tick, rec = row + 1 + j, tuple(float(v) for v in recorded[j])
                raise LogDivergence(
                    f"tick {tick} (t = {self.log.arrays['tick_time'][tick]:.6g} s): the log recorded command "
                    f"{rec}, the consumer asked {self._command}", self.log.path, "command")
        self._tape.row = row + ticks

