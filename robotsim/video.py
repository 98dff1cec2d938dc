"""Browser-playable MP4 (H.264, yuv420p, moov atom first) through imageio-ffmpeg, written atomically.

OpenCV's own writer cannot encode H.264 from the pip wheels, so frames go to the
ffmpeg binary that ships with ``imageio-ffmpeg``: BGR frames are converted to I420
with OpenCV here and piped to ffmpeg, which encodes in its own process, in
parallel with the rendering. The video is written under a temporary name and
renamed when complete, so an interrupted recording never leaves a half-written
file under the final name. (It keeps its own temporary file rather than
:func:`robotsim.files.atomic_path`: the file stays open across many ``write``
calls and ``abort`` must also stop ffmpeg.)
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from types import TracebackType
from typing import Any

import cv2
import numpy as np


def check_output_path(path: str | Path, suffixes: tuple[str, ...] = (".mp4",)) -> Path:
    """Fail early, with a clear message, when ``path`` cannot be written."""
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise ValueError(f"output {p} must end in {' or '.join(suffixes)}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OSError(f"cannot create the folder {parent} for {p}: {exc.strerror}") from None
    if not parent.is_dir():
        raise OSError(f"cannot write {p}: {parent} is not a folder")
    if not os.access(parent, os.W_OK):
        raise OSError(f"cannot write {p}: the folder {parent} is not writable")
    if p.exists() and p.is_dir():
        raise OSError(f"cannot write {p}: it is a folder")
    return p


class VideoWriter:
    """Write BGR frames to an H.264 MP4; use as a context manager.

    On an exception inside the ``with`` block (KeyboardInterrupt included) the
    partial file is removed and nothing appears under ``path``.
    """

    def __init__(
        self, path: str | Path, width: int, height: int, fps: float = 30.0, crf: int = 26,
        preset: str = "veryfast",
    ) -> None:  # fmt: skip
        import imageio_ffmpeg

        self.path = check_output_path(path)
        if width % 2 or height % 2:
            raise ValueError(f"H.264 with yuv420p needs even frame sizes, got {width}x{height}")
        self.width, self.height, self.fps = width, height, fps
        self.tmp = self.path.with_name(f".{self.path.stem}.partial.mp4")
        self.frames = 0
        self._gen: Any = imageio_ffmpeg.write_frames(
            str(self.tmp),
            (width, height),
            pix_fmt_in="yuv420p",
            pix_fmt_out="yuv420p",
            fps=fps,
            codec="libx264",
            quality=None,
            macro_block_size=2,
            ffmpeg_log_level="error",
            output_params=["-preset", preset, "-crf", str(crf), "-movflags", "+faststart"],
        )
        self._gen.send(None)
        self._open = True

    def write(self, frame: np.ndarray) -> None:
        if frame.shape != (self.height, self.width, 3) or frame.dtype != np.uint8:
            raise ValueError(
                f"frame must be uint8 of shape ({self.height}, {self.width}, 3), got {frame.dtype} {frame.shape}"
            )
        # BGR -> I420 here (OpenCV, BT.601 limited range as decoders assume): half the bytes
        # through the pipe, and more exact than ffmpeg's default swscale (greys stay grey).
        self._gen.send(cv2.cvtColor(frame, cv2.COLOR_BGR2YUV_I420))
        self.frames += 1

    def close(self) -> Path:
        """Finish the file and move it to its final name."""
        if self._open:
            self._open = False
            self._gen.close()
            if self.frames == 0:
                self.tmp.unlink(missing_ok=True)
                raise ValueError(f"no frames were written to {self.path}")
            self.tmp.replace(self.path)
        return self.path

    def abort(self) -> None:
        """Stop and delete the partial file."""
        if self._open:
            self._open = False
            try:  # imageio-ffmpeg kills ffmpeg (instead of waiting for it) on a KeyboardInterrupt
                self._gen.throw(KeyboardInterrupt)
            except (KeyboardInterrupt, StopIteration, RuntimeError, OSError):
                pass
        self.tmp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def probe(path: str | Path) -> dict[str, Any]:
    """Codec, size, frame count and duration of a video, read back with ffmpeg."""
    import re

    import imageio_ffmpeg

    exe = imageio_ffmpeg.get_ffmpeg_exe()
    out = subprocess.run(
        [exe, "-hide_banner", "-i", str(path), "-map", "0:v:0", "-c", "copy", "-f", "null", "-"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    text = out.stderr
    m = re.search(r"Video: (\w+).*?, (\d+)x(\d+)", text)
    frames = re.findall(r"frame=\s*(\d+)", text)
    dur = re.search(r"Duration: (\d+):(\d+):([\d.]+)", text)
    info: dict[str, Any] = {"codec": m.group(1) if m else None}
    if m:
        info["width"], info["height"] = int(m.group(2)), int(m.group(3))
    info["frames"] = int(frames[-1]) if frames else None
    if dur:
        h, mi, s = dur.groups()
        info["duration"] = int(h) * 3600 + int(mi) * 60 + float(s)
    info["pix_fmt_yuv420p"] = "yuv420p" in text
    with open(path, "rb") as fh:
        head = fh.read(64 * 1024)
    info["moov_first"] = 0 <= head.find(b"moov") < max(head.find(b"mdat"), 0) or (
        head.find(b"moov") >= 0 and head.find(b"mdat") < 0
    )
    return info
