"""How long the loaders take to refuse (or load) inputs at and beyond the limits of docs/LIMITS.md.

Run from the repository root: ``python docs/limits_timing.py`` (nothing is written outside a temporary folder).
Each line: the input, the seconds until the loader returned or raised, and the start of its message.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import time
import zipfile

import numpy as np

sys.path.insert(0, os.getcwd())

from basekit.errors import InputError  # noqa: E402
from neuromod.evolution import CoverageTask, train_with_genome  # noqa: E402
from neuromod.grn import MAX_PROTEINS, Genome, random_genome  # noqa: E402
from neuromod.io import load_q_table  # noqa: E402
from neuromod.maps import load_map  # noqa: E402
from neuromod.sweep import World  # noqa: E402
from neuromod.training import TrainConfig  # noqa: E402
from robotsim.room import load_room  # noqa: E402


def timed(name: str, load) -> None:
    t0 = time.perf_counter()
    try:
        load()
        outcome = "loaded"
    except InputError as err:
        outcome = str(err).split(": ", 1)[1][:72]
    print(f"{name:42s} {time.perf_counter() - t0:7.3f} s  {outcome}")


def main() -> None:
    folder = tempfile.mkdtemp()

    def write(name: str, data: bytes) -> str:
        path = os.path.join(folder, name)
        with open(path, "wb") as fh:
            fh.write(data)
        return path

    item = b"  - {type: circle, x: 1.0, y: 1.0, r: 0.02}\n"
    big = b"cell_size: 0.4\nobstacles:\n" + item * ((128 * 1024 - 100) // len(item))
    timed("grid map YAML just under 128 KiB", lambda: load_map(write("big.yaml", big)))
    huge = os.path.join(folder, "huge.yaml")
    with open(huge, "wb") as fh:
        fh.truncate(50 * 1024**2)
    timed("50 MB map file", lambda: load_map(huge))
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    timed("YAML alias bomb (9^9 strings)", lambda: load_map(write("bomb.yaml", bomb.encode())))
    timed("YAML nested 30000 deep", lambda: load_room(write("deep.yaml", b"a: " + b"[" * 30000 + b"]" * 30000)))
    timed("JSON nested 200000 deep", lambda: Genome.from_json(write("deep.json", b"[" * 200000 + b"]" * 200000)))
    with open("assets/genomes/best_obstacles30.json") as fh:
        genome = json.load(fh)
    genome["proteins"] = genome["proteins"][:7] + [{"id": 1, "enh": 2, "inh": 3, "type": "regulatory"}] * 10_000
    timed("genome of 10,007 proteins", lambda: Genome.from_json(write("g.json", json.dumps(genome).encode())))
    q = os.path.join(folder, "q.npz")
    with zipfile.ZipFile(q, "w") as z, z.open("Q.npy", "w") as fp:
        np.lib.format.write_array_header_2_0(fp, {"descr": "<f8", "fortran_order": False, "shape": (10**10,)})
        fp.write(b"\0" * 80)
    timed("Q-table whose header claims 10^10 floats", lambda: load_q_table(q))
    os.makedirs(os.path.join(folder, "ros"))
    write("ros/big.pgm", b"P5\n100000 100000\n255\n" + b"\0" * 1000)
    write("ros/big.yaml", b"image: big.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    timed("PGM header of 100000 x 100000", lambda: load_room(os.path.join(folder, "ros", "big.yaml")))
    shutil.copy("assets/maps/ros/room.pgm", os.path.join(folder, "ros", "room.pgm"))
    write("ros/fine.yaml", b"image: room.pgm\nresolution: 1.0e-9\norigin: [0, 0, 0]\ncell_size: 0.4\n")
    timed("ROS resolution 1e-9 m/pixel, cell_size 0.4", lambda: load_room(os.path.join(folder, "ros", "fine.yaml")))
    shutil.rmtree(folder)

    task = CoverageTask(World(30), TrainConfig(), 0, None)
    rng = np.random.default_rng(0)
    train_with_genome(task, random_genome(rng, 1))  # compile the kernels first
    for n in (50, MAX_PROTEINS, 500):
        g = random_genome(rng, n - 7)
        t0 = time.perf_counter()
        train_with_genome(task, g)
        print(f"one training (default TrainConfig) under a GRN of {n:3d} proteins: {time.perf_counter() - t0:6.2f} s")


if __name__ == "__main__":
    main()
