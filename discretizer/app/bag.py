"""ROS 2 bags of the application's runs, and the localiser replayed over a real robot's bag.

Out: a run as a bag that RViz and Foxglove open (docs/BAGS.md). The sensor
stream is :mod:`robotsim.ros_bag`'s; this module adds what belongs to the
application: the room as ``nav_msgs/OccupancyGrid`` on ``/map``, the
localiser's ``map -> odom`` on ``/tf``, its estimate on ``/amcl_pose`` and its
particles on ``/particlecloud`` (after every filter update, as AMCL publishes
them), and, for a simulated run, the true pose on ``/ground_truth/pose`` (for
scoring: nothing in the localiser reads it). :class:`BagRecorder` records a
live run (``transfer --record-bag``); :func:`log_to_bag` converts a sensor log
(``discretizer bag``), the localiser then being replayed open loop over it.

In: :func:`replay_bag` runs the localiser open loop over a bag's scans and
odometry (``replay --bag``) on a map, and scores its track against the bag's
reference poses when it has some.

The map frame is the room's frame moved to the map's origin: for this
project's maps the two coincide; for a ``map_server`` YAML the room starts at
the image's lower-left corner (``robotsim.ros_map``), which the map frame puts
at ``origin``.
"""

from __future__ import annotations

import math
import os
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np

from basekit.errors import InputError
from robotsim.noise import compose_pose, wrap_angle
from robotsim.ros_bag import (
    FRAMES,
    OCCUPANCY_GRID,
    POSE_ARRAY,
    POSE_COV,
    POSE_STAMPED,
    TF,
    TOPICS,
    BagWriter,
    Frames,
    MapInfo,
    Topics,
    read_bag,
    stamp_ns,
    write_sensor_stream,
)

MAP_RESOLUTION = 0.05
"""Metres per cell of the /map written for this project's rooms (map_server's usual 5 cm)."""
TF_PERIOD_S = 0.1
"""The localiser's map -> odom is written at least this often (and after every update)."""
MAP_TOLERANCE = 1e-6
"""Relative (resolution) and absolute (origin, m and rad) tolerance when a map is compared with a bag's /map."""
MAP_CELLS_DIFFERENT = 0.02
"""A map whose cells differ from the bag's /map in more than this fraction is not the map the bag was recorded in."""


# ---------------------------------------------------------------- the map frame


def map_origin(room) -> tuple[float, float]:
    """The room frame's origin in the map frame: (0, 0) for this project's maps; a map_server map's origin moved
    to the lower-left corner of its image turned by the origin's yaw."""
    ros = (room.meta or {}).get("ros")
    if not ros:
        return 0.0, 0.0
    ox, oy, yaw = (float(v) for v in ros["origin"])
    if yaw == 0.0:
        return ox, oy
    from robotsim.ros_map import image_dimensions

    image = ros["image"] if os.path.isabs(ros["image"]) else os.path.join(os.path.dirname(room.source or ""),
                                                                         ros["image"])
    with open(image, "rb") as fh:
        w, h = image_dimensions(fh.read(4096))
    c, s = math.cos(yaw), math.sin(yaw)
    res = float(ros["resolution"])
    corners = np.array([[0, 0], [w, 0], [0, h], [w, h]], dtype=float) @ np.array([[c, s], [-s, c]])
    lo = corners.min(axis=0) * res
    return ox + float(lo[0]), oy + float(lo[1])


def room_map_info(room) -> MapInfo:
    """The /map geometry a room is written with (this project's rooms) or was read from (map_server maps)."""
    ros = (room.meta or {}).get("ros")
    if ros:
        res = float(ros["resolution"])
        return MapInfo("map", res, -1, -1, tuple(float(v) for v in ros["origin"]))
    n = int(round(room.size / MAP_RESOLUTION))
    return MapInfo("map", MAP_RESOLUTION, n, n, (0.0, 0.0, 0.0))


def check_map_against_bag(room, map_path: str, bag_map: MapInfo | None, bag_path: str) -> None:
    """The map must be the one the bag was recorded in: its resolution and origin as the bag's /map has them."""
    if bag_map is None:
        return
    mine = room_map_info(room)
    if abs(mine.resolution - bag_map.resolution) > MAP_TOLERANCE * bag_map.resolution:
        raise InputError(f"{mine.resolution:g} m per cell, but the bag {bag_path} has {bag_map.resolution:g} on its "
                         "/map (info.resolution): not the map the scans were recorded in", map_path, "resolution")
    if max(abs(a - b) for a, b in zip(mine.origin, bag_map.origin)) > MAP_TOLERANCE:
        shown = ", ".join(f"{v:g}" for v in mine.origin)
        theirs = ", ".join(f"{v:g}" for v in bag_map.origin)
        raise InputError(f"[{shown}], but the bag {bag_path} has [{theirs}] on its /map (info.origin): not the map "
                         "the scans were recorded in", map_path, "origin")
    grid = map_cells(room)
    if grid.shape != (bag_map.height, bag_map.width):
        raise InputError(f"makes a {grid.shape[1]} x {grid.shape[0]} cell map, but the bag {bag_path} has "
                         f"{bag_map.width} x {bag_map.height} on its /map (info.width/height): not the map the scans "
                         "were recorded in", map_path, "size")
    if bag_map.occupied is not None:
        differ = float(np.mean(grid != bag_map.occupied))
        if differ > MAP_CELLS_DIFFERENT:
            raise InputError(f"{100 * differ:.0f}% of its cells differ from the bag {bag_path}'s /map (data): not the "
                             "map the scans were recorded in", map_path, "obstacles")


def map_cells(room) -> np.ndarray:
    """The room's /map cells (True: occupied or unknown), row 0 at the origin: a map_server map's own pixels,
    this project's rooms rasterised at :data:`MAP_RESOLUTION`."""
    if (room.meta or {}).get("ros"):
        from robotsim.ros_map import blocked_pixels, parse_ros_fields, read_map_image

        source = room.source or ""
        fields = parse_ros_fields(room.meta["ros"], source)
        image = fields.image if os.path.isabs(fields.image) else os.path.join(os.path.dirname(source), fields.image)
        return blocked_pixels(read_map_image(image, source), fields)
    return room.occupancy(MAP_RESOLUTION)


def add_map(bag: BagWriter, room, ns: int, topics: Topics = TOPICS, frames: Frames = FRAMES) -> None:
    """The room as nav_msgs/OccupancyGrid (100 occupied, 0 free, row 0 at the origin), latched, as map_server
    publishes it; a map_server map keeps its own resolution and origin."""
    info = room_map_info(room)
    T = bag.msgs.T
    grid = map_cells(room)
    height, width = grid.shape
    ox, oy, oyaw = info.origin
    meta = T["nav_msgs/msg/MapMetaData"](map_load_time=bag.msgs.time(ns), resolution=info.resolution,
                                         width=width, height=height, origin=bag.msgs.pose(ox, oy, oyaw))
    data = np.where(grid, 100, 0).astype(np.int8).ravel()
    bag.add(topics.map, OCCUPANCY_GRID, ns, T[OCCUPANCY_GRID](header=bag.msgs.header(ns, frames.map), info=meta,
                                                              data=data), latched=True)


# ---------------------------------------------------------------- the localiser's outputs


def _covariance(particles: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The 6 x 6 pose covariance (x, y, z, roll, pitch, yaw) of a weighted particle cloud, as AMCL reports it."""
    w = weights / weights.sum()
    mx, my = w @ particles[:, 0], w @ particles[:, 1]
    s, c = w @ np.sin(particles[:, 2]), w @ np.cos(particles[:, 2])
    dth = np.arctan2(np.sin(particles[:, 2] - math.atan2(s, c)), np.cos(particles[:, 2] - math.atan2(s, c)))
    d = np.column_stack([particles[:, 0] - mx, particles[:, 1] - my, dth])
    cov3 = (d * w[:, None]).T @ d
    out = np.zeros((6, 6))
    idx = [0, 1, 5]
    for i in range(3):
        for j in range(3):
            out[idx[i], idx[j]] = cov3[i, j]
    return out.ravel()


class LocaliserTopics:
    """Collects the localiser's outputs while a run goes (live or replayed) and adds them to a bag.

    ``sample(time, odometry, estimator)``: the estimator's pose (room frame)
    and the driver's odometry at ``time``; after every filter update it adds
    /amcl_pose and /particlecloud, and /tf map -> odom after every update and
    at least every :data:`TF_PERIOD_S`.
    """

    def __init__(self, bag: BagWriter, offset: tuple[float, float], topics: Topics = TOPICS,
                 frames: Frames = FRAMES):
        self.bag, self.offset, self.topics, self.frames = bag, offset, topics, frames
        self._updates = None
        self._last_tf = -math.inf

    def _map_pose(self, pose):
        return pose[0] + self.offset[0], pose[1] + self.offset[1], pose[2]

    def sample(self, time: float, odom, est) -> None:
        m, ns = self.bag.msgs, stamp_ns(time)
        est_pose = self._map_pose(est.pose())
        updated = est.updates != self._updates
        self._updates = est.updates
        if updated or time - self._last_tf >= TF_PERIOD_S - 1e-9:
            # map -> odom = (map -> base) composed with (odom -> base)^-1, as AMCL publishes it.
            ox, oy, oth = float(odom.x), float(odom.y), float(odom.theta)
            inv = (-(ox * math.cos(oth) + oy * math.sin(oth)), ox * math.sin(oth) - oy * math.cos(oth), -oth)
            x, y, th = compose_pose(est_pose, inv)
            self.bag.add(self.topics.tf, TF, ns, m.tf([m.transform(ns, self.frames.map, self.frames.odom, x, y,
                                                                    wrap_angle(th))]))
            self._last_tf = time
        if not updated:
            return
        loc = getattr(est, "loc", None)
        cov = None
        if loc is not None:
            particles = np.array(loc.particles, dtype=np.float64)
            particles[:, 0] += self.offset[0]
            particles[:, 1] += self.offset[1]
            cov = _covariance(particles, np.asarray(loc.weights, dtype=np.float64))
            cloud = m.T["geometry_msgs/msg/PoseArray"](header=m.header(ns, self.frames.map),
                                                       poses=[m.pose(*p) for p in particles])
            self.bag.add(self.topics.particlecloud, POSE_ARRAY, ns, cloud)
        msg = m.T[POSE_COV](header=m.header(ns, self.frames.map), pose=m.pose_cov(*est_pose, covariance=cov))
        self.bag.add(self.topics.amcl_pose, POSE_COV, ns, msg)


def add_truth(bag: BagWriter, time: float, pose, offset, topics: Topics = TOPICS, frames: Frames = FRAMES):
    """The simulator's true pose on ``topics.truth`` (geometry_msgs/PoseStamped in the map frame)."""
    m, ns = bag.msgs, stamp_ns(time)
    msg = m.T[POSE_STAMPED](header=m.header(ns, frames.map),
                            pose=m.pose(pose[0] + offset[0], pose[1] + offset[1], pose[2]))
    bag.add(topics.truth, POSE_STAMPED, ns, msg)


# ---------------------------------------------------------------- out: a log or a live run as a bag


def log_to_bag(log_path: str, out: str | os.PathLike, map_path: str | None = None, storage: str = "mcap",
               seed: int = 0, estimator: str = "mcl") -> dict:
    """A sensor log as a bag at ``out``: its sensor stream; with a map (``map_path``, else the log's meta ``map``
    if any) also /map and the localiser replayed open loop over it (``replay --localiser-only``'s track).

    A log holds no ground truth, so neither does the bag. Returns what was written.
    """
    from discretizer.app.replay import localise_open_loop
    from robotsim import load_room
    from robotsim.sensorlog import LogDriver, load_log

    log = load_log(log_path)
    bag = BagWriter(out, storage)  # a bad destination fails before the work
    map_path = map_path or log.meta.get("map")
    room = load_room(map_path) if map_path else None
    write_sensor_stream(bag, log)
    if room is not None:
        first = stamp_ns(float(log.arrays["tick_time"][0]))
        add_map(bag, room, first)
        topics = LocaliserTopics(bag, map_origin(room))
        localise_open_loop(LogDriver(log, strict=False), room, estimator, seed,
                           observer=lambda d, est: topics.sample(d.time, d.odometry(), est))
    bag.write()
    return {"bag": str(out), "log": str(log_path), "map": map_path, "topics": bag.topics(), "storage": storage}


class BagRecorder:
    """Records a live physics run as a bag: ``robot_factory`` for the driver, ``recording(env)`` for the rest.

    The factory wraps the simulated robot in a :class:`robotsim.sensorlog.RecordingDriver`
    (in memory: nothing is written until :meth:`write`); the ``recording``
    context (the shape of ``discretizer.app.agent_video.AgentVideo.recording``) hands
    the environment an ``on_tick`` hook that samples the live localiser and
    the true pose every control period. :meth:`write` writes the bag.
    """

    def __init__(self, path: str | os.PathLike, room_path: str, meta: dict | None = None, storage: str = "mcap"):
        from robotsim import load_room

        self.path = Path(path)
        self.bag = BagWriter(self.path, storage)
        self.room = load_room(room_path)
        self.meta = dict(meta or {})
        self.offset = map_origin(self.room)
        self.recorders: list = []
        self.localiser = LocaliserTopics(self.bag, self.offset)
        self.truth_samples = 0

    def robot_factory(self, inner=None):
        from discretizer.env_physics import sim_robot
        from robotsim.sensorlog import RecordingDriver

        inner = inner or sim_robot

        def make(room, hardware, noise, seed, start):
            driver, truth = inner(room, hardware, noise, seed, start)
            # Never closed, so never written to this name: the bag is written from its arrays.
            rec = RecordingDriver(driver, str(self.path) + ".npz", meta=self.meta, stamp_created=False)
            self.recorders.append(rec)
            return rec, truth

        return make

    @contextmanager
    def recording(self, env):
        def on_tick(env_):
            self.localiser.sample(env_.driver.time, env_.driver.odometry(), env_.est)
            if env_.truth is not None:
                add_truth(self.bag, env_.driver.time, env_.truth.pose(), self.offset)
                self.truth_samples += 1

        yield {"on_tick": on_tick}, None

    def write(self) -> Path:
        from robotsim.sensorlog import SensorLog, log_meta

        if not self.recorders:
            raise ValueError("nothing was recorded")
        rec = self.recorders[-1]
        log = SensorLog(path=str(self.path), spec=rec.spec, meta=log_meta(rec.spec, self.meta, stamp_created=False),
                        arrays=rec.arrays())
        write_sensor_stream(self.bag, log)
        add_map(self.bag, self.room, stamp_ns(float(log.arrays["tick_time"][0])))
        return self.bag.write()


class Recordings:
    """Several ``recording(env)`` contexts (a video and a bag) as one: their ``on_tick`` hooks and ``on_step``
    callbacks are called in turn."""

    def __init__(self, *parts):
        self.parts = [p for p in parts if p is not None]

    @contextmanager
    def recording(self, env):
        with ExitStack() as stack:
            got = [stack.enter_context(p.recording(env)) for p in self.parts]
            ticks = [o.get("on_tick") for o, _ in got if o.get("on_tick")]
            steps = [s for _, s in got if s is not None]

            def on_tick(env_):
                for f in ticks:
                    f(env_)

            def on_step(*args):
                for f in steps:
                    f(*args)

            yield {"on_tick": on_tick}, on_step


# ---------------------------------------------------------------- in: the localiser over a bag


def replay_bag(bag_path: str, map_path: str, topics: Topics = TOPICS, *, estimator: str = "mcl", seed: int = 0,
               start=None, reference_topic: str | None = None, map_frame: str = "map", radius: float | None = None,
               wheel_base: float | None = None, wheel_radius: float | None = None) -> dict:
    """The localiser open loop over a bag: its track in the map frame and, where the bag has reference poses,
    the error against them.

    ``start`` (map frame): the pose the robot set off from; default the bag's
    first /initialpose, else the map's ``start`` (this project's maps: its
    start cell's centre, heading east, as a run starts), else none (MCL
    localises globally). Everything is read and checked before the
    localiser runs; the caller writes the outputs.
    """
    from discretizer.app.replay import localise_open_loop
    from robotsim import load_room

    run = read_bag(bag_path, topics, reference_topic=reference_topic, map_frame=map_frame, radius=radius,
                   wheel_base=wheel_base, wheel_radius=wheel_radius)
    room = load_room(map_path)
    check_map_against_bag(room, map_path, run.map_info, bag_path)
    offset = map_origin(room)
    origin = None
    if start is not None:
        origin = "--start"
    elif run.initial_pose is not None:
        start, origin = run.initial_pose, topics.initialpose
    if start is not None:
        start = (start[0] - offset[0], start[1] - offset[1], start[2])
        if not (0.0 <= start[0] <= room.size and 0.0 <= start[1] <= room.size):
            raise InputError(f"({start[0] + offset[0]:g}, {start[1] + offset[1]:g}) is outside the map", origin,
                             "start")
    elif room.start is not None or not (room.meta or {}).get("ros"):
        start, origin = "default", "the map's start"
    else:
        start, origin = "global", "none (global localisation)"
    track = localise_open_loop(run.driver(), room, estimator, seed, start)
    track[:, 1] += offset[0]
    track[:, 2] += offset[1]
    result = {"bag": str(bag_path), "map": str(map_path), "estimator": estimator, "seed": seed,
              "ticks": len(track) - 1, "start": origin, "base_frame": run.base_frame, "scan_frame": run.scan_frame,
              "mount": {"offset": list(run.mounts[run.log.spec.rangers[0].name].offset),
                        "matrix": [list(r) for r in run.mounts[run.log.spec.rangers[0].name].matrix]},
              "spec": {"beams": len(run.log.spec.rangers[0].angles), "range_min": run.log.spec.rangers[0].range_min,
                       "range_max": run.log.spec.rangers[0].range_max, "scan_rate_hz": run.log.spec.rangers[0].rate_hz,
                       "tick_s": run.log.spec.dt, "gyro": run.log.spec.has_gyro},
              "repairs": run.report, "final_estimate": [float(v) for v in track[-1, 1:]]}
    if run.reference is not None:
        result["reference"] = {"topic": run.reference_topic, **track_error(track, run.reference)}
    return {"track": track, "result": result}


def track_error(track: np.ndarray, reference: np.ndarray) -> dict:
    """Position and heading error of ``track`` (time, x, y, theta per tick) against reference poses (time, x, y,
    theta), the track taken as it stood at each reference time (its last tick not after it)."""
    t = track[:, 0]
    inside = (reference[:, 0] >= t[0]) & (reference[:, 0] <= t[-1])
    ref = reference[inside]
    if len(ref) == 0:
        return {"poses": 0}
    rows = np.searchsorted(t, ref[:, 0] + 1e-9, side="right") - 1
    est = track[rows]
    pos = np.hypot(est[:, 1] - ref[:, 1], est[:, 2] - ref[:, 2])
    head = np.abs(np.arctan2(np.sin(est[:, 3] - ref[:, 3]), np.cos(est[:, 3] - ref[:, 3])))
    return {"poses": int(len(ref)), "mean_m": float(pos.mean()), "rms_m": float(np.sqrt((pos ** 2).mean())),
            "p95_m": float(np.percentile(pos, 95)), "max_m": float(pos.max()), "final_m": float(pos[-1]),
            "heading_mean_rad": float(head.mean()), "heading_max_rad": float(head.max())}
