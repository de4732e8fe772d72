"""ROS 2 bags of a robot's sensor stream: a sensor log written as standard messages, and a real robot's bag read as one.

The bag format and the messages are the ``rosbags`` library's (pure Python,
no ROS install): rosbag2 with MCAP storage (the ROS 2 default since Iron) or
sqlite3, and ROS 1 ``.bag`` files for reading, as its ``AnyReader`` gives
them. Nothing here serialises a message by hand. docs/SENSORLOG.md gives the
mapping topic by topic, field by field, with frames (REP 105), units (REP
103) and time stamps.

:class:`BagWriter` collects messages and writes the bag atomically (a
temporary folder beside it, renamed into place). :func:`write_sensor_stream`
adds a :class:`robotsim.sensorlog.SensorLog`'s channels to one.
:func:`read_bag` reads a bag's ``LaserScan``, ``Odometry`` and (if there)
``Imu`` into a validated ``SensorLog`` on a tick of its own (one tick per
odometry message), together with the laser's mount from ``/tf_static``, the
reference poses and the initial pose the bag carries, and a report of what it
had to repair (clock jumps, out-of-order stamps, NaN or zero ranges).
:class:`MountedScans` wraps any driver so that its scans are re-expressed
from the laser's frame in the body frame the localiser assumes.

The localiser's outputs (``map`` -> ``odom``, the particle cloud) are the
application's: ``discretizer.app.bag`` writes them with :class:`BagWriter`.
"""

from __future__ import annotations

import bisect
import dataclasses
import json
import math
import os
import secrets
import shutil
import stat
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path, PurePath

import numpy as np

from basekit.errors import InputError
from robotsim.interface import HardwareSpec, RangeSensorSpec, Scan
from robotsim.sensorlog import FORMAT, SensorLog, log_meta, scan_key, spec_from_dict

STORAGES = ("mcap", "sqlite3")
"""rosbag2 storage plugins the writer offers (MCAP, the ROS 2 default, first)."""
BAG_SUFFIXES = (".mcap", ".db3", ".bag")
"""Single files read as bags: an MCAP or sqlite3 rosbag2 storage file, a ROS 1 bag."""
MAX_BAG_BYTES = 2 * 1024**3
"""Bytes a bag read may hold (its storage files together), as a sensor log (``robotsim.sensorlog.MAX_LOG_BYTES``):
the reader keeps every scan and pose in memory. This project's bags take about 46 kB a simulated second, so
this is some 13 hours; a TurtleBot3's 5 Hz scans and 30 Hz odometry are smaller still."""
JUMP_S = 1.0
"""Seconds. Between two odometry messages the header clock and the recorder's clock may disagree by this much
(latency, buffering); more is a clock jump, and the stamps after it are moved back onto one timeline."""
ANGLE_TOLERANCE = 1e-5
"""Radians: LaserScan angles are float32, so beams of two scans (or of a scan and a spec) agree within this."""
DEFAULT_RADIUS = 0.17
"""Metres: the robot radius assumed for a bag that does not say (this project's vacuum; TurtleBot3 Burger 0.105)."""
DEFAULT_WHEEL_BASE = 0.235
"""Metres: the wheel base assumed for a bag that does not say (TurtleBot3 Burger 0.160); only /cmd_vel uses it."""
BAG_WHEEL_RADIUS = 0.03125
"""Metres. The simulated vacuum's encoders count distance; its bags give the wheels this radius to publish angles
(rad) on /joint_states, a power of two so that metres -> radians -> metres is exact."""
DEFAULT_WHEEL_RADIUS = 0.033
"""Metres: the wheel radius assumed for a bag that does not say (TurtleBot3's)."""
WHEEL_JOINTS = ("wheel_left_joint", "wheel_right_joint")
"""The joint names of the drive wheels on /joint_states (TurtleBot3's)."""

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
IMU = "sensor_msgs/msg/Imu"
JOINT_STATE = "sensor_msgs/msg/JointState"
TF = "tf2_msgs/msg/TFMessage"
STRING = "std_msgs/msg/String"
BOOL = "std_msgs/msg/Bool"
FLOAT64 = "std_msgs/msg/Float64"
TWIST = "geometry_msgs/msg/Twist"
POSE_COV = "geometry_msgs/msg/PoseWithCovarianceStamped"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
REFERENCE_TYPES = (POSE_STAMPED, POSE_COV, ODOMETRY)
"""Message types a reference pose (ground truth, another localiser's estimate) may come as."""


@dataclass(frozen=True)
class Topics:
    """Topic names, with the defaults ROS drivers and nav2 use."""

    scan: str = "/scan"
    odom: str = "/odom"
    imu: str = "/imu"
    tf: str = "/tf"
    tf_static: str = "/tf_static"
    joint_states: str = "/joint_states"
    cmd_vel: str = "/cmd_vel"
    bumper_left: str = "/bumper/left"
    bumper_right: str = "/bumper/right"
    dirt: str = "/dirt"
    meta: str = "/robotsim/meta"
    map: str = "/map"
    amcl_pose: str = "/amcl_pose"
    particlecloud: str = "/particlecloud"
    initialpose: str = "/initialpose"
    truth: str = "/ground_truth/pose"
    """The simulator's true pose: for scoring only, never read by the localiser."""


@dataclass(frozen=True)
class Frames:
    """REP 105 frame names."""

    map: str = "map"
    odom: str = "odom"
    base: str = "base_link"
    laser: str = "base_scan"


TOPICS = Topics()
"""The default topic names."""
FRAMES = Frames()
"""The default frame names."""


# ---------------------------------------------------------------- time, rotations, messages


def stamp_ns(t: float) -> int:
    """Seconds as integer nanoseconds (a ROS time stamp), rounded to the nearest."""
    return int(round(float(t) * 1e9))


def ns_seconds(ns: int) -> float:
    """Integer nanoseconds as seconds (correctly rounded)."""
    return int(ns) / 1e9


def yaw_quaternion(theta: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``theta`` about z."""
    return 0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta)


def quaternion_yaw(x: float, y: float, z: float, w: float) -> float:
    """The heading (rotation about z, in (-pi, pi]) of a quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """The 3 x 3 rotation matrix of a quaternion (normalised first)."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(n) and n > 1e-9):
        raise ValueError("not a rotation: a zero or non-finite quaternion")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@lru_cache(maxsize=1)
def typestore():
    """The message definitions bags are written with (ROS 2 Humble's: LaserScan, Odometry, ... as since)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


class Msgs:
    """Builders of the standard messages this project writes (from the type store's own classes)."""

    def __init__(self):
        self.T = typestore().types

    def time(self, ns: int):
        return self.T["builtin_interfaces/msg/Time"](sec=int(ns) // 10**9, nanosec=int(ns) % 10**9)

    def header(self, ns: int, frame: str):
        return self.T["std_msgs/msg/Header"](stamp=self.time(ns), frame_id=frame)

    def vector(self, x=0.0, y=0.0, z=0.0):
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def quaternion(self, theta: float):
        x, y, z, w = yaw_quaternion(theta)
        return self.T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)

    def pose(self, x: float, y: float, theta: float):
        return self.T["geometry_msgs/msg/Pose"](position=self.T["geometry_msgs/msg/Point"](x=float(x), y=float(y),
                                                                                           z=0.0),
                                                orientation=self.quaternion(theta))

    def pose_cov(self, x, y, theta, covariance=None):
        cov = np.zeros(36) if covariance is None else np.asarray(covariance, dtype=np.float64)
        return self.T["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(x, y, theta), covariance=cov)

    def transform(self, ns: int, parent: str, child: str, x: float, y: float, theta: float, z: float = 0.0):
        tf = self.T["geometry_msgs/msg/Transform"](translation=self.vector(x, y, z), rotation=self.quaternion(theta))
        return self.T["geometry_msgs/msg/TransformStamped"](header=self.header(ns, parent), child_frame_id=child,
                                                             transform=tf)

    def tf(self, transforms):
        return self.T[TF](transforms=list(transforms))

    def odometry(self, ns, frames: Frames, x, y, theta, v, omega):
        twist = self.T["geometry_msgs/msg/TwistWithCovariance"](
            twist=self.T["geometry_msgs/msg/Twist"](linear=self.vector(v), angular=self.vector(z=omega)),
            covariance=np.zeros(36))
        return self.T[ODOMETRY](header=self.header(ns, frames.odom), child_frame_id=frames.base,
                                pose=self.pose_cov(x, y, theta), twist=twist)

    def imu(self, ns, frame: str, yaw_rate: float):
        unknown = np.zeros(9)
        unknown[0] = -1.0  # REP 145: -1 in the first element means "not measured"
        return self.T[IMU](header=self.header(ns, frame),
                           orientation=self.T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                           orientation_covariance=unknown.copy(), angular_velocity=self.vector(z=yaw_rate),
                           angular_velocity_covariance=np.zeros(9), linear_acceleration=self.vector(),
                           linear_acceleration_covariance=unknown.copy())

    def laser_scan(self, ns, frame: str, ranger: RangeSensorSpec, ranges: np.ndarray):
        a = ranger.angles
        inc = (a[-1] - a[0]) / (len(a) - 1) if len(a) > 1 else 0.0
        return self.T[LASER_SCAN](header=self.header(ns, frame), angle_min=float(a[0]), angle_max=float(a[-1]),
                                  angle_increment=float(inc), time_increment=0.0, scan_time=1.0 / ranger.rate_hz,
                                  range_min=float(ranger.range_min), range_max=float(ranger.range_max),
                                  ranges=np.asarray(ranges, dtype=np.float32),
                                  intensities=np.zeros(0, dtype=np.float32))

    def joint_state(self, ns, frame: str, names, positions):
        empty = np.zeros(0)
        return self.T[JOINT_STATE](header=self.header(ns, frame), name=list(names),
                                   position=np.asarray(positions, dtype=np.float64), velocity=empty, effort=empty)

    def twist(self, v: float, omega: float):
        return self.T[TWIST](linear=self.vector(v), angular=self.vector(z=omega))

    def scalar(self, msgtype: str, value):
        return self.T[msgtype](data=value)


def is_uniform(angles) -> bool:
    """Whether beam angles are evenly spaced and increasing (what a LaserScan can say)."""
    a = np.asarray(angles, dtype=np.float64)
    if len(a) < 2:
        return True
    d = np.diff(a)
    return bool(d[0] > 0 and np.all(np.abs(d - d[0]) <= 1e-9))


# ---------------------------------------------------------------- writing


def _latched_qos():
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, zero, zero,
               QosLiveliness.AUTOMATIC, zero, False)


class BagWriter:
    """Messages collected with :meth:`add`, then written as one rosbag2 folder by :meth:`write`.

    Messages are serialised as they are added and written in time order. The
    bag is written into a temporary folder beside ``path`` and renamed into
    place, so a failure leaves nothing behind; like ``ros2 bag record``, it
    refuses a ``path`` that exists.
    """

    def __init__(self, path: str | os.PathLike, storage: str = "mcap"):
        self.path = Path(path)
        if storage not in STORAGES:
            raise InputError(f"unknown bag storage {storage!r} (choose from {', '.join(STORAGES)})", field="storage")
        self.storage = storage
        check_bag_destination(self.path)
        self.msgs = Msgs()
        self._records: list[tuple[int, int, str, bytes]] = []
        self._types: dict[str, str] = {}
        self._latched: set[str] = set()

    def add(self, topic: str, msgtype: str, ns: int, msg, latched: bool = False) -> None:
        """Add ``msg`` (a type store message of ``msgtype``) on ``topic`` at time ``ns`` (the bag's log time)."""
        if self._types.setdefault(topic, msgtype) != msgtype:
            raise ValueError(f"topic {topic} already carries {self._types[topic]}, not {msgtype}")
        if latched:
            self._latched.add(topic)
        data = typestore().serialize_cdr(msg, msgtype)
        self._records.append((int(ns), len(self._records), topic, bytes(data)))

    def topics(self) -> dict[str, str]:
        """Topic -> message type of what was added."""
        return dict(self._types)

    def write(self) -> Path:
        """Write the bag (MCAP: ``path/NAME.mcap`` and ``metadata.yaml``); raises InputError if it cannot."""
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        check_bag_destination(self.path)
        staging = self.path.parent / f".{self.path.name}.{secrets.token_hex(8)}.tmp"
        try:
            staging.mkdir()
            inner = staging / self.path.name
            writer = Writer(inner, version=9, storage_plugin=StoragePlugin[self.storage.upper()])
            if self.storage == "mcap":
                # zstd-compressed chunks: what ros2 bag record --compression-mode storage writes; Foxglove reads it.
                writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            writer.open()
            try:
                conns = {}
                for topic, msgtype in self._types.items():
                    qos = [_latched_qos()] if topic in self._latched else []
                    conns[topic] = writer.add_connection(topic, msgtype, typestore=typestore(),
                                                         offered_qos_profiles=qos)
                for ns, _, topic, data in sorted(self._records):
                    writer.write(conns[topic], ns, data)
            except BaseException:
                writer.abort()
                raise
            writer.close()
            os.replace(inner, self.path)
        except OSError as exc:
            raise InputError(f"cannot write the bag: {exc.strerror or exc}", str(self.path)) from None
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        return self.path


def check_bag_destination(path: Path) -> None:
    """A bag can be written at ``path``: its folder exists and nothing is there yet (InputError otherwise)."""
    if not path.parent.is_dir():
        raise InputError("the folder to write the bag into does not exist", str(path))
    if path.exists():
        raise InputError("already exists: a bag is written to a new folder (as ros2 bag record does)", str(path))


def _increments(odo: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forward speed and yaw rate between consecutive odometry rows (0 for the first row)."""
    v, w = np.zeros(len(t)), np.zeros(len(t))
    if len(t) > 1:
        dt = np.diff(t)
        dx, dy = np.diff(odo[:, 0]), np.diff(odo[:, 1])
        heading = odo[:-1, 2]
        v[1:] = (dx * np.cos(heading) + dy * np.sin(heading)) / dt
        w[1:] = np.diff(odo[:, 2]) / dt
    return v, w


def laser_frame(spec: HardwareSpec, index: int, frames: Frames) -> str:
    """The frame of range sensor ``index``: REP 105's laser frame for the first, ``<name>_link`` for others."""
    return frames.laser if index == 0 else f"{spec.rangers[index].name}_link"


def scan_topic(spec: HardwareSpec, index: int, topics: Topics) -> str:
    """The topic of range sensor ``index``: ``topics.scan`` for the first, ``<scan>/<name>`` for others."""
    return topics.scan if index == 0 else f"{topics.scan}/{spec.rangers[index].name}"


def write_sensor_stream(bag: BagWriter, log: SensorLog, topics: Topics = TOPICS, frames: Frames = FRAMES) -> None:
    """Add every channel of ``log`` to ``bag`` as standard messages (docs/SENSORLOG.md, "As a ROS 2 bag").

    Log times are the messages' header stamps (the driver's clock, as a bag
    recorded with ``use_sim_time``). Range sensors must have evenly spaced
    beams (what a LaserScan can say); every preset of this project has.
    """
    spec, a, m = log.spec, log.arrays, bag.msgs
    for r in spec.rangers:
        if not is_uniform(r.angles):
            raise InputError(f"range sensor {r.name!r}: its beams are not evenly spaced, which a LaserScan cannot "
                             "say", log.path, "meta.spec.rangers")
    t, odo = a["tick_time"], a["odometry"]
    ns = [stamp_ns(v) for v in t]
    first = ns[0]
    bag.add(topics.meta, STRING, first, m.scalar(STRING, json.dumps(log.meta, allow_nan=False)), latched=True)
    # The project's range sensors measure from the body centre: their frames sit on base_link.
    mounts = [m.transform(first, frames.base, laser_frame(spec, i, frames), 0.0, 0.0, 0.0)
              for i in range(len(spec.rangers))]
    bag.add(topics.tf_static, TF, first, m.tf(mounts), latched=True)
    v, w = _increments(odo, t)
    command, previous = a["command"], None
    for i, k in enumerate(ns):
        x, y, th = (float(val) for val in odo[i, :3])
        bag.add(topics.odom, ODOMETRY, k, m.odometry(k, frames, x, y, th, v[i], w[i]))
        bag.add(topics.tf, TF, k, m.tf([m.transform(k, frames.odom, frames.base, x, y, th)]))
        if spec.has_gyro:
            bag.add(topics.imu, IMU, k, m.imu(k, frames.base, float(a["yaw_rate"][i])))
        wheels = (float(odo[i, 3]) / BAG_WHEEL_RADIUS, float(odo[i, 4]) / BAG_WHEEL_RADIUS)
        bag.add(topics.joint_states, JOINT_STATE, k, m.joint_state(k, frames.base, WHEEL_JOINTS, wheels))
        bag.add(topics.bumper_left, BOOL, k, m.scalar(BOOL, bool(a["bumpers"][i, 0])))
        bag.add(topics.bumper_right, BOOL, k, m.scalar(BOOL, bool(a["bumpers"][i, 1])))
        if spec.has_dirt_sensor:
            bag.add(topics.dirt, FLOAT64, k, m.scalar(FLOAT64, float(a["dirt"][i])))
        # The command in force during tick i + 1, sent when tick i ended (only when it changes).
        if i + 1 < len(ns):
            left, right = (float(c) for c in command[i + 1])
            if (left, right) != previous:
                bag.add(topics.cmd_vel, TWIST, k, m.twist(0.5 * (left + right), (right - left) / spec.wheel_base))
                previous = (left, right)
    for j, r in enumerate(spec.rangers):
        frame, topic = laser_frame(spec, j, frames), scan_topic(spec, j, topics)
        for stamp, ranges in zip(a[scan_key(r.name, "stamp")], a[scan_key(r.name, "ranges")]):
            k = stamp_ns(stamp)
            bag.add(topic, LASER_SCAN, k, m.laser_scan(k, frame, r, ranges))


def write_log_bag(path: str | os.PathLike, log: SensorLog, storage: str = "mcap", topics: Topics = TOPICS,
                  frames: Frames = FRAMES) -> Path:
    """``log``'s sensor stream alone as a bag at ``path`` (``discretizer.app.bag`` adds the map and the localiser)."""
    bag = BagWriter(path, storage)
    write_sensor_stream(bag, log, topics, frames)
    return bag.write()


# ---------------------------------------------------------------- reading


@dataclass(frozen=True)
class Mount:
    """Where a range sensor sits on the body, as the bag's /tf_static says: beam endpoints in the body frame's
    plane are ``offset + range * (matrix @ (cos a, sin a))`` (``matrix``: the mount's rotation projected on the
    floor plane; a mirror for a laser mounted upside down)."""

    offset: tuple[float, float] = (0.0, 0.0)
    matrix: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 0.0), (0.0, 1.0))

    @property
    def identity(self) -> bool:
        return self.offset == (0.0, 0.0) and self.matrix == ((1.0, 0.0), (0.0, 1.0))

    def to_body(self, angles: np.ndarray, ranges: np.ndarray, range_max: float) -> tuple[np.ndarray, np.ndarray]:
        """Body-frame (angles, ranges) from the body centre of the beams; ``inf`` stays ``inf``."""
        (m00, m01), (m10, m11) = self.matrix
        c, s = np.cos(angles), np.sin(angles)
        dx, dy = m00 * c + m01 * s, m10 * c + m11 * s
        hit = np.isfinite(ranges)
        r = np.where(hit, ranges, 0.0)
        px, py = self.offset[0] + r * dx, self.offset[1] + r * dy
        out_a = np.where(hit, np.arctan2(py, px), np.arctan2(dy, dx))
        out_r = np.where(hit, np.hypot(px, py), np.inf)
        return out_a, out_r

    @property
    def reach(self) -> float:
        """How much farther than the laser's own range a body-frame range can be (m)."""
        return math.hypot(*self.offset)


class MountedScans:
    """A driver whose scans are re-expressed from each sensor's mount (:class:`Mount`) in the body frame.

    Everything else passes through. A beam's body-frame range and angle are
    those of its endpoint seen from the body centre, which is all a
    likelihood-field sensor model uses; ``range_min`` becomes 0 and
    ``range_max`` grows by the mount's offset, since validity was decided in
    the laser's own frame (a beam without echo stays ``inf``). Sensors with an
    identity mount are served their scans unchanged.
    """

    def __init__(self, driver, mounts: dict[str, Mount]):
        self._driver = driver
        self.spec = driver.spec
        self.mounts = {k: v for k, v in mounts.items() if not v.identity}

    def __getattr__(self, name):
        return getattr(self._driver, name)

    @property
    def time(self) -> float:
        return self._driver.time

    def command(self, left, right):
        self._driver.command(left, right)

    def wait(self, ticks: int = 1):
        self._driver.wait(ticks)

    def odometry(self):
        return self._driver.odometry()

    def yaw_rate(self):
        return self._driver.yaw_rate()

    def bumpers(self):
        return self._driver.bumpers()

    def dirt(self):
        return self._driver.dirt()

    def scan(self, sensor: str) -> Scan | None:
        s = self._driver.scan(sensor)
        mount = self.mounts.get(sensor)
        if s is None or mount is None:
            return s
        angles, ranges = mount.to_body(np.asarray(s.angles, dtype=float), np.asarray(s.ranges, dtype=float),
                                       s.range_max)
        return replace(s, angles=angles, ranges=ranges, range_min=0.0, range_max=s.range_max + mount.reach)


@dataclass(frozen=True)
class MapInfo:
    """A bag's ``nav_msgs/OccupancyGrid`` geometry (its cells are not kept)."""

    frame: str
    resolution: float
    width: int
    height: int
    origin: tuple[float, float, float]
    occupied: np.ndarray | None = field(default=None, compare=False, repr=False)
    """(height, width) True where a cell is occupied (>= 65, map_server's threshold) or unknown (-1); row 0 at the
    origin."""


@dataclass(frozen=True)
class BagRun:
    """What :func:`read_bag` found: the sensor stream as a validated log, and what goes with it."""

    path: str
    log: SensorLog
    """The sensor stream on its own tick (one per odometry message): ``LogDriver(run.log)`` replays it."""
    mounts: dict[str, Mount]
    """Range sensor name -> its mount on the body (from /tf_static)."""
    topics: dict[str, str]
    """Every topic in the bag -> its message type."""
    base_frame: str
    scan_frame: str
    time_origin_ns: int
    """The header stamp (ns) of the first odometry message: ``tick_time`` counts seconds from it."""
    reference: np.ndarray | None = None
    """(k, 4) time (s, on the log's clock), x, y, theta of the reference poses in the map frame, or None."""
    reference_topic: str | None = None
    initial_pose: tuple[float, float, float] | None = None
    """The first /initialpose (map frame), as RViz's "2D Pose Estimate" gives AMCL, or None."""
    map_info: MapInfo | None = None
    report: dict = field(default_factory=dict)
    """What had to be repaired: clock jumps, out-of-order or duplicate stamps, ranges without echo, dropped scans."""

    def driver(self):
        """The stream as an open-loop driver with scans in the body frame (``MountedScans`` of a ``LogDriver``)."""
        from robotsim.sensorlog import LogDriver

        return MountedScans(LogDriver(self.log, strict=False), self.mounts)


def open_bag(path: str | os.PathLike):
    """A rosbags ``AnyReader`` for ``path`` (rosbag2 folder, .mcap/.db3 file, ROS 1 .bag), not yet opened."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    p = Path(path)
    if not p.exists():
        raise InputError("does not exist", str(p))
    if p.is_dir():
        if not (p / "metadata.yaml").exists():
            raise InputError("is a folder without metadata.yaml: not a rosbag2 bag", str(p))
        files = _storage_files(p)
    elif p.suffix not in BAG_SUFFIXES:
        raise InputError(f"is not a bag: want a rosbag2 folder or a {', '.join(BAG_SUFFIXES)} file", str(p))
    else:
        files = [p]
    total = 0
    for f in files:
        try:
            st = f.stat()
        except OSError as err:
            raise InputError(f"cannot read file ({err.strerror or err})", str(f)) from None
        if not stat.S_ISREG(st.st_mode):  # a FIFO would wait for a writer for ever
            raise InputError("is not a regular file", str(f))
        total += st.st_size
    if total > MAX_BAG_BYTES:
        raise InputError(f"holds {total / 1024**3:.3g} GiB, more than the {MAX_BAG_BYTES / 1024**3:g} GiB limit "
                         "(docs/LIMITS.md)", str(p))
    store = get_typestore(Stores.ROS1_NOETIC if p.suffix == ".bag" else Stores.ROS2_HUMBLE)
    return AnyReader([p], default_typestore=store)


def _storage_files(folder: Path) -> list[Path]:
    """The storage files a rosbag2 folder's metadata.yaml lists, the metadata read as every user YAML is
    (size, no aliases; ``basekit.userfiles``) before the bag library parses it again."""
    from basekit.userfiles import read_yaml

    meta_path = folder / "metadata.yaml"
    meta = read_yaml(meta_path, error=InputError)
    info = meta.get("rosbag2_bagfile_information") if isinstance(meta, dict) else None
    if not isinstance(info, dict):
        raise InputError("must be a mapping holding rosbag2_bagfile_information", str(meta_path))
    names = info.get("relative_file_paths")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise InputError("must be a non-empty list of file names", str(meta_path),
                         "rosbag2_bagfile_information.relative_file_paths")
    return [meta_path] + [folder / PurePath(n).name for n in names]  # the bag library reads them so


class _Stream:
    """One topic's messages as read: receive time, header stamp (ns), and what was taken from the message."""

    def __init__(self):
        self.log: list[int] = []
        self.stamp: list[int] = []
        self.items: list = []

    def __len__(self):
        return len(self.log)


def _stamp(header) -> int:
    return int(header.stamp.sec) * 10**9 + int(header.stamp.nanosec)


def _pose_of(msg, msgtype: str):
    pose = msg.pose.pose if msgtype in (POSE_COV, ODOMETRY) else msg.pose
    p, q = pose.position, pose.orientation
    return float(p.x), float(p.y), quaternion_yaw(float(q.x), float(q.y), float(q.z), float(q.w))


def _unsigned(msgtype: str) -> bool:
    return msgtype in (BOOL, FLOAT64, TWIST, STRING, TF)


class _Clock:
    """The header clock's jumps against the recorder's, found on the odometry stream (see :data:`JUMP_S`).

    Each segment between jumps has an offset (header stamp - receive time);
    a stamp of a segment is moved by that segment's offset less the first's,
    so the whole run lies on one timeline. A message is placed in the segment
    current when it was received, or the one before if its own offset is
    nearer that one's (a scan stamped before the jump, received after it).
    """

    def __init__(self, odom: _Stream):
        self.starts: list[int] = []
        self.offsets: list[int] = []
        order = sorted(range(len(odom)), key=lambda i: odom.log[i])
        for i in order:
            off = odom.stamp[i] - odom.log[i]
            if not self.offsets or abs(off - self.offsets[-1]) > JUMP_S * 1e9:
                self.starts.append(odom.log[i])
                self.offsets.append(off)
        self.jumps = [(ns_seconds(self.offsets[k] - self.offsets[k - 1])) for k in range(1, len(self.offsets))]

    def correct(self, log_ns: int, stamp_ns_: int | None) -> int:
        """The stamp on the first segment's timeline (an unstamped message: its receive time moved onto it)."""
        if len(self.offsets) <= 1:
            return stamp_ns_ if stamp_ns_ is not None else log_ns + (self.offsets[0] if self.offsets else 0)
        k = max(0, bisect.bisect_right(self.starts, log_ns) - 1)
        if stamp_ns_ is None:
            return log_ns + self.offsets[0]
        own = stamp_ns_ - log_ns
        if k > 0 and abs(own - self.offsets[k - 1]) < abs(own - self.offsets[k]):
            k -= 1
        return stamp_ns_ - (self.offsets[k] - self.offsets[0])


def _check_type(topics: dict[str, str], topic: str, wanted, path: str, required: bool) -> bool:
    wanted = (wanted,) if isinstance(wanted, str) else tuple(wanted)
    if topic not in topics:
        if required:
            shown = ", ".join(sorted(topics)) or "none"
            raise InputError(f"missing: the bag has no such topic (it has: {shown})", path, topic)
        return False
    if topics[topic] not in wanted:
        raise InputError(f"carries {topics[topic]}, not {' or '.join(wanted)}", path, topic)
    return True


def read_bag(path: str | os.PathLike, topics: Topics = TOPICS, *, reference_topic: str | None = None,
             map_frame: str = "map", radius: float | None = None, wheel_base: float | None = None,
             wheel_radius: float | None = None) -> BagRun:
    """Read a bag's scans, odometry (and IMU, bumpers, dirt, commands, if there) into a :class:`BagRun`.

    ``reference_topic``: where reference poses are (default: ``topics.truth``
    if the bag has it, else ``topics.amcl_pose``, else none). ``radius`` and
    ``wheel_base`` are for a bag that does not carry this project's hardware
    spec (default :data:`DEFAULT_RADIUS`, :data:`DEFAULT_WHEEL_BASE`), and
    ``wheel_radius`` turns its /joint_states into wheel travel (default
    :data:`DEFAULT_WHEEL_RADIUS`; this project's bags: :data:`BAG_WHEEL_RADIUS`). Any
    fault raises InputError naming the bag and the topic or field, before
    anything is written.
    """
    path = str(path)
    try:
        return _read_bag(path, topics, reference_topic, map_frame, radius, wheel_base, wheel_radius)
    except InputError:
        raise
    except Exception as exc:  # the library's errors for a damaged, truncated or foreign file are many
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(f"cannot read the bag ({text[:300]})", path) from None


def _read_bag(path, topics: Topics, reference_topic, map_frame, radius, wheel_base, wheel_radius) -> BagRun:
    reader = open_bag(path)
    with reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        _check_type(types, topics.scan, LASER_SCAN, path, True)
        _check_type(types, topics.odom, ODOMETRY, path, True)
        has_imu = _check_type(types, topics.imu, IMU, path, False)
        optional = {name: _check_type(types, getattr(topics, name), wanted, path, False) for name, wanted in (
            ("tf_static", TF), ("meta", STRING), ("map", OCCUPANCY_GRID), ("initialpose", POSE_COV),
            ("bumper_left", BOOL), ("bumper_right", BOOL), ("dirt", FLOAT64), ("cmd_vel", TWIST),
            ("joint_states", JOINT_STATE))}
        if reference_topic is None:
            reference_topic = next((t for t in (topics.truth, topics.amcl_pose) if t in types), None)
        if reference_topic is not None:
            _check_type(types, reference_topic, REFERENCE_TYPES, path, True)
        wanted = {topics.scan, topics.odom} | ({topics.imu} if has_imu else set()) | {
            getattr(topics, n) for n, ok in optional.items() if ok} | ({reference_topic} if reference_topic else set())
        streams = {t: _Stream() for t in wanted}
        static: list = []
        first: dict = {}
        conns = [c for c in reader.connections if c.topic in wanted]
        for conn, log_ns, raw in reader.messages(connections=conns):
            topic, msgtype = conn.topic, conn.msgtype
            try:
                msg = reader.deserialize(raw, msgtype)
            except Exception as exc:
                raise InputError(f"a message cannot be decoded as {msgtype} ({' '.join(str(exc).split())[:200]})",
                                 path, topic) from None
            s = streams[topic]
            item = _take(topic, msgtype, msg, topics, reference_topic, path, len(s))
            if topic == topics.tf_static:
                static.extend(item)
                continue
            if topic in (topics.meta, topics.map, topics.initialpose):
                first.setdefault(topic, (item, msg))
                continue
            if item is None:
                continue
            s.log.append(int(log_ns))
            s.stamp.append(None if _unsigned(msgtype) else _stamp(msg.header))
            s.items.append(item)
    return _assemble(path, types, topics, streams, static, first, reference_topic, map_frame, radius, wheel_base,
                     wheel_radius)


def _take(topic, msgtype, msg, topics: Topics, reference_topic, path, index):
    """The part of one message the reader keeps (checked for what must be finite)."""
    where = f"message {index}"

    def finite(values, what):
        if not all(math.isfinite(float(v)) for v in values):
            raise InputError(f"{where}: {what} is not finite", path, topic)

    if topic == topics.scan:
        ranges = np.array(msg.ranges, dtype=np.float64)
        head = (float(msg.angle_min), float(msg.angle_increment), len(ranges), float(msg.range_min),
                float(msg.range_max), float(msg.scan_time))
        finite(head, "angle_min, angle_increment, range_min, range_max or scan_time")
        if not 0 <= head[3] < head[4]:
            raise InputError(f"{where}: range_min {head[3]:g}, range_max {head[4]:g}: need 0 <= min < max", path,
                             topic)
        if len(ranges) == 0:
            raise InputError(f"{where}: ranges is empty", path, topic)
        return head, msg.header.frame_id, ranges
    if topic == topics.odom:
        pose = _pose_of(msg, ODOMETRY)
        finite(pose, "pose")
        return pose, msg.header.frame_id, msg.child_frame_id
    if topic == topics.imu:
        finite([msg.angular_velocity.z], "angular_velocity.z")
        return float(msg.angular_velocity.z)
    if topic == topics.tf_static:
        out = []
        for tf in msg.transforms:
            tr, q = tf.transform.translation, tf.transform.rotation
            vals = (tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w)
            finite(vals, f"the transform {tf.header.frame_id} -> {tf.child_frame_id}")
            out.append((tf.header.frame_id, tf.child_frame_id, tuple(float(v) for v in vals)))
        return out
    if topic == topics.meta:
        return msg.data
    if topic == topics.map:
        info = msg.info
        o = info.origin
        origin = (float(o.position.x), float(o.position.y),
                  quaternion_yaw(float(o.orientation.x), float(o.orientation.y), float(o.orientation.z),
                                 float(o.orientation.w)))
        cells = np.asarray(msg.data, dtype=np.int16)
        if cells.size != int(info.width) * int(info.height):
            raise InputError(f"{where}: {cells.size} cells for {info.width} x {info.height}", path, f"{topic} data")
        occupied = ((cells >= 65) | (cells < 0)).reshape(int(info.height), int(info.width))
        return MapInfo(msg.header.frame_id, float(info.resolution), int(info.width), int(info.height), origin,
                       occupied)
    if topic in (topics.initialpose, reference_topic):
        pose = _pose_of(msg, msgtype)
        finite(pose, "pose")
        return pose, msg.header.frame_id
    if topic in (topics.bumper_left, topics.bumper_right):
        return bool(msg.data)
    if topic == topics.dirt:
        value = float(msg.data)
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"{where}: data {value!r} must be a finite amount >= 0", path, topic)
        return value
    if topic == topics.joint_states:
        names = list(msg.name)
        if not all(j in names for j in WHEEL_JOINTS) or len(msg.position) != len(names):
            return None  # another joint group's state (an arm, a caster): not the wheels
        pos = tuple(float(msg.position[names.index(j)]) for j in WHEEL_JOINTS)
        finite(pos, "the wheels' position")
        return pos
    if topic == topics.cmd_vel:
        vals = (float(msg.linear.x), float(msg.angular.z))
        finite(vals, "linear.x or angular.z")
        return vals
    raise AssertionError(topic)


def _sorted_stream(s: _Stream, clock: _Clock) -> tuple[np.ndarray, list, int, int]:
    """(corrected stamps ns, items) in time order, with how many came out of order and how many duplicates
    (a stamp not after the one before) were dropped."""
    stamps = [clock.correct(r, h) for r, h in zip(s.log, s.stamp)]
    order = sorted(range(len(stamps)), key=lambda i: (stamps[i], i))
    out_of_order = sum(1 for a, b in zip(order, order[1:]) if b < a)
    keep, items, dropped = [], [], 0
    for i in order:
        if keep and stamps[i] <= keep[-1]:
            dropped += 1
            continue
        keep.append(stamps[i])
        items.append(s.items[i])
    return np.array(keep, dtype=np.int64), items, out_of_order, dropped


def _chain(static: list, parent: str, child: str, path: str, field_name: str) -> np.ndarray:
    """The 4 x 4 transform of ``child`` in ``parent`` through the /tf_static tree."""
    up = {c: (p, vals) for p, c, vals in static}

    def to_root(frame):
        out, seen = [(frame, np.eye(4))], {frame}
        while frame in up:
            p, (x, y, z, qx, qy, qz, qw) = up[frame]
            m = np.eye(4)
            try:
                m[:3, :3] = quaternion_matrix(qx, qy, qz, qw)
            except ValueError as err:
                raise InputError(f"the transform {p} -> {frame}: {err}", path, field_name) from None
            m[:3, 3] = (x, y, z)
            out.append((p, m @ out[-1][1]))
            frame = p
            if frame in seen:
                raise InputError(f"the frames loop at {frame}", path, field_name)
            seen.add(frame)
        return out

    from_child = dict(to_root(child))   # frame -> T(frame <- child)
    for frame, t_frame_parent in to_root(parent):  # T(frame <- parent)
        if frame in from_child:
            return np.linalg.inv(t_frame_parent) @ from_child[frame]
    raise InputError(f"has no transform from {parent} to the scans' frame {child} (the laser's mount)", path,
                     field_name)


def _mount(static, base: str, frame: str, path: str, topic: str) -> Mount:
    if frame == base or not frame:
        return Mount()
    t = _chain(static, base, frame, path, topic)
    m = t[:2, :2]
    if abs(abs(np.linalg.det(m)) - 1.0) > 0.05:
        raise InputError(f"the laser frame {frame} is tilted out of the floor plane (projected rotation "
                         f"determinant {np.linalg.det(m):.3f}): a planar scan cannot be placed", path, topic)
    clean = tuple(tuple(0.0 if abs(v) < 1e-12 else (float(round(v)) if abs(v - round(v)) < 1e-12 else float(v))
                        for v in row) for row in m)
    offset = tuple(0.0 if abs(v) < 1e-12 else float(v) for v in t[:2, 3])
    return Mount(offset=offset, matrix=clean)


def _nice(value: float) -> float:
    """A float32 field as the decimal it was written as (0.12, not 0.11999999731779099)."""
    return float(str(np.float32(value)))


def _assemble(path, types, topics: Topics, streams, static, first, reference_topic, map_frame, radius,
              wheel_base, wheel_radius) -> BagRun:
    odom = streams[topics.odom]
    if len(odom) < 2:
        raise InputError(f"holds {len(odom)} message(s): a run needs at least two", path, topics.odom)
    if len(streams[topics.scan]) == 0:
        raise InputError("holds no message", path, topics.scan)
    clock = _Clock(odom)
    report: dict = {"clock_jumps_s": clock.jumps}
    o_ns, o_items, o_late, o_dup = _sorted_stream(odom, clock)
    if len(o_ns) < 2:
        raise InputError(f"its {len(odom)} messages carry {len(o_ns)} distinct stamp: a run needs at least two",
                         path, f"{topics.odom} header.stamp")
    s_ns, s_items, s_late, s_dup = _sorted_stream(streams[topics.scan], clock)
    report.update({"odom_messages": len(o_items), "odom_out_of_order": o_late, "odom_duplicates_dropped": o_dup,
                   "scan_messages": len(s_items), "scan_out_of_order": s_late, "scan_duplicates_dropped": s_dup})
    base = o_items[0][2] or "base_link"
    odom_frame = o_items[0][1]
    for k, (_, frame, child) in enumerate(o_items):
        if (frame, child or "base_link") != (odom_frame, base):
            raise InputError(f"message {k}: frames {frame} -> {child}, the first was {odom_frame} -> {base}", path,
                             f"{topics.odom} header.frame_id/child_frame_id")
    head0, scan_frame, _ = s_items[0]
    for k, (head, frame, _) in enumerate(s_items):
        if frame != scan_frame:
            raise InputError(f"scan {k}: frame {frame!r}, the first scan's was {scan_frame!r}", path,
                             f"{topics.scan} header.frame_id")
        if head[2] != head0[2] or abs(head[0] - head0[0]) > ANGLE_TOLERANCE or abs(head[1] - head0[1]) > 1e-7:
            raise InputError(f"scan {k}: {head[2]} beams from {head[0]:.6g} rad by {head[1]:.6g}, the first scan "
                             f"had {head0[2]} from {head0[0]:.6g} by {head0[1]:.6g}: the beams must not change", path,
                             topics.scan)
        if (head[3], head[4]) != (head0[3], head0[4]):
            raise InputError(f"scan {k}: range limits {head[3]:g}-{head[4]:g} m, the first scan's {head0[3]:g}-"
                             f"{head0[4]:g} m", path, f"{topics.scan} range_min/range_max")
    mount = _mount(static, base, scan_frame, path, topics.tf_static)

    # The hardware: this project's own spec when the bag carries it, otherwise what the messages say.
    meta = None
    if topics.meta in first:
        try:
            meta = json.loads(first[topics.meta][0])
        except ValueError:
            meta = None
        if not (isinstance(meta, dict) and meta.get("format") == FORMAT):
            meta = None
    n_beams = head0[2]
    laser_angles = head0[0] + head0[1] * np.arange(n_beams)
    o_t = (o_ns - o_ns[0]) / 1e9
    dt = float(np.median(np.diff(o_t)))
    if meta is not None:
        spec = spec_from_dict(meta.get("spec"), path, f"{topics.meta} spec")
        if not spec.rangers:
            raise InputError("has no range sensor", path, f"{topics.meta} spec.rangers")
        ranger = spec.rangers[0]
        if len(ranger.angles) != n_beams or np.max(np.abs(np.asarray(ranger.angles) - laser_angles)) > ANGLE_TOLERANCE:
            raise InputError(f"the spec's {ranger.name!r} has {len(ranger.angles)} beams that differ from the scans' "
                             f"{n_beams}", path, f"{topics.meta} spec.rangers[0].angles")
        spec = replace(spec, rangers=(ranger,), has_gyro=spec.has_gyro and _has(streams, topics.imu),
                       has_dirt_sensor=spec.has_dirt_sensor and _has(streams, topics.dirt))
    else:
        rate = 1.0 / float(np.median(np.diff(s_ns))) * 1e9 if len(s_ns) > 1 else 1.0 / max(head0[5], dt)
        r = radius if radius is not None else DEFAULT_RADIUS
        ranger = RangeSensorSpec("laser", tuple(float(a) for a in laser_angles), _nice(head0[3]), _nice(head0[4]),
                                 float(rate))
        spec = HardwareSpec(name=Path(path).stem or "bag", radius=r,
                            wheel_base=wheel_base if wheel_base is not None else DEFAULT_WHEEL_BASE,
                            max_wheel_speed=1.0, max_wheel_accel=2.0, brush_radius=r, dt=dt, rangers=(ranger,),
                            has_gyro=_has(streams, topics.imu), has_dirt_sensor=_has(streams, topics.dirt))
    try:
        spec.validate()
    except ValueError as exc:
        raise InputError(str(exc), path, topics.scan) from None

    if wheel_radius is None:
        wheel_radius = BAG_WHEEL_RADIUS if meta is not None else DEFAULT_WHEEL_RADIUS
    arrays, scan_report = _arrays(spec, o_ns, o_items, s_ns, s_items, streams, topics, clock, head0, wheel_radius)
    report.update(scan_report)
    extra = {"source": f"rosbag {Path(path).name}", "topics": {"scan": topics.scan, "odom": topics.odom}}
    if meta is not None:
        doc = {**meta, "spec": dataclasses.asdict(spec)}
    else:
        doc = log_meta(spec, extra, stamp_created=False)
    log = SensorLog(path=path, spec=spec, meta=doc, arrays=arrays)

    reference = None
    if reference_topic is not None and len(streams[reference_topic]):
        r_ns, r_items, _, _ = _sorted_stream(streams[reference_topic], clock)
        for k, (_, frame) in enumerate(r_items):
            if frame != map_frame:
                raise InputError(f"message {k}: in frame {frame!r}, not the map frame {map_frame!r}", path,
                                 f"{reference_topic} header.frame_id")
        reference = np.column_stack([(r_ns - o_ns[0]) / 1e9, np.array([p for p, _ in r_items], dtype=np.float64)])
    initial = None
    if topics.initialpose in first:
        pose, frame = first[topics.initialpose][0]
        if frame != map_frame:
            raise InputError(f"in frame {frame!r}, not the map frame {map_frame!r}", path,
                             f"{topics.initialpose} header.frame_id")
        initial = pose
    map_info = first[topics.map][0] if topics.map in first else None
    if map_info is not None and map_info.frame != map_frame:
        raise InputError(f"in frame {map_info.frame!r}, not the map frame {map_frame!r}", path,
                         f"{topics.map} header.frame_id")
    return BagRun(path=path, log=log, mounts={spec.rangers[0].name: mount}, topics=types, base_frame=base,
                  scan_frame=scan_frame, time_origin_ns=int(o_ns[0]), reference=reference,
                  reference_topic=reference_topic if reference is not None else None, initial_pose=initial,
                  map_info=map_info, report=report)


def _has(streams, topic: str) -> bool:
    return topic in streams and len(streams[topic]) > 0


def _arrays(spec, o_ns, o_items, s_ns, s_items, streams, topics: Topics, clock, head0, wheel_radius):
    """The sensor-log channels on the odometry's tick (docs/SENSORLOG.md, "Reading a bag")."""
    n = len(o_ns)
    t = (o_ns - o_ns[0]) / 1e9
    xy = np.array([p[:2] for p, _, _ in o_items], dtype=np.float64)
    theta = np.unwrap(np.array([p[2] for p, _, _ in o_items], dtype=np.float64))
    half = 0.5 * spec.wheel_base

    def on_ticks(topic):
        """Per tick, the messages of ``topic`` stamped in (t[i-1], t[i]] (row 0: up to t[0])."""
        if topic not in streams or not len(streams[topic]):
            return None
        ns, items, _, _ = _sorted_stream(streams[topic], clock)
        bounds = np.searchsorted(ns, o_ns, side="right")
        return [items[(bounds[i - 1] if i else 0):bounds[i]] for i in range(n)], items, bounds

    got = on_ticks(topics.joint_states)
    if got is not None:
        # The encoders: the wheels' angles on /joint_states, the newest at each tick.
        wheels = np.empty((n, 2))
        held = got[1][0]
        for i, states in enumerate(got[0]):
            held = states[-1] if states else held
            wheels[i] = held
        left, right = wheels[:, 0] * wheel_radius, wheels[:, 1] * wheel_radius
    else:
        # No encoders recorded: the wheel travel the odometry implies (only "did they turn" is used).
        ds = np.zeros(n)
        if n > 1:
            d = np.diff(xy, axis=0)
            ds[1:] = d[:, 0] * np.cos(theta[:-1]) + d[:, 1] * np.sin(theta[:-1])
        dth = np.concatenate([[0.0], np.diff(theta)])
        left, right = np.cumsum(ds - dth * half), np.cumsum(ds + dth * half)
    odometry = np.column_stack([xy, theta, left, right])

    yaw = np.full(n, np.nan)
    if spec.has_gyro:
        got = on_ticks(topics.imu)
        held = got[1][0]
        for i, rates in enumerate(got[0]):
            if rates:
                total = 0.0
                for r in rates:
                    total += r
                yaw[i] = total / len(rates)
                held = rates[-1]
            else:
                yaw[i] = held  # no sample in this tick: the last one holds
    bumpers = np.zeros((n, 2), dtype=bool)
    for col, topic in enumerate((topics.bumper_left, topics.bumper_right)):
        got = on_ticks(topic)
        if got is None:
            continue
        state = False
        for i, values in enumerate(got[0]):
            bumpers[i, col] = any(values) if values else state
            state = values[-1] if values else state
    dirt = np.zeros(n)
    if spec.has_dirt_sensor:
        got = on_ticks(topics.dirt)
        for i, values in enumerate(got[0]):
            total = 0.0
            for v in values:
                total += v
            dirt[i] = total
    command = np.zeros((n, 2))
    got = on_ticks(topics.cmd_vel)
    if got is not None:
        current = (0.0, 0.0)
        for i in range(1, n):
            if got[0][i - 1]:
                v, w = got[0][i - 1][-1]
                current = (v - w * half, v + w * half)
            command[i] = current

    # Scans: each arrives at the first tick not before its stamp; one per tick (a newer replaces an older one).
    ranger = spec.rangers[0]
    lo, hi = head0[3], head0[4]
    ticks = np.searchsorted(o_ns, s_ns, side="left")
    keep: dict[int, int] = {}
    late = 0
    for k, tick in enumerate(ticks):
        if tick >= n:
            late += 1
            continue
        keep[int(tick)] = k
    chosen = sorted(keep.items())
    replaced = len(s_ns) - late - len(chosen)
    raw = np.array([s_items[k][2] for _, k in chosen], dtype=np.float64).reshape(-1, len(ranger.angles))
    with np.errstate(invalid="ignore"):
        echo = np.isfinite(raw) & (raw >= lo) & (raw <= hi)
    report = {"scans_after_last_odom_dropped": late, "scans_replaced_in_same_tick": replaced,
              "ranges_nan": int(np.isnan(raw).sum()), "ranges_zero": int((raw == 0).sum()),
              "ranges_inf": int(np.isinf(raw).sum()),
              "ranges_outside_limits": int((np.isfinite(raw) & (raw != 0) & ~echo).sum())}
    ranges = np.where(echo, raw, np.inf)
    stamps = np.array([(s_ns[k] - o_ns[0]) / 1e9 for _, k in chosen], dtype=np.float64)
    tick_rows = np.array([tick for tick, _ in chosen], dtype=np.int64)
    scan_odo = np.empty((len(chosen), 5))
    for j, (tick, k) in enumerate(chosen):
        if s_ns[k] == o_ns[tick] or tick == 0:
            scan_odo[j] = odometry[tick]
        else:
            f = (s_ns[k] - o_ns[tick - 1]) / (o_ns[tick] - o_ns[tick - 1])
            scan_odo[j] = odometry[tick - 1] + f * (odometry[tick] - odometry[tick - 1])
    name = ranger.name
    arrays = {"tick_time": t, "command": command, "odometry": odometry, "yaw_rate": yaw, "bumpers": bumpers,
              "dirt": dirt, scan_key(name, "stamp"): stamps, scan_key(name, "tick"): tick_rows,
              scan_key(name, "ranges"): ranges, scan_key(name, "odometry"): scan_odo}
    return arrays, report
