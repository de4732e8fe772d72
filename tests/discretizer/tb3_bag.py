"""A bag shaped like a TurtleBot3 Burger's, written with the rosbags library's own writer (none of this project's code).

The robot drives a circle, turns about in place and drives it back in a
4 m room with three boxes (a map_server map with a negative origin, as
SLAM maps have); what it records is what a TurtleBot3's bringup publishes:

- /scan: LDS-01, 360 beams at 1 degree from 0 rad, 5 Hz, 0.12-3.5 m, 1 cm
  noise, 0 where there was no return (beyond 3.5 m, nearer than 0.12 m, a
  dropout); frame base_scan, 3.2 cm behind base_link and 17.2 cm up;
- /odom: nav_msgs/Odometry at 30 Hz, odom -> base_footprint, from wheel
  speeds with a 2 % scale error and a heading that drifts;
- /imu: 100 Hz, a gyro with a bias; /joint_states: the wheel angles (r = 33 mm);
- /tf_static: base_footprint -> base_link -> base_scan; /tf: odom -> base_footprint;
- /initialpose (map frame), and the true pose on /ground_truth/odom (Odometry, map frame).

Stamps are wall-clock nanoseconds (1.7e9 s); each message is logged a little
after its stamp (latency: scans 30 ms). ``oddities`` adds what real bags hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

RES = 0.05
ORIGIN = (-2.0, -2.0)
SIZE_PX = 80
WALL = 1.9  # the free square is [-1.9, 1.9]^2
BOXES = ((-0.25, -0.25, 0.25, 0.25), (1.0, -1.35, 1.4, -1.05), (-1.45, 0.85, -1.15, 1.35))  # x0, y0, x1, y1
RADIUS, WHEEL_SEP, WHEEL_R = 0.105, 0.160, 0.033
MOUNT = (-0.032, 0.0, 0.172)  # base_link -> base_scan
EPOCH_NS = 1_700_000_000 * 10**9
START = (1.0, 0.0, math.pi / 2)


@dataclass
class Oddities:
    nan_fraction: float = 0.0
    inf_fraction: float = 0.0
    scan_latency_s: float = 0.03
    swap_odom_every: int = 0  # swap the stamps of two consecutive odometry messages every this many
    duplicate_odom: bool = False
    clock_jump: tuple[float, float] | None = None  # (at s, by s): the header clock jumps, the recorder's does not
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_xy: tuple[float, float] = (MOUNT[0], MOUNT[1])
    claimed_mount_rpy: tuple[float, float, float] | None = None  # what /tf_static says, if not the truth
    claimed_mount_xy: tuple[float, float] | None = None
    omit: tuple[str, ...] = ()
    types: dict = field(default_factory=dict)  # topic -> message type to write instead (bad input)


def write_map(folder: Path, resolution: float = RES, origin=ORIGIN) -> Path:
    """The room as a map_server PGM + YAML; returns the YAML."""
    c = (np.arange(SIZE_PX) + 0.5) * RES
    x, y = ORIGIN[0] + c[None, :], ORIGIN[1] + c[:, None]
    occ = (np.abs(x) > WALL) | (np.abs(y) > WALL)
    for x0, y0, x1, y1 in BOXES:
        occ |= (x > x0) & (x < x1) & (y > y0) & (y < y1)
    img = np.where(occ[::-1], 0, 254).astype(np.uint8)  # PGM rows run north to south
    (folder / "tb3_map.pgm").write_bytes(b"P5\n%d %d\n255\n" % (SIZE_PX, SIZE_PX) + img.tobytes())
    yaml = folder / "tb3_map.yaml"
    yaml.write_text(f"image: tb3_map.pgm\nresolution: {resolution}\norigin: [{origin[0]}, {origin[1]}, 0.0]\n"
                    "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return yaml


def _segments():
    segs = [((-WALL, -WALL), (WALL, -WALL)), ((WALL, -WALL), (WALL, WALL)), ((WALL, WALL), (-WALL, WALL)),
            ((-WALL, WALL), (-WALL, -WALL))]
    for x0, y0, x1, y1 in BOXES:
        segs += [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))]
    return np.array(segs, dtype=float)


def cast(ox, oy, directions):
    """Distance along each unit direction (k, 2) from (ox, oy) to the nearest wall or box edge."""
    s = _segments()
    p, q = s[:, 0], s[:, 1] - s[:, 0]
    d = directions[:, None, :]
    denom = d[..., 0] * q[None, :, 1] - d[..., 1] * q[None, :, 0]
    w = p[None] - np.array([ox, oy])[None, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * q[None, :, 1] - w[..., 1] * q[None, :, 0]) / denom
        u = (w[..., 0] * d[..., 1] - w[..., 1] * d[..., 0]) / denom
    t = np.where((np.abs(denom) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1), t, np.inf)
    return t.min(axis=1)


def motion(t):
    """(v, omega) of the true motion at time t (s)."""
    if t < 1.0:
        return 0.0, 0.0
    if t < 21.0:
        return 0.15, 0.15
    if t < 21.0 + math.pi / 0.6:
        return 0.0, 0.6
    if t < 42.0:
        return 0.15, -0.15
    return 0.0, 0.0


def rpy_quaternion(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def rpy_matrix(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
                              math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def write_bag(path: Path, odd: Oddities | None = None, seconds: float = 43.0, seed: int = 0,
              storage: str = "mcap") -> Path:
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    odd = odd or Oddities()
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    rng = np.random.default_rng(seed)

    def stamp(ns):
        return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)

    def header(ns, frame):
        return T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id=frame)

    def vec(x=0.0, y=0.0, z=0.0):
        return T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def quat(x, y, z, w):
        return T["geometry_msgs/msg/Quaternion"](x=float(x), y=float(y), z=float(z), w=float(w))

    def pose(x, y, th):
        return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
                                           orientation=quat(0, 0, math.sin(th / 2), math.cos(th / 2)))

    def odometry(ns, frame, child, x, y, th, v, w):
        return T["nav_msgs/msg/Odometry"](
            header=header(ns, frame), child_frame_id=child,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(x, y, th), covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=vec(v), angular=vec(z=w)), covariance=np.zeros(36)))

    def transform(ns, parent, child, xyz, q):
        return T["geometry_msgs/msg/TransformStamped"](
            header=header(ns, parent), child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](translation=vec(*xyz), rotation=quat(*q)))

    out = []  # (log ns, topic, type, message)

    def add(topic, msgtype, log_ns, msg):
        if topic in odd.omit:
            return
        out.append((int(log_ns), topic, odd.types.get(topic, msgtype), msg))

    # The truth at 300 Hz, then the sensors sampled from it.
    dt = 1.0 / 300
    n = int(seconds / dt)
    truth = np.empty((n + 1, 3))
    truth[0] = START
    enc = np.zeros((n + 1, 3))
    wheel = np.zeros((n + 1, 2))
    drift = 0.0
    for k in range(n):
        v, w = motion(k * dt)
        x, y, th = truth[k]
        truth[k + 1] = (x + v * dt * math.cos(th + w * dt / 2), y + v * dt * math.sin(th + w * dt / 2), th + w * dt)
        vm = v * 1.02
        wm = w * 1.03 + (0.004 if v or w else 0.0) + drift
        drift += rng.normal(0, 1e-5)
        ex, ey, eth = enc[k]
        enc[k + 1] = (ex + vm * dt * math.cos(eth + wm * dt / 2), ey + vm * dt * math.sin(eth + wm * dt / 2),
                      eth + wm * dt)
        wheel[k + 1] = wheel[k] + np.array([vm - wm * WHEEL_SEP / 2, vm + wm * WHEEL_SEP / 2]) * dt / WHEEL_R

    def header_ns(t):
        ns = EPOCH_NS + int(round(t * 1e9))
        if odd.clock_jump is not None and t >= odd.clock_jump[0]:
            ns += int(round(odd.clock_jump[1] * 1e9))
        return ns

    def log_ns(t, latency):
        return EPOCH_NS + int(round((t + latency) * 1e9))

    latched = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, QosTime(0, 0),
                  QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)
    claimed_rpy = odd.claimed_mount_rpy if odd.claimed_mount_rpy is not None else odd.mount_rpy
    claimed_xy = odd.claimed_mount_xy if odd.claimed_mount_xy is not None else odd.mount_xy
    t0 = header_ns(0.0)
    add("/tf_static", "tf2_msgs/msg/TFMessage", log_ns(0, 0), T["tf2_msgs/msg/TFMessage"](transforms=[
        transform(t0, "base_footprint", "base_link", (0, 0, 0.010), (0, 0, 0, 1)),
        transform(t0, "base_link", "base_scan", (claimed_xy[0], claimed_xy[1], MOUNT[2]),
                  rpy_quaternion(*claimed_rpy))]))
    init = T["geometry_msgs/msg/PoseWithCovarianceStamped"](
        header=header(t0, "map"), pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose(*START),
                                                                                 covariance=np.zeros(36)))
    add("/initialpose", "geometry_msgs/msg/PoseWithCovarianceStamped", log_ns(0, 0.001), init)

    odom_rows = list(range(0, n + 1, 10))  # 30 Hz
    stamps = [header_ns(k * dt) for k in odom_rows]
    if odd.swap_odom_every:
        for j in range(5, len(stamps) - 1, odd.swap_odom_every):
            stamps[j], stamps[j + 1] = stamps[j + 1], stamps[j]
    for j, k in enumerate(odom_rows):
        t = k * dt
        v, w = motion(t)
        ex, ey, eth = enc[k]
        msg = odometry(stamps[j], "odom", "base_footprint", ex, ey, eth, v, w)
        add("/odom", "nav_msgs/msg/Odometry", log_ns(t, 0.002), msg)
        if odd.duplicate_odom and j == 40:
            add("/odom", "nav_msgs/msg/Odometry", log_ns(t, 0.003), msg)
        add("/tf", "tf2_msgs/msg/TFMessage", log_ns(t, 0.002), T["tf2_msgs/msg/TFMessage"](transforms=[
            transform(stamps[j], "odom", "base_footprint", (ex, ey, 0), (0, 0, math.sin(eth / 2), math.cos(eth / 2)))]))
        js = T["sensor_msgs/msg/JointState"](header=header(stamps[j], "base_link"),
                                             name=["wheel_left_joint", "wheel_right_joint"],
                                             position=wheel[k].copy(), velocity=np.zeros(2), effort=np.zeros(0))
        add("/joint_states", "sensor_msgs/msg/JointState", log_ns(t, 0.002), js)
        x, y, th = truth[k]
        add("/ground_truth/odom", "nav_msgs/msg/Odometry", log_ns(t, 0.001),
            odometry(header_ns(t), "map", "base_footprint", x, y, th, v, w))
    unknown = np.zeros(9)
    unknown[0] = -1
    for k in range(0, n + 1, 3):  # 100 Hz
        t = k * dt
        _, w = motion(t)
        imu = T["sensor_msgs/msg/Imu"](header=header(header_ns(t), "imu_link"), orientation=quat(0, 0, 0, 1),
                                       orientation_covariance=unknown.copy(),
                                       angular_velocity=vec(z=w + 0.002 + rng.normal(0, 0.003)),
                                       angular_velocity_covariance=np.zeros(9), linear_acceleration=vec(z=9.81),
                                       linear_acceleration_covariance=np.zeros(9))
        add("/imu", "sensor_msgs/msg/Imu", log_ns(t, 0.001), imu)
    inc = 2 * math.pi / 360
    beam = np.arange(360) * np.float32(inc)
    mount_m = rpy_matrix(*odd.mount_rpy)
    for k in range(0, n + 1, 60):  # 5 Hz
        t = k * dt
        x, y, th = truth[k]
        c, s = math.cos(th), math.sin(th)
        lx, ly = x + c * odd.mount_xy[0] - s * odd.mount_xy[1], y + s * odd.mount_xy[0] + c * odd.mount_xy[1]
        d_body = mount_m @ np.vstack([np.cos(beam), np.sin(beam), np.zeros(360)])
        dirs = np.column_stack([c * d_body[0] - s * d_body[1], s * d_body[0] + c * d_body[1]])
        r = cast(lx, ly, dirs) + rng.normal(0, 0.01, 360)
        r[(r > 3.5) | (r < 0.12) | (rng.random(360) < 0.01)] = 0.0
        r[rng.random(360) < odd.nan_fraction] = np.nan
        r[rng.random(360) < odd.inf_fraction] = np.inf
        scan = T["sensor_msgs/msg/LaserScan"](header=header(header_ns(t), "base_scan"), angle_min=0.0,
                                              angle_max=float(np.float32(359 * inc)), angle_increment=inc,
                                              time_increment=0.0, scan_time=0.2, range_min=0.12, range_max=3.5,
                                              ranges=r.astype(np.float32), intensities=np.zeros(0, np.float32))
        add("/scan", "sensor_msgs/msg/LaserScan", log_ns(t, odd.scan_latency_s), scan)

    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
    writer.open()
    conns = {}
    for log_time, topic, msgtype, msg in sorted(out, key=lambda m: m[0]):
        if topic not in conns:
            qos = [latched] if topic == "/tf_static" else []
            conns[topic] = writer.add_connection(topic, msgtype, typestore=ts, offered_qos_profiles=qos)
        if msgtype != msg.__msgtype__:
            msg = T["std_msgs/msg/String"](data="not what this topic should carry")
        writer.write(conns[topic], log_time, ts.serialize_cdr(msg, msgtype))
    writer.close()
    return path


if __name__ == "__main__":
    # python tests/discretizer/tb3_bag.py FOLDER [--oddities]: the map (tb3_map.yaml/.pgm) and the bag (FOLDER/tb3), as the
    # tests make them; --oddities: NaN and inf ranges, late scans, swapped and duplicate stamps, a 100 s clock
    # jump, the laser upside down and turned a quarter (docs/BAGS.md).
    import sys

    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    odd = Oddities(nan_fraction=0.05, inf_fraction=0.02, scan_latency_s=0.25, swap_odom_every=50,
                   duplicate_odom=True, clock_jump=(20.0, 100.0), mount_rpy=(math.pi, 0.0, math.pi / 2),
                   mount_xy=(-0.05, 0.03)) if "--oddities" in sys.argv[2:] else Oddities()
    print(write_map(out), write_bag(out / "tb3", odd))
