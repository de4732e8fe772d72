"""Interrupted runs: SIGINT/SIGTERM to a sweep, an evolution or a render, to the parent or its whole group.

Each stops its workers (none outlives the parent), removes its temporary
files, leaves earlier complete outputs untouched, prints one line and no
traceback, and exits 130 (SIGINT) or 143 (SIGTERM); evolve says how to resume.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from neuromod.evolve_run import CHECKPOINT, content_digest
from tests.support import ROOT

EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}


def _start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", *args], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}, start_new_session=True)


def _children(pid: int) -> list[int]:
    run = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True)
    return [int(p) for p in run.stdout.split()]


def _wait_for(condition, timeout=60.0):
    t0 = time.monotonic()
    while not condition():
        assert time.monotonic() - t0 < timeout, "the command never started its work"
        time.sleep(0.05)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _interrupt(proc, sig, group: bool, workers: list[int]) -> str:
    (os.killpg if group else os.kill)(proc.pid, sig)
    err = proc.communicate(timeout=60)[1]
    _wait_for(lambda: not any(_alive(w) for w in workers), timeout=10)
    assert proc.returncode == EXIT[sig], err
    assert "Traceback" not in err and err.count("\n") == 1, err
    return err


def _hidden(folder) -> list[str]:
    return [n for root, _, names in os.walk(folder) for n in names if n.startswith(".") or n.endswith(".tmp")]


@pytest.mark.parametrize("sig, group", [
    pytest.param(signal.SIGTERM, False, id="SIGTERM-parent", marks=pytest.mark.slow),
    pytest.param(signal.SIGINT, True, id="SIGINT-group"),
])
def test_an_interrupted_sweep_stops_its_workers_and_keeps_the_old_outputs(tmp_path, sig, group):
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.csv").write_text("an earlier complete sweep\n")
    proc = _start(["neuromod", "sweep", "--obstacles", "0", "--seeds", "50", "--workers", "2", "--episodes", "50",
                   "--steps", "100", "--quiet", "--out", str(out)], tmp_path)
    _wait_for(lambda: len(_children(proc.pid)) >= 2)
    workers = _children(proc.pid)
    time.sleep(0.5)  # the workers are training
    err = _interrupt(proc, sig, group, workers)
    assert ("terminated" if sig == signal.SIGTERM else "interrupted") in err
    assert (out / "sweep.csv").read_text() == "an earlier complete sweep\n"
    assert sorted(os.listdir(out)) == ["sweep.csv"] and not _hidden(tmp_path)


def test_an_interrupted_evolution_keeps_its_last_checkpoint_and_says_how_to_resume(tmp_path):
    out = tmp_path / "evo"
    proc = _start(["neuromod", "evolve", "--obstacles", "0", "--runs", "2", "--population", "4",
                   "--generations", "500", "--episodes", "10", "--steps", "60", "--seed", "1", "--workers", "2",
                   "--quiet", "--out", str(out)], tmp_path)
    _wait_for(lambda: (out / CHECKPOINT).exists())
    workers = _children(proc.pid)
    err = _interrupt(proc, signal.SIGINT, True, workers)
    assert f"--resume {out}" in err and "--out" not in err.split("continue with:")[1]
    state = json.loads((out / CHECKPOINT).read_text())
    assert state["digest"] == content_digest({k: v for k, v in state.items() if k != "digest"})
    assert not (out / "result.json").exists() and not _hidden(tmp_path)


@pytest.mark.parametrize("sig", [pytest.param(signal.SIGTERM, id="SIGTERM"),
                                 pytest.param(signal.SIGINT, id="SIGINT", marks=pytest.mark.slow)])
def test_an_interrupted_render_leaves_no_partial_video(tmp_path, sig):
    (tmp_path / "v.mp4").write_bytes(b"an earlier video")
    proc = _start(["robotsim", "render", "--map", os.path.join(ROOT, "assets", "maps", "empty_room.yaml"),
                   "--controller", "bounce", "--seconds", "600", "--speedup", "1", "--size", "128",
                   "--out", str(tmp_path / "v.mp4")], tmp_path)
    _wait_for(lambda: _hidden(tmp_path))  # encoding has begun
    encoders = _children(proc.pid)
    _interrupt(proc, sig, True, encoders)
    assert os.listdir(tmp_path) == ["v.mp4"] and (tmp_path / "v.mp4").read_bytes() == b"an earlier video"


def test_workers_die_with_a_parent_killed_without_warning(tmp_path):
    proc = _start(["neuromod", "sweep", "--obstacles", "0", "--seeds", "50", "--workers", "2", "--episodes", "50",
                   "--steps", "100", "--quiet", "--out", str(tmp_path / "out")], tmp_path)
    _wait_for(lambda: len(_children(proc.pid)) >= 2)
    workers = _children(proc.pid)
    proc.kill()  # SIGKILL: no handler runs, the kernel's parent-death signal must stop the workers
    proc.communicate(timeout=30)
    _wait_for(lambda: not any(_alive(w) for w in workers), timeout=10)


def test_the_resume_hint_keeps_every_flag_but_the_output_folder():
    from pathlib import Path

    from neuromod.cli_evolution import resume_command

    command = ["neuromod", "evolve", "--obstacles", "30", "--out", "runs/a b", "--seed", "3", "--out=x"]
    assert resume_command(command, Path("runs/a b")) == "neuromod evolve --obstacles 30 --seed 3 --resume 'runs/a b'"


@pytest.mark.slow
def test_an_interrupted_table2_says_to_run_it_again_and_leaves_no_temporary(tmp_path):
    out = tmp_path / "t2"
    proc = _start(["neuromod", "table2", "--quick", "--workers", "2", "--quiet", "--out", str(out)], tmp_path)
    _wait_for(lambda: any(out.rglob(CHECKPOINT)), timeout=120)
    workers = _children(proc.pid)
    err = _interrupt(proc, signal.SIGTERM, True, workers)
    assert "terminated" in err and "running the same command again" in err
    assert not _hidden(tmp_path)
    for checkpoint in out.rglob(CHECKPOINT):
        state = json.loads(checkpoint.read_text())
        assert state["digest"] == content_digest({k: v for k, v in state.items() if k != "digest"})


def test_a_stop_while_the_program_leaves_does_not_kill_it_by_the_signal(tmp_path):
    """CPython resets the stop handlers to the default before its teardown, so a SIGTERM then (here: from an exit
    callback) would end a finished command by the signal (status -15); basekit.cli_kit.leave exits with the
    command's own status. tools/signal_stress.py --at after-output gives the timing version."""
    code = ("import atexit, os, signal, sys\n"
            "atexit.register(lambda: os.kill(os.getpid(), signal.SIGTERM))\n"
            "sys.argv = ['robotsim', 'run', '--map', 'nowhere.yaml', '--controller', 'bounce', '--out', 'o']\n"
            "from robotsim.cli import main\n"
            "main()\n"
            "raise SystemExit('main returned')\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert run.returncode == 2, (run.returncode, run.stderr)
    assert run.stderr.count("\n") == 1 and "nowhere.yaml" in run.stderr, run.stderr
    assert os.listdir(tmp_path) == []
