"""The live viewer: the Gymnasium env's render_mode="human" and robotsim view, under Xvfb."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest


@pytest.fixture(scope="module")
def display() -> Iterator[str]:
    """A virtual X display (Debian's xvfb, installed by make test) for the module's tests."""
    exe = shutil.which("Xvfb")
    if exe is None:
        raise RuntimeError("Xvfb is not installed: `apt-get install xvfb` (make test does it)")
    for n in range(90, 130):
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists():
            break
    proc = subprocess.Popen(
        [exe, f":{n}", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 10
    while not Path(f"/tmp/.X11-unix/X{n}").exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError(f"Xvfb did not start on :{n}")
        time.sleep(0.05)
    old = {k: os.environ.get(k) for k in ("DISPLAY", "SDL_VIDEODRIVER")}
    os.environ["DISPLAY"] = f":{n}"
    os.environ["SDL_VIDEODRIVER"] = "x11"  # a real X11 window, not SDL's off-screen driver
    try:
        yield f":{n}"
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        proc.terminate()
        proc.wait(10)


def _key(key: int) -> None:
    import pygame

    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=key, mod=0, unicode="", scancode=0))


def _outside(shown: np.ndarray, rect: object) -> np.ndarray:
    """A mask of the window's pixels outside ``rect`` (a pygame.Rect: the badge)."""
    import pygame

    assert isinstance(rect, pygame.Rect)
    mask = np.ones(shown.shape[:2], bool)
    mask[rect.top : rect.bottom, rect.left : rect.right] = False
    return mask


def test_the_viewer_shows_frames_and_obeys_its_keys(display: str) -> None:
    import pygame

    from robotsim.viewer import PAUSED, Viewer

    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (120, 160, 3), dtype=np.uint8) for _ in range(5)]
    originals = [f.copy() for f in frames]
    with Viewer(160, 120, fps=200.0) as v:
        assert pygame.display.get_driver() == "x11"
        assert v.show(frames[0]) and v.badge is None and v.badge_rect is None
        assert np.array_equal(v.read_back(), frames[0])  # the window holds the frame, BGR
        _key(pygame.K_PLUS)
        _key(pygame.K_PLUS)
        _key(pygame.K_MINUS)
        assert v.show(frames[1]) and v.speed == 2.0
        # the speed in the window's corner, the rest of the window the frame
        shown, rect = v.read_back(), v.badge_rect
        assert v.badge == "2x" and rect.right <= 160 and rect.top < 20
        outside = _outside(shown, rect)
        assert np.array_equal(shown[outside], frames[1][outside])
        assert not np.array_equal(shown[~outside], frames[1][~outside])
        # paused: a step key lets exactly one frame through
        _key(pygame.K_SPACE)
        _key(pygame.K_RIGHT)
        assert v.show(frames[2]) and v.paused and v.badge == PAUSED
        shown, outside = v.read_back(), _outside(v.read_back(), v.badge_rect)
        assert np.array_equal(shown[outside], frames[2][outside])
        _key(pygame.K_SPACE)  # resume
        assert v.show(frames[3]) and not v.paused and v.badge == "2x"
        _key(pygame.K_MINUS)  # 1x: nothing over the frame
        assert v.show(frames[4]) and v.badge is None
        assert np.array_equal(v.read_back(), frames[4])
        _key(pygame.K_q)
        assert not v.show(frames[0])  # quit: not drawn
        assert np.array_equal(v.read_back(), frames[4])
        with pytest.raises(ValueError, match="shape"):
            v.show(frames[0][:10])
    # the badge is the window's: the frames given to it are as they were
    assert all(np.array_equal(f, o) for f, o in zip(frames, originals, strict=True))


def _until(check: Callable[[], bool], seconds: float = 20.0) -> bool:
    deadline = time.monotonic() + seconds
    while not check():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def test_the_fullscreen_key_and_the_paused_state_drawn_while_waiting(display: str) -> None:
    """``f`` fills the screen with the frame scaled to fit (bilinear) and goes back; the
    window says it is paused while it waits, and redraws when a key changes its state."""
    import cv2
    import pygame

    from robotsim.viewer import PAUSED, Viewer

    rng = np.random.default_rng(1)
    frames = [rng.integers(0, 256, (120, 160, 3), dtype=np.uint8) for _ in range(3)]
    with Viewer(160, 120, fps=200.0) as v:
        screen = pygame.display.get_desktop_sizes()[0]
        assert screen == (1280, 1024)  # the fixture's Xvfb
        # 160x120 on 1280x1024: scaled 8x to 1280x960, 32 rows of black above and below
        fitted = cv2.resize(frames[0], (1280, 960), interpolation=cv2.INTER_LINEAR)
        assert v.show(frames[0]) and not v.fullscreen
        _key(pygame.K_f)
        assert v.show(frames[0]) and v.fullscreen and v.badge is None
        shown = v.read_back()
        assert shown.shape == (1024, 1280, 3)
        assert np.array_equal(shown[32:992], fitted)
        assert not shown[:32].any() and not shown[992:].any()

        # paused, waiting in show(frames[1]): the window shows frames[0] with the badge;
        # f while waiting goes back to the window at once; right steps to frames[1]
        seen: dict[str, tuple[np.ndarray, pygame.Rect]] = {}

        def user() -> None:  # what the user sees while show() waits, and the keys pressed
            try:
                if _until(lambda: v.badge == PAUSED):
                    seen["paused, fullscreen"] = (v.read_back(), v.badge_rect.copy())
                _key(pygame.K_f)
                if _until(lambda: v.read_back().shape == (120, 160, 3) and v.badge == PAUSED):
                    seen["paused, window"] = (v.read_back(), v.badge_rect.copy())
            finally:
                _key(pygame.K_RIGHT)

        _key(pygame.K_SPACE)
        thread = threading.Thread(target=user)
        thread.start()
        assert v.show(frames[1]) and v.paused
        thread.join(30)
        full, rect = seen["paused, fullscreen"]
        outside = _outside(full, rect)
        assert full.shape == (1024, 1280, 3) and rect.right <= 1280 and rect.top < 64
        assert np.array_equal(full[outside], shown[outside])  # the frame it paused on
        assert not np.array_equal(full[~outside], shown[~outside])  # and the badge
        window, rect = seen["paused, window"]
        outside = _outside(window, rect)
        assert np.array_equal(window[outside], frames[0][outside])  # redrawn, in the window
        shown = v.read_back()  # the step: the next frame, still with the badge
        assert np.array_equal(shown[outside], frames[1][outside]) and v.badge == PAUSED
        _key(pygame.K_SPACE)
        assert v.show(frames[2]) and v.badge is None
        assert np.array_equal(v.read_back(), frames[2])


def test_a_viewer_that_falls_behind_says_so_once(display: str) -> None:
    """Frames made slower than asked (40 ms a frame for 40 fps): after LAG_WINDOW_S of
    playback one warning, not one a window, naming both rates and what to do, and the
    window says it is behind; at a speed it keeps up with, the note goes."""
    import pygame

    from robotsim.viewer import LAG_WINDOW_S, Viewer, ViewerLagWarning

    frame = np.zeros((120, 160, 3), np.uint8)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with Viewer(160, 120, fps=40.0) as v:
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < 2 * LAG_WINDOW_S + 0.5:  # 40 ms: 25 fps at most
                time.sleep(0.04)
                assert v.show(frame)
            assert v.warned and v.behind is not None and v.behind < 27
            assert v.badge is not None and v.badge.startswith("behind: ") and v.badge.endswith(" of 40 fps")
            shown = v.read_back()
            outside = _outside(shown, v.badge_rect)
            assert not shown[outside].any() and shown[~outside].any()  # the frame, and the badge
            _key(pygame.K_MINUS)  # 20 fps asked: it keeps up, the badge says the speed
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < LAG_WINDOW_S + 0.3:
                time.sleep(0.04)
                assert v.show(frame)
            assert v.behind is None and v.badge == "0.5x"
    lag = [w for w in caught if issubclass(w.category, ViewerLagWarning)]
    assert len(lag) == 1, [str(w.message) for w in caught]
    text = str(lag[0].message)
    assert "cannot keep up" in text and "of the 40 asked" in text and "1x of 40 fps" in text
    assert "--size" in text and "--speed" in text


def test_env_render_mode_human_draws_each_step_in_a_window(display: str) -> None:
    from robotsim.env import PredatorAvoidanceEnv
    from robotsim.render import frame_of, render
    from robotsim.style import RenderStyle

    env = PredatorAvoidanceEnv(render_mode="human")
    env.metadata = {**env.metadata, "render_fps": 1000}
    try:
        env.reset(seed=3)
        steps = 0
        for a in (0, 4, 8):
            steps += 1
            if env.step(a)[2]:
                break
        viewer, style = env._renderer
        shown = viewer.read_back()
        label = f"hex world, map {env.world_config.map}"
        expected = render(frame_of(env.world, label=label), style)
        assert isinstance(style, RenderStyle) and np.array_equal(shown, expected)
        assert viewer.frames == 1 + steps  # reset and each step
        assert env.render() is None
    finally:
        env.close()
    assert env._renderer is None


def test_robotsim_view_plays_and_ends(display: str, tmp_path: Path) -> None:
    cmd = [
        sys.executable,
        "-m",
        "scenarios.cli",
        "view",
        "--world",
        "hex",
        "--train-episodes",
        "50",
        "--episodes",
        "1",
        "--max-steps",
        "4",
        "--size",
        "320x240",
        "--speed",
        "64",
        "--title",
        "live",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=os.environ.copy())
    assert out.returncode == 0, out.stderr
    assert "frames shown" in out.stdout


def test_the_viewer_without_a_display_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from robotsim.viewer import Viewer, ViewerError

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("SDL_VIDEODRIVER", raising=False)
    with pytest.raises(ViewerError, match="DISPLAY is not set"):
        Viewer(64, 64)


def test_a_display_that_does_not_answer_is_a_clear_error() -> None:
    """SDL falls back to an invisible driver when DISPLAY names no X server: the viewer
    says so instead of playing into nothing (a subprocess: pygame's display is global)."""
    for n in range(200, 260):
        if not Path(f"/tmp/.X11-unix/X{n}").exists():
            break
    env = {k: v for k, v in os.environ.items() if k not in ("SDL_VIDEODRIVER", "WAYLAND_DISPLAY")}
    env["DISPLAY"] = f":{n}"
    code = (
        "from robotsim.viewer import Viewer, ViewerError\n"
        "try:\n    Viewer(64, 64)\nexcept ViewerError as e:\n    print('ERROR', e)\n"
        "else:\n    print('OPENED')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=60, check=True).stdout  # fmt: skip
    assert out.startswith("ERROR the live viewer cannot open a window"), out


def test_robotsim_view_without_a_display_exits_2_with_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from scenarios.cli import main

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("SDL_VIDEODRIVER", raising=False)
    assert main(["view", "--world", "hex", "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "DISPLAY is not set" in err and "internal error" not in err
