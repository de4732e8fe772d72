"""The command-line side of ROS 2 bags: ``discretizer bag``, ``replay --bag`` and ``transfer --record-bag``.

Kept beside ``discretizer.app.cli`` so that the bag flags live in one place; the
work is ``discretizer.app.bag``'s. Topic names are flags with the ROS defaults
(``robotsim.ros_bag.Topics``).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from basekit import argtypes
from basekit.errors import InputError
from basekit.flags import add_seed_arg
from discretizer.transfer_config import ESTIMATORS, choice_of

STORAGES = "robotsim.ros_bag:STORAGES"  # the registry the storage flags read when parsed (the parser stays light)
TOPIC_FLAGS = (("scan", "LaserScan"), ("odom", "Odometry (odom -> the robot's base frame)"),
               ("imu", "Imu (its angular_velocity.z is the gyro), if there"),
               ("tf_static", "the laser's mount (TFMessage)"),
               ("joint_states", "the wheels' JointState (wheel_left_joint, wheel_right_joint), if there"),
               ("initialpose", "the start pose (PoseWithCovarianceStamped, map frame), if there"),
               ("map", "an OccupancyGrid the map is checked against, if there"))


def new_bag(text: str) -> Path:
    """A bag folder to create: its place writable, nothing there yet (ros2 bag record refuses one that is)."""
    path = argtypes.out_dir(text)
    if path.exists():
        raise argparse.ArgumentTypeError(f"{text} already exists: a bag is written to a new folder")
    return path


new_bag.__name__ = "bag folder"


def _pose(text: str) -> tuple[float, float, float]:
    values = argtypes.number_list(argtypes.number(float))(text)
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"want X,Y,THETA (metres, metres, radians), got {text!r}")
    return tuple(float(v) for v in values)


_pose.__name__ = "pose"


def _topic(text: str) -> str:
    if not text.strip() or any(c.isspace() for c in text):
        raise argparse.ArgumentTypeError(f"must be a ROS name (not empty, no spaces), got {text!r}")
    return text


_topic.__name__ = "name"


def topics_of(args):
    from robotsim.ros_bag import Topics

    return dataclasses.replace(Topics(), **{name: getattr(args, f"{name}_topic") for name, _ in TOPIC_FLAGS})


def add_record_bag_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--record-bag", type=new_bag, default=None, metavar="DIR",
                   help="also write the physics run as a ROS 2 bag (MCAP) in this new folder: sensors, /map, the "
                   "localiser's /tf, /amcl_pose, /particlecloud and the true pose on /ground_truth/pose "
                   "(docs/BAGS.md)")
    p.add_argument("--bag-storage", type=choice_of(STORAGES), default="mcap",
                   help="with --record-bag: storage (robotsim.ros_bag.STORAGES; default mcap)")


def add_replay_bag_flags(p: argparse.ArgumentParser) -> None:
    """``replay --bag``'s flags (the --bag flag itself is in replay's --log/--bag group)."""
    from robotsim.ros_bag import DEFAULT_RADIUS, DEFAULT_WHEEL_RADIUS, Topics

    g = p.add_argument_group("with --bag (docs/SENSORLOG.md, 'Reading a bag')")
    g.add_argument("--map", type=argtypes.in_file, default=None, metavar="YAML",
                   help="the room: a map_server YAML (or this project's map) the bag was recorded in")
    g.add_argument("--start", type=_pose, default=None, metavar="X,Y,THETA",
                   help="start pose in the map frame (default: the bag's first /initialpose, else the map's start; "
                   "for a map_server map without one, global localisation)")
    defaults = Topics()
    for name, what in TOPIC_FLAGS:
        g.add_argument(f"--{name.replace('_', '-')}-topic", type=_topic, default=getattr(defaults, name),
                       metavar="TOPIC",
                       help=f"{what} (default {getattr(defaults, name)})")
    g.add_argument("--reference-topic", type=_topic, default=None, metavar="TOPIC",
                   help="poses to score the track against (PoseStamped, PoseWithCovarianceStamped or Odometry in "
                   f"the map frame; default {defaults.truth} if the bag has it, else {defaults.amcl_pose})")
    g.add_argument("--map-frame", type=_topic, default="map", metavar="FRAME",
                   help="the map frame's name (default map)")
    g.add_argument("--robot-radius", type=argtypes.number(float, low=0.01, high=1.0), default=None, metavar="M",
                   help=f"for a bag not from this project: the robot's radius (default {DEFAULT_RADIUS} m; "
                   "TurtleBot3 Burger 0.105)")
    g.add_argument("--wheel-radius", type=argtypes.number(float, low=0.001, high=1.0), default=None, metavar="M",
                   help=f"for a bag not from this project: turns /joint_states into wheel travel (default "
                   f"{DEFAULT_WHEEL_RADIUS} m, TurtleBot3's)")
    add_seed_arg(g, "the localiser's seed")


def replay_bag_command(args, version: str) -> int:
    from basekit.atomic import write_atomic, write_json
    from basekit.cli_kit import result_record
    from discretizer.app.bag import replay_bag

    t0 = time.perf_counter()
    if args.map is None:
        raise InputError("needs the map the bag was recorded in (a map_server YAML)", field="--map")
    got = replay_bag(str(args.bag), str(args.map), topics_of(args), estimator=args.estimator, seed=args.seed,
                     start=args.start, reference_topic=args.reference_topic, map_frame=args.map_frame,
                     radius=args.robot_radius, wheel_radius=args.wheel_radius)
    track, result = got["track"], got["result"]
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "track.csv", "t,x,y,theta\n" + "".join(f"{t:.4f},{x:.5f},{y:.5f},{th:.5f}\n"
                                                               for t, x, y, th in track))
    config = {"bag": str(args.bag), "map": str(args.map), "estimator": args.estimator,
              "topics": dataclasses.asdict(topics_of(args)), "reference_topic": args.reference_topic,
              "start": None if args.start is None else list(args.start)}
    rest = {k: v for k, v in result.items() if k not in ("seed",)}
    write_json(out / "replay.json", result_record(args, version=version, config=config, seed=args.seed,
                                                  wall_s=time.perf_counter() - t0, **rest))
    ref = result.get("reference")
    scored = (f", error against {ref['topic']}: mean {100 * ref['mean_m']:.1f} cm, max {100 * ref['max_m']:.1f} cm "
              f"over {ref['poses']} poses") if ref and ref.get("poses") else ""
    print(f"{args.bag}: {result['ticks']} ticks, start {result['start']}{scored} -> {out}/track.csv")
    return 0


def add_bag_command(sub) -> None:
    p = sub.add_parser("bag", help="convert a sensor log (.npz, transfer --record) to a ROS 2 bag",
                       description="Write a sensor log as a rosbag2 (MCAP by default) of standard messages "
                       "(docs/SENSORLOG.md, 'As a ROS 2 bag'). With a map (--map, or the log's own) the bag also "
                       "holds /map and the localiser replayed open loop over the log (/tf map -> odom, /amcl_pose, "
                       "/particlecloud). A log has no ground truth; transfer --record-bag records a run with it.")
    p.add_argument("--log", type=argtypes.in_file, required=True, metavar="NPZ", help="the sensor log")
    p.add_argument("--map", type=argtypes.in_file, default=None, metavar="YAML",
                   help="the room (default: the one the log's meta names, if any)")
    p.add_argument("--no-localiser", action="store_true", help="write the sensor stream alone, without /map and "
                   "the localiser")
    p.add_argument("--storage", type=choice_of(STORAGES), default="mcap",
                   help="rosbag2 storage (robotsim.ros_bag.STORAGES; default mcap)")
    p.add_argument("--estimator", type=choice_of(ESTIMATORS), default="mcl",
                   help="the localiser replayed (discretizer.localisation.ESTIMATORS; default mcl)")
    add_seed_arg(p, "the localiser's seed")
    p.add_argument("--out", type=new_bag, required=True, metavar="DIR", help="the bag folder to create")
    p.set_defaults(handler=_bag)


def _bag(args) -> int:
    from discretizer.app.bag import log_to_bag
    from robotsim.ros_bag import write_log_bag
    from robotsim.sensorlog import load_log

    t0 = time.perf_counter()
    if args.no_localiser:
        write_log_bag(args.out, load_log(args.log), storage=args.storage)
        what = "the sensor stream"
    else:
        got = log_to_bag(str(args.log), args.out, None if args.map is None else str(args.map), args.storage,
                         args.seed, args.estimator)
        what = "the sensor stream" + (", /map and the localiser" if got["map"] else " (no map: no localiser)")
    print(f"{args.log}: {what} -> {args.out} ({time.perf_counter() - t0:.1f} s)")
    return 0


def bag_recorder(args, meta: dict | None = None):
    """The :class:`discretizer.app.bag.BagRecorder` of ``--record-bag``, or None."""
    if getattr(args, "record_bag", None) is None:
        return None
    from discretizer.app.bag import BagRecorder

    return BagRecorder(args.record_bag, str(args.map), meta=meta, storage=args.bag_storage)
