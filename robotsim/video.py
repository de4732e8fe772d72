"""Browser-playable H.264 MP4 through imageio-ffmpeg's bundled ffmpeg.

OpenCV's wheels carry no H.264 encoder (their ``mp4v`` files do not play in
browsers), so frames go to ffmpeg's libx264 as raw yuv420p, out as yuv420p with
the index at the front (``+faststart``) so a browser can start playing
before the whole file has arrived. The file is written under a temporary
name in the target folder and renamed into place only when complete, so a
failed run never leaves a half-written video behind.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from fractions import Fraction

import numpy as np

from basekit.atomic import atomic_path
from basekit.interrupt import interrupts_held


class VideoWriter:
    """Context manager: ``with VideoWriter(path, (w, h), fps) as v: v.write(frame)``.

    Frames go to a hidden ``.tmp`` file that is renamed to ``path`` only when
    the block ends without an exception and with at least one frame; on any
    exception (SIGTERM included, see ``basekit.cli_kit``) ffmpeg is stopped
    and the file removed. ffmpeg's messages are captured, never printed: they
    appear only inside the error they explain.
    """

    def __init__(self, path: str, size: tuple[int, int], fps: float = 30.0, crf: int = 23, preset: str = "ultrafast"):
        w, h = size
        if w % 2 or h % 2:
            raise ValueError(f"yuv420p needs even frame dimensions, got {w}x{h}")
        self.path = os.fspath(path)
        self.size = (int(w), int(h))
        self.fps = float(fps)
        self.crf = crf
        self.preset = preset
        self.frames = 0
        self._proc: subprocess.Popen | None = None
        self._log = None
        self._target = None

    def _command(self, out: str) -> list[str]:
        import imageio_ffmpeg

        w, h = self.size
        return [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-v", "error",
                # Converting in-process (OpenCV's SIMD BT.601 limited range, the
                # same convention ffmpeg assumes) halves the bytes piped per frame.
                "-f", "rawvideo", "-pix_fmt", "yuv420p", "-s", f"{w}x{h}",
                "-r", str(Fraction(self.fps).limit_denominator()), "-i", "-",
                "-an", "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-preset", self.preset, "-crf", str(self.crf),
                "-movflags", "+faststart", "-f", "mp4", out]

    def __enter__(self) -> "VideoWriter":
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        self._target = atomic_path(self.path)
        tmp = self._target.__enter__()
        try:
            self._log = tempfile.TemporaryFile()
            # Its own session: a Ctrl-C to the terminal's group reaches this process, which stops ffmpeg itself
            # (in _discard). A stop waits until Popen has returned: raised inside it, it would leave an ffmpeg
            # nobody knows of, which writes the temporary file again after it has been removed.
            with interrupts_held():
                self._proc = subprocess.Popen(self._command(str(tmp)), stdin=subprocess.PIPE,
                                              stdout=subprocess.DEVNULL, stderr=self._log, start_new_session=True)
        except BaseException:
            self._discard(*sys.exc_info())
            raise
        return self

    def write(self, frame: np.ndarray) -> None:
        w, h = self.size
        if frame.shape != (h, w, 3) or frame.dtype != np.uint8:
            raise ValueError(f"frame must be uint8 {h}x{w}x3, got {frame.dtype} {frame.shape}")
        import cv2

        try:
            self._proc.stdin.write(cv2.cvtColor(frame, cv2.COLOR_RGB2YUV_I420).tobytes())
        except BrokenPipeError:
            raise OSError(f"ffmpeg stopped while encoding {self.path}: {self._ffmpeg_said()}") from None
        self.frames += 1

    def _ffmpeg_said(self) -> str:
        self._log.seek(0)
        lines = self._log.read().decode("utf-8", "replace").strip().splitlines()
        return lines[-1] if lines else "no message"

    def _discard(self, exc_type, exc, tb) -> None:
        proc, log, target = self._proc, self._log, self._target
        self._proc = self._log = self._target = None
        if proc is not None:
            proc.kill()
            proc.wait()
            try:
                proc.stdin.close()
            except OSError:  # the frames still buffered for the killed ffmpeg
                pass
        if log is not None:
            log.close()
        if target is not None:
            target.__exit__(exc_type, exc, tb)

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self._discard(exc_type, exc, tb)
            return
        try:
            self._proc.stdin.close()
            code = self._proc.wait()
            if code != 0:
                raise OSError(f"ffmpeg failed (exit {code}) encoding {self.path}: {self._ffmpeg_said()}")
        except BaseException:
            self._discard(*sys.exc_info())
            raise
        if self.frames == 0:
            self._discard(ValueError, ValueError("no frames"), None)  # an empty video is not an output
            return
        self._log.close()
        self._proc = self._log = None
        target, self._target = self._target, None
        target.__exit__(None, None, None)
