"""Rendering and encoding throughput: 640x640, 1280x720, 1920x1080 and the comparison grids.

Frames come from one recorded physics episode (snapshots taken every control period,
as ``robotsim video`` takes them). For each size:

* ``render``: draw every frame, keeping none (memory stays flat: an earlier version
  kept every 1280x720 frame, ~2.5 GB, and so measured memory pressure, not drawing);
* ``encode``: write pre-drawn frames to H.264 MP4 (60 distinct frames, cycled);
* ``both``: the real recording path, drawing and encoding each frame. ffmpeg encodes in
  its own process, so ``both`` can approach the slower of the two.

The grids draw two (side by side) or four (2 x 2) panels of the same episode per frame
and compose them, as ``robotsim video --compare`` does. Run: ``python -m benchmarks.render``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from controllers.agent import Agent, BrainConfig, agent_rngs
from controllers.base import Transition
from robotsim import WorldConfig
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.render import Frame, render
from robotsim.style import RenderStyle
from robotsim.video import VideoWriter
from scenarios.video.config import VideoConfig
from scenarios.video.episodes import Recorder
from scenarios.video.record import compose


def snapshots(n: int) -> list[Frame]:
    """``n`` frames of physics episodes, one per control period, with the HUD's numbers."""
    cfg = VideoConfig(train_episodes=0)
    agent = Agent(BrainConfig(), agent_rngs(np.random.SeedSequence(0)))
    world = PhysicsWorld(WorldConfig(max_steps=200), PhysicsConfig(), np.random.default_rng(0))
    frames: list[Frame] = []
    rec = Recorder(cfg, agent, [], "physics world, map paper")
    world.on_tick = lambda w: frames.append(rec.snap(w))
    while len(frames) < n:
        p = world.reset()
        while not p.done and len(frames) < n:
            a = agent.act(p)
            rec.counts[agent.last_system] += 1
            nxt = world.step(a)
            agent.observe(Transition(p, a, nxt))
            p = nxt
    return frames[:n]


def drawer(width: int, height: int, panels: int) -> Callable[[Frame], np.ndarray]:
    """A function drawing one frame of this size: the frame itself, or ``panels``
    panels of it composed into a grid."""
    if panels == 1:
        style = RenderStyle(width=width, height=height)
        return lambda f: render(f, style)
    cols, rows = (2, 1) if panels == 2 else (2, 2)
    pstyle = RenderStyle(width=width // cols // 2 * 2, height=height // rows // 2 * 2)
    bg = pstyle.background
    return lambda f: compose([render(f, pstyle) for _ in range(panels)], width, height, bg)


def bench(frames: list[Frame], width: int, height: int, panels: int, folder: Path) -> dict[str, float]:
    draw = drawer(width, height, panels)
    draw(frames[0])  # the static layers are drawn once, here
    n = len(frames)
    t0 = time.perf_counter()
    checksum = 0
    for f in frames:
        checksum += int(draw(f)[0, 0, 0])  # nothing kept
    t_render = time.perf_counter() - t0
    distinct = [draw(f) for f in frames[:: max(1, n // 60)][:60]]
    t0 = time.perf_counter()
    with VideoWriter(folder / "encode.mp4", width, height, 30) as w:
        for i in range(n):
            w.write(distinct[i % len(distinct)])
    t_encode = time.perf_counter() - t0
    t0 = time.perf_counter()
    with VideoWriter(folder / "both.mp4", width, height, 30) as w:
        for f in frames:
            w.write(draw(f))
    t_both = time.perf_counter() - t0
    return {"render": n / t_render, "encode": n / t_encode, "both": n / t_both}


CASES = {
    "640x640": (640, 640, 1),
    "1280x720": (1280, 720, 1),
    "1920x1080": (1920, 1080, 1),
    "grid 2 @1920x1080": (1920, 1080, 2),
    "grid 4 @1920x1080": (1920, 1080, 4),
}


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=900, help="frames per measurement")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    frames = snapshots(args.frames)
    res: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, (w, h, panels) in CASES.items():
            res[name] = bench([dataclasses.replace(f) for f in frames], w, h, panels, Path(tmp))
    if args.json:
        print(json.dumps(res))
        return res
    print(f"{'size':18s} {'render':>8s} {'encode':>8s} {'both':>8s}   frames/s")
    for size, r in res.items():
        print(f"{size:18s} {r['render']:8.0f} {r['encode']:8.0f} {r['both']:8.0f}")
    print("target: >= 300 frames/s end to end (both) at 640x640")
    return res


if __name__ == "__main__":
    main()
