"""The hostile corpus of issue 22: every entry point fed what a hostile or careless user hands it.

    python tools/hostile_corpus.py                 # every case; a summary per class, failures listed
    python tools/hostile_corpus.py --sample 40     # a seeded sample, one case or more of every class
    python tools/hostile_corpus.py --list          # the cases, one a line (class, entry point, name)
    python tools/hostile_corpus.py --only maps     # the cases of one class (or --match TEXT in their names)

Each case runs a command line (or a loader) in a folder of its own, in a child process forked from this one
once everything is imported and the numba kernels are loaded, so that its time is the command's own. It
passes when the command

- refuses: exit code 2, exactly one line ``error: ...`` on stderr that names the file and field (or the
  flag) the case expects, no traceback, within TIME_LIMIT_S, and the folder holds afterwards exactly the
  inputs it held before (nothing written, no folder left); or, for a case that may be valid ("either"),
  runs to exit code 0;
- and never runs past HANG_S (a hang fails the case and is killed).

The signal cases start ``python -m PROG`` as a subprocess and stop it with SIGINT or SIGTERM (during its
imports or its run, several robots with video among them): exit 130 or 143, one line, no traceback, no
output, no temporary file, no folder left. ``tests/test_hostile_corpus.py`` runs a sample; docs/LIMITS.md
gives the whole corpus's pass count.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import random
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
import traceback
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import basekit  # noqa: E402,F401  (first: NumPy's kernels as every run of the project has them, basekit.numerics)
from basekit.assets import MAPS, genome_path  # noqa: E402

GENOME = genome_path("best_obstacles30.json")
TIME_LIMIT_S = 2.0
"""A refusal must come within this (wall time of the forked child: the command's own work)."""
HANG_S = 60.0
"""A case still running after this has hung."""
SIGNAL_CLASS = "signals"


@dataclass
class Case:
    """One hostile input to one entry point."""

    cls: str
    """The class of issue 22 it belongs to."""
    entry: str
    """The entry point, e.g. ``robotsim run``."""
    name: str
    argv: list[str] = field(default_factory=list)
    """The command line after the program name (paths relative to the case's folder)."""
    files: dict = field(default_factory=dict)
    """Inputs written into the case's folder: name -> bytes, str, or a callable(folder) that makes it."""
    needles: tuple[str, ...] = ()
    """What the one error line must contain (the file and the field, or the flag)."""
    expect: str = "refuse"
    """"refuse" (exit 2), "either" (exit 0 or a refusal) or "ok" (exit 0)."""
    call: Callable | None = None
    """A library case: ``call(folder) -> exit code`` instead of a command line."""
    signal_at: tuple[float, float] | None = None
    """A signal case: (signal number, seconds after the start) to send to a subprocess."""
    check: Callable | None = None
    """Extra check after the run: ``check(folder) -> str | None`` (a reason to fail)."""

    @property
    def prog(self) -> str:
        return self.entry.split()[0]

    @property
    def label(self) -> str:
        return f"{self.cls} | {self.entry} | {self.name}"


# ---------------------------------------------------------------- inputs


def text_of(name: str) -> str:
    return (MAPS / name).read_text()


def without(text: str, *keys: str) -> str:
    """A map's YAML without its top-level ``keys`` (and their indented blocks)."""
    out, skipping = [], False
    for line in text.splitlines():
        top = line and not line[0].isspace() and not line.startswith("#")
        if top:
            skipping = line.split(":")[0] in keys
        if not skipping:
            out.append(line)
    return "\n".join(out) + "\n"


def yaml_value(v) -> str:
    return json.dumps(v) if not isinstance(v, float) or v == v and abs(v) != float("inf") else \
        (".nan" if v != v else ".inf" if v > 0 else "-.inf")


GRID_FREE = "grid:\n" + "".join('  - ".........."\n' for _ in range(10))
GRID_FULL = "grid:\n" + "".join('  - "##########"\n' for _ in range(10))
GRID_ONE = "grid:\n" + "".join('  - "%s"\n' % ("#########." if i == 0 else "##########") for i in range(10))
LIVING = text_of("furnished_living.yaml")
FURNISHED = text_of("furnished.yaml")
EMPTY = text_of("empty_room.yaml")


def living_with(movers: str | None = None, displaced: str | None = None) -> str:
    base = without(LIVING, *([k for k, v in (("movers", movers), ("displaced", displaced)) if v is not None]))
    return base + (f"movers:\n{movers}" if movers is not None else "") + \
        (f"displaced:\n{displaced}" if displaced is not None else "")


CAT = "  - {name: cat, shape: disc, r: 0.12, wander: %s}\n"


def map_mutations() -> list[tuple[str, str, str, str]]:
    """(name, map text, field named in the error, stage): "parse" refused by every reader of the room,
    "fit" by every command that puts a robot in it, "grid" only where the robot's grid version is built."""
    base = without(FURNISHED, "start")
    m = []
    for key in ("cell_sise", "gird", "obstacels", "strat", "mover", "displace", "wrapp", "nmae", "Start"):
        m.append((f"top-level typo {key}", FURNISHED + f"{key}: 1\n", key, "parse"))
    starts = [("on a wall", "{x: 0, y: 0}", "start", "fit"), ("in the plant pot", "{x: 0.3, y: 0.3}", "start", "fit"),
              ("in the sofa", "{x: 1.2, y: 2.0}", "start", "fit"), ("outside", "{x: 10, y: 10}", "start", "parse"),
              ("x NaN", "{x: .nan, y: 1}", "start.x", "parse"), ("x inf", "{x: .inf, y: 1}", "start.x", "parse"),
              ("x a string", "{x: a, y: 1}", "start.x", "parse"), ("no y", "{x: 1}", "start.y", "parse"),
              ("theta typo", "{x: 2.0, y: 0.6, thetta: 90}", "start.thetta", "parse"),
              ("a list", "[1, 2]", "start", "parse"), ("a string", "here", "start", "parse"),
              ("theta inf", "{x: 2.0, y: 0.6, theta: .inf}", "start.theta", "parse"),
              ("x huge", "{x: 1.0e+308, y: 1}", "start", "parse"), ("x bool", "{x: true, y: 1}", "start.x", "parse"),
              ("extra key", "{x: 2.0, y: 0.6, z: 0}", "start.z", "parse")]
    for name, value, fld, stage in starts:
        m.append((f"start {name}", base + f"start: {value}\n", fld, stage))
    for value in ("0", "-1", ".nan", ".inf", "1.0e+308", "x", "true", "0.01", "100", "[0.4]"):
        m.append((f"cell_size {value}", without(FURNISHED, "cell_size") + f"cell_size: {value}\n", "cell_size",
                  "parse"))
    empty = without(EMPTY, "grid", "start")
    grids = [("nine rows", "grid:\n" + "".join('  - ".........."\n' for _ in range(9)), "grid"),
             ("a bad symbol", GRID_FREE.replace("..........", ".....x....", 1), "grid[0]"),
             ("a long row", GRID_FREE.replace("..........", "...........", 1), "grid[0]"),
             ("a number", "grid: 5\n", "grid"), ("a row that is a list", GRID_FREE.replace('"..........', '[1]  #', 1),
                                                  "grid[0]")]
    for name, grid, fld in grids:
        m.append((f"grid {name}", empty + grid, fld, "parse"))
    obstacles = [("circle r -1", "{type: circle, x: 1, y: 1, r: -1}", "obstacles[0].r"),
                 ("circle r NaN", "{type: circle, x: 1, y: 1, r: .nan}", "obstacles[0].r"),
                 ("rect w 0", "{type: rect, x: 1, y: 1, w: 0, h: 1}", "obstacles[0].w"),
                 ("polygon of two points", "{type: polygon, points: [[0, 0], [1, 1]]}", "obstacles[0].points"),
                 ("crossing polygon", "{type: polygon, points: [[0, 0], [1, 1], [1, 0], [0, 1]]}",
                  "obstacles[0].points"),
                 ("unknown type", "{type: blob, x: 1, y: 1}", "obstacles[0].type"),
                 ("key typo", "{type: circle, x: 1, y: 1, r: 0.2, radius: 1}", "obstacles[0].radius"),
                 ("outside the room", "{type: circle, x: 9, y: 9, r: 0.2}", "obstacles[0]"),
                 ("not a mapping", "5", "obstacles[0]"),
                 ("x infinite", "{type: circle, x: .inf, y: 1, r: 0.2}", "obstacles[0].x"),
                 ("angle a string", "{type: rect, x: 1, y: 1, w: 1, h: 1, angle: left}", "obstacles[0].angle")]
    for name, value, fld in obstacles:
        m.append((f"obstacle {name}", without(EMPTY, "start") + f"obstacles:\n  - {value}\n", fld, "parse"))
    m.append(("obstacles a mapping", without(EMPTY, "start") + "obstacles: {a: 1}\n", "obstacles", "parse"))
    for name, value, fld in (("name a list", "name: [1]", "name"), ("wrap a string", "wrap: yes please", "wrap"),
                             ("description a number", "description: 5", "description")):
        key = value.split(":")[0]
        m.append((name, without(FURNISHED, key) + value + "\n", fld, "parse"))
    wanders = [("a point region", "{region: [1, 1, 1.000000000001, 1.000000000001], speed: 0.3}", "region"),
               ("an inverted region", "{region: [3, 3, 2, 2], speed: 0.3}", "region"),
               ("a region outside", "{region: [2.6, 1.45, 9, 3.35], speed: 0.3}", "region"),
               ("a thin region", "{region: [2.6, 1.45, 2.65, 3.35], speed: 0.3}", "region"),
               ("speed 1e9", "{region: [2.6, 1.45, 3.8, 3.35], speed: 1.0e+9}", "speed"),
               ("speed 0", "{region: [2.6, 1.45, 3.8, 3.35], speed: 0}", "speed"),
               ("speed -1", "{region: [2.6, 1.45, 3.8, 3.35], speed: -1}", "speed"),
               ("speed NaN", "{region: [2.6, 1.45, 3.8, 3.35], speed: .nan}", "speed"),
               ("speed a string", "{region: [2.6, 1.45, 3.8, 3.35], speed: fast}", "speed"),
               ("speed 3.1", "{region: [2.6, 1.45, 3.8, 3.35], speed: 3.1}", "speed"),
               ("region of three", "{region: [2.6, 1.45, 3.8], speed: 0.3}", "region"),
               ("region NaN", "{region: [.nan, 1.45, 3.8, 3.35], speed: 0.3}", "region"),
               ("a key typo", "{region: [2.6, 1.45, 3.8, 3.35], sped: 0.3}", "sped"),
               ("no speed", "{region: [2.6, 1.45, 3.8, 3.35]}", "speed"),
               ("a list", "[1, 2]", "")]
    for name, value, fld in wanders:
        where = "movers[0].wander" + (f".{fld}" if fld else "")
        m.append((f"wander {name}", living_with(movers=CAT % value), where, "parse"))
    movers = [("shape unknown", "{name: x, shape: blob, r: 0.1, wander: {region: [1, 1, 2, 2], speed: 0.3}}",
               "movers[0].shape"),
              ("r -1", "{name: x, shape: disc, r: -1, wander: {region: [1, 1, 2, 2], speed: 0.3}}", "movers[0].r"),
              ("box w 0", "{name: x, shape: box, w: 0, h: 1, wander: {region: [1, 1, 2, 2], speed: 0.3}}",
               "movers[0].w"),
              ("no motion", "{name: x, shape: disc, r: 0.1}", "movers[0]"),
              ("both motions", "{name: x, shape: disc, r: 0.1, wander: {region: [1, 1, 2, 2], speed: 0.3}, "
               "path: {waypoints: [[1, 1], [2, 2]], speed: 0.5}}", "movers[0]"),
              ("one waypoint", "{name: x, shape: disc, r: 0.1, path: {waypoints: [[1, 1]], speed: 0.5}}",
               "movers[0].path.waypoints"),
              ("a waypoint outside", "{name: x, shape: disc, r: 0.1, path: {waypoints: [[1, 1], [9, 9]], speed: 0.5}}",
               "movers[0].path.waypoints[1]"),
              ("empty speeds", "{name: x, shape: disc, r: 0.1, path: {waypoints: [[1, 1], [2, 2]], speeds: []}}",
               "movers[0].path.speeds"),
              ("speeds miscounted", "{name: x, shape: disc, r: 0.1, path: {waypoints: [[1, 1], [2, 2], [1, 2]], "
               "speeds: [0.1, 0.2]}}", "movers[0].path"),
              ("mode zigzag", "{name: x, shape: disc, r: 0.1, path: {waypoints: [[1, 1], [2, 2]], speed: 0.5, "
               "mode: zigzag}}", "movers[0].path.mode"),
              ("path speed 1e9", "{name: x, shape: disc, r: 0.1, path: {waypoints: [[1, 1], [2, 2]], speed: 1.0e+9}}",
               "movers[0].path.speed"),
              ("standing path", "{name: x, shape: disc, r: 0.1, path: {waypoints: [[1, 1], [1, 1]], speed: 0.5}}",
               "movers[0].path"),
              ("name a list", "{name: [x], shape: disc, r: 0.1, wander: {region: [1, 1, 2, 2], speed: 0.3}}",
               "movers[0].name"),
              ("a key typo", "{name: x, shape: disc, r: 0.1, wandr: {region: [1, 1, 2, 2], speed: 0.3}}",
               "movers[0].wandr"),
              ("a string", "cat", "movers[0]"),
              ("parked on the start", "{name: x, shape: disc, r: 0.3, path: {waypoints: [[2.0, 0.6], [2.0, 0.61]], "
               "speed: 0.01}}", "movers"),
              ("a wander parked on the start", "{name: x, shape: disc, r: 0.3, wander: {region: [1.95, 0.55, 2.1, "
               "0.7], speed: 0.3}}", "movers[0].wander.region")]
    for name, value, fld in movers:
        m.append((f"mover {name}", living_with(movers=f"  - {value}\n"), fld, "fit" if "parked" in name else "parse"))
    m.append(("movers a mapping", living_with(movers="  cat: 1\n"), "movers", "parse"))
    displaced = [("name a list", "[chair_south]", "displaced[0].name"), ("no such group", "sofa", "displaced[0].name"),
                 ("name a number", "5", "displaced[0].name")]
    for name, value, fld in displaced:
        m.append((f"displaced {name}", living_with(displaced=f"  - {{name: {value}, max_shift: 0.1}}\n"), fld,
                  "parse"))
    for name, value, fld in (("max_shift -1", "{name: chair_south, max_shift: -1}", "displaced[0].max_shift"),
                             ("max_shift NaN", "{name: chair_south, max_shift: .nan}", "displaced[0].max_shift"),
                             ("max_rotate_deg 200", "{name: chair_south, max_rotate_deg: 200}",
                              "displaced[0].max_rotate_deg"),
                             ("a key typo", "{name: chair_south, max_shfit: 0.1}", "displaced[0].max_shfit"),
                             ("twice", "{name: chair_south}\n  - {name: chair_south}", "displaced[1].name")):
        m.append((f"displaced {name}", living_with(displaced=f"  - {value}\n"), fld, "parse"))
    m.append(("displaced a mapping", living_with(displaced="  chair_south: 1\n"), "displaced", "parse"))
    m.append(("a named obstacle's displace typo",
              LIVING.replace("{type: circle, x: 0.30, y: 0.30, r: 0.18}",
                             "{type: circle, x: 0.30, y: 0.30, r: 0.18, name: pot, displace: {max_shif: 1}}"),
              "obstacles[15].displace.max_shif", "parse"))
    m.append(("a named obstacle with an empty name",
              LIVING.replace("{type: circle, x: 0.30, y: 0.30, r: 0.18}", "{type: circle, x: 0.30, y: 0.30, r: 0.18, "
                             "name: ''}"), "obstacles[15].name", "parse"))
    m.append(("no free cell", without(EMPTY, "grid", "start") + GRID_FULL, "", "fit"))
    m.append(("no room in the furniture", without(EMPTY, "start") + "obstacles:\n  - {type: rect, x: 2, y: 2, w: 4, "
              "h: 4}\n", "", "fit"))
    return m


ROS_YAML = (MAPS / "ros" / "room.yaml").read_text().replace("image: room.pgm", f"image: {MAPS / 'ros' / 'room.pgm'}")


def ros_mutations() -> list[tuple[str, str, str]]:
    def put(key, value):
        lines = [ln for ln in ROS_YAML.splitlines() if not ln.startswith(f"{key}:")]
        return "\n".join(lines) + f"\n{key}: {value}\n"

    return [("key typo", ROS_YAML + "resolutoin: 0.05\n", "resolutoin"), ("resolution 0", put("resolution", "0"),
                                                                             "resolution"),
            ("resolution 1e-9", put("resolution", "1.0e-9"), ""), ("origin of two", put("origin", "[1, 2]"), "origin"),
            ("negate 2", put("negate", "2"), "negate"), ("mode unknown", put("mode", "fuzzy"), "mode"),
            ("thresholds crossed", put("occupied_thresh", "0.1"), "occupied_thresh"),
            ("image missing", put("image", "nothere.pgm"), ""), ("image a number", put("image", "5"), "image"),
            ("cell_size 0", put("cell_size", "0"), "cell_size"), ("start on a wall", put("start", "{x: 0, y: 0}"),
                                                                  "start")]


ROBOT_FIELDS = ("radius", "mass", "wheel_base", "max_wheel_speed", "max_wheel_accel", "traction_mu", "bumper_travel",
                "bumper_arc_deg", "bumper_centre_deg", "brush_radius", "range_max", "fan_range_max")
NOISE_FIELDS = ("wheel_speed_sigma", "slip_sigma", "odom_period_s", "range_sigma", "range_dropout", "bump_miss",
                "wheel_scale_left", "wheel_scale_right", "wheel_base_error", "carpet_drift", "gyro_sigma",
                "gyro_bias_sigma", "gyro_bias_walk", "dirt_miss", "dirt_false_alarm")
BAD_NUMBERS = (".nan", ".inf", "-.inf", "-1", "1.0e+300", "1.0e+400", "x", "true", "[1]", "{a: 1}")


def config_mutations() -> list[tuple[str, str, str, str]]:
    """(name, config YAML, field named, expectation)."""
    c = []
    for f in ROBOT_FIELDS:
        for v in BAD_NUMBERS:
            c.append((f"robot.{f} {v}", f"robot: {{{f}: {v}}}\n", f"robot.{f}", "refuse"))
        for v in ("0", "0.0001", "1000"):
            c.append((f"robot.{f} {v}", f"robot: {{{f}: {v}}}\n", f"robot.{f}", "either"))
    for v in ("[.nan, 0]", "[.inf]", "[]", "x", "[400]", "[" + ", ".join(["0.0"] * 2000) + "]", "[a]"):
        c.append((f"robot.fan_angles_deg {v[:12]}", f"robot: {{fan_angles_deg: {v}}}\n", "robot.fan_angles_deg",
                  "refuse"))
    c.append(("robot.fan_angles_deg [0]", "robot: {fan_angles_deg: [0]}\n", "", "either"))
    for v in ("0", "201", "1.5", "x", "-1", "100000", ".nan"):
        c.append((f"dirt.pixels_per_cell {v}", f"dirt: {{pixels_per_cell: {v}}}\n", "dirt.pixels_per_cell", "refuse"))
    c.append(("dirt.initial dusty", "dirt: {initial: dusty}\n", "dirt.initial", "refuse"))
    c.append(("dirt.initial 5", "dirt: {initial: 5}\n", "dirt.initial", "refuse"))
    for f in ("initial_fraction", "efficiency", "accumulate_per_s"):
        for v in (".nan", ".inf", "-0.1", "1.5", "x", "true"):
            c.append((f"dirt.{f} {v}", f"dirt: {{{f}: {v}}}\n", f"dirt.{f}", "refuse"))
        c.append((f"dirt.{f} 0.5", f"dirt: {{{f}: 0.5}}\n", "", "either"))
    for f in NOISE_FIELDS:
        for v in (".nan", ".inf", "x", "11", "-11", "true"):
            c.append((f"noise.{f} {v}", f"noise: {{{f}: {v}}}\n", f"noise.{f}", "refuse"))
        c.append((f"noise.{f} 0.01", f"noise: {{{f}: 0.01}}\n", "", "either"))
    for v in ("[.nan, 0, 0, 0]", "[1, 2]", "x", "[11, 0, 0, 0]", "[-1, 0, 0, 0]"):
        c.append((f"noise.odom_alpha {v}", f"noise: {{odom_alpha: {v}}}\n", "noise.odom_alpha", "refuse"))
    tops = [("the issue's dt 1, substeps 1", "{dt: 1, substeps: 1, control_hz: 1}", "substeps", "refuse"),
            ("dt 0", "{dt: 0}", "dt", "refuse"), ("dt -1", "{dt: -1}", "dt", "refuse"), ("dt NaN", "{dt: .nan}", "dt",
                                                                                          "refuse"),
            ("dt 2", "{dt: 2}", "dt", "refuse"), ("dt 1e-9", "{dt: 1.0e-9}", "substeps", "refuse"),
            ("substeps 0", "{substeps: 0}", "substeps", "refuse"), ("substeps 1.5", "{substeps: 1.5}", "substeps",
                                                                   "refuse"),
            ("substeps 1e5", "{substeps: 100000}", "substeps", "refuse"), ("control_hz 0", "{control_hz: 0}",
                                                                          "control_hz", "refuse"),
            ("control_hz 7", "{control_hz: 7}", "control_hz", "refuse"), ("control_hz inf", "{control_hz: .inf}",
                                                                          "control_hz", "refuse"),
            ("a 50 ms step", "{dt: 0.05, substeps: 1, control_hz: 20}", "substeps", "refuse"),
            ("a 50 ms step of two", "{dt: 0.1, substeps: 2, control_hz: 10}", "substeps", "refuse"),
            ("dt 1 with 30 substeps", "{dt: 1, substeps: 30, control_hz: 1}", "substeps", "refuse"),
            ("a fast robot", "{robot: {max_wheel_speed: 2}}", "substeps", "refuse"),
            ("a fast robot, fine steps", "{robot: {max_wheel_speed: 2}, substeps: 3}", "", "either"),
            ("dt 0.1 with 10 substeps", "{dt: 0.1, substeps: 10, control_hz: 10}", "", "either"),
            ("dt 1 with 59 substeps", "{dt: 1, substeps: 59, control_hz: 1}", "", "either"),
            ("unknown top key", "{dtt: 0.1}", "dtt", "refuse"), ("unknown robot key", "{robot: {radios: 1}}",
                                                                 "robot.radios", "refuse"),
            ("unknown dirt key", "{dirt: {pixel_per_cell: 3}}", "dirt.pixel_per_cell", "refuse"),
            ("unknown noise key", "{noise: {gyro_sigm: 1}}", "noise.gyro_sigm", "refuse"),
            ("robot a number", "{robot: 5}", "robot", "refuse"), ("dirt a list", "{dirt: [1]}", "dirt", "refuse"),
            ("a list", "[1, 2]", "", "refuse"), ("brush wider than the body", "{robot: {brush_radius: 0.3}}",
                                                 "robot.brush_radius", "refuse"),
            ("wheels wider than the body", "{robot: {wheel_base: 0.5}}", "robot.wheel_base", "refuse"),
            ("bumper centre past its arc", "{robot: {bumper_centre_deg: 100}}", "robot.bumper_centre_deg", "refuse")]
    for name, value, fld, expect in tops:
        c.append((name, f"{value}\n", fld, expect))
    return c


def meta_mutations() -> list[tuple[str, dict, str, str]]:
    """(name, changes to a transfer log's meta (None deletes), field named, who refuses: "both" or "agent")."""
    m = []
    for key, values in (("seed", ["x", [1], -1, 2**32, 1.5, True, None]),
                        ("steps", [1e12, -5, 0, "5", 10**5, True]), ("episodes", [0, -1, 10**6, "2", 2.5]),
                        ("sensing", ["sonar", "oracle", "ir", 5, None]), ("estimator", ["kalman", 5, ""]),
                        ("noise", ["loud", 5]), ("learn_online", ["yes", 1, None]),
                        ("agent", ["x", 5, [], {"type": "fixed"}, {"type": "grn"}, {"type": "tabular"}]),
                        ("agent.alpha", [2, -0.5, "x", True, None]), ("agent.lam", [float("1e309") if False else 9]),
                        ("agent.type", ["grn", 5, "q_table"])):
        for v in values:
            m.append((f"meta.{key} = {json.dumps(v)[:20]}", {key: v}, f"meta.{key.split('.')[0]}", "agent"))
    for key, values in (("map", [5, "", None, [], "nowhere.yaml"]), ("map_sha256", ["x", 5, "0" * 64]),
                        ("map_text", [5, "cell_size: 0.4\n", "x" * (200 * 1024)]), ("created", [5, [], None])):
        for v in values:
            # A log that holds its map's text replays whatever its map is called.
            who = "either" if v == "nowhere.yaml" else "both"
            m.append((f"meta.{key} = {json.dumps(v)[:20]}", {key: v}, "meta.created" if key == "created" else
                      "meta.map", who))
    for key in ("map", "seed", "agent", "sensing", "steps"):
        m.append((f"meta.{key} deleted", {key: "__DEL__"}, f"meta.{key}", "both" if key == "map" else "agent"))
    for name in ("sede", "extra", "mapp"):
        m.append((f"unknown meta key {name}", {name: 1}, f"meta.{name}", "agent"))
    m.append(("unknown agent key", {"agent.betta": 1}, "meta.agent.betta", "agent"))
    spec = [("radius 1e6", {"spec.radius": 1e6}), ("radius -1", {"spec.radius": -1}), ("radius x", {"spec.radius": "x"}),
            ("dt 0", {"spec.dt": 0}), ("dt 5", {"spec.dt": 5}), ("bumper_arc 10", {"spec.bumper_arc": 10}),
            ("brush wider than the body", {"spec.brush_radius": 0.5}), ("name empty", {"spec.name": ""}),
            ("has_gyro 1", {"spec.has_gyro": 1}), ("an unknown spec key", {"spec.wheels": 2}),
            ("rate 1e9", {"spec.rangers.0.rate_hz": 1e9}), ("range_max 1e9", {"spec.rangers.0.range_max": 1e9}),
            ("range_min above max", {"spec.rangers.0.range_min": 7.0}), ("sigma -1", {"spec.rangers.0.sigma": -1}),
            ("no beams", {"spec.rangers.0.angles": []}), ("a beam angle 100", {"spec.rangers.0.angles.0": 100}),
            ("a ranger's unknown key", {"spec.rangers.0.fov": 1}), ("rangers a mapping", {"spec.rangers": {"a": 1}}),
            ("dirt floor -1", {"spec.dirt_sensor_floor": -1}), ("spec a list", {"spec": [1]}),
            ("format other", {"format": "rosbag"}), ("version 2", {"version": 2}), ("version x", {"version": "x"}),
            ("spec deleted", {"spec": "__DEL__"})]
    for name, change in spec:
        first = next(iter(change))
        m.append((f"meta {name}", change, "meta." + first.split(".")[0] if first != "spec" else "meta.spec", "both"))
    return m


def set_path(doc, dotted: str, value):
    parts = dotted.split(".")
    for p in parts[:-1]:
        doc = doc[int(p)] if isinstance(doc, list) else doc[p]
    last = parts[-1]
    if value == "__DEL__":
        del doc[last]
    elif isinstance(doc, list):
        doc[int(last)] = value
    else:
        doc[last] = value


def write_npz(path: Path, arrays: dict, meta: dict | None = None) -> None:
    members = dict(arrays)
    if meta is not None:
        members["meta"] = __import__("numpy").frombuffer(json.dumps(meta).encode(), dtype="uint8")
    __import__("numpy").savez_compressed(path, **members)


def patched_zip(data: bytes, *, method: int | None = None, encrypted: bool = False) -> bytes:
    """A zip's first member claiming compression ``method`` or encryption, in its local and central headers."""
    data = bytearray(data)
    central = data.find(b"PK\x01\x02")
    for flags_at, method_at in ((6, 8), (central + 8, central + 10)):
        if method is not None:
            struct.pack_into("<H", data, method_at, method)
        if encrypted:
            struct.pack_into("<H", data, flags_at, struct.unpack_from("<H", data, flags_at)[0] | 1)
    return bytes(data)


def archive_damage(good: bytes) -> list[tuple[str, bytes, str]]:
    """(name, bytes, words the error must hold) for a damaged .npz made from ``good``."""
    out = [("compression method 99", patched_zip(good, method=99), "compression method 99"),
           ("compression method 12 (bzip2)", patched_zip(good, method=12), "compression method 12"),
           ("an encrypted member", patched_zip(good, encrypted=True), "encrypted"),
           ("empty", b"", "empty"), ("not a zip", b"Q: not an archive\n" * 10, "not a .npz"),
           ("cut in half", good[:len(good) // 2], ""), ("cut to its first bytes", good[:30], ""),
           ("random bytes", random.Random(7).randbytes(3000), "")]
    for share in (0.1, 0.5, 0.9):
        flipped = bytearray(good)
        k = int(share * len(good))
        if flipped:
            flipped[k] ^= 0xFF
        out.append((f"a byte flipped {int(100 * share)} % in", bytes(flipped), ""))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("Q.npy", good[:10])
        z.writestr("evil.pkl", b"cos\nsystem\n(S'echo hi'\ntR.")
    out.append(("a pickle member", buf.getvalue(), "evil.pkl"))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z, z.open("Q.npy", "w") as fp:
        __import__("numpy").lib.format.write_array_header_2_0(fp, {"descr": "<f8", "fortran_order": False,
                                                                   "shape": (10**10,)})
    out.append(("a header of 80 GB", buf.getvalue(), "limit"))
    return out


def checkpoint_mutations() -> list[tuple[str, Callable, str]]:
    """(name, edit of a checkpoint's state, field named): each resumed with its digest recomputed by hand."""
    def run0(**kw):
        return lambda s: s["runs"][0].update(**kw)

    def rng(**kw):
        return lambda s: s["runs"][0]["rng"].update(**kw)

    def inner(**kw):
        return lambda s: s["runs"][0]["rng"]["state"].update(**kw)

    def hist(**kw):
        return lambda s: s["runs"][0]["history"][0].update(**kw)

    def params(**kw):
        return lambda s: s["runs"][0]["params"].update(**kw)

    return [
        ("rng state negative", inner(state=-5), "runs[0].rng.state.state"),
        ("rng state 2^129", inner(state=2**129), "runs[0].rng.state.state"),
        ("rng inc a string", inner(inc="x"), "runs[0].rng.state.inc"),
        ("rng state a float", inner(state=1.5), "runs[0].rng.state.state"),
        ("rng of MT19937", rng(bit_generator="MT19937"), "runs[0].rng.bit_generator"),
        ("rng has_uint32 2", rng(has_uint32=2), "runs[0].rng.has_uint32"),
        ("rng uinteger -1", rng(uinteger=-1), "runs[0].rng.uinteger"),
        ("rng uinteger 2^40", rng(uinteger=2**40), "runs[0].rng.uinteger"),
        ("rng a string", run0(rng="x"), "runs[0].rng"),
        ("rng an unknown key", rng(seed=1), "runs[0].rng.seed"),
        ("history of strings", run0(history=["a", "b"]), "runs[0].history[0]"),
        ("history too short", run0(history=[]), "runs[0].history"),
        ("history a mapping", run0(history={"a": 1}), "runs[0].history"),
        ("history best a string", hist(best="x"), "runs[0].history[0].best"),
        ("history best_size 10^6", hist(best_size=10**6), "runs[0].history[0].best_size"),
        ("history generation 7", hist(generation=7), "runs[0].history[0].generation"),
        ("history unknown column", hist(median=1), "runs[0].history[0].median"),
        ("history a row missing a column", lambda s: s["runs"][0]["history"][0].pop("mean"),
         "runs[0].history[0].mean"),
        ('"config": "x"', lambda s: s.update(config="x"), "config"),
        ('"config": []', lambda s: s.update(config=[]), "config"),
        ("config of another seed", lambda s: s["config"].update(seed=99), "--resume"),
        ("started a number", lambda s: s.update(started=5), "started"),
        ("runs a mapping", lambda s: s.update(runs={"a": 1}), "runs"),
        ("a run a string", lambda s: s["runs"].__setitem__(0, "x"), "runs[0]"),
        ("params max_proteins 10^6", params(max_proteins=10**6), "runs[0].params"),
        ("params population 10^6", params(population=10**6), "runs[0].params"),
        ("params a string", run0(params="x"), "runs[0].params"),
        ("params p_add NaN-like string", params(p_add="NaN"), "runs[0].params"),
        ("params missing a key", lambda s: s["runs"][0]["params"].pop("tournament"), "runs[0].params"),
        ("generation 10^9", run0(generation=10**9), "runs[0].generation"),
        ("generation a string", run0(generation="2"), "runs[0].generation"),
        ("generation true", run0(generation=True), "runs[0].generation"),
        ("population cut", lambda s: s["runs"][0]["population"].pop(), "runs[0].population"),
        ("population of strings", lambda s: s["runs"][0].update(population=["x"] * 4), "runs[0].population[0]"),
        ("a genome of 1000 proteins", lambda s: s["runs"][0]["population"][0].update(
            proteins=(s["runs"][0]["population"][0]["proteins"] * 1000)[:1000]), "runs[0].population[0]"),
        ("a genome's beta a string", lambda s: s["runs"][0]["population"][0].update(beta="x"),
         "runs[0].population[0]"),
        ("fitness of strings", run0(fitness=["x"] * 4), "runs[0].fitness"),
        ("fitness cut", lambda s: s["runs"][0]["fitness"].pop(), "runs[0].fitness"),
        ("fitness null after a generation", run0(fitness=None), "runs[0].fitness"),
        ("filter_draws a string", run0(filter_draws="x"), "runs[0].filter_draws"),
        ("filter_draws 10^9", run0(filter_draws=10**9), "runs[0].filter_draws"),
        ("filter_passed above draws", run0(filter_passed=10**8), "runs[0].filter_passed"),
        ("an unknown run key", run0(sede=1), "runs[0].sede"),
        ("a run key missing", lambda s: s["runs"][0].pop("rng"), "runs[0].rng"),
        ("an unknown top key", lambda s: s.update(extra=1), "checkpoint.json"),
    ]


def cache_damage() -> list[tuple[str, Callable]]:
    """(name, damage to a table2 sweep cache's rows, key kept): each must be recomputed, not trusted."""
    return [("a row missing", lambda rows: rows.pop()), ("a score missing", lambda rows: rows[3].pop("train_score")),
            ("a score a string", lambda rows: rows[0].update(train_score="x")),
            ("a triple changed", lambda rows: rows[1].update(alpha=0.7)), ("rows reversed", lambda rows: rows.reverse()),
            ("a row a string", lambda rows: rows.__setitem__(2, "x")), ("a seed true", lambda rows: rows[0].update(
                seed=True)), ("an extra column", lambda rows: rows[4].update(extra=1)),
            ("rows a mapping", None), ("a score null", lambda rows: rows[5].update(test_score=None))]


STARTS = [("outside the grid", "10,10;0,0", "--starts"), ("negative", "-1,0;0,0", "--starts"),
          ("huge", "99999999999999999999,1;0,0", "--starts"), ("letters", "a,b;0,0", "--starts"),
          ("one number", "1;0,0", "--starts"), ("three numbers", "1,2,3;0,0", "--starts"), ("empty", "", "--starts"),
          ("only a separator", ";", "--starts"), ("the same cell twice", "5,5;5,5", "--starts"),
          ("an obstructed cell", "0,4;5,5", "--starts"), ("another obstructed cell", "5,5;2,0", "--starts"),
          ("a cell of a single robot, obstructed", "0,4", "--starts"),
          ("more cells than robots", "5,5;6,6;7,7", "--starts"), ("spaces", " 5 , 5 ; 6 , 6 ", ""),
          ("a float", "5.5,5;6,6", "--starts")]


SCHEDULERS = [("a gopher URL", "gopher://x", "--scheduler"), ("colons only", "::::", "--scheduler"),
              ("port 0", "tcp://host:0", "--scheduler"), ("port 99999", "tcp://host:99999", "--scheduler"),
              ("websockets", "ws://h:1", "--scheduler"), ("in-process", "inproc://x", "--scheduler"),
              ("a space in the host", "tcp://ho st:1", "--scheduler"), ("a bad IPv6", "tcp://[zz]:1", "--scheduler"),
              ("a service that answers HTTP", "{http}", "--scheduler"),
              ("a service that greets as SSH", "{ssh}", "--scheduler"),
              ("a service that sends junk frames", "{junk}", "--scheduler"),
              ("a closed port", "{closed}", "--scheduler"),
              ("an address nothing answers", "tcp://10.255.255.1:8786", "--scheduler"),
              ("a host that does not resolve", "tcp://no-such-host.invalid:8786", "--scheduler")]

GENOMES = [("empty", b"", ""), ("not JSON", b"{beta: 1", "malformed JSON"),
           ("beta NaN", b'{"beta": NaN, "delta": 1, "proteins": []}', "beta"),
           ("beta a string", None, "beta"), ("10000 proteins", None, "more than the 200"),
           ("no delta", None, "delta"), ("nested deep", b'{"beta": ' + b"[" * 5000 + b"]" * 5000 + b"}", "nested"),
           ("a duplicate key", None, "duplicate key"), ("Latin-1", b'{"beta": 1.0, "name": "\xe9"}', "UTF-8"),
           ("a list", b"[1, 2]", ""), ("a protein's type unknown", None, "")]


def genome_bytes(name: str, data: bytes | None) -> bytes:
    if data is not None:
        return data
    good = json.loads(GENOME.read_text())
    if name == "beta a string":
        good["beta"] = "x"
    elif name == "10000 proteins":
        good["proteins"] = good["proteins"][:7] + [{"id": 1, "enh": 2, "inh": 3, "type": "regulatory"}] * 10_000
    elif name == "no delta":
        del good["delta"]
    elif name == "a duplicate key":
        return GENOME.read_text().replace("{", '{"beta": 1.0, ', 1).encode()
    elif name == "a protein's type unknown":
        good["proteins"][8]["type"] = "magic"
    return json.dumps(good).encode()


STUDY_ARGV = ["study", "--rooms", "empty_room", "--controllers", "bounce,fixed", "--seeds", "1", "--seconds", "1",
              "--no-videos", "--bootstrap", "10", "--episodes", "2", "--steps", "5", "--workers", "1", "--quiet"]
"""A study small enough to finish in seconds: one room, a classic controller and an agent, one seed, 1 s runs."""

STUDY_FLAGS = [  # (name, flag, value, words the line must hold)
    ("a room that is no file", "--rooms", "nowhere", "nowhere"), ("a room listed twice", "--rooms",
                                                                   "empty_room,empty_room", "--rooms"),
    ("rooms empty", "--rooms", ",", "--rooms"), ("a room whose start is on a wall", "--rooms", "late.yaml",
                                                  "late.yaml"),
    ("a room with a mover of a point region", "--rooms", "point.yaml", "point.yaml"),
    ("a controller unknown", "--controllers", "bounce,nope", "--controllers"),
    ("a controller listed twice", "--controllers", "bounce,bounce", "--controllers"),
    ("seeds 0", "--seeds", "0", "--seeds"), ("seeds 10^6", "--seeds", "1000000", "--seeds"),
    ("seeds x", "--seeds", "x", "--seeds"), ("first seed past the top", "--first-seed", "4294967296", "--first-seed"),
    ("first seed -1", "--first-seed", "-1", "--first-seed"), ("sensing sonar", "--sensing", "sonar", "--sensing"),
    ("sensing twice", "--sensing", "lidar,lidar", "--sensing"), ("robots 3", "--robots", "3", "--robots"),
    ("robots 0", "--robots", "0", "--robots"), ("robots 5", "--robots", "5", "--robots"),
    ("robots x", "--robots", "x", "--robots"), ("noise loud", "--noise", "loud", "--noise"),
    ("estimator kalman", "--estimator", "kalman", "--estimator"), ("estimator empty", "--estimator", "",
                                                                    "--estimator"),
    ("time factor 0", "--time-factor", "0", "--time-factor"), ("time factor NaN", "--time-factor", "nan",
                                                                "--time-factor"),
    ("time factor inf", "--time-factor", "inf", "--time-factor"), ("time factor 51", "--time-factor", "51",
                                                                    "--time-factor"),
    ("seconds 0.5", "--seconds", "0.5", "--seconds"), ("seconds 1e9", "--seconds", "1e9", "--seconds"),
    ("seconds NaN", "--seconds", "nan", "--seconds"), ("episodes 0", "--episodes", "0", "--episodes"),
    ("steps 0", "--steps", "0", "--steps"), ("steps 1e12", "--steps", "1e12", "--steps"),
    ("bootstrap 0", "--bootstrap", "0", "--bootstrap"), ("bootstrap 1e9", "--bootstrap", "1000000000", "--bootstrap"),
    ("compare a controller not in the study", "--compare", "bounce:spiral", "--compare"),
    ("compare a controller with itself", "--compare", "bounce:bounce", "--compare"),
    ("compare without a colon", "--compare", "bounce", "--compare"),
    ("metrics unknown", "--metrics", "speed", "--metrics"), ("seed -1", "--seed", "-1", "--seed"),
    ("workers 0", "--workers", "0", "--workers"), ("scheduler garbage", "--scheduler", "::::", "--scheduler"),
    ("scheduler a closed port", "--scheduler", "{closed}", "--scheduler"),
    ("scheduler a service that answers HTTP", "--scheduler", "{http}", "--scheduler"),
]


def study_edits() -> list[tuple[str, str, Callable, str]]:
    """(name, file of a stopped study's folder, edit of its JSON (or a callable on the file's bytes), field named):
    each resumed with ``--resume``."""
    def cfg(**kw):
        return lambda d: d["config"].update(**kw)

    def top(**kw):
        return lambda d: d.update(**kw)

    def rec(**kw):
        return lambda d: d["record"]["curve"].update(**kw)

    def summary(**kw):
        return lambda d: d["record"].update(**kw)

    def run(**kw):
        return lambda d: d.update(**kw)

    def drop(key):
        return lambda d: d.pop(key)

    meta = [("not JSON", None, b"{format: 1"), ("a list", lambda d: d.clear() or None, b"[1, 2]"),
            ("format other", top(format="discretizer-study/0"), "format"), ("version other", top(version="0.0.1"),
                                                                           "version"),
            ("config missing", drop("config"), "config"), ("config a string", top(config="x"), "config"),
            ("config a list", top(config=[1]), "config"), ("config an unknown key", cfg(roms=["empty_room"]), "config"),
            ("config.rooms a number", cfg(rooms=5), "rooms"), ("config.rooms of numbers", cfg(rooms=[5]), "rooms"),
            ("config.rooms a file that is gone", cfg(rooms=["gone.yaml"]), "rooms"),
            ("config.seeds a string", cfg(seeds="x"), "seeds"), ("config.seeds 10^9", cfg(seeds=10**9), "seeds"),
            ("config.seeds true", cfg(seeds=True), "seeds"), ("config.time_factor a string", cfg(time_factor="x"),
                                                              "time_factor"),
            ("config.seconds a string", cfg(seconds="x"), "seconds"), ("config.noise a list", cfg(noise=[]), "noise"),
            ("config.noise unknown", cfg(noise="loud"), "noise"), ("config.controllers unknown",
                                                                   cfg(controllers=["nope"]), "controllers"),
            ("config.controllers a string", cfg(controllers="bounce"), "controllers"),
            ("config.robots of strings", cfg(robots=["1"]), "robots"), ("config.videos a string", cfg(videos="no"),
                                                                        "videos"),
            ("config.bootstrap NaN-like string", cfg(bootstrap="NaN"), "bootstrap"),
            ("config.episodes a float", cfg(episodes=2.5), "episodes"), ("config.compare a number", cfg(compare=5),
                                                                         "compare"),
            ("config.metrics of numbers", cfg(metrics=[1]), "metrics"),
            ("digest of another config", top(digest="0" * 16), "digest"),
            ("runs a string", top(runs="x"), "runs"), ("rooms a list", top(rooms=[1]), "rooms")]
    runs = [("not JSON", None, b"{index: 0"), ("a list", None, b"[0]"), ("index a string", run(index="0"), "index"),
            ("index out of the plan", run(index=99), "index"), ("key of another run", run(key="x"), "key"),
            ("record a string", run(record="x"), "record"), ("record missing", drop("record"), "record"),
            ("record.t a string", rec(t="x"), "record"), ("record.floor of strings", rec(floor=["x", "y"]), "record"),
            ("record.floor cut", lambda d: d["record"]["curve"]["floor"].pop(), "record"),
            ("record.floor NaN", rec(floor=[float("nan")] * 2), "record"),
            ("record.bumps missing", lambda d: d["record"]["curve"].pop("bumps"), "record"),
            ("record's curve a list", summary(curve=[1]), "record"), ("record's floor a string", summary(floor="x"),
                                                                      "record.floor"),
            ("record's time to 90 % a string", summary(time_to_90_s="x"), "record.time_to_90_s"),
            ("record's auc missing", lambda d: d["record"].pop("auc"), "record.auc"),
            ("record.distance_m empty", rec(distance_m=[]), "record"),
            ("cells a string", run(cells="x"), "cells"), ("cells missing", drop("cells"), "cells"),
            ("cells 5", run(cells=5), "cells"), ("primitives a string", run(primitives="x"), "primitives"),
            ("agent a number", run(agent=5), "agent"), ("agent of another run", run(agent="x"), "agent"),
            ("an unknown key", run(extra=1), "extra"), ("wall_s a string", run(wall_s="x"), "wall_s"),
            ("cpu_s a list", run(cpu_s=[1]), "cpu_s")]
    agent = [("empty", None, b""), ("not a zip", None, b"not an archive\n" * 20)]
    out = [(f"study.json: {n}", "study.json", e, f) for n, e, f in meta]
    out += [(f"a finished run: {n}", "runs/00000.json", e, f) for n, e, f in runs]
    out += [(f"a trained agent: {n}", "AGENT", e, f) for n, e, f in agent]
    return out


def _study_files(target: str, edit, raw: bytes | None):
    def make(folder: Path):
        study = folder / "st"
        shutil.copytree(BASES["study"], study)
        (study / "runs" / "00001.json").unlink()  # a stopped study: one run left to do
        path = study / target if target != "AGENT" else next((study / "agents").glob("*.npz"))
        if raw is not None:
            path.write_bytes(raw)
        else:
            data = json.loads(path.read_text())
            edit(data)
            path.write_text(json.dumps(data))
    return make


BAD_FLAG_VALUES = ("nan", "inf", "1e999", "x", "1e12", "")
R30 = str(MAPS / "room30_a.yaml")
FURN = str(MAPS / "furnished.yaml")
FIXED = ["--alpha", "1", "--gamma", "0.1", "--lam", "1"]
BASE_ARGV = {
    "neuromod train": ["train", "--obstacles", "3", *FIXED, "--out", "out"],
    "neuromod sweep": ["sweep", "--obstacles", "0", "--seeds", "1", "--values", "0.5", "--quiet", "--out", "out"],
    "neuromod choices": ["choices", "--seeds", "1", "--quiet", "--out", "out"],
    "neuromod multi": ["multi", "--obstacles", "3", *FIXED, "--out", "out"],
    "neuromod evolve": ["evolve", "--obstacles", "0", "--runs", "1", "--population", "4", "--generations", "1",
                        "--quiet", "--out", "out"],
    "neuromod table2": ["table2", "--quick", "--quiet", "--out", "out"],
    "neuromod train-grn": ["train-grn", "--genome", str(GENOME), "--obstacles", "0", "--out", "out"],
    "neuromod ablation": ["ablation", "--genome", str(GENOME), "--obstacles", "0", "--seeds", "1", "--quiet",
                          "--out", "out"],
    "robotsim run": ["run", "--map", FURN, "--controller", "bounce", "--seconds", "5", "--out", "out"],
    "robotsim render": ["render", "--map", FURN, "--controller", "bounce", "--seconds", "5", "--size", "64",
                        "--out", "v.mp4"],
    "robotsim bench": ["bench", "--seconds", "1", "--frames", "2", "--repeats", "1"],
    "robotsim drift": ["drift", "--runs", "1"],
    "discretizer transfer": ["transfer", "--map", R30, *FIXED, "--episodes", "2", "--steps", "5", "--controllers",
                             "none", "--out", "out"],
    "discretizer demo": ["demo", "--episodes", "2", "--steps", "5", "--controllers", "none", "--out", "out"],
    "discretizer transfer-table": ["transfer-table", "--maps", R30, "--noises", "none", "--sensings", "oracle",
                                   "--episodes", "2", "--steps", "5", "--quiet", "--out", "out"],
    "discretizer kidnap-table": ["kidnap-table", "--maps", R30, "--trials", "1", "--steps", "5", "--kidnap-at", "2",
                                 "--within", "3", "--quiet", "--out", "out"],
    "discretizer replay": ["replay", "--log", "log.npz", "--out", "out"],
    "discretizer bench": ["bench", "--repeats", "1", "--seconds", "1"],
    "neuromod nearest-dirt": ["nearest-dirt", "--genome", str(GENOME), "--obstacles", "0", "--seeds", "1",
                              "--selection-seeds", "1", "--bootstrap", "10", "--episodes", "2", "--steps", "5",
                              "--workers", "1", "--quiet", "--out", "out"],
    "neuromod bench": ["bench", "--quick"],
    "discretizer bag": ["bag", "--log", "log.npz", "--out", "newbag"],
    "discretizer replay --bag": ["replay", "--bag", "bag", "--map", R30, "--out", "out"],
    "discretizer transfer --record-bag": ["transfer", "--map", R30, *FIXED, "--episodes", "2", "--steps", "5",
                                          "--controllers", "none", "--record-bag", "newbag", "--out", "out"],
}
NUMERIC_FLAGS = {
    "neuromod train": ["--episodes", "--steps", "--epsilon", "--q-init", "--dirt", "--trace-floor", "--seed",
                       "--map-seed", "--alpha", "--gamma", "--lam", "--obstacles", "--regrowth", "--mover-speed",
                       "--change-every", "--movers", "--displace"],
    "neuromod sweep": ["--seeds", "--first-seed", "--workers", "--episodes", "--steps"],
    "neuromod choices": ["--seeds", "--workers", "--episodes"],
    "neuromod multi": ["--robots", "--episodes", "--steps", "--alpha", "--seed"],
    "neuromod evolve": ["--runs", "--population", "--generations", "--tasks-per-eval", "--workers", "--seed"],
    "neuromod table2": ["--runs", "--population", "--generations", "--seed", "--workers"],
    "neuromod train-grn": ["--episodes", "--steps", "--seed"],
    "neuromod ablation": ["--seeds", "--bootstrap", "--selection-seeds", "--workers", "--first-seed"],
    "robotsim run": ["--seconds", "--seed", "--dirt-fraction", "--accumulate"],
    "robotsim render": ["--speedup", "--fps", "--size", "--seconds"],
    "robotsim bench": ["--seconds", "--frames", "--repeats"],
    "robotsim drift": ["--side", "--runs", "--seed"],
    "discretizer transfer": ["--episodes", "--steps", "--seed", "--speedup", "--kidnap-at", "--alpha"],
    "discretizer demo": ["--episodes", "--steps", "--speedup", "--seed"],
    "discretizer transfer-table": ["--episodes", "--steps", "--seed", "--robots"],
    "discretizer kidnap-table": ["--trials", "--steps", "--kidnap-at", "--within"],
    "discretizer bench": ["--repeats", "--seconds"],
    "neuromod nearest-dirt": ["--seeds", "--first-seed", "--selection-seeds", "--first-selection-seed", "--seed",
                              "--bootstrap", "--episodes", "--steps", "--epsilon", "--q-init", "--dirt",
                              "--trace-floor", "--regrowth", "--movers", "--mover-speed", "--displace",
                              "--change-every", "--robots", "--workers"],
    "discretizer replay --bag": ["--robot-radius", "--wheel-radius", "--seed"],
    "discretizer bag": ["--seed"],
}
ZERO_FLAGS = {  # flags where 0 (or -1) is absurd: (entry, flag, value)
    "neuromod nearest-dirt": [("--seeds", "0"), ("--selection-seeds", "0"), ("--bootstrap", "0"), ("--robots", "0"),
                              ("--robots", "5"), ("--episodes", "0"), ("--steps", "0"), ("--workers", "0"),
                              ("--seed", "-1"), ("--obstacles", ""), ("--obstacles", "100"), ("--obstacles", "-1"),
                              ("--obstacles", "0,0"), ("--placement", "nowhere"), ("--scenarios", "x")],
    "discretizer replay --bag": [("--robot-radius", "0"), ("--robot-radius", "-1"), ("--wheel-radius", "0"),
                                 ("--seed", "-1"), ("--start", "x"), ("--start", "1,2"), ("--start", "nan,0,0"),
                                 ("--start", "1e9,0,0"), ("--start", "100,100,0"), ("--start", "1,1,inf"),
                                 ("--estimator", "kalman")],
    "discretizer bag": [("--seed", "-1"), ("--storage", "zip"), ("--estimator", "kalman"), ("--storage", "")],
    "discretizer transfer --record-bag": [("--bag-storage", "zip"), ("--bag-storage", ""), ("--record-bag", ""),
                                          ("--robots", "2")],
    "neuromod bench": [("--json", "x"), ("--repeats", "3"), ("--quick", "1")],
}
OUT_FLAGS = [  # (entry, flag, kind: dir or file, the file it writes in a folder)
    ("neuromod train", "--out", "dir", "result.json"), ("neuromod sweep", "--out", "dir", "sweep.csv"),
    ("neuromod choices", "--out", "dir", "choices.json"), ("neuromod multi", "--out", "dir", "result.json"),
    ("neuromod evolve", "--out", "dir", "checkpoint.json"), ("neuromod table2", "--out", "dir", "table2.md"),
    ("neuromod train-grn", "--out", "dir", "result.json"), ("neuromod ablation", "--out", "dir", "ablation.json"),
    ("robotsim run", "--out", "dir", "result.json"), ("robotsim render", "--out", "file", "v.mp4"),
    ("discretizer transfer", "--out", "dir", "result.json"), ("discretizer transfer", "--video", "file", "v.mp4"),
    ("discretizer transfer", "--record", "file", "log.npz"), ("discretizer demo", "--out", "dir", "result.json"),
    ("discretizer transfer-table", "--out", "dir", "table.md"), ("discretizer kidnap-table", "--out", "dir",
                                                                 "kidnap.md"),
    ("discretizer replay", "--out", "dir", "replay.json"),
    ("neuromod nearest-dirt", "--out", "dir", "nearest_dirt.csv"),
    ("discretizer bag", "--out", "bag", "metadata.yaml"), ("discretizer replay --bag", "--out", "dir", "replay.json"),
    ("discretizer transfer --record-bag", "--record-bag", "bag", "metadata.yaml"),
]
"""(entry, flag, kind: a folder, a file, or a bag folder (which must not exist yet), the file it writes there)"""


def with_flag(argv: list[str], flag: str, value: str) -> list[str]:
    """``argv`` with ``flag`` set to ``value`` (replaced if present, else added)."""
    out = list(argv)
    if flag in out:
        out[out.index(flag) + 1] = value
    else:
        out += [flag, value]
    return out


BASES: dict = {}
"""What the cases are made from, prepared once by :func:`prepare_bases`: a recorded log, a stopped evolution's
checkpoint, a Q-table, a table2 sweep cache, local services for the scheduler cases."""

PHYSICS_ENTRIES = {  # entry -> argv for a room file "m.yaml" (a robot is put in the room)
    "robotsim run": ["run", "--map", "m.yaml", "--controller", "bounce", "--seconds", "5", "--out", "out"],
    "robotsim render": ["render", "--map", "m.yaml", "--controller", "bounce", "--seconds", "5", "--size", "64",
                        "--out", "v.mp4"],
    "discretizer transfer": ["transfer", "--map", "m.yaml", *FIXED, "--episodes", "2", "--steps", "5",
                             "--controllers", "none", "--out", "out"],
    "discretizer kidnap-table": ["kidnap-table", "--maps", "m.yaml", "--trials", "1", "--steps", "5", "--kidnap-at",
                                 "2", "--within", "3", "--quiet", "--out", "out"],
    "discretizer transfer-table": ["transfer-table", "--maps", "m.yaml", "--noises", "none", "--sensings", "oracle",
                                   "--episodes", "2", "--steps", "5", "--quiet", "--out", "out"],
}
PARSE_ONLY_ENTRIES = {  # entries that read the room but put no robot in it
    "discretizer demo": ["demo", "--map", "m.yaml", "--episodes", "2", "--steps", "5", "--controllers", "none",
                         "--out", "out"],
    "robotsim drift": ["drift", "--map", "m.yaml", "--runs", "1"],
}


def _log_files(change: dict):
    def make(folder: Path):
        meta = json.loads(json.dumps(BASES["meta"]))
        for key, value in change.items():
            set_path(meta, key, value)
        write_npz(folder / "log.npz", BASES["arrays"], meta)
    return make


def _checkpoint_files(edit: Callable):
    def make(folder: Path):
        from neuromod.evolve_run import content_digest

        state = json.loads(json.dumps(BASES["checkpoint"]))
        edit(state)
        content = {k: v for k, v in state.items() if k != "digest"}
        try:
            state["digest"] = content_digest(content)
        except (TypeError, ValueError):
            pass
        (folder / "evo").mkdir()
        (folder / "evo" / "checkpoint.json").write_text(json.dumps(state))
    return make


def _cache_case(damage):
    def call(folder: Path) -> int:
        from neuromod.parallel import InlineExecutor
        from neuromod.table2 import Budget, _rl_rows

        world, cfg, budget = BASES["cache_setting"]
        cache = folder / "sweep.json"
        good = json.loads(json.dumps(BASES["cache"]))
        data = json.loads(json.dumps(good))
        if damage is None:
            data["rows"] = {"a": 1}
        else:
            damage(data["rows"])
        cache.write_text(json.dumps(data))
        rows = _rl_rows(world, [0, 1], Budget(**budget), cfg, InlineExecutor(), False, cache)
        if rows != good["rows"] or json.loads(cache.read_text()) != good:
            print("error: the damaged cache was trusted", file=sys.stderr)
            return 1
        cache.unlink()
        return 0
    return call


def _preset_case(change: dict | None, name: str = "demo"):
    """The demo preset with ``change``, validated and made ready as ``discretizer demo`` would: the refusal is one
    InputError line (printed as the command line prints it)."""
    def call(folder: Path) -> int:
        from dataclasses import replace

        from basekit.errors import InputError
        from discretizer.prepare import PrepareCache
        from discretizer.transfer_config import preset

        try:
            config = replace(preset(name), **(change or {}))
            config.resolved().validate()
            PrepareCache().setting(config.map)
            config.agent_spec()
            config.load_q_table()
        except InputError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        return 0
    return call


def _links(folder: Path) -> None:
    os.symlink("loop_b", folder / "loop_a")
    os.symlink("loop_a", folder / "loop_b")
    os.symlink("nowhere", folder / "dangling")
    (folder / "afile").write_text("x")


def _immutable(name: str):
    def make(folder: Path):
        target = folder / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text("{}")
        if subprocess.run(["chattr", "+i", str(target)], capture_output=True).returncode != 0:
            raise RuntimeError("chattr +i is not permitted here")
    return make


def _good_bag(folder: Path) -> None:
    shutil.copytree(BASES["bag"], folder / "bag")


def _needs(entry: str) -> dict:
    """The inputs ``entry``'s base command line reads (made in the case's folder)."""
    return {"discretizer bag": {"log.npz": _log_files({})}, "discretizer replay --bag": {"bag": _good_bag}}.get(
        entry, {})


BAG_VARIANTS = [  # (synthetic bag, the topic the error names, or "")
    ("/scan of std_msgs/String", "/scan"), ("no scan", "/scan"), ("no odometry", "/odom"),
    ("one odometry message", "/odom"), ("odometry of one stamp", ""), ("odometry of NaN poses", "/odom"),
    ("scans of no beams", "/scan"), ("range_min above range_max", "/scan"), ("/imu of LaserScan", "/imu"),
    ("/tf_static in a loop", "/tf_static"), ("a laser tilted", "/tf_static"), ("a scan of 100000 beams", "/scan")]


def synthetic_bag(path: Path, variant: str, ticks: int = 20) -> None:
    """A small bag of another robot (scans, odometry, its laser's mount; no meta), spoilt as ``variant`` says."""
    import numpy as np

    from robotsim.interface import RangeSensorSpec
    from robotsim.ros_bag import FRAMES, LASER_SCAN, ODOMETRY, STRING, TF, BagWriter

    w = BagWriter(path)
    m = w.msgs
    beams = 100_000 if "100000" in variant else 90
    ranger = RangeSensorSpec(name="lidar", angles=tuple(np.linspace(-np.pi, np.pi, beams, endpoint=False)),
                             range_min=0.05, range_max=6.0, rate_hz=5.0, sigma=0.01)
    for k in range(ticks):
        ns = 10**9 + k * 10**8
        if variant != "no odometry" and not (variant == "one odometry message" and k):
            x = float("nan") if "NaN" in variant else 1.0 + 0.01 * k
            w.add("/odom", ODOMETRY, ns, m.odometry(10**9 if "one stamp" in variant else ns, FRAMES, x, 1.0, 0.0,
                                                    0.1, 0.0))
        if k % 2:
            continue
        if variant == "/scan of std_msgs/String":
            w.add("/scan", STRING, ns, m.scalar(STRING, "x"))
        elif variant != "no scan":
            scan = m.laser_scan(ns, FRAMES.laser, ranger, np.full(0 if "no beams" in variant else beams, 1.5,
                                                                  dtype=np.float32))
            if "range_min" in variant:
                scan.range_min = 9.0
            w.add("/scan", LASER_SCAN, ns, scan)
        if variant == "/imu of LaserScan":
            w.add("/imu", LASER_SCAN, ns, m.laser_scan(ns, FRAMES.laser, ranger, np.ones(beams, np.float32)))
    mount = m.transform(10**9, FRAMES.base, FRAMES.laser, 0, 0, 0)
    if variant == "a laser tilted":
        q = mount.transform.rotation
        q.x, q.y, q.z, q.w = 0.3826834, 0.0, 0.0, 0.9238795
    mounts = [mount] + ([m.transform(10**9, FRAMES.laser, FRAMES.base, 0, 0, 0)] if "loop" in variant else [])
    w.add("/tf_static", TF, 10**9, m.tf(mounts), latched=True)
    w.write()


def _bag_files(edit: Callable):
    """A copy of the good bag as ``bag``, then ``edit(folder / "bag")``."""
    def make(folder: Path):
        _good_bag(folder)
        edit(folder / "bag")
    return make


def _put(name: str, data):
    def edit(bag: Path):
        target = bag / name
        if callable(data):
            data(target)
        elif isinstance(data, bytes):
            target.write_bytes(data)
        else:
            target.write_text(data)
    return edit


def _meta_edit(change: Callable):
    def edit(bag: Path):
        import yaml

        meta = yaml.safe_load((bag / "metadata.yaml").read_text())
        change(meta["rosbag2_bagfile_information"])
        (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    return edit


def _sparse(path: Path, size: int = 3 * 1024**3) -> None:
    with open(path, "wb") as fh:
        fh.truncate(size)


def bag_cases() -> list[Case]:
    """ROS 2 bags for ``replay --bag`` (damaged, truncated, oversized, foreign, of the wrong topics and types),
    damaged sensor logs for ``discretizer bag``."""
    cases = []
    add = cases.append
    replay = BASE_ARGV["discretizer replay --bag"]
    mcap = lambda bag: next(bag.glob("*.mcap"))  # noqa: E731
    garbage = random.Random(5).randbytes(5000)

    def storage(cut=None, data=None):
        def edit(bag: Path):
            target = mcap(bag)
            if cut is not None:
                good = target.read_bytes()
                target.write_bytes(good[:int(cut * len(good))])
            elif data == "sparse":
                _sparse(target)
            elif data == "fifo":
                target.unlink()
                os.mkfifo(target)
            else:
                target.write_bytes(data)
        return edit

    folder = [
        ("metadata.yaml missing", lambda bag: (bag / "metadata.yaml").unlink(), "metadata.yaml"),
        ("metadata.yaml empty", _put("metadata.yaml", b""), "metadata.yaml"),
        ("metadata.yaml of random bytes", _put("metadata.yaml", garbage), "metadata.yaml"),
        ("metadata.yaml a list", _put("metadata.yaml", "[1, 2]\n"), "metadata.yaml"),
        ("metadata.yaml an alias bomb", _put("metadata.yaml", "a: &a [x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a]"
                                              "\nrosbag2_bagfile_information: [*b, *b, *b, *b]\n"), "aliases"),
        ("metadata.yaml of 200 KiB", _put("metadata.yaml", "# x\n" * 51200), "limit"),
        ("metadata.yaml nested 100 deep", _put("metadata.yaml", "[" * 100 + "]" * 100 + "\n"), "metadata.yaml"),
        ("metadata.yaml a Python tag", _put("metadata.yaml", "rosbag2_bagfile_information: !!python/object/apply:"
                                            "os.system [echo hi]\n"), "metadata.yaml"),
        ("metadata.yaml a duplicate key", lambda bag: (bag / "metadata.yaml").write_text(
            (bag / "metadata.yaml").read_text() + "rosbag2_bagfile_information: 1\n"), "duplicate"),
        ("relative_file_paths missing", _meta_edit(lambda i: i.pop("relative_file_paths")), "relative_file_paths"),
        ("relative_file_paths a number", _meta_edit(lambda i: i.update(relative_file_paths=5)),
         "relative_file_paths"),
        ("relative_file_paths empty", _meta_edit(lambda i: i.update(relative_file_paths=[])), "relative_file_paths"),
        ("relative_file_paths naming a file that is not there",
         _meta_edit(lambda i: i.update(relative_file_paths=["nothere.mcap"])), "nothere.mcap"),
        ("relative_file_paths climbing out", _meta_edit(lambda i: i.update(relative_file_paths=["../../etc/passwd"])),
         "passwd"),
        ("version 99", _meta_edit(lambda i: i.update(version=99)), ""),
        ("version a string", _meta_edit(lambda i: i.update(version="x")), ""),
        ("storage_identifier unknown", _meta_edit(lambda i: i.update(storage_identifier="zip")), ""),
        ("compression_format unknown", _meta_edit(lambda i: i.update(compression_format="rar",
                                                                      compression_mode="file")), ""),
        ("storage empty", storage(data=b""), ""), ("storage cut to 10 %", storage(cut=0.1), ""),
        ("storage cut in half", storage(cut=0.5), ""), ("storage cut to 99 %", storage(cut=0.99), ""),
        ("storage of random bytes", storage(data=garbage), ""), ("storage a FIFO", storage(data="fifo"),
                                                                  "not a regular file"),
        ("storage of 3 GiB", storage(data="sparse"), "limit"),
    ]
    for share in (0.1, 0.5, 0.9):
        def flip(bag: Path, share=share):
            data = bytearray(mcap(bag).read_bytes())
            data[int(share * len(data))] ^= 0xFF
            mcap(bag).write_bytes(bytes(data))
        folder.append((f"storage with a byte flipped {int(100 * share)} % in", flip, "either"))
    for name, edit, words in folder:
        either = words == "either"
        add(Case("ROS 2 bags", "discretizer replay --bag", f"bag folder: {name}", replay, {"bag": _bag_files(edit)},
                 ("bag",) + ((words,) if words and not either else ()), "either" if either else "refuse"))

    def one_file(name: str, make):
        def files(folder: Path):
            make(folder / name)
        return files

    singles = [("x.mcap", "cut in half", lambda p: p.write_bytes(BASES["bag_mcap"][:len(BASES["bag_mcap"]) // 2]), ""),
               ("x.mcap", "empty", lambda p: p.write_bytes(b""), ""),
               ("x.mcap", "random bytes", lambda p: p.write_bytes(garbage), ""),
               ("x.mcap", "a FIFO", lambda p: os.mkfifo(p), "not a regular file"),
               ("x.mcap", "3 GiB", _sparse, "limit"), ("x.mcap", "a link to /dev/zero",
                                                        lambda p: os.symlink("/dev/zero", p), "not a regular file"),
               ("x.mcap", "a link to nowhere", lambda p: os.symlink("nowhere", p), ""),
               ("x.db3", "random bytes", lambda p: p.write_bytes(garbage), ""),
               ("x.db3", "empty", lambda p: p.write_bytes(b""), ""),
               ("x.db3", "a sqlite database of no bag", _empty_sqlite, ""),
               ("x.bag", "random bytes", lambda p: p.write_bytes(garbage), ""),
               ("x.bag", "empty", lambda p: p.write_bytes(b""), ""),
               ("x.bag", "a ROS 1 header and nothing else", lambda p: p.write_bytes(b"#ROSBAG V2.0\n"), ""),
               ("x.txt", "of another kind", lambda p: p.write_text("x"), "not a bag"),
               ("x.mcap", "a folder so named", lambda p: p.mkdir(), "metadata.yaml")]
    for name, what, make, words in singles:
        add(Case("ROS 2 bags", "discretizer replay --bag", f"{name}: {what}", with_flag(replay, "--bag", name),
                 {name: one_file(name, make)}, (name,) + ((words,) if words else ())))
    add(Case("ROS 2 bags", "discretizer replay --bag", "a bag that does not exist", with_flag(replay, "--bag", "nope"),
             {}, ("nope",)))
    for variant, topic in BAG_VARIANTS:
        add(Case("ROS 2 bags", "discretizer replay --bag", f"another robot's bag: {variant}",
                 with_flag(replay, "--bag", "sb"), {"sb": lambda folder, v=variant: synthetic_bag(folder / "sb", v)},
                 ("sb",) + ((topic,) if topic else ())))
    for flag, topic in (("--scan-topic", "/odom"), ("--scan-topic", "/nope"), ("--odom-topic", "/scan"),
                        ("--odom-topic", "/nope"), ("--imu-topic", "/scan"), ("--tf-static-topic", "/odom"),
                        ("--joint-states-topic", "/odom"), ("--initialpose-topic", "/scan"), ("--map-topic", "/scan"),
                        ("--reference-topic", "/scan"), ("--reference-topic", "/nope"), ("--scan-topic", ""),
                        ("--odom-topic", ""), ("--map-frame", "nope")):
        add(Case("ROS 2 bags", "discretizer replay --bag", f"{flag} {topic!r}", with_flag(replay, flag, topic),
                 {"bag": _good_bag}, ("bag", topic) if topic else (flag,)))
    for what, files, words in (("a map that is not there", {}, "m.yaml"),
                               ("a map of random bytes", {"m.yaml": garbage}, "m.yaml"),
                               ("a ROS map of resolution 0", {"m.yaml": [t for n, t, _ in ros_mutations()
                                                                        if n == "resolution 0"][0]}, "resolution"),
                               ("a map with a mover of a point region", {"m.yaml": living_with(
                                   movers=CAT % "{region: [1, 1, 1.000000000001, 1.000000000001], speed: 0.3}")},
                                "region")):
        add(Case("ROS 2 bags", "discretizer replay --bag", f"--map: {what}", with_flag(replay, "--map", "m.yaml"),
                 {"bag": _good_bag, **files}, ("m.yaml", words)))
    add(Case("ROS 2 bags", "discretizer replay --bag", "--map missing", [a for a in replay if a != R30 and
                                                                         a != "--map"], {"bag": _good_bag}, ("--map",)))
    conv = BASE_ARGV["discretizer bag"]
    for no_localiser in (False, True):
        argv = conv + (["--no-localiser"] if no_localiser else [])
        entry = "discretizer bag" + (" --no-localiser" if no_localiser else "")
        for i, (name, _, words) in enumerate(archive_damage(b"0" * 6000)):
            files = {"log.npz": (lambda folder, i=i: (folder / "log.npz").write_bytes(
                archive_damage(BASES["log_bytes"])[i][1]))}
            add(Case("ROS 2 bags", entry, f"log archive: {name}", argv, files, ("log.npz",) + ((words,) if words else
                                                                                              ()),
                     "either" if "flipped" in name else "refuse"))
        for name, change, fld, who in meta_mutations():
            if who == "both" and not name.startswith("meta.map"):
                add(Case("ROS 2 bags", entry, name, argv, {"log.npz": _log_files(change)}, ("log.npz", fld)))
    for what, files, words in (("a map that is not there", {}, "m.yaml"),
                               ("a map of random bytes", {"m.yaml": garbage}, "m.yaml"),
                               ("a map with a start on a wall", {"m.yaml": without(FURNISHED, "start") +
                                                                 "start: {x: 0, y: 0}\n"}, "start")):
        add(Case("ROS 2 bags", "discretizer bag", f"--map: {what}", conv + ["--map", "m.yaml"],
                 {"log.npz": _log_files({}), **files}, ("m.yaml", words)))
    return cases


def _empty_sqlite(path: Path) -> None:
    import sqlite3

    with sqlite3.connect(path) as db:
        db.execute("create table x (a)")
    db.close()


def _frozen_folder(folder: Path) -> None:
    (folder / "frozen").mkdir()
    if subprocess.run(["chattr", "+i", str(folder / "frozen")], capture_output=True).returncode != 0:
        raise RuntimeError("chattr +i is not permitted here")


def build_cases() -> list[Case]:
    cases: list[Case] = []
    add = cases.append
    # The issue's classes, in its order.
    for name, text, fld, stage in map_mutations():
        cls = ("simulator hangs" if name.startswith(("wander", "mover", "movers")) else
               "displaced names" if name.startswith(("displaced", "a named")) else
               "start poses" if name.startswith("start") else "rooms with no room" if stage == "fit" and "no" in name
               else "silent typos" if "typo" in name else "map fields")
        entries = dict(PHYSICS_ENTRIES) if stage != "parse" else {**PHYSICS_ENTRIES, **PARSE_ONLY_ENTRIES}
        if stage == "parse" and not name.startswith(("wander", "mover", "displaced", "a named")):
            entries["neuromod train"] = ["train", "--map", "m.yaml", *FIXED, "--episodes", "2", "--out", "out"]
            entries["neuromod nearest-dirt"] = with_flag(BASE_ARGV["neuromod nearest-dirt"], "--map", "m.yaml")
        for entry, argv in entries.items():
            needles = ("m.yaml",) + ((fld,) if fld else ())
            if entry.startswith("neuromod") and "typo" not in name and (fld.startswith("obstacles") or
                                                                      "type: rect" in text or "type: circle" in text):
                needles = ("m.yaml",)  # the grid model refuses continuous shapes before their fields
            add(Case(cls, entry, f"map: {name}", argv, {"m.yaml": text}, needles))
    for name, text, fld in ros_mutations():
        for entry, argv in PHYSICS_ENTRIES.items():
            add(Case("map fields", entry, f"ROS map: {name}", argv, {"m.yaml": text}, ("m.yaml",) +
                     ((fld,) if fld else ())))
    for name, text, fld, expect in config_mutations():
        cls = "unstable physics" if not name.startswith(("robot", "dirt", "noise")) else "robot config numbers"
        cls = "silent typos" if "unknown" in name else cls
        for entry, argv in (("robotsim run", ["run", "--map", FURN, "--controller", "bounce", "--seconds", "1",
                                              "--config", "c.yaml", "--out", "out"]),
                            ("robotsim render", ["render", "--map", FURN, "--controller", "bounce", "--seconds", "1",
                                                 "--size", "64", "--fps", "5", "--config", "c.yaml", "--out",
                                                 "v.mp4"])):
            add(Case(cls, entry, f"config: {name}", argv, {"c.yaml": text}, ("c.yaml",) + ((fld,) if fld else ()),
                     expect))
    for name, change, fld, who in meta_mutations():
        for extra in ([], ["--localiser-only"]):
            expect = "refuse" if (who == "both" or not extra) and who != "either" else "either"
            add(Case("sensor-log meta", "discretizer replay" + (" --localiser-only" if extra else ""), name,
                     ["replay", "--log", "log.npz", *extra, "--out", "out"], {"log.npz": _log_files(change)},
                     ("log.npz",) + ((fld,) if fld and expect == "refuse" else ()), expect))
    for kind in ("log", "q"):  # the damaged bytes are made from the good archives of prepare_bases
        for i, (name, _, words) in enumerate(archive_damage(b"0" * 6000)):
            files = {"bad.npz": (lambda folder, kind=kind, i=i: (folder / "bad.npz").write_bytes(
                archive_damage(BASES["log_bytes" if kind == "log" else "q_bytes"])[i][1]))}
            if kind == "log":
                entries = [("discretizer replay", ["replay", "--log", "bad.npz", "--out", "out"]),
                           ("discretizer replay --localiser-only", ["replay", "--log", "bad.npz", "--localiser-only",
                                                                    "--out", "out"])]
            else:
                files["log.npz"] = _log_files({})
                entries = [("discretizer transfer --q-table", ["transfer", "--map", R30, "--q-table", "bad.npz",
                                                               "--steps", "3", "--controllers", "none", "--out", "out"]),
                           ("discretizer replay --q-table", ["replay", "--log", "log.npz", "--q-table", "bad.npz",
                                                             "--out", "out"])]
            for entry, argv in entries:
                # A flipped byte in a header field zipfile ignores leaves the arrays intact: they may load.
                add(Case("npz archives", entry, f"{kind} archive: {name}", argv, files,
                         ("bad.npz",) + ((words,) if words else ()), "either" if "flipped" in name else "refuse"))
    for name, edit, fld in checkpoint_mutations():
        add(Case("checkpoint fields", "neuromod evolve --resume", f"checkpoint: {name}",
                 ["evolve", "--obstacles", "30", "--seed", "5", "--runs", "2", "--episodes", "3", "--steps", "40",
                  "--population", "4", "--generations", "3", "--workers", "1", "--quiet", "--resume", "evo"],
                 {"evo": _checkpoint_files(edit)}, ("evo",) + ((fld,) if fld else ())))
    for name, damage in cache_damage():
        add(Case("checkpoint fields", "neuromod table2 (sweep cache)", f"cache: {name}", expect="ok",
                 call=_cache_case(damage)))
    for name, value, flag in STARTS:
        for robots in ("2", None):
            if robots is None and value.count(";") != 0:
                continue
            argv = ["transfer", "--map", R30, *FIXED, "--episodes", "2", "--steps", "5", "--controllers", "none",
                    "--starts", value, "--out", "out"] + (["--robots", robots] if robots else [])
            add(Case("start poses", "discretizer transfer --starts", f"--starts {name}" + (" (2 robots)" if robots
                                                                                            else ""),
                     argv, {}, (flag,) if flag else (), "refuse" if flag else "either"))
    for name, motion in (("a mover parked", "path: {waypoints: [[2.2, 2.2], [2.2, 2.21]], speed: 0.01}"),
                         ("a wander parked", "wander: {region: [2.15, 2.15, 2.3, 2.3], speed: 0.3}")):
        add(Case("start poses", "discretizer transfer --starts", f"{name} on a teammate's start",
                 ["transfer", "--map", "m.yaml", *FIXED, "--episodes", "2", "--steps", "5", "--controllers", "none",
                  "--robots", "2", "--starts", "8,4;4,5", "--out", "out"],
                 {"m.yaml": living_with(movers=f"  - {{name: x, shape: disc, r: 0.3, {motion}}}\n")},
                 ("m.yaml", "movers")))
    rooms = [("no free cell", without(EMPTY, "grid", "start") + GRID_FULL),
             ("one free cell", without(EMPTY, "grid", "start") + GRID_ONE)]
    for name, text in rooms:
        for n in ("2", "3", "4"):
            add(Case("rooms with no room", "discretizer transfer --robots", f"{name}, {n} robots",
                     ["transfer", "--map", "m.yaml", *FIXED, "--episodes", "2", "--steps", "5", "--controllers", "none",
                      "--robots", n, "--out", "out"], {"m.yaml": text}, ("m.yaml",)))
            add(Case("rooms with no room", "discretizer transfer-table --robots", f"{name}, {n} robots",
                     ["transfer-table", "--maps", "m.yaml", "--robots", f"1,{n}", "--noises", "none", "--sensings",
                      "oracle", "--episodes", "2", "--steps", "5", "--quiet", "--out", "out"], {"m.yaml": text},
                     ("m.yaml",)))
            add(Case("rooms with no room", "neuromod multi", f"{name}, {n} robots",
                     ["multi", "--map", "m.yaml", *FIXED, "--robots", n, "--episodes", "2", "--steps", "5", "--out",
                      "out"], {"m.yaml": text}, ("--robots",) if "one" in name else ("m.yaml",)))
    for name, address, flag in SCHEDULERS:
        for entry in ("neuromod sweep", "neuromod evolve", "neuromod ablation", "neuromod choices", "neuromod table2",
                      "neuromod nearest-dirt"):
            argv = BASE_ARGV[entry] + ["--scheduler", address]
            add(Case("--scheduler", entry, f"--scheduler {name}", argv, {}, (flag,)))
    out_kinds = [("a symbolic link loop", "loop_a", "symbolic link loop"),
                 ("under a symbolic link loop", "loop_a/x", "symbolic link loop"),
                 ("a dangling link", "dangling", "does not exist"), ("under a dangling link", "dangling/x",
                                                                     "does not exist"),
                 ("under a file", "afile/x", "is a file"), ("under /proc", "/proc/hostile/x", "/proc")]
    for entry, flag, kind, name in OUT_FLAGS:
        needs = _needs(entry)
        add(Case("slow refusals", entry, f"{flag} in an immutable folder",
                 with_flag(BASE_ARGV[_base(entry)], flag, "frozen/x" if kind != "file" else f"frozen/{name}"),
                 {**needs, "frozen": _frozen_folder}, (flag, "frozen")))
        if kind == "bag":
            for what, value in (("an existing folder", "afile"), ("an existing empty folder", "empty")):
                add(Case("slow refusals", entry, f"{flag} {what}", with_flag(BASE_ARGV[entry], flag, value),
                         {**needs, "afile": "x", "empty": lambda folder: (folder / "empty").mkdir()},
                         (flag, "exists")))
        for what, value, words in out_kinds:
            target = value if kind != "file" else f"{value}.{name.split('.')[-1]}" if "/" in value or value in (
                "loop_a", "dangling") else value
            if kind == "file" and value in ("loop_a", "dangling"):
                target = f"{value}/{name}"
            add(Case("slow refusals", entry, f"{flag} {what}", with_flag(BASE_ARGV[_base(entry)], flag, target),
                     {**needs, "links": _links}, (flag, words)))
        held = "held/" + ("result.json" if kind == "dir" else name)
        add(Case("slow refusals", entry, f"{flag} an immutable old output",
                 with_flag(BASE_ARGV[_base(entry)], flag, "held" if kind != "file" else held),
                 {**needs, "held": _immutable(held)}, (flag, "immutable")))
        late = _late_refusal(entry)
        add(Case("a refusal leaves a folder", entry, f"{flag} in new folders, then a late refusal",
                 with_flag(late, flag, "new/deeper" if kind != "file" else f"new/deeper/{name}"),
                 {**needs, "late.yaml": without(FURNISHED, "start") + "start: {x: 0, y: 0}\n",
                  "log.npz": _log_files({})},
                 ("--scheduler",) if "--scheduler" in late else ("late.yaml",)))
    for name, data, words in GENOMES:
        for entry, argv in (("discretizer transfer --genome", ["transfer", "--map", R30, "--genome", "g.json",
                                                               "--episodes", "2", "--steps", "5", "--controllers",
                                                               "none", "--out", "out"]),
                            ("neuromod train-grn", ["train-grn", "--genome", "g.json", "--obstacles", "0", "--out",
                                                    "out"]),
                            ("discretizer transfer-table --genome", ["transfer-table", "--maps", R30, "--genome",
                                                                     "g.json", "--quiet", "--out", "out"]),
                            ("discretizer demo --genome", ["demo", "--genome", "g.json", "--out", "out"]),
                            ("neuromod ablation", ["ablation", "--genome", "g.json", "--obstacles", "0", "--quiet",
                                                   "--out", "out"]),
                            ("neuromod nearest-dirt --genome", with_flag(BASE_ARGV["neuromod nearest-dirt"],
                                                                         "--genome", "g.json"))):
            add(Case("genomes", entry, f"genome: {name}", argv, {"g.json": genome_bytes(name, data)},
                     ("g.json",) + ((words,) if words else ())))
    point = living_with(movers=CAT % "{region: [1, 1, 1.000000000001, 1.000000000001], speed: 0.3}")
    for name, flag, value, words in STUDY_FLAGS:
        add(Case("study flags", "discretizer study", name, with_flag(STUDY_ARGV + ["--out", "out"], flag, value),
                 {"late.yaml": without(FURNISHED, "start") + "start: {x: 0, y: 0}\n", "point.yaml": point},
                 (words,)))
    add(Case("study flags", "discretizer study", "--out a folder with a file in it", STUDY_ARGV + ["--out", "full"],
             {"full": lambda folder: (folder / "full").mkdir() or (folder / "full" / "x").write_text("x")},
             ("full", "--out")))
    add(Case("study flags", "discretizer study", "--resume a folder that does not exist",
             STUDY_ARGV + ["--resume", "nowhere"], {}, ("nowhere", "--resume")))
    add(Case("study flags", "discretizer study", "--resume a folder of no study",
             STUDY_ARGV + ["--resume", "empty"], {"empty": lambda folder: (folder / "empty").mkdir()},
             ("empty", "--resume")))
    for name, flag, value, words in (("--preset", "--preset", "small", "--preset"),
                                     ("--seeds of another study", "--seeds", "3", "seeds"),
                                     ("--rooms of another study", "--rooms", "furnished", "rooms")):
        add(Case("study flags", "discretizer study", f"--resume with {name}",
                 ["study", "--resume", "st", "--workers", "1", "--quiet", flag, value],
                 {"st": _study_files("study.json", lambda d: None, None)}, (words,)))
    for name, target, edit, fld in study_edits():
        raw = edit if isinstance(edit, bytes) else fld if isinstance(fld, bytes) else None
        words = ("st/",) + ((fld,) if isinstance(fld, str) else ())
        add(Case("study --resume folder", "discretizer study --resume", name,
                 ["study", "--resume", "st", "--workers", "1", "--quiet"],
                 {"st": _study_files(target, None if raw is not None else edit, raw)}, words))
    for name, change, fld in (("map a number", {"map": 5}, "--map"), ("genome a number", {"genome": 5}, "--genome"),
                              ("a genome that is no genome", {"genome": "g.json"}, "g.json"),
                              ("speedup NaN", {"speedup": float("nan")}, "--speedup"),
                              ("seed -1", {"seed": -1}, "--seed"), ("episodes true", {"episodes": True}, "--episodes"),
                              ("controllers unknown", {"controllers": ("nope",)}, "--controllers"),
                              ("steps 0", {"steps": 0}, "steps"), ("noise unknown", {"noise": "loud"}, "noise"),
                              ("sensing unknown", {"sensing": "sonar"}, "sensing"),
                              ("starts off the grid", {"robots": ("agent", "agent"), "starts": ((10, 10), (0, 0))},
                               "starts"),
                              ("two agents", {"alpha": 1.0, "gamma": 0.1, "lam": 1.0}, "--genome"),
                              ("a map that is gone", {"map": "gone.yaml"}, "gone.yaml"),
                              ("kidnap with the oracle", {"sensing": "oracle", "kidnap_at": 2}, "--kidnap-at"),
                              ("robots a number", {"robots": 3}, "robots")):
        add(Case("transfer presets", "TransferConfig(demo preset)", f"preset demo with {name}",
                 files={"g.json": b'{"beta": 1'}, call=_preset_case(change), needles=(fld,)))
    add(Case("transfer presets", "TransferConfig(demo preset)", "an unknown preset", call=_preset_case(None, "demoo"),
             needles=("demoo",)))
    for entry, flags in NUMERIC_FLAGS.items():
        for flag in flags:
            for value in BAD_FLAG_VALUES:
                add(Case("flags", entry, f"{flag} {value!r}", with_flag(BASE_ARGV[entry], flag, value), _needs(entry),
                         (f"argument {flag}",)))
    for entry, pairs in ZERO_FLAGS.items():
        for flag, value in pairs:
            if entry == "neuromod bench":  # flags of no value: anything after them is an argument it has not
                add(Case("flags", entry, f"{flag} {value!r}", ["bench", flag, value], {}, ("unrecognized",)))
                continue
            add(Case("flags", entry, f"{flag} {value!r}", with_flag(BASE_ARGV[entry], flag, value), _needs(entry),
                     (flag,)))
    cases += bag_cases()
    cases += signal_cases()
    return cases


def _base(entry: str) -> str:
    return entry if entry in BASE_ARGV else entry.rsplit(" ", 1)[0]


def _late_refusal(entry: str) -> list[str]:
    """A command line of ``entry`` whose input is refused only after its output folders are in place: a room whose
    start is on a wall (found when the robot is put in it), a log with a wrong field, a resume of no run."""
    argv = BASE_ARGV[_base(entry)]
    if entry == "discretizer bag":
        return with_flag(argv, "--log", "late.yaml")
    if entry == "discretizer replay --bag":
        return with_flag(argv, "--bag", "late.yaml")
    if entry.startswith(("robotsim", "discretizer transfer", "discretizer demo")):
        return with_flag(argv, "--map", "late.yaml")
    if entry.startswith(("discretizer transfer-table", "discretizer kidnap-table")):
        return with_flag(argv, "--maps", "late.yaml")
    if entry == "discretizer replay":
        return with_flag(argv, "--log", "late.yaml")
    if entry == "neuromod nearest-dirt":
        return with_flag(argv, "--map", "late.yaml")
    if entry in ("neuromod train", "neuromod multi", "neuromod train-grn"):
        i = argv.index("--obstacles")  # the grid refuses a room with continuous shapes
        return argv[:i] + ["--map", "late.yaml"] + argv[i + 2:]
    if entry == "neuromod ablation":
        return with_flag(argv, "--genome", "late.yaml")
    return with_flag(argv, "--workers", "1") + ["--scheduler", "{closed}"]


AFTER_OUTPUT = -3.0
"""A signal case's moment: within 0.3 s after the command printed its last line (LAST_LINE), while it leaves."""
LAST_LINE = " wall -> "
FLEET_VIDEO = ["discretizer", "transfer", "--map", R30, *FIXED, "--episodes", "2", "--steps", "60", "--robots", "3",
               "--video", "v.mp4", "--out", "out"]


def signal_cases() -> list[Case]:
    """SIGINT and SIGTERM while a command line imports, while numba compiles, and while it runs."""
    cases = []
    imports = {"neuromod": ["train", "--obstacles", "3", *FIXED, "--out", "out"],
               "robotsim": ["run", "--map", FURN, "--controller", "bounce", "--seconds", "600", "--out", "out"],
               "discretizer": ["transfer", "--map", R30, *FIXED, "--out", "out"]}
    for sig in (signal.SIGINT, signal.SIGTERM):
        for prog, argv in imports.items():
            cases.append(Case(SIGNAL_CLASS, f"{prog} (while importing)", f"{sig.name} during the imports",
                              [prog, *argv], signal_at=(sig, -1.0)))
        runs = [("robotsim run", ["robotsim", "run", "--map", FURN, "--controller", "bounce", "--seconds", "86400",
                                  "--out", "out"], 3.0),
                ("robotsim render", ["robotsim", "render", "--map", str(MAPS / "furnished_living.yaml"), "--controller",
                                     "bounce", "--seconds", "600", "--speedup", "1", "--size", "128", "--out",
                                     "v.mp4"], 4.0),
                ("discretizer transfer", ["discretizer", "transfer", "--map", FURN, *FIXED, "--episodes", "5",
                                          "--steps", "200", "--out", "out"], 5.0),
                ("discretizer transfer --robots 2 --video", ["discretizer", "transfer", "--map", FURN, *FIXED,
                                                              "--episodes", "2", "--steps", "60", "--robots", "2",
                                                              "--video", "v.mp4", "--out", "out"], 6.0),
                ("discretizer transfer --robots 3 --video (late)", ["discretizer", "transfer", "--map", R30, *FIXED,
                                                                     "--episodes", "2", "--steps", "60", "--robots",
                                                                     "3", "--video", "v.mp4", "--out", "out"], 12.0),
                ("neuromod sweep --workers 2", ["neuromod", "sweep", "--obstacles", "0", "--seeds", "50", "--workers",
                                                "2", "--quiet", "--out", "out"], 4.0),
                ("discretizer kidnap-table", ["discretizer", "kidnap-table", "--maps", R30, "--trials", "50",
                                              "--quiet", "--out", "out"], 6.0),
                ("discretizer transfer --record-bag", ["discretizer", "transfer", "--map", FURN, *FIXED, "--episodes",
                                                       "5", "--steps", "200", "--record-bag", "bag", "--out", "out"],
                 5.0),
                ("neuromod nearest-dirt --workers 2", ["neuromod", "nearest-dirt", "--obstacles", "0", "--seeds", "50",
                                                       "--workers", "2", "--quiet", "--out", "out"], 4.0),
                ("neuromod bench", ["neuromod", "bench"], 4.0)]
        for entry, argv, at in runs:
            cases.append(Case(SIGNAL_CLASS, entry, f"{sig.name} after {at:g} s", argv, signal_at=(sig, at)))
        cases.append(Case(SIGNAL_CLASS, "discretizer transfer --robots 3 --video (leaving)",
                          f"{sig.name} just after the last line", FLEET_VIDEO, signal_at=(sig, AFTER_OUTPUT)))
        cases.append(Case(SIGNAL_CLASS, "robotsim run (numba compiling)", f"{sig.name} while numba compiles",
                          ["robotsim", "run", "--map", FURN, "--controller", "bounce", "--seconds", "60", "--out", "out"],
                          signal_at=(sig, -2.0)))
    return cases


# ---------------------------------------------------------------- running


@dataclass
class Result:
    case: Case
    ok: bool
    why: str
    seconds: float
    code: int | None
    err: str


def prepare_bases(folder: Path, quiet: bool = True) -> None:
    """Make what the cases are built from, and import and warm everything the commands use."""
    import contextlib
    import socket
    import threading

    import numpy as np

    import discretizer.app.cli  # noqa: F401
    import neuromod.cli  # noqa: F401
    import robotsim.cli  # noqa: F401
    from discretizer.app.transfer import transfer
    from discretizer.transfer_config import TransferConfig
    from neuromod.evolution import StrategyParams
    from neuromod.evolve_run import CHECKPOINT, EvolveSpec, run_evolution
    from neuromod.io import save_npz
    from neuromod.parallel import InlineExecutor
    from neuromod.sweep import World
    from neuromod.table2 import Budget, _rl_rows
    from neuromod.training import TrainConfig

    for module in ("robotsim.episode", "robotsim.render", "robotsim.video", "robotsim.drift", "robotsim.bench_sim",
                   "discretizer.physics_fleet", "discretizer.app.replay", "discretizer.app.agent_video",
                   "discretizer.app.transfer_plots", "discretizer.app.bench_bridge", "neuromod.ablation",
                   "neuromod.choices", "neuromod.multi_train",
                   "neuromod.table2", "neuromod.plots", "distributed", "matplotlib.pyplot", "tqdm", "scipy.ndimage"):
        __import__(module)
    folder.mkdir(parents=True, exist_ok=True)
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        room = folder / "room30_a.yaml"
        shutil.copy(MAPS / "room30_a.yaml", room)
        log = folder / "log.npz"
        transfer(TransferConfig(map=str(room), alpha=1.0, gamma=0.1, lam=1.0, episodes=2, steps=5, seed=3,
                                controllers=(), record=str(log)))
        robotsim.cli.main(["run", "--map", FURN, "--controller", "bounce", "--seconds", "1", "--out",
                           str(folder / "warm")])
        robotsim.cli.main(["run", "--map", str(MAPS / "furnished_living.yaml"), "--controller", "bounce",
                           "--seconds", "1", "--out", str(folder / "warm")])
        neuromod.cli.main(["multi", "--obstacles", "3", *FIXED, "--robots", "2", "--episodes", "1", "--steps", "5",
                           "--out", str(folder / "warm")])
        spec = EvolveSpec(World(30), seed=5, runs=2, cfg=TrainConfig(episodes=3, steps=40),
                          strategy=StrategyParams(population=4, generations=3))
        run_evolution(spec, folder / "evo", InlineExecutor(), progress=False, stop_after=2)
        budget = {"runs": 1, "population": 2, "generations": 0, "values": (0.5, 1.0), "quick": True}
        world, cfg = World(0), TrainConfig(episodes=2, steps=20)
        _rl_rows(world, [0, 1], Budget(**budget), cfg, InlineExecutor(), False, folder / "cache.json")
        import discretizer.app.cli

        discretizer.app.cli.main(STUDY_ARGV + ["--out", str(folder / "study")])
        BASES["study"] = folder / "study"
        discretizer.app.cli.main(["bag", "--log", str(log), "--map", str(room), "--out", str(folder / "bag")])
        discretizer.app.cli.main(["replay", "--bag", str(folder / "bag"), "--map", str(room), "--out",
                              str(folder / "warm")])
        BASES["bag"] = folder / "bag"
        BASES["bag_mcap"] = next((folder / "bag").glob("*.mcap")).read_bytes()
    with np.load(log) as z:
        BASES["arrays"] = {k: z[k] for k in z.files if k != "meta"}
        BASES["meta"] = json.loads(z["meta"].tobytes())
    BASES["log_bytes"] = log.read_bytes()
    save_npz(folder / "q.npz", Q=np.zeros((6561, 4)))
    BASES["q_bytes"] = (folder / "q.npz").read_bytes()
    BASES["checkpoint"] = json.loads((folder / "evo" / CHECKPOINT).read_text())
    BASES["cache"] = json.loads((folder / "cache.json").read_text())
    BASES["cache_setting"] = (world, cfg, budget)

    def greeter(greeting: bytes | None) -> str:
        server = socket.socket()
        server.bind(("127.0.0.1", 0))
        server.listen(64)

        def serve():
            while True:
                conn, _ = server.accept()
                if greeting is not None:
                    with contextlib.suppress(OSError):
                        conn.sendall(greeting)

        threading.Thread(target=serve, daemon=True).start()
        BASES.setdefault("servers", []).append(server)
        return f"tcp://127.0.0.1:{server.getsockname()[1]}"

    closed = socket.socket()
    closed.bind(("127.0.0.1", 0))
    closed_port = closed.getsockname()[1]
    closed.close()
    BASES["services"] = {"{http}": greeter(None), "{ssh}": greeter(b"SSH-2.0-OpenSSH_9.6\r\n"),
                         "{junk}": greeter(struct.pack("<Q", 40) + b"\x05" * 40),
                         "{closed}": f"tcp://127.0.0.1:{closed_port}"}


def _listing(folder: Path) -> dict:
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root) / name
            out[str(path.relative_to(folder))] = "link" if path.is_symlink() else "dir" if path.is_dir() else \
                path.stat().st_size
    return out


def _temporaries(folder: Path) -> list[str]:
    return [n for n in _listing(folder) if Path(n).name.startswith(".") and n.endswith(".tmp")]


def _materialise(case: Case, folder: Path) -> list[str]:
    for name, content in case.files.items():
        if callable(content):
            content(folder)
        elif isinstance(content, bytes):
            (folder / name).write_bytes(content)
        else:
            (folder / name).write_text(content)
    services = BASES.get("services", {})
    return [services.get(a, a) for a in case.argv]


def _unfreeze(folder: Path) -> None:
    subprocess.run(["chattr", "-R", "-i", str(folder)], capture_output=True)


def run_forked(case: Case, folder: Path, io_dir: Path, argv: list[str]) -> tuple[int | None, float, str]:
    """Run ``case`` in a child forked from this process, in ``folder``; (exit code or None for a hang, s, stderr)."""
    from discretizer.app.cli import main as discretizer_main
    from neuromod.cli import main as neuromod_main
    from robotsim.cli import main as robotsim_main

    mains = {"neuromod": neuromod_main, "robotsim": robotsim_main, "discretizer": discretizer_main}
    err_path, out_path = io_dir / "stderr", io_dir / "stdout"
    sys.stdout.flush()
    sys.stderr.flush()
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # the child
        code = 1
        try:
            os.setpgid(0, 0)
            os.chdir(folder)
            for fd, path in ((1, out_path), (2, err_path)):
                handle = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
                os.dup2(handle, fd)
                os.close(handle)
            # Python's streams onto the new descriptors (under pytest, sys.stderr is its capture, not fd 2).
            sys.stdout = sys.__stdout__ = open(1, "w", closefd=False)
            sys.stderr = sys.__stderr__ = open(2, "w", closefd=False)
            try:
                code = case.call(folder) if case.call is not None else mains[case.prog](argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 1
            except BaseException:
                traceback.print_exc()
                code = 1
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(int(code or 0))
    deadline = t0 + HANG_S
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.perf_counter() > deadline:
            with __import__("contextlib").suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return None, time.perf_counter() - t0, err_path.read_text(errors="replace")
        time.sleep(0.002)
    seconds = time.perf_counter() - t0
    code = os.waitstatus_to_exitcode(status)
    return code, seconds, err_path.read_text(errors="replace")


def _wait_for_numpy(pid: int, timeout: float) -> None:
    """Until ``pid`` has numpy's core loaded (so its package __init__ has run its first line), or timeout."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            if "_multiarray_umath" in Path(f"/proc/{pid}/maps").read_text():
                return
        except OSError:
            return
        time.sleep(0.002)


def run_signalled(case: Case, folder: Path) -> tuple[int | None, float, str]:
    sig, at = case.signal_at
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cache = None
    if at == -2.0:  # a numba cache of its own: every kernel compiles again
        cache = tempfile.mkdtemp(prefix="numba-", dir=folder.parent)
        env["NUMBA_CACHE_DIR"] = cache
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", *case.argv], cwd=folder, env=env,
                            stdout=subprocess.PIPE if at == AFTER_OUTPUT else subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    if at == -1.0:
        _wait_for_numpy(proc.pid, 30)
    elif at == AFTER_OUTPUT:
        for line in proc.stdout:
            if LAST_LINE in line:
                break
        time.sleep(random.Random(case.name).uniform(0.0, 0.3))
    else:
        time.sleep(random.Random(case.name).uniform(1.5, 4.0) if at == -2.0 else at)
    os.killpg(proc.pid, sig)
    try:
        err = proc.communicate(timeout=HANG_S)[1]
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        return None, time.perf_counter() - t0, "(hung after the signal)"
    finally:
        if cache:
            shutil.rmtree(cache, ignore_errors=True)
    time.sleep(0.2)  # workers the kernel kills with their parent
    return proc.returncode, time.perf_counter() - t0, err


def judge(case: Case, code, seconds: float, err: str, before: dict, after: dict, temporaries: list[str],
          time_limit: float = TIME_LIMIT_S) -> str:
    """Why ``case`` failed, or "" when it passed (``time_limit``: how soon a refusal must come)."""
    lines = err.strip().splitlines()
    if code is None:
        return f"hung (killed after {HANG_S:g} s)"
    if "Traceback" in err:
        return "traceback"
    if temporaries:
        return f"left temporary files {temporaries}"
    if case.signal_at is not None and case.signal_at[1] == AFTER_OUTPUT and code == 0 and not lines:
        return ""  # the run was complete: a stop while it leaves changes nothing (basekit.cli_kit.leave)
    if case.signal_at is not None and case.signal_at[1] == AFTER_OUTPUT and code == (
            143 if case.signal_at[0] == signal.SIGTERM else 130) and len(lines) == 1:
        return ""  # the stop came before the run had quite finished: one line, the status of the stop
    if case.signal_at is not None:
        want = 143 if case.signal_at[0] == signal.SIGTERM else 130
        if code != want:
            return f"exit {code}, not {want}"
        if len(lines) != 1 or not lines[0].startswith("error: "):
            return f"{len(lines)} lines on stderr"
        if after != before:
            return f"left {sorted(set(after) - set(before))}"
        return ""
    if code == 0 and case.expect in ("either", "ok"):
        return ""
    if code == 0:
        return "ran: it should have been refused"
    if case.expect == "ok":
        return f"exit {code}"
    if code != 2:
        return f"exit {code}"
    if len(lines) != 1 or not lines[0].startswith("error: "):
        return f"{len(lines)} lines on stderr"
    needles = case.needles[:1] if case.expect == "either" else case.needles  # a may-be-valid case: its file
    missing = [n for n in needles if n not in lines[0]]
    if missing:
        return f"the line does not name {missing}"
    if after != before:
        return f"left {sorted(set(after) ^ set(before))}"
    if seconds > time_limit:
        return f"refused after {seconds:.1f} s"
    return ""


def run_case(case: Case, base: Path, index: int, time_limit: float = TIME_LIMIT_S) -> Result:
    folder = base / f"case{index:05d}"
    io_dir = base / f"io{index:05d}"
    folder.mkdir()
    io_dir.mkdir()
    try:
        if case.signal_at is not None:
            before = {}
            code, seconds, err = run_signalled(case, folder)
        else:
            argv = _materialise(case, folder)
            before = _listing(folder)
            code, seconds, err = run_forked(case, folder, io_dir, argv)
        after = _listing(folder)
        why = judge(case, code, seconds, err, before, after, _temporaries(folder), time_limit)
    except RuntimeError as exc:  # a case this machine cannot set up (chattr not permitted)
        return Result(case, True, f"skipped: {exc}", 0.0, None, "")
    finally:
        _unfreeze(folder)
        shutil.rmtree(folder, ignore_errors=True)
        shutil.rmtree(io_dir, ignore_errors=True)
    return Result(case, not why, why, seconds, code, err.strip().splitlines()[-1] if err.strip() else "")


def sample(cases: list[Case], n: int, seed: int = 22) -> list[Case]:
    """``n`` cases (at least one of every class), the same ones for the same ``n`` and ``seed``."""
    rng = random.Random(seed)
    by_class: dict[str, list[Case]] = {}
    for c in cases:
        by_class.setdefault(c.cls, []).append(c)
    chosen = [rng.choice(group) for group in by_class.values()]
    rest = [c for c in cases if c not in chosen and c.signal_at is None]
    chosen += rng.sample(rest, max(0, n - len(chosen)))
    return chosen


def per_class(cases: list[Case], k: int, seed: int = 22, signals: int = 1) -> list[Case]:
    """``k`` cases of every class (``signals`` of the signal class, which take seconds each), seeded."""
    rng = random.Random(seed)
    by_class: dict[str, list[Case]] = {}
    for c in cases:
        by_class.setdefault(c.cls, []).append(c)
    chosen = []
    for cls, group in by_class.items():
        chosen += rng.sample(group, min(len(group), signals if cls == SIGNAL_CLASS else k))
    return chosen


def run_corpus(cases: list[Case], progress: bool = True, time_limit: float = TIME_LIMIT_S) -> list[Result]:
    base = Path(tempfile.mkdtemp(prefix="hostile-corpus-"))
    try:
        prepare_bases(base / "bases")
        results = []
        for i, case in enumerate(cases):
            r = run_case(case, base, i, time_limit)
            results.append(r)
            if progress:
                mark = "ok  " if r.ok else "FAIL"
                print(f"{mark} {r.seconds:5.2f}s {case.label}" + ("" if r.ok else f"  <- {r.why}: {r.err[:160]}"),
                      flush=True)
        return results
    finally:
        for server in BASES.get("servers", []):
            server.close()
        _unfreeze(base)
        shutil.rmtree(base, ignore_errors=True)


def summary(results: list[Result]) -> str:
    by_class: dict[str, list[Result]] = {}
    for r in results:
        by_class.setdefault(r.case.cls, []).append(r)
    rows = [f"{'class':<28} {'cases':>6} {'passed':>7} {'slowest refusal':>16}"]
    for cls, rs in by_class.items():
        slow = max((r.seconds for r in rs if r.code == 2), default=0.0)
        rows.append(f"{cls:<28} {len(rs):>6} {sum(r.ok for r in rs):>7} {slow:>15.2f}s")
    entries = {r.case.entry.split(" --")[0].split(" (")[0] for r in results}
    rows.append(f"{'all':<28} {len(results):>6} {sum(r.ok for r in results):>7}   ({len(entries)} entry points)")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sample", type=int, default=None, help="run a seeded sample of this many cases")
    p.add_argument("--only", default=None, help="only the cases of this class")
    p.add_argument("--match", default=None, help="only the cases whose label holds this text")
    p.add_argument("--list", action="store_true", help="list the cases and stop")
    p.add_argument("--quiet", action="store_true", help="print only the failures and the summary")
    args = p.parse_args(argv)
    cases = build_cases()
    if args.only:
        cases = [c for c in cases if c.cls == args.only]
    if args.match:
        cases = [c for c in cases if args.match in c.label]
    if args.sample is not None:
        cases = sample(cases, args.sample)
    if args.list:
        for c in cases:
            print(c.label)
        print(f"{len(cases)} cases")
        return 0
    t0 = time.perf_counter()
    results = run_corpus(cases, progress=not args.quiet)
    if args.quiet:
        for r in results:
            if not r.ok:
                print(f"FAIL {r.case.label}  <- {r.why}: {r.err[:160]}")
    print(summary(results))
    print(f"{time.perf_counter() - t0:.0f} s wall")
    return 0 if all(r.ok for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
