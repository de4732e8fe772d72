"""Send SIGTERM (or SIGINT) to a command line at many moments of its run and count how it ends.

    python tools/signal_stress.py --tries 100                  # the fleet-with-video transfer, moments over its run
    python tools/signal_stress.py --tries 60 --at after-output # moments just after it printed its last line
    python tools/signal_stress.py --tries 100 --burn 1          # under a niced CPU burner beside it
    python tools/signal_stress.py --tries 50 -- robotsim run --map assets/maps/furnished.yaml --controller bounce

Every try starts ``python -m PROG ARGS`` in a fresh folder (its own process group, as a terminal's job) and
sends the signal to the group: with ``--at run``, at a moment drawn uniformly from the start to 1.1 times the
command's own duration (the shorter of two runs without a signal, measured first); with ``--at after-output``,
a moment drawn from [0, ``--window``] s after the command printed its last line (one holding LAST_LINE: the run
is done, the interpreter is leaving). A try is clean when the command exits 130/143 with one line ``error: ...``
and leaves nothing, or when it has finished (exit 0, its outputs complete, no line on stderr) before the signal
could stop it. Any other end (killed by the signal: a negative status; a traceback; more lines; a temporary
file) is listed.
The moments are seeded (``--seed``), so a run can be repeated.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FLEET_VIDEO = ["discretizer", "transfer", "--map", str(ROOT / "assets" / "maps" / "room30_a.yaml"), "--alpha", "1",
               "--gamma", "0.1", "--lam", "1", "--episodes", "2", "--steps", "60", "--robots", "3", "--video",
               "v.mp4", "--out", "out"]
"""The command of issue 22's one unexplained end: SIGTERM to a three-robot transfer with video gave -15."""
LAST_LINE = " wall -> "
"""What a transfer's (and most commands') last line on stdout holds: the run is done, its outputs in place."""


def _burn() -> None:
    os.nice(19)
    x = 0
    while True:
        x = (x * 1103515245 + 12345) % 2**31


def _start(argv: list[str], folder: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", *argv], cwd=folder, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)


def _left(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def one_try(argv: list[str], sig: int, at: str, moment: float, folder: Path) -> tuple[str, float]:
    """How one try ended (a short word; "clean..." when it ended as it should) and when the signal went."""
    proc = _start(argv, folder)
    t0 = time.perf_counter()
    if at == "after-output":
        for line in proc.stdout:  # until the line that says the run is done
            if LAST_LINE in line.decode(errors="replace"):
                break
        time.sleep(moment)
    else:
        while time.perf_counter() - t0 < moment and proc.poll() is None:
            time.sleep(0.001)
    sent = time.perf_counter() - t0
    finished_before = proc.poll() is not None
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        finished_before = True
    _, err = proc.communicate(timeout=120)
    err = err.decode(errors="replace").strip()
    lines = err.splitlines()
    code = proc.returncode
    temporaries = [n for n in _left(folder) if Path(n).name.startswith(".") and n.endswith(".tmp")]
    want = 143 if sig == signal.SIGTERM else 130
    if "Traceback" in err:
        return "traceback", sent
    if temporaries:
        return "temporary files left", sent
    if code == want and len(lines) == 1 and lines[0].startswith("error: ") and not _left(folder):
        return "clean: stopped", sent
    if code == 0 and not lines:
        return "clean: finished" + (" before the signal" if finished_before else ""), sent
    if code is not None and code < 0:
        return f"killed by signal {-code}", sent
    return f"exit {code}, {len(lines)} lines, left {_left(folder)}", sent


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tries", type=int, default=100)
    p.add_argument("--at", choices=("run", "after-output"), default="run")
    p.add_argument("--window", type=float, default=1.0, help="with --at after-output: seconds after the output")
    p.add_argument("--signal", choices=("SIGTERM", "SIGINT"), default="SIGTERM")
    p.add_argument("--burn", type=int, default=0, help="CPU burners at nice 19 beside the tries")
    p.add_argument("--seed", type=int, default=22)
    p.add_argument("command", nargs="*", help="PROG ARGS (default: the fleet-with-video transfer)")
    args = p.parse_args(argv)
    command = args.command or FLEET_VIDEO
    sig = getattr(signal, args.signal)
    rng = random.Random(args.seed)
    burners = [multiprocessing.Process(target=_burn, daemon=True) for _ in range(args.burn)]
    for b in burners:
        b.start()
    base = Path(tempfile.mkdtemp(prefix="signal-stress-"))
    try:
        duration = None
        if args.at == "run":  # the shorter of two runs: the first may fill numba's cache
            times = []
            for k in range(2):
                folder = base / f"measure{k}"
                folder.mkdir()
                t0 = time.perf_counter()
                proc = _start(command, folder)
                proc.communicate()
                times.append(time.perf_counter() - t0)
            duration = min(times)
            print(f"the command alone: {', '.join(f'{t:.1f}' for t in times)} s, exit {proc.returncode}", flush=True)
        ends: Counter = Counter()
        odd = []
        for i in range(args.tries):
            folder = base / f"try{i:04d}"
            folder.mkdir()
            moment = rng.uniform(0, args.window if args.at == "after-output" else 1.1 * duration)
            end, sent = one_try(command, sig, args.at, moment, folder)
            ends[end] += 1
            if not end.startswith("clean"):
                odd.append(f"try {i}: signal at {sent:.3f} s: {end}")
                print(odd[-1], flush=True)
            shutil.rmtree(folder, ignore_errors=True)
        print(f"{args.tries} tries, {args.signal} at {args.at}" + (f" (0-{args.window:g} s after)" if
                                                                   args.at == "after-output" else "") +
              f", {args.burn} burner(s):")
        for end, n in ends.most_common():
            print(f"  {n:4d}  {end}")
        return 0 if not odd else 1
    finally:
        for b in burners:
            b.terminate()
        shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
