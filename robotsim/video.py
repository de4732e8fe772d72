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
import tempfile

import numpy as np


class VideoWriter:
    """Context manager: ``with VideoWriter(path, (w, h), fps) as v: v.write(frame)``."""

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
        self._gen = None
        self._tmp: str | None = None

    def __enter__(self) -> "VideoWriter":
        import imageio_ffmpeg

        folder = os.path.dirname(os.path.abspath(self.path))
        os.makedirs(folder, exist_ok=True)
        fd, self._tmp = tempfile.mkstemp(prefix="." + os.path.basename(self.path) + ".", suffix=".partial.mp4",
                                         dir=folder)
        os.close(fd)
        self._gen = imageio_ffmpeg.write_frames(
            self._tmp,
            self.size,
            # Converting in-process (OpenCV's SIMD BT.601 limited range, the
            # same convention ffmpeg assumes) halves the bytes piped per frame.
            pix_fmt_in="yuv420p",
            pix_fmt_out="yuv420p",
            fps=self.fps,
            codec="libx264",
            quality=None,
            macro_block_size=2,
            ffmpeg_log_level="error",
            output_params=["-preset", self.preset, "-crf", str(self.crf), "-movflags", "+faststart",
                           "-f", "mp4"],
        )
        self._gen.send(None)
        return self

    def write(self, frame: np.ndarray) -> None:
        w, h = self.size
        if frame.shape != (h, w, 3) or frame.dtype != np.uint8:
            raise ValueError(f"frame must be uint8 {h}x{w}x3, got {frame.dtype} {frame.shape}")
        import cv2

        self._gen.send(cv2.cvtColor(frame, cv2.COLOR_RGB2YUV_I420))
        self.frames += 1

    def __exit__(self, exc_type, exc, tb) -> None:
        gen, tmp = self._gen, self._tmp
        self._gen = self._tmp = None
        try:
            if gen is not None:
                gen.close()
        except Exception:
            if exc_type is None:
                if tmp and os.path.exists(tmp):
                    os.remove(tmp)
                raise
        if exc_type is None and self.frames > 0:
            _chmod_like_new_file(tmp)
            os.replace(tmp, self.path)
        elif tmp and os.path.exists(tmp):
            os.remove(tmp)


def _chmod_like_new_file(path: str) -> None:
    """mkstemp makes files 0600; give the final file the permissions open() would have."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)
