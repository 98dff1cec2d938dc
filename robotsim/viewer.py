"""A live window for the frames the videos are made of (pygame, an optional extra).

:class:`Viewer` shows BGR frames at a frame rate, with keys to control playback:

===============  ===========================================================
``space``        pause / resume
``right`` ``.``  one frame forward (while paused)
``+`` ``up``     twice as fast (up to 64x)
``-`` ``down``   half as fast (down to 1/16x)
``f``            fullscreen / back to the window
``q`` ``esc``    quit (so does closing the window)
===============  ===========================================================

The window shows the frame pixel for pixel. Fullscreen, on a screen of another size,
the frame is scaled to fit (bilinear, ``cv2.resize``) and centred on black.

A badge in the window's top-right corner says when playback is not plain real time:
``paused (space: resume, right: step)``, the speed (``2x``, ``0.5x``), or ``behind: 21 of
30 fps`` when frames come slower than asked. At 1x, keeping up, nothing is drawn over the
frame, so the window is the recorded video's frame. The badge is drawn in the window
only, never into the frame, so a recorded video never has it.

When frames come slower than asked (the median interval over :data:`LAG_WINDOW_S` of
playback is more than 1/:data:`LAG_RATIO` of the asked one), it warns once
(:class:`ViewerLagWarning`), naming the rate reached, the rate asked and what to do.

Frames go to the window as a surface on their own pixels (``pygame.image.frombuffer``,
no copy), and on X11 the viewer asks SDL for its shared-memory framebuffer
(``SDL_FRAMEBUFFER_ACCELERATION=0``, unless that variable is set): SDL's default there
uploads each frame as an OpenGL texture, which under Xvfb (Mesa's software OpenGL) took
~10 ms a frame at 1920x1080, against under 1 ms (``python -m benchmarks.viewer``).

It needs ``pygame`` (``pip install 'robotsim[view]'``) and a display (``DISPLAY``
on X11; a test runs it under Xvfb). The Gymnasium env's ``render_mode="human"``
and ``robotsim view`` draw through it.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
import warnings
from typing import Any

import cv2
import numpy as np

#: Slowest and fastest playback, as multiples of the frame rate.
MIN_SPEED, MAX_SPEED = 1.0 / 16.0, 64.0
#: Seconds of playback (at one speed, not paused) over which the viewer judges its rate.
LAG_WINDOW_S = 2.0
#: The share of the asked rate below which the viewer is behind.
LAG_RATIO = 0.9
#: The badge's text while paused.
PAUSED = "paused (space: resume, right: step)"


class ViewerError(OSError):
    """The live viewer cannot open: pygame is missing or there is no display (an
    :class:`OSError`, so the command line reports it in one line, exit status 2)."""


class NoDisplayError(ViewerError):
    """There is no display to open a window on (none set, or one that does not answer):
    ``robotsim view`` stops with it, the Gymnasium env's ``render_mode="human"`` warns
    and draws off-screen."""


class ViewerLagWarning(RuntimeWarning):
    """The viewer shows frames slower than asked (said once per window)."""


def _pygame() -> Any:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    if not os.environ.get("XDG_RUNTIME_DIR"):  # SDL prints an error line without one

        runtime = os.path.join(tempfile.gettempdir(), f"robotsim-xdg-{getattr(os, 'getuid', lambda: 0)()}")
        os.makedirs(runtime, mode=0o700, exist_ok=True)
        os.environ["XDG_RUNTIME_DIR"] = runtime
    try:
        import pygame  # optional (the view extra) and slow to import
    except ImportError:
        raise ViewerError(
            "the live viewer needs pygame: pip install 'robotsim[view]' (or pip install pygame)"
        ) from None
    return pygame


class Viewer:
    """A window showing BGR frames at ``fps`` x ``speed``, with pause, step, speed and
    fullscreen keys.

    :meth:`show` draws a frame and waits until it is due (or, while paused, until a
    key steps or resumes); it returns ``False`` once the user quits. The viewer keeps
    the last frame (a reference, not a copy) to draw it again while paused, when a key
    changes the badge or the fullscreen.
    """

    def __init__(self, width: int, height: int, fps: float = 30.0, title: str = "robotsim",
                 speed: float = 1.0) -> None:  # fmt: skip
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        if not (np.isfinite(speed) and MIN_SPEED <= speed <= MAX_SPEED):
            raise ValueError(f"speed must be within {MIN_SPEED:g}..{MAX_SPEED:g}, got {speed!r}")
        pg = self._pg = _pygame()
        if os.environ.get("SDL_VIDEODRIVER") not in ("dummy", "offscreen") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            raise NoDisplayError(
                "the live viewer needs a display: DISPLAY is not set (on a server, run it "
                "under Xvfb: xvfb-run robotsim view ...; or record a video instead)"
            )
        self.width, self.height, self.fps, self.speed = width, height, fps, speed
        self.title = title
        self.paused = False
        self.quit = False
        self.fullscreen = False
        self.frames = 0
        #: The badge drawn in the window now (``None``: nothing over the frame).
        self.badge: str | None = None
        #: The rate reached (frames/s) while behind the asked one, else ``None``.
        self.behind: float | None = None
        #: Where the badge is in the window (a ``pygame.Rect``; ``None`` without one).
        self.badge_rect: Any = None
        #: Whether it has warned that it falls behind (once per viewer).
        self.warned = False
        self._frame: np.ndarray | None = None  # the last frame shown
        self._fit: tuple[int, int, int, int] | None = None  # where a scaled frame goes
        self._scaled: np.ndarray | None = None  # its pixels, reused frame to frame
        self._font: Any = None
        self._badges: dict[tuple[str, int], Any] = {}
        self._opened = 0  # windows made (a fullscreen key makes one)
        self._drawn: tuple[str | None, int] = (None, 0)  # the badge and window last drawn
        self._window: tuple[float, bool] | None = None  # the lag window's speed, fullscreen
        self._since = 0.0
        self._last = 0.0
        self._intervals: list[float] = []
        self._drawing: list[float] = []
        self._env_set = False
        try:
            pg.display.init()
            driver = pg.display.get_driver()
            asked = os.environ.get("SDL_VIDEODRIVER")
            if driver in ("dummy", "offscreen") and driver != asked:
                # SDL falls back to an invisible driver when the display does not answer
                pg.display.quit()
                raise NoDisplayError(
                    f"the live viewer cannot open a window: the display "
                    f"{os.environ.get('DISPLAY') or os.environ.get('WAYLAND_DISPLAY')!r} does "
                    f"not answer (SDL fell back to its {driver!r} driver, which shows nothing)"
                )
            if driver == "x11" and "SDL_FRAMEBUFFER_ACCELERATION" not in os.environ:
                # X11's shared-memory framebuffer, not an OpenGL texture a frame (SDL reads
                # the hint when a window's surface is made; restored on close)
                os.environ["SDL_FRAMEBUFFER_ACCELERATION"] = "0"
                self._env_set = True
            self._open()
        except pg.error as exc:
            self._restore_env()
            raise ViewerError(f"the live viewer cannot open a window: {exc}") from None
        pg.display.set_caption(title)
        self._due = time.perf_counter()

    # -- the window ------------------------------------------------------------------------
    def _open(self) -> None:
        """(Re)make the window, fullscreen or of the frame's size, and where frames go."""
        pg = self._pg
        if self.fullscreen:
            self.screen = pg.display.set_mode((0, 0), pg.FULLSCREEN)
        else:
            self.screen = pg.display.set_mode((self.width, self.height))
            for _ in range(3):  # leaving fullscreen, pygame's first surface can keep its size
                if self.screen.get_size() == (self.width, self.height):
                    break
                self.screen = pg.display.set_mode((self.width, self.height))
        sw, sh = self.screen.get_size()
        self._fit, self._scaled = None, None
        if (sw, sh) != (self.width, self.height):
            s = min(sw / self.width, sh / self.height)
            w, h = max(1, round(self.width * s)), max(1, round(self.height * s))
            self._fit = ((sw - w) // 2, (sh - h) // 2, w, h)
            self._scaled = np.empty((h, w, 3), np.uint8)
        self.screen.fill((0, 0, 0))
        self._badges.clear()
        self._opened += 1

    def _toggle_fullscreen(self) -> None:
        self.fullscreen = not self.fullscreen
        try:
            self._open()
        except self._pg.error as exc:
            self.fullscreen = False
            self._open()
            warnings.warn(f"the live viewer cannot go fullscreen: {exc}", RuntimeWarning, stacklevel=4)

    def _badge_text(self) -> str | None:
        if self.paused:
            return PAUSED
        parts = [] if self.speed == 1 else [f"{self.speed:g}x"]
        if self.behind is not None:
            parts.append(f"behind: {self.behind:.0f} of {self.fps * self.speed:g} fps")
        return "  ".join(parts) or None

    def _badge_surface(self, text: str) -> Any:
        """The badge, white on translucent black, sized to the window (cached)."""
        pg = self._pg
        sw, sh = self.screen.get_size()
        size = max(14, min(sh // 30, sw // 40))
        key = (text, size)
        if key not in self._badges:
            if len(self._badges) > 64:  # "behind: N of M fps" changes its N
                self._badges.clear()
            if self._font is None:
                pg.font.init()
                self._font = {}
            while True:  # as large as fits the window's width
                if size not in self._font:
                    self._font[size] = pg.font.Font(None, size)
                label = self._font[size].render(text, True, (255, 255, 255))
                if label.get_width() + size <= sw or size <= 8:
                    break
                size -= 2
            pad = max(2, size // 4)
            box = pg.Surface((label.get_width() + 2 * pad, label.get_height() + 2 * pad), pg.SRCALPHA)
            box.fill((0, 0, 0, 170))
            box.blit(label, (pad, pad))
            self._badges[key] = box
        return self._badges[key]

    def _draw(self) -> None:
        """The last frame (scaled to fit, fullscreen) and the badge, then flip."""
        pg = self._pg
        frame = self._frame
        if self._fit is not None:
            self.screen.fill((0, 0, 0))  # the borders, and where a badge was
        if frame is not None:
            if self._fit is None:  # a surface on the frame's own pixels: no copy, no swap
                self.screen.blit(pg.image.frombuffer(frame, (self.width, self.height), "BGR"), (0, 0))
            else:
                x, y, w, h = self._fit
                assert self._scaled is not None
                cv2.resize(frame, (w, h), dst=self._scaled, interpolation=cv2.INTER_LINEAR)
                self.screen.blit(pg.image.frombuffer(self._scaled, (w, h), "BGR"), (x, y))
        self.badge = self._badge_text()
        self._drawn = (self.badge, self._opened)
        self.badge_rect = None
        if self.badge is not None:
            box = self._badge_surface(self.badge)
            margin = max(2, box.get_height() // 3)
            x = max(0, self.screen.get_width() - box.get_width() - margin)
            self.badge_rect = self.screen.blit(box, (x, margin))
        pg.display.flip()

    # -- keys ------------------------------------------------------------------------------
    def _handle(self, event: Any) -> bool:
        """Apply one event; whether it asks for the next frame (a step while paused)."""
        pg = self._pg
        if event.type == pg.QUIT:
            self.quit = True
        elif event.type == pg.KEYDOWN:
            key = event.key
            if key in (pg.K_q, pg.K_ESCAPE):
                self.quit = True
            elif key == pg.K_SPACE:
                self.paused = not self.paused
                self._due = time.perf_counter()
            elif key in (pg.K_RIGHT, pg.K_PERIOD):
                return True
            elif key in (pg.K_PLUS, pg.K_EQUALS, pg.K_KP_PLUS, pg.K_UP):
                self.speed = min(MAX_SPEED, self.speed * 2)
            elif key in (pg.K_MINUS, pg.K_KP_MINUS, pg.K_DOWN):
                self.speed = max(MIN_SPEED, self.speed / 2)
            elif key == pg.K_f:
                self._toggle_fullscreen()
        return False

    def _caption(self) -> None:
        state = PAUSED if self.paused else f"{self.speed:g}x"
        self._pg.display.set_caption(f"{self.title}  [{state}]  frame {self.frames}")

    # -- pace ------------------------------------------------------------------------------
    def _judge(self, start: float, end: float, stepped: bool) -> None:
        """Keep the intervals between frames shown at one speed and, every
        :data:`LAG_WINDOW_S` of them, judge whether they come as fast as asked (their
        median, so that one stall, such as the next episode being simulated, is not)."""
        state = (self.speed, self.fullscreen)
        if self.paused or stepped or state != self._window:  # a new window
            self._window = None if self.paused or stepped else state
            self._since, self._intervals, self._drawing = end, [], []
            self.behind = None
        else:
            self._intervals.append(end - self._last)
            self._drawing.append(end - start)
        self._last = end
        if end - self._since < LAG_WINDOW_S or len(self._intervals) < 5:
            return
        asked = self.fps * self.speed
        interval = statistics.median(self._intervals)
        reached = 1.0 / interval
        self.behind = reached if reached < LAG_RATIO * asked else None
        if self.behind is not None and not self.warned:
            self.warned = True
            drawing = statistics.median(self._drawing)
            warnings.warn(
                f"the live viewer cannot keep up: it shows {reached:.1f} frames/s of the "
                f"{asked:g} asked ({self.speed:g}x of {self.fps:g} fps; a frame takes "
                f"{interval * 1e3:.1f} ms, {drawing * 1e3:.1f} ms of it in the window and "
                f"{(interval - drawing) * 1e3:.1f} ms making it). A smaller frame "
                f"(robotsim view --size) or a lower speed (--speed, the - key) keeps up",
                ViewerLagWarning, stacklevel=3,
            )  # fmt: skip
        self._since, self._intervals, self._drawing = end, [], []

    def show(self, bgr: np.ndarray) -> bool:
        """Draw one BGR ``uint8`` frame of the window's size and wait until the next is
        due; ``False`` when the user has quit (the frame is then not drawn)."""
        if bgr.shape != (self.height, self.width, 3) or bgr.dtype != np.uint8:
            raise ValueError(
                f"frame must be uint8 of shape ({self.height}, {self.width}, 3), got "
                f"{bgr.dtype} {bgr.shape}"
            )
        pg = self._pg
        stepped = False
        for event in pg.event.get():
            stepped |= self._handle(event)
        while self.paused and not stepped and not self.quit:  # wait for a key
            if (self._badge_text(), self._opened) != self._drawn:
                self._draw()  # the last frame again, in the state it is paused in
            self._caption()
            stepped = self._handle(pg.event.wait(100))
        if self.quit:
            return False
        start = time.perf_counter()
        self._frame = np.ascontiguousarray(bgr)
        self._draw()
        self.frames += 1
        if self.frames % 15 == 1:
            self._caption()
        end = time.perf_counter()
        self._judge(start, end, stepped)
        if not self.paused:
            self._due += 1.0 / (self.fps * self.speed)
            if self._due > end:
                time.sleep(self._due - end)
            else:
                self._due = end  # behind: do not rush to catch up
        return True

    def read_back(self) -> np.ndarray:
        """What the window shows now, as a BGR ``uint8`` array (for tests): the frame,
        with the badge when there is one; fullscreen, the whole screen."""
        rgb = self._pg.surfarray.array3d(self._pg.display.get_surface())
        return np.ascontiguousarray(rgb.swapaxes(0, 1)[:, :, ::-1])

    def _restore_env(self) -> None:
        if self._env_set:
            os.environ.pop("SDL_FRAMEBUFFER_ACCELERATION", None)
            self._env_set = False

    def close(self) -> None:
        """Close the window."""
        self._pg.display.quit()
        self._restore_env()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
