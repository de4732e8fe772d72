"""The command-line kit (basekit.cli_kit, basekit.argtypes, basekit.flags) on all three command lines.

Every command line answers --version; bad flags, missing, undecodable and
unreadable files give one line and exit 2 with no traceback and nothing
written; Ctrl-C and SIGTERM stop with 130 and 143; every result JSON has the
one record shape; flag values absurd in size, non-finite or empty, and output
paths the OS would refuse, are refused when parsed, naming the limit.
"""

import argparse
import errno
import json
import os
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from basekit import argtypes
from basekit.cli_kit import Parser, error_line, run
from basekit.errors import InputError
from basekit.flags import add_config_args, config_flag, config_from_args
from discretizer.app.cli import main as discretizer_main
from neuromod.cli import main as neuromod_main
from robotsim.cli import main as robotsim_main
from tests.support import ROOT, refusal_line

MAIN = {"neuromod": neuromod_main, "robotsim": robotsim_main, "discretizer": discretizer_main}
FURNISHED = str(ROOT / "assets" / "maps" / "furnished.yaml")
ROOM30 = str(ROOT / "assets" / "maps" / "room30_a.yaml")
RECORD_KEYS = ["version", "command", "config", "seed", "wall_s"]


@pytest.mark.parametrize("prog", sorted(MAIN))
def test_every_command_line_answers_version(prog):
    out = subprocess.run([sys.executable, "-m", prog, "--version"], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0 and out.stdout.strip() == f"{prog} 0.1.0"


@pytest.fixture
def bad_files(tmp_path):
    undecodable = tmp_path / "latin1.yaml"
    undecodable.write_bytes("cell_size: 0.4\nname: caf\xe9\n".encode("latin-1"))
    genome = tmp_path / "latin1.json"
    genome.write_bytes(b'{"beta": 1.0, "name": "\xe9"}')
    folder = tmp_path / "a_folder.yaml"
    folder.mkdir()
    return {"undecodable": undecodable, "genome": genome, "folder": folder, "missing": tmp_path / "gone.yaml"}


def _cases(f, out):
    train = ["train", "--alpha", "1", "--gamma", "1", "--lam", "1", "--out", str(out)]
    run_ = ["run", "--controller", "bounce", "--seconds", "1", "--out", str(out)]
    transfer = ["transfer", "--alpha", "1", "--gamma", "0.1", "--lam", "1", "--steps", "3", "--out", str(out)]
    return [
        ("neuromod", train + ["--map", str(f["missing"])], "gone.yaml"),
        ("neuromod", train + ["--map", str(f["undecodable"])], "latin1.yaml: file is not UTF-8 text"),
        ("neuromod", train + ["--map", str(f["folder"])], "a_folder.yaml"),
        ("neuromod", train + ["--obstacles", "3", "--frobnicate"], "frobnicate"),
        ("neuromod", ["train-grn", "--genome", str(f["genome"]), "--obstacles", "0", "--out", str(out)],
         "latin1.json: file is not UTF-8 text"),
        ("robotsim", run_ + ["--map", str(f["missing"])], "gone.yaml"),
        ("robotsim", run_ + ["--map", str(f["undecodable"])], "latin1.yaml: file is not UTF-8 text"),
        ("robotsim", run_ + ["--map", FURNISHED, "--config", str(f["undecodable"])], "latin1.yaml"),
        ("robotsim", run_ + ["--map", str(f["folder"])], "a_folder.yaml"),
        ("robotsim", run_ + ["--map", FURNISHED, "--dirt", "full"], "--dirt"),  # renamed --dirt-layout
        ("discretizer", transfer + ["--map", str(f["missing"])], "gone.yaml"),
        ("discretizer", transfer + ["--map", str(f["undecodable"])], "latin1.yaml: file is not UTF-8 text"),
        ("discretizer", ["transfer", "--map", FURNISHED, "--genome", str(f["genome"]), "--out", str(out)],
         "latin1.json: file is not UTF-8 text"),
        ("discretizer", ["replay", "--log", str(f["missing"]), "--out", str(out)], "gone.yaml"),
        ("discretizer", transfer + ["--map", FURNISHED, "--sensing", "sonar"], "--sensing"),
    ]


@pytest.mark.parametrize("case", range(len(_cases({k: Path(k) for k in ("undecodable", "genome", "folder",
                                                                         "missing")}, Path("out")))))
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, monkeypatch, bad_files, case):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    prog, argv, needle = _cases(bad_files, out)[case]
    assert MAIN[prog](argv) == 2
    assert needle in refusal_line(capsys)
    assert not out.exists()


@pytest.mark.parametrize("prog, argv", [
    ("neuromod", ["train", "--map", "x.yaml", "--alpha", "2"]),
    ("robotsim", ["run", "--map", "x.yaml", "--controller", "bounce", "--seconds", "1e308", "--out", "o"]),
    ("discretizer", ["transfer", "--map", "x.yaml", "--alpha", "1", "--speedup", "inf", "--out", "o"]),
])
def test_a_subprocess_sees_one_line_and_no_traceback(tmp_path, prog, argv):
    proc = subprocess.run([sys.executable, "-m", prog, *argv], capture_output=True, text=True, cwd=tmp_path,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: ")
    assert list(tmp_path.iterdir()) == []


def _parser_with(handler):
    def build():
        p = Parser(prog="kit")
        p.set_defaults(handler=handler)
        return p

    return build


def test_the_wrapper_turns_os_errors_interrupts_and_sigterm_intorefusal_line(capsys):
    def os_error(args):
        raise OSError(errno.EACCES, "Permission denied", "/some/where/result.json")

    assert run(_parser_with(os_error), []) == 2
    assert refusal_line(capsys) == "error: /some/where/result.json: Permission denied"

    def interrupted(args):
        raise KeyboardInterrupt

    assert run(_parser_with(interrupted), []) == 130
    assert refusal_line(capsys) == "error: interrupted"

    def terminated(args):
        os.kill(os.getpid(), signal.SIGTERM)
        signal.sigtimedwait([], 0)  # the handler runs at the next bytecode boundary

    before = signal.getsignal(signal.SIGTERM)
    assert run(_parser_with(terminated), []) == 143
    assert refusal_line(capsys) == "error: terminated"
    assert signal.getsignal(signal.SIGTERM) is before

    def input_error(args):
        raise InputError("must be > 0", "maps/x.yaml", "cell_size")

    assert run(_parser_with(input_error), []) == 2
    assert refusal_line(capsys) == "error: maps/x.yaml: cell_size: must be > 0"


def test_an_undecodable_file_is_named(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_bytes(b"ok\n\xff\xfe")
    with pytest.raises(UnicodeDecodeError) as info:
        path.read_text(encoding="utf-8")
    assert error_line(info.value) == f"{path}: file is not UTF-8 text (byte 3)"


def _check_record(rec: dict, prog: str, argv: list[str]) -> None:
    assert list(rec)[:5] == RECORD_KEYS
    assert rec["version"] == "0.1.0" and rec["command"] == [prog, *argv]
    assert isinstance(rec["config"], dict) and rec["wall_s"] >= 0
    assert not {"wall_time_s", "evolution_seed"} & set(rec)


def test_result_records_have_one_shape(tmp_path, capsys):
    argv = ["train", "--obstacles", "30", "--alpha", "1", "--gamma", "0.1", "--lam", "1", "--episodes", "2",
            "--trace-floor", "0.001", "--seed", "3", "--out", str(tmp_path / "t")]
    assert neuromod_main(argv) == 0
    rec = json.loads((tmp_path / "t" / "result.json").read_text())
    _check_record(rec, "neuromod", argv)
    assert rec["seed"] == 3 and rec["config"]["trace_floor"] == 0.001  # a TrainConfig field the flags once missed

    argv = ["run", "--map", FURNISHED, "--controller", "bounce", "--seconds", "2", "--dirt-layout", "cells",
            "--out", str(tmp_path / "r")]
    assert robotsim_main(argv) == 0
    rec = json.loads((tmp_path / "r" / "result.json").read_text())
    _check_record(rec, "robotsim", argv)
    assert rec["seed"] == 0 and rec["config"]["dirt"]["initial"] == "cells"  # --seed defaults to 0 everywhere

    argv = ["transfer", "--map", ROOM30, "--alpha", "1", "--gamma", "0.1", "--lam", "1", "--episodes", "2",
            "--steps", "4", "--sensing", "oracle", "--controllers", "none", "--out", str(tmp_path / "x")]
    assert discretizer_main(argv) == 0
    rec = json.loads((tmp_path / "x" / "result.json").read_text())
    _check_record(rec, "discretizer", argv)
    assert rec["config"]["controllers"] == [] and rec["steps"] == 4


def _hostile(tmp_path):
    a_file = tmp_path / "plain.txt"  # the test writes it
    train = ["train", "--obstacles", "3", "--alpha", "1", "--gamma", "1", "--lam", "1"]
    out = ["--out", str(tmp_path / "out")]
    run_ = ["run", "--map", FURNISHED, "--controller", "bounce"]
    transfer = ["transfer", "--map", ROOM30, "--alpha", "1", "--gamma", "0.1", "--lam", "1"]
    return [
        ("neuromod", train + ["--steps", "1000000000000"] + out, ["--steps", "100000"]),
        ("neuromod", train + ["--episodes", "100000", "--steps", "100000"] + out, ["steps", "10000000"]),
        ("neuromod", train + ["--q-init", "nan"] + out, ["--q-init", "finite"]),
        ("neuromod", train + ["--seed", str(2**64)] + out, ["--seed", "4294967295"]),
        ("neuromod", train + ["--out", ""], ["--out", "empty"]),
        ("neuromod", train + ["--out", "/proc/self/runs"], ["--out", "/proc"]),
        ("neuromod", train + ["--out", str(a_file / "runs")], ["--out", "plain.txt", "is a file"]),
        ("neuromod", ["sweep", "--obstacles", "0", "--seeds", "1000000000"] + out, ["--seeds", "10000"]),
        ("neuromod", ["sweep", "--obstacles", "0", "--seeds", "1", "--values", ""] + out, ["--values", "at least"]),
        ("neuromod", ["sweep", "--obstacles", "0", "--seeds", "1", "--workers", "100000"] + out,
         ["--workers", "512"]),
        ("neuromod", ["evolve", "--obstacles", "0", "--population", "10000000"] + out, ["--population", "10000"]),
        ("neuromod", ["sweep", "--obstacles", "0", "--seeds", "1", "--scheduler", ""] + out, ["--scheduler", "empty"]),
        ("neuromod", ["ablation", "--obstacles", ""] + out, ["--obstacles", "at least"]),
        ("robotsim", run_ + ["--seconds", "1e308"] + out, ["--seconds", "86400"]),
        ("robotsim", run_ + ["--seconds", "inf"] + out, ["--seconds", "finite"]),
        ("robotsim", run_ + ["--accumulate", "nan"] + out, ["--accumulate", "finite"]),
        ("robotsim", ["render", "--map", FURNISHED, "--controller", "bounce", "--size", "100000",
                      "--out", str(tmp_path / "v.mp4")], ["--size", "4096"]),
        ("robotsim", ["render", "--map", FURNISHED, "--controller", "bounce", "--out", str(a_file / "v.mp4")],
         ["--out", "is a file"]),
        ("robotsim", ["drift", "--noise", ""], ["--noise", "at least"]),
        ("discretizer", transfer + ["--speedup", "inf"] + out, ["--speedup", "finite"]),
        ("discretizer", transfer + ["--steps", "1000000000000"] + out, ["--steps", "100000"]),
        ("discretizer", transfer + ["--episodes", "1000000000"] + out, ["--episodes", "100000"]),
        ("discretizer", transfer + ["--episodes", "100000", "--steps", "100000"] + out, ["steps", "10000000"]),
        ("discretizer", transfer + ["--controllers", ""] + out, ["--controllers", "at least"]),
        ("discretizer", transfer + ["--video", "/proc/v.mp4"] + out, ["--video", "/proc"]),
        ("discretizer", transfer + ["--record", str(a_file / "log.npz")] + out, ["--record", "is a file"]),
        ("discretizer", ["transfer-table", "--maps", ""] + out, ["--maps", "at least"]),
        ("discretizer", ["transfer-table", "--noises", ","] + out, ["--noises", "at least"]),
        ("discretizer", ["kidnap-table", "--trials", "1e9"] + out, ["--trials", "integer"]),
        ("discretizer", ["demo", "--out", ""], ["--out", "empty"]),
    ]


@pytest.mark.parametrize("case", range(len(_hostile(Path("tmp")))))
def test_hostile_flags_are_refused_when_parsed(tmp_path, capsys, monkeypatch, case):
    monkeypatch.chdir(tmp_path)  # where an empty --out would write
    (tmp_path / "plain.txt").write_text("x")
    prog, argv, needles = _hostile(tmp_path)[case]
    before = sorted(tmp_path.iterdir())
    assert MAIN[prog](argv) == 2
    line = refusal_line(capsys)
    assert all(n in line for n in needles), line
    assert sorted(tmp_path.iterdir()) == before


def test_number_types_check_form_finiteness_and_limits():
    steps = argtypes.positive(int, 100, "steps per episode")
    assert steps("7") == 7
    for text, needle in (("0", "> 0"), ("101", "at most 100 (steps per episode)"), ("1.5", "an integer"),
                         ("", "an integer")):
        with pytest.raises(argparse.ArgumentTypeError, match=needle.replace("(", r"\(").replace(")", r"\)")):
            steps(text)
    for text in ("nan", "inf", "-inf", "1e999"):
        with pytest.raises(argparse.ArgumentTypeError, match="finite"):
            argtypes.unit_float(text)
    assert argtypes.number_list(argtypes.unit_float)("0.1, 0.5,") == (0.1, 0.5)
    assert argtypes.name_list(("a", "b"), none_word="none")("none") == []
    with pytest.raises(argparse.ArgumentTypeError, match="unknown value 'c'"):
        argtypes.name_list(("a", "b"))("a,c")


@dataclass(frozen=True)
class _Toy:
    """A config whose fields are flags."""

    count: int = field(default=3, metadata=config_flag("how many", argtypes.positive(int, 10)))
    mode: str = field(default="x", metadata=config_flag("which mode", choices=("x", "y"), flag="--the-mode"))
    hidden: float = 1.5  # no metadata: not a flag


def test_flags_are_built_from_the_dataclass_fields():
    p = Parser(prog="toy")
    add_config_args(p, _Toy)
    text = p.format_help()
    assert "--count" in text and "how many (default 3)" in text and "--the-mode" in text and "--hidden" not in text
    assert config_from_args(_Toy, p.parse_args([])) == _Toy()
    assert config_from_args(_Toy, p.parse_args(["--count", "7", "--the-mode", "y"])) == _Toy(count=7, mode="y")
    with pytest.raises(InputError, match="--count"):
        p.parse_args(["--count", "11"])


def test_every_train_config_field_is_a_flag():
    from dataclasses import fields

    from neuromod.cli import build_parser
    from neuromod.training import TrainConfig

    sub = build_parser()._subparsers._group_actions[0].choices["train"]
    dests = {a.dest for a in sub._actions}
    assert {f.name for f in fields(TrainConfig)} <= dests


@pytest.mark.slow
def test_sigterm_stops_a_long_run_with_one_line_and_no_output(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "robotsim", "run", "--map", FURNISHED, "--controller", "bounce",
                             "--seconds", "86400", "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        with pytest.raises(subprocess.TimeoutExpired):
            proc.wait(timeout=4)  # well into the simulated day (it takes minutes)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143 and err == "error: terminated\n"
    assert not out.exists()


def test_a_stop_signal_inside_a_swallowing_callback_is_not_lost(capsys):
    # cffi prints and drops an exception raised in a callback from C; the wrapper retries outside it.
    swallowed = []
    callback_globals = {"__name__": "pymunk._callbacks", "os": os, "signal": signal, "swallowed": swallowed}
    exec("def callback():\n"
         "    try:\n"
         "        os.kill(os.getpid(), signal.SIGTERM)\n"
         "        for _ in range(10000):\n"
         "            pass\n"
         "    except BaseException as exc:\n"
         "        swallowed.append(exc)\n", callback_globals)

    def handler(args):
        callback_globals["callback"]()
        for _ in range(1000):
            signal.sigtimedwait([], 0.001)  # outside the callback the retried signal stops the run
        return 0

    assert run(_parser_with(handler), []) == 143
    assert swallowed == [] and refusal_line(capsys) == "error: terminated"


def _links(tmp_path):
    (tmp_path / "loop_a").symlink_to(tmp_path / "loop_b")
    (tmp_path / "loop_b").symlink_to(tmp_path / "loop_a")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "real").mkdir()
    (tmp_path / "to_real").symlink_to(tmp_path / "real")


@pytest.mark.parametrize("out, words", [
    ("loop_a", "is a symbolic link loop"),
    ("loop_a/runs/x", "is under"),
    ("dangling", "which does not exist"),
    ("dangling/runs", "is under"),
])
def test_an_out_through_a_broken_or_looping_link_is_refused_before_the_run(tmp_path, capsys, out, words):
    _links(tmp_path)
    argv = ["run", "--map", FURNISHED, "--controller", "bounce", "--seconds", "86400", "--out", str(tmp_path / out)]
    assert robotsim_main(argv) == 2  # at once: the simulated day would take minutes
    line = refusal_line(capsys)
    assert "--out" in line and words in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling", "loop_a", "loop_b", "real", "to_real"]


def test_an_out_through_a_good_link_is_accepted(tmp_path):
    _links(tmp_path)
    assert argtypes.out_dir(str(tmp_path / "to_real" / "x")) == tmp_path / "to_real" / "x"
    assert argtypes.out_file(".mp4")(str(tmp_path / "to_real" / "v.mp4")).name == "v.mp4"


def _immutable(path) -> bool:
    done = subprocess.run(["chattr", "+i", str(path)], capture_output=True)
    return done.returncode == 0


def test_an_out_whose_old_result_cannot_be_replaced_is_refused_before_the_run(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "result.json").write_text("{}")
    if not _immutable(out / "result.json"):
        pytest.skip("chattr +i needs CAP_LINUX_IMMUTABLE")
    try:
        argv = ["run", "--map", FURNISHED, "--controller", "bounce", "--seconds", "86400", "--out", str(out)]
        assert robotsim_main(argv) == 2
        assert "result.json is immutable" in refusal_line(capsys)
    finally:
        subprocess.run(["chattr", "-i", str(out / "result.json")])


def test_a_refusal_after_the_out_folder_was_made_leaves_no_folder(tmp_path, capsys):
    def late_refusal(args):
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "sub").mkdir(exist_ok=True)
        raise InputError("refused after the folder was made", "x.yaml", "start")

    def build():
        p = Parser(prog="kit")
        p.add_argument("--out", type=argtypes.out_dir)
        p.set_defaults(handler=late_refusal)
        return p

    (tmp_path / "kept").mkdir()
    assert run(build, ["--out", str(tmp_path / "new" / "deeper")]) == 2
    refusal_line(capsys)
    assert run(build, ["--out", str(tmp_path / "kept")]) == 2  # it existed: the command did not make it
    refusal_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept"] and (tmp_path / "kept" / "sub").is_dir()


def test_a_failed_command_keeps_what_it_wrote_in_a_folder_it_made(tmp_path, capsys):
    def interrupted(args):
        args.out.mkdir()
        (args.out / "checkpoint.json").write_text("{}")  # an evolution's: --resume needs it
        raise KeyboardInterrupt

    def build():
        p = Parser(prog="kit")
        p.add_argument("--out", type=argtypes.out_dir)
        p.set_defaults(handler=interrupted)
        return p

    assert run(build, ["--out", str(tmp_path / "evo")]) == 130
    assert (tmp_path / "evo" / "checkpoint.json").exists()


def test_a_stop_swallowed_by_a_c_callback_still_stops_the_run(capsys):
    # A C callback drops the exception raised in it (here: sys.unraisablehook, as ctypes and cffi call it).
    def handler(args):
        os.kill(os.getpid(), signal.SIGINT)
        try:
            signal.sigtimedwait([], 0)
        except KeyboardInterrupt as exc:
            sys.unraisablehook(type("U", (), {"exc_value": exc, "exc_type": type(exc), "exc_traceback": None,
                                              "err_msg": None, "object": None})())
        for _ in range(1000):
            signal.sigtimedwait([], 0.001)  # the stop is raised again, outside the callback
        return 0

    assert run(_parser_with(handler), []) == 130
    assert refusal_line(capsys) == "error: interrupted"


def test_an_error_a_stop_turns_into_inside_c_code_is_the_stop(capsys):
    def handler(args):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            signal.sigtimedwait([], 0)
        except KeyboardInterrupt:
            raise SystemError("<built-in function step> returned a result with an exception set") from None

    assert run(_parser_with(handler), []) == 143
    assert refusal_line(capsys) == "error: terminated"


def test_a_signal_while_the_command_line_imports_is_one_line(tmp_path):
    code = ("import sys; sys.argv = ['neuromod']\n"
            "from basekit.interrupt import stop_early\n"
            "stop_early('neuromod')\n"
            "import os, signal, time\n"
            "os.kill(os.getpid(), signal.{sig})\n"
            "time.sleep(30)  # the heavy imports\n")
    # The child starts as from a terminal, whatever launched the suite: a shell's background job (``make test &``)
    # ignores SIGINT, and a Python started so leaves it ignored, which stop_early then respects.
    as_from_a_terminal = lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)  # noqa: E731
    for sig, status, word in (("SIGINT", 130, "interrupted"), ("SIGTERM", 143, "terminated")):
        proc = subprocess.run([sys.executable, "-c", code.format(sig=sig)], capture_output=True, text=True,
                              cwd=ROOT, timeout=60, preexec_fn=as_from_a_terminal)
        assert proc.returncode == status and proc.stderr == f"error: {word}\n"


@pytest.mark.parametrize("pkg", sorted(MAIN))
def test_each_package_stops_cleanly_before_its_first_import(pkg):
    import ast

    tree = ast.parse((ROOT / pkg / "__init__.py").read_text())
    body = [n for n in tree.body if not (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant))]
    body = [n for n in body if not (isinstance(n, ast.ImportFrom) and n.module == "__future__")]
    first_imports = [n for n in body[:2] if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert [n.module for n in first_imports] == ["basekit.interrupt"]
    call = body[1]
    assert isinstance(call, ast.Expr) and call.value.func.id == "stop_early" and call.value.args[0].value == pkg


@pytest.mark.parametrize("text, words", [
    ("gopher://x", "unknown scheme 'gopher'"), ("::::", "brackets"), ("tcp://host:0", "[1, 65535]"),
    ("tcp://ho st:1", "malformed host"), ("tcp://[zz]:1", "not an IPv6 address"), ("ws://h:1", "unknown scheme"),
])
def test_a_malformed_scheduler_address_is_refused_when_parsed(text, words):
    with pytest.raises(argparse.ArgumentTypeError, match=words.replace("[", r"\[").replace("(", r"\(")):
        argtypes.scheduler_address(text)
    assert argtypes.scheduler_address("localhost:1") == "tcp://localhost:1"
    assert argtypes.scheduler_address("tcp://[::1]") == "tcp://[::1]:8786"


def _greeter(greeting: bytes | None):
    """A local TCP service that sends ``greeting`` to every connection (None: says nothing, as an HTTP server)."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            if greeting is not None:
                conn.sendall(greeting)

    threading.Thread(target=serve, daemon=True).start()
    return server, f"tcp://127.0.0.1:{server.getsockname()[1]}"


DASK_HELLO = bytes.fromhex("3a00000000000000" "0100000000000000" "2a00000000000000") + \
    b"\x83\xabcompression\xc0\xa6python\x93\x03\x0b\x07\xafpickle-protocol\x05"  # a scheduler's, as recorded


@pytest.mark.parametrize("greeting, words", [
    (None, "no Dask scheduler answered"), (b"SSH-2.0-OpenSSH_9.6\r\n", "claims"),
    (b"HTTP/1.0 400 Bad request\r\n\r\n", "claims"), (DASK_HELLO[:8] + b"\xff" * 58, "not Dask's handshake"),
])
def test_a_service_that_is_not_a_dask_scheduler_is_refused_quickly(greeting, words):
    import time

    from neuromod.parallel import probe_scheduler

    server, address = _greeter(greeting)
    try:
        t0 = time.monotonic()
        with pytest.raises(InputError, match=words) as err:
            probe_scheduler(address)
        assert err.value.field == "--scheduler" and "\n" not in str(err.value)
        assert time.monotonic() - t0 < 30  # a hang guard, not a speed figure: the probe gives up after 1 s
        probe_scheduler(_greeter(DASK_HELLO)[1])  # what a scheduler says passes
    finally:
        server.close()


def test_an_unreachable_scheduler_leaves_no_folder(tmp_path, capsys):
    server, address = _greeter(None)
    server.close()  # nothing listens there now
    out = tmp_path / "runs" / "sweep"
    argv = ["sweep", "--obstacles", "0", "--seeds", "1", "--values", "0.5", "--episodes", "1", "--steps", "5",
            "--quiet", "--scheduler", address, "--out", str(out)]
    assert neuromod_main(argv) == 2
    assert "--scheduler" in refusal_line(capsys) and list(tmp_path.iterdir()) == []
