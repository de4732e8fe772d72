"""basekit.atomic: outputs appear whole with a new file's permissions, or not at all, and leave no temporary file."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from basekit.atomic import TEMP_SUFFIX, atomic_file, atomic_path, save_figure, write_atomic, write_json
from basekit.cli_kit import Terminated


def _mode_of_new_file(tmp_path) -> int:
    probe = tmp_path / "probe"
    probe.write_text("")
    mode = os.stat(probe).st_mode & 0o777
    probe.unlink()
    return mode


@pytest.mark.parametrize("data", ["text é\n", b"\x00bytes"])
def test_a_written_file_has_the_content_and_the_mode_of_a_new_file(tmp_path, data):
    expected = _mode_of_new_file(tmp_path)
    write_atomic(tmp_path / "out", data)
    assert (tmp_path / "out").read_bytes() == (data.encode() if isinstance(data, str) else data)
    assert os.stat(tmp_path / "out").st_mode & 0o777 == expected
    assert os.listdir(tmp_path) == ["out"]


def test_an_old_umask_gives_the_file_what_open_would_give_it(tmp_path):
    old = os.umask(0o027)
    try:
        write_atomic(tmp_path / "out", "x")
        assert os.stat(tmp_path / "out").st_mode & 0o777 == 0o640
    finally:
        os.umask(old)


@pytest.mark.parametrize("interrupt", [KeyboardInterrupt, Terminated, SystemExit, ValueError])
def test_an_interrupted_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, interrupt):
    (tmp_path / "out.json").write_text("old")
    with pytest.raises(interrupt):
        with atomic_file(tmp_path / "out.json") as fh:
            fh.write(b"half")
            raise interrupt()
    assert (tmp_path / "out.json").read_text() == "old" and os.listdir(tmp_path) == ["out.json"]


def test_the_temporary_name_is_hidden_and_does_not_look_finished(tmp_path):
    with atomic_path(tmp_path / "clip.mp4") as tmp:
        assert tmp.name.startswith(".clip.mp4.") and tmp.name.endswith(TEMP_SUFFIX)
        assert tmp.parent == tmp_path and not tmp.name.endswith(".mp4")
        tmp.write_bytes(b"video")
    assert os.listdir(tmp_path) == ["clip.mp4"]


def test_json_refuses_nan_when_asked_and_writes_nothing(tmp_path):
    write_json(tmp_path / "a.json", {"x": [1, 2.5]})
    assert json.loads((tmp_path / "a.json").read_text()) == {"x": [1, 2.5]}
    with pytest.raises(ValueError):
        write_json(tmp_path / "b.json", {"x": float("nan")}, allow_nan=False)
    assert os.listdir(tmp_path) == ["a.json"]


def test_a_figure_is_written_whole_and_closed(tmp_path):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot(np.arange(3))
    save_figure(fig, tmp_path / "f.png", dpi=50)
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.fignum_exists(fig.number)
    fig, _ = plt.subplots()
    with pytest.raises(ValueError):
        save_figure(fig, tmp_path / "g.png", format="no-such-format")
    assert os.listdir(tmp_path) == ["f.png"] and not plt.fignum_exists(fig.number)


def test_a_video_that_fails_or_is_interrupted_leaves_nothing(tmp_path):
    from robotsim.video import VideoWriter

    frame = np.zeros((64, 64, 3), np.uint8)
    with pytest.raises(Terminated):
        with VideoWriter(str(tmp_path / "v.mp4"), (64, 64), fps=10) as video:
            video.write(frame)
            raise Terminated()
    assert os.listdir(tmp_path) == []
    with VideoWriter(str(tmp_path / "v.mp4"), (64, 64), fps=10):
        pass  # no frame: no video
    assert os.listdir(tmp_path) == []
    with VideoWriter(str(tmp_path / "v.mp4"), (64, 64), fps=10) as video:
        video.write(frame)
    assert os.listdir(tmp_path) == ["v.mp4"] and os.path.getsize(tmp_path / "v.mp4") > 0
