"""The live viewer: the Gymnasium env's render_mode="human" and robotsim view, under Xvfb."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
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


def test_the_viewer_shows_frames_and_obeys_its_keys(display: str) -> None:
    import pygame

    from robotsim.viewer import Viewer

    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (120, 160, 3), dtype=np.uint8) for _ in range(4)]
    with Viewer(160, 120, fps=200.0) as v:
        assert pygame.display.get_driver() == "x11"
        assert v.show(frames[0])
        assert np.array_equal(v.read_back(), frames[0])  # the window holds the frame, BGR
        _key(pygame.K_PLUS)
        _key(pygame.K_PLUS)
        _key(pygame.K_MINUS)
        assert v.show(frames[1]) and v.speed == 2.0
        # paused: a step key lets exactly one frame through
        _key(pygame.K_SPACE)
        _key(pygame.K_RIGHT)
        assert v.show(frames[2]) and v.paused
        assert np.array_equal(v.read_back(), frames[2])
        _key(pygame.K_SPACE)  # resume
        assert v.show(frames[3]) and not v.paused
        _key(pygame.K_q)
        assert not v.show(frames[0])  # quit: not drawn
        assert np.array_equal(v.read_back(), frames[3])
        with pytest.raises(ValueError, match="shape"):
            v.show(frames[0][:10])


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
