"""Browser-playable MP4 (H.264, yuv420p, moov atom first) through imageio-ffmpeg, written atomically.

OpenCV's own writer cannot encode H.264 from the pip wheels, so frames go to the
ffmpeg binary that ships with ``imageio-ffmpeg``: BGR frames are converted to I420
with OpenCV here and piped to ffmpeg, which encodes in its own process, in
parallel with the rendering. The video is written under a unique temporary name,
checked (ffmpeg's exit status, then the file read back) and renamed only then, so
neither an interrupted recording nor a failed encode (a full disk) leaves a file
under the final name. (It manages its temporary file itself rather than with
:func:`robotsim.files.atomic_path`: the file stays open across many ``write``
calls and ``abort`` must also stop ffmpeg.)
"""

from __future__ import annotations

import os
import re
import select
import subprocess
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import Any

import cv2
import imageio_ffmpeg
import numpy as np
from PIL import Image

from robotsim.files import (
    atomic_path,
    check_writable,
    fsync_file,
    remove_stale_partials,
    temporary_sibling,
)


def check_output_path(
    path: str | Path, suffixes: tuple[str, ...] = (".mp4",), name: str = "output"
) -> Path:
    """Fail early, with a clear message, when ``path`` cannot be written (``name``: what
    to call it, e.g. the flag that gave it)."""
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise ValueError(f"{name} {p} must end in {' or '.join(suffixes)}")
    # Nothing is created yet: a run that fails later leaves no folder behind.

    check_writable(p)
    return p


#: Seconds ffmpeg may go without taking a frame's data before the recording fails.
STALL_SECONDS = 120.0


class VideoWriter:
    """Write BGR frames to an H.264 MP4; use as a context manager.

    Frames are piped to an ffmpeg process writing a uniquely named temporary file
    (:func:`robotsim.files.temporary_sibling`). :meth:`close` checks ffmpeg's exit
    status, reads the file back (:func:`probe`: H.264, every frame, index first)
    and only then renames it to ``path``; a failure (a full disk, a killed ffmpeg)
    raises :class:`OSError` with ffmpeg's own message and leaves nothing under
    ``path``. On an exception inside the ``with`` block (KeyboardInterrupt
    included) ffmpeg is stopped and the partial file removed.
    """

    def __init__(
        self, path: str | Path, width: int, height: int, fps: float = 30.0, crf: int = 26,
        preset: str = "veryfast",
    ) -> None:  # fmt: skip


        self.path = check_output_path(path)
        if width % 2 or height % 2:
            raise ValueError(f"H.264 with yuv420p needs even frame sizes, got {width}x{height}")
        self.width, self.height, self.fps = width, height, fps
        self.tmp = temporary_sibling(self.path)
        self._made = [d for d in (self.path.parent, *self.path.parent.parents) if not d.exists()]
        """Folders this writer creates (removed again by :meth:`abort` if left empty)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)

        remove_stale_partials(self.path)
        self.frames = 0
        cmd = [
            imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-hide_banner", "-loglevel", "error",
            "-f", "rawvideo", "-pix_fmt", "yuv420p", "-s", f"{width}x{height}", "-r", f"{fps}",
            "-i", "-", "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-preset", preset,
            "-crf", str(crf), "-movflags", "+faststart", "-f", "mp4", str(self.tmp),
        ]  # fmt: skip
        # ffmpeg's messages go to a file, not a pipe: a pipe nobody reads can fill and block it
        self._log = tempfile.TemporaryFile()
        self._proc: subprocess.Popen[bytes] | None = subprocess.Popen(
            cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._log
        )
        assert self._proc.stdin is not None
        self._fd = self._proc.stdin.fileno()
        os.set_blocking(self._fd, False)

    def _ffmpeg_says(self) -> str:
        self._log.seek(0)
        lines = self._log.read().decode(errors="replace").strip().splitlines()
        return lines[-1] if lines else "no message"

    def write(self, frame: np.ndarray) -> None:
        """Encode one BGR ``uint8`` frame of the writer's size."""
        if frame.shape != (self.height, self.width, 3) or frame.dtype != np.uint8:
            raise ValueError(
                f"frame must be uint8 of shape ({self.height}, {self.width}, 3), got {frame.dtype} {frame.shape}"
            )
        if self._proc is None:
            raise ValueError(f"the video {self.path} is already closed")
        # BGR -> I420 here (OpenCV, BT.601 limited range as decoders assume): half the bytes
        # through the pipe, and more exact than ffmpeg's default swscale (greys stay grey).
        data = memoryview(cv2.cvtColor(frame, cv2.COLOR_BGR2YUV_I420).tobytes())
        try:
            self._send(data)
        except OSError as exc:
            if self._proc.poll() is None:  # stalled rather than dead: stop it
                self._proc.kill()
            code = self._proc.wait()
            said = self._ffmpeg_says() if code > 0 else str(exc)
            self.abort()
            raise OSError(
                f"cannot write {self.path}: ffmpeg stopped (exit {code}): {said}"
            ) from None
        self.frames += 1

    def _send(self, data: memoryview) -> None:
        """Write to ffmpeg's pipe without ever blocking in the kernel for long.

        The pipe is non-blocking and we wait for room in short ``select`` slices, so the
        main thread keeps returning to Python: a Ctrl-C delivered to another thread
        (tqdm's monitor, say) is then handled at once instead of after a blocked
        ``write`` returns, which it may never do if ffmpeg stalls. ffmpeg that takes
        no data for :data:`STALL_SECONDS` is an error.
        """

        assert self._proc is not None and self._proc.stdin is not None
        fd = self._fd
        waited_since = time.monotonic()
        while data:
            _, ready, _ = select.select([], [fd], [], 0.2)
            if not ready:
                if self._proc.poll() is not None:
                    raise BrokenPipeError("ffmpeg exited")
                if time.monotonic() - waited_since > STALL_SECONDS:
                    raise OSError(f"ffmpeg took no data for {STALL_SECONDS:g} s")
                continue
            try:
                n = os.write(fd, data)
            except BlockingIOError:
                continue
            data = data[n:]
            waited_since = time.monotonic()

    def close(self) -> Path:
        """Finish the file, check it, and move it to its final name."""
        proc, self._proc = self._proc, None
        if proc is None:
            return self.path
        try:
            assert proc.stdin is not None
            try:
                proc.stdin.close()
            except OSError:
                pass
            code = proc.wait()
            if self.frames == 0:
                raise ValueError(f"no frames were written to {self.path}")
            if code != 0:
                raise OSError(
                    f"cannot write {self.path}: ffmpeg exit {code}: {self._ffmpeg_says()}"
                )
            info = probe(self.tmp)
            if info["codec"] != "h264" or info["frames"] != self.frames or not info["moov_first"]:
                raise OSError(
                    f"cannot write {self.path}: the encoded file does not read back "
                    f"({info['frames']} of {self.frames} frames, codec {info['codec']})"
                )

            fsync_file(self.tmp)
            self.tmp.replace(self.path)
        finally:
            self.tmp.unlink(missing_ok=True)
            self._log.close()
        return self.path

    def abort(self) -> None:
        """Stop ffmpeg (without waiting for it to finish) and delete the partial file."""
        proc, self._proc = self._proc, None
        if proc is not None:
            proc.kill()
            proc.wait()
            if proc.stdin is not None:
                try:
                    proc.stdin.close()
                except OSError:
                    pass
            self._log.close()
        self.tmp.unlink(missing_ok=True)
        for folder in self._made:  # deepest first
            try:
                folder.rmdir()
            except OSError:
                break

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


def is_valid_video(path: str | Path) -> bool:
    """True when ``path`` is an H.264 MP4 that decodes with at least one frame."""
    try:
        info = probe(path)
    except OSError:
        return False
    return info["codec"] == "h264" and bool(info["frames"]) and bool(info["moov_first"])


def probe(path: str | Path) -> dict[str, Any]:
    """Codec, size, frame count and duration of a video, read back with ffmpeg."""


    if not Path(path).is_file():
        raise OSError(f"no video at {path}")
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


#: The widest GIF :class:`GifWriter` writes (slides show them small; a 1080p GIF is tens of MB).
GIF_MAX_WIDTH = 960


class GifWriter:
    """An animated GIF for slides: every ``every``-th BGR frame, at half size (at most
    :data:`GIF_MAX_WIDTH` px wide), with one palette for the whole clip.

    Frames are kept PNG-compressed in memory (about 0.1 MB each, instead of 1.5 MB raw at
    960x540). :meth:`close` builds a 256-colour :class:`FlatPalette` from frames spread
    over the whole clip, maps every frame onto it without dithering (the drawn colours
    stay exact, so the frames stay flat and Pillow stores only the region that changed
    from one frame to the next) and writes the file atomically
    (:func:`robotsim.files.atomic_path`).
    """

    def __init__(self, path: str | Path, width: int, height: int, fps: float, every: int) -> None:
        self.path = check_output_path(path, (".gif",))
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        scale = min(0.5, GIF_MAX_WIDTH / width)
        self.size = (max(1, round(width * scale)), max(1, round(height * scale)))
        self.every = every
        # GIF delays are in hundredths of a second
        self.duration_ms = max(20, 10 * round(100 * every / fps))
        self._seen = 0
        self._png: list[bytes] = []

    @property
    def frames(self) -> int:
        """Frames kept so far (one per ``every`` written)."""
        return len(self._png)

    def write(self, frame: np.ndarray) -> None:
        """Take one BGR ``uint8`` frame (kept when it is an ``every``-th one)."""
        keep = self._seen % self.every == 0
        self._seen += 1
        if keep:
            small = cv2.resize(frame, self.size, interpolation=cv2.INTER_AREA)
            ok, buf = cv2.imencode(".png", small, [cv2.IMWRITE_PNG_COMPRESSION, 1])
            if not ok:
                raise OSError(f"cannot encode a frame of {self.path}")
            self._png.append(buf.tobytes())

    def _rgb(self, i: int) -> np.ndarray:
        bgr = cv2.imdecode(np.frombuffer(self._png[i], np.uint8), cv2.IMREAD_COLOR)
        assert bgr is not None  # encoded by write() a moment ago
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def close(self) -> Path:
        """Build the palette, write the GIF and return its path."""

        if not self._png:
            raise ValueError(f"no frames were written to {self.path}")
        n = len(self._png)
        sample = np.concatenate(
            [self._rgb(i) for i in np.linspace(0, n - 1, min(n, 8)).astype(int)]
        )
        palette = FlatPalette(sample)
        frames = [palette.image(self._rgb(i)) for i in range(n)]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(self.path) as tmp:
            frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:],
                           duration=self.duration_ms, loop=0, optimize=False)  # fmt: skip
        self._png.clear()
        return self.path


class FlatPalette:
    """A 256-colour palette for the renderer's flat-colour frames, and an exact mapping.

    A *flat* colour is one some pixel shares with its four neighbours: the fills, lines
    and markers the renderer draws, however small (a hidden escape's red cross), have
    such pixels, anti-aliased edges hardly any. The palette holds up to ``exact`` flat
    colours of ``sample`` (an RGB image) as they are, the most common first, and
    median-cut colours of the remaining pixels (the edges) for the rest; a sample with
    256 colours or fewer is kept whole. (A median cut alone merges a small red cross into
    its surroundings when little else in the frame is red.) Each pixel maps to its
    nearest palette colour (Euclidean in RGB), without dithering, through a table of the
    24-bit colours met so far.
    """

    def __init__(self, sample: np.ndarray, exact: int = 224) -> None:

        packed = _packed(sample)
        colours = np.unique(packed)
        if len(colours) <= 256:
            keep = colours
        else:
            c = packed[1:-1, 1:-1]
            flat = ((c == packed[:-2, 1:-1]) & (c == packed[2:, 1:-1])
                    & (c == packed[1:-1, :-2]) & (c == packed[1:-1, 2:]))  # fmt: skip
            inner, counts = np.unique(c[flat], return_counts=True)
            keep = inner[np.argsort(-counts, kind="stable")[:exact]]
            rest = sample.reshape(-1, 3)[~np.isin(packed.ravel(), keep)]
            cut = Image.fromarray(rest.reshape(1, -1, 3)).quantize(
                colors=256 - len(keep), method=Image.Quantize.MEDIANCUT
            )
            values = cut.getpalette() or []  # r, g, b, r, g, b, ...
            extra = np.asarray(values[: 3 * (256 - len(keep))], np.int64).reshape(-1, 3)
            keep = np.unique(np.concatenate([keep, _packed(extra.astype(np.uint8))]))
        self.colours = np.stack([(keep >> 16) & 255, (keep >> 8) & 255, keep & 255], axis=1)
        self._lut = np.full(1 << 24, -1, np.int16)

    def indices(self, rgb: np.ndarray) -> np.ndarray:
        """The palette index of each pixel of an RGB image (``uint8``, same height and width)."""
        packed = _packed(rgb)
        idx = self._lut[packed]
        missing = np.unique(packed[idx < 0])
        if len(missing):
            pix = np.stack([(missing >> 16) & 255, (missing >> 8) & 255, missing & 255], axis=1)
            # |p - c|^2 up to the |p|^2 term, in float32: every term is an integer below
            # 2^24, so the distances and their ties are exact
            pal = self.colours.astype(np.float32)
            d = (pal**2).sum(axis=1)[None, :] - 2.0 * (pix.astype(np.float32) @ pal.T)
            self._lut[missing] = d.argmin(axis=1)
            idx = self._lut[packed]
        return idx.astype(np.uint8)

    def image(self, rgb: np.ndarray) -> Any:
        """The RGB image as a Pillow palette ("P") image on this palette."""

        img = Image.fromarray(self.indices(rgb), mode="P")
        img.putpalette(self.colours.astype(np.uint8).ravel().tolist())
        return img


def _packed(rgb: np.ndarray) -> np.ndarray:
    """Each RGB ``uint8`` triple of an array (last axis) as one integer 0xRRGGBB."""
    a = rgb.astype(np.int64)
    return (a[..., 0] << 16) | (a[..., 1] << 8) | a[..., 2]


def write_still(path: str | Path, frame: np.ndarray) -> Path:
    """One BGR frame as a small PNG for slides or a README: a 256-colour
    :class:`FlatPalette` without dithering (every colour the renderer filled with is kept
    exactly), written atomically; a third to a fifth of a full-colour PNG's size."""

    p = check_output_path(path, (".png",))
    rgb = cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
    still = FlatPalette(rgb).image(rgb)
    p.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(p) as tmp:
        still.save(tmp, format="PNG", optimize=True)
    return p
