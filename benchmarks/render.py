"""Rendering and encoding throughput at 640x640 and 1280x720, in one run.

Frames come from one recorded physics episode (snapshots taken every control
period); "render" draws them, "encode" writes pre-drawn frames to H.264 MP4,
"both" is the real recording path. ffmpeg encodes in its own process, so "both"
can approach the slower of the two. Run: ``python -m benchmarks.render``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from controllers.agent import Agent, BrainConfig, agent_rngs
from controllers.base import Transition
from robotsim import WorldConfig
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.render import Frame, RenderStyle, render
from robotsim.video import VideoWriter
from scenarios.video import Recorder, VideoConfig


def snapshots(n: int) -> list[Frame]:
    cfg = VideoConfig(train_episodes=0)
    agent = Agent(BrainConfig(), agent_rngs(np.random.SeedSequence(0)))
    world = PhysicsWorld(WorldConfig(max_steps=200), PhysicsConfig(), np.random.default_rng(0))
    frames: list[Frame] = []
    rec = Recorder(cfg, agent, [])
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


def bench(frames: list[Frame], style: RenderStyle, folder: Path) -> dict[str, float]:
    t0 = time.perf_counter()
    images = [render(f, style) for f in frames]
    t_render = time.perf_counter() - t0
    t0 = time.perf_counter()
    with VideoWriter(folder / "encode.mp4", style.width, style.height, 30) as w:
        for img in images:
            w.write(img)
    t_encode = time.perf_counter() - t0
    t0 = time.perf_counter()
    with VideoWriter(folder / "both.mp4", style.width, style.height, 30) as w:
        for f in frames:
            w.write(render(f, style))
    t_both = time.perf_counter() - t0
    n = len(frames)
    return {"render": n / t_render, "encode": n / t_encode, "both": n / t_both}


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=900)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    frames = snapshots(args.frames)
    res: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for w, h in ((640, 640), (1280, 720)):
            style = RenderStyle(width=w, height=h)
            render(frames[0], style)  # the static layer is drawn once, here
            res[f"{w}x{h}"] = bench([dataclasses.replace(f) for f in frames], style, Path(tmp))
    if args.json:
        print(json.dumps(res))
        return res
    print(f"{'size':10s} {'render':>10s} {'encode':>10s} {'both':>10s}   frames/s")
    for size, r in res.items():
        print(f"{size:10s} {r['render']:10.0f} {r['encode']:10.0f} {r['both']:10.0f}")
    print("target: >= 300 frames/s end to end (both) at 640x640")
    return res


if __name__ == "__main__":
    main()
