"""The robotsim command line end to end: run, render (H.264 MP4), bench, and bad input."""

import json
import os
import subprocess
import sys

import pytest

from robotsim.cli import build_parser, main
from tests.support import MAPS, ROOT, refusal_line

FURNISHED = os.path.join(MAPS, "furnished.yaml")


def test_run_writes_result_json(tmp_path, capsys):
    out = tmp_path / "run1"
    rc = main(["run", "--map", FURNISHED, "--controller", "bounce", "--seconds", "20", "--seed", "4",
               "--noise", "mild", "--out", str(out)])
    assert rc == 0
    data = json.loads((out / "result.json").read_text())
    for key in ("floor_coverage", "time_to_90_s", "path_length_m", "redundancy", "bumps", "dirt_removed", "seed",
                "config", "version"):
        assert key in data
    assert data["seed"] == 4 and data["time_to_90_s"] is None and data["config"]["noise"]["slip_sigma"] > 0
    assert "floor coverage" in capsys.readouterr().out
    assert "coverage" not in data and "coverage" not in data["metrics"]
    assert [p.name for p in out.iterdir()] == ["result.json"]


def test_run_is_reproducible(tmp_path):
    args = ["run", "--map", FURNISHED, "--controller", "spiral", "--seconds", "15", "--seed", "9",
            "--noise", "realistic", "--out"]
    assert main(args + [str(tmp_path / "a")]) == 0
    assert main(args + [str(tmp_path / "b")]) == 0
    a = json.loads((tmp_path / "a" / "result.json").read_text())
    b = json.loads((tmp_path / "b" / "result.json").read_text())
    assert a["metrics"] == b["metrics"]


def test_render_writes_browser_playable_h264(tmp_path):
    import imageio_ffmpeg

    out = tmp_path / "clip.mp4"
    rc = main(["render", "--map", os.path.join(MAPS, "ros", "room.yaml"), "--controller", "wall",
               "--seconds", "12", "--speedup", "6", "--out", str(out)])
    assert rc == 0
    head = out.read_bytes()[:4096]
    assert b"ftyp" in head and b"moov" in head  # faststart: index first
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(out)],
                           capture_output=True, text=True)
    stream = [line for line in probe.stderr.splitlines() if "Video:" in line][0]
    assert "h264" in stream and "avc1" in stream and "yuv420p" in stream and "640x640" in stream
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4"]  # no temp files left


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["run", "--map", "no/such/map.yaml", "--controller", "bounce"], "no/such/map.yaml"),
        (["run", "--map", FURNISHED, "--controller", "zigzag"], "controller"),
        (["run", "--map", FURNISHED, "--controller", "bounce", "--noise", "loud"], "noise"),
        (["run", "--map", FURNISHED, "--controller", "bounce", "--seconds", "-5"], "--seconds"),
        (["run", "--map", FURNISHED, "--controller", "bounce", "--seed", "x"], "--seed"),
        (["run", "--map", FURNISHED, "--controller", "bounce", "--dirt-fraction", "2"], "--dirt-fraction"),
        (["run", "--map", FURNISHED, "--controller", "bounce", "--frobnicate"], "frobnicate"),
        (["render", "--map", FURNISHED, "--controller", "bounce", "--size", "641"], "--size"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_no_output(tmp_path, capsys, argv, needle):
    out = tmp_path / ("v.mp4" if argv[0] == "render" else "out")
    rc = main(argv + ["--out", str(out)])
    assert rc == 2
    assert needle in refusal_line(capsys)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "body, needle",
    [
        ("cell_size: 0.4\ngrid: [oops\n", "malformed YAML"),
        ('cell_size: 0.4\ngrid: ["..........", ".........."]\n', "grid"),
        ("cell_size: 0.4\ngrid:\n" + '  - ".........."\n' * 10
         + "obstacles:\n  - {type: rect, x: 3.9, y: 2, w: 1, h: 1}\n",
         "obstacles[0]"),
        ("cell_size: 0.4\ngrid:\n" + '  - "#........."\n' * 10 + "start: {x: 0.2, y: 2.0}\n", "start"),
        ("image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "image"),
    ],
)
def test_bad_maps_through_cli(tmp_path, capsys, body, needle):
    bad = tmp_path / "maps" / "bad.yaml"
    bad.parent.mkdir()
    bad.write_text(body)
    out = tmp_path / "v.mp4"
    assert main(["render", "--map", str(bad), "--controller", "bounce", "--out", str(out)]) == 2
    line = refusal_line(capsys)
    assert str(bad) in line and needle in line
    assert not out.exists()


def test_render_refuses_non_mp4_and_subprocess_has_no_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "robotsim", "render", "--map", FURNISHED, "--controller", "bounce",
         "--out", str(tmp_path / "v.avi")],
        capture_output=True, text=True, cwd=ROOT,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: ") and ".mp4" in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_help_everywhere(capsys):
    for argv in ([], ["run"], ["render"], ["bench"]):
        with pytest.raises(SystemExit) as info:
            main(argv + ["--help"])
        assert info.value.code == 0
        assert "usage:" in capsys.readouterr().out


def test_parser_is_extensible():
    from robotsim import cli

    @cli.command
    def _add_example(sub):
        sub.add_parser("extension-example", help="a demo").set_defaults(handler=lambda args: 0)

    try:
        assert main(["extension-example"]) == 0
        assert "extension-example" in build_parser().format_help()
    finally:
        cli._COMMANDS.remove(_add_example)


def test_bench_json_small(capsys):
    assert main(["bench", "--json", "--seconds", "5", "--frames", "10", "--repeats", "1"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["realtime_factor"] > 0 and data["render_fps"] > 0
    assert data["realtime_factor_cpu"] > 0 and data["bare_pymunk_realtime_factor_cpu"] > 0
    assert data["realtime_factor_vs_bare_pymunk"] == pytest.approx(
        data["realtime_factor_cpu"] / data["bare_pymunk_realtime_factor_cpu"])
    assert data["living_vs_static"] == pytest.approx(data["realtime_factor_living"] / data["realtime_factor_furnished"])
    assert data["fleet_robots"] == 4 and data["fleet_vs_one_robot"] == pytest.approx(
        data["fleet_realtime_factor"] / data["realtime_factor"])


def test_config_file_and_result_json_reproduce_a_run(tmp_path):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("noise: {slip_sigma: 0.02, odom_alpha: [0.01, 0.01, 0.01, 0.01]}\n"
                   "dirt: {initial: cells, initial_fraction: 0.5}\n")
    base = ["run", "--map", FURNISHED, "--controller", "bounce", "--seconds", "10", "--seed", "2"]
    assert main(base + ["--config", str(cfg), "--out", str(tmp_path / "a")]) == 0
    first = json.loads((tmp_path / "a" / "result.json").read_text())
    assert first["config"]["noise"]["slip_sigma"] == 0.02 and first["config"]["dirt"]["initial"] == "cells"
    assert main(base + ["--config", str(tmp_path / "a" / "result.json"), "--out", str(tmp_path / "b")]) == 0
    again = json.loads((tmp_path / "b" / "result.json").read_text())
    assert again["metrics"] == first["metrics"] and again["config"] == first["config"]


def test_bad_config_file(tmp_path, capsys):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("robot: {radius: -0.1}\n")
    rc = main(["run", "--map", FURNISHED, "--controller", "bounce", "--config", str(cfg),
               "--out", str(tmp_path / "out")])
    assert rc == 2
    line = refusal_line(capsys)
    assert str(cfg) in line and "robot.radius" in line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("body, field", [("dt: .inf\n", "dt"), ("robot: {fan_angles_deg: [0, .nan]}\n",
                                                                 "robot.fan_angles_deg[1]")])
def test_a_config_number_must_be_finite(tmp_path, capsys, body, field):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(body)
    assert main(["run", "--map", FURNISHED, "--controller", "bounce", "--config", str(cfg),
                 "--out", str(tmp_path / "out")]) == 2
    line = refusal_line(capsys)
    assert f"{field}: must be finite" in line and not (tmp_path / "out").exists()


def test_failed_render_leaves_no_video(tmp_path):
    import numpy as np

    from robotsim.video import VideoWriter

    target = tmp_path / "v.mp4"
    with pytest.raises(RuntimeError):
        with VideoWriter(str(target), (64, 64), fps=10) as video:
            for _ in range(5):
                video.write(np.zeros((64, 64, 3), np.uint8))
            raise RuntimeError("controller crashed mid-episode")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="even"):
        VideoWriter(str(target), (65, 64))
