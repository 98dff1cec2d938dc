"""Escape videos: train (or load) a prey, then record episodes as MP4, GIF or PNG frames.

In the physics world a frame is drawn after every control period (30 frames per
simulated second); in the hex world one per decision. The HUD shows the episode,
the step, the fear, the system in control (with the share of steps so far) and
both surprise filters.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from tqdm import tqdm

from controllers.agent import Agent, BrainConfig, agent_rngs, load_tables
from controllers.arbitration import ArbitratorConfig, ReliabilityArbitrator
from controllers.base import Transition
from robotsim.config import (
    MAX_EPISODES,
    MAX_STEPS,
    ConfigError,
    check_choice,
    check_nested,
    check_range,
)
from robotsim.files import atomic_path, temporary_sibling
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.percept import Termination
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.render import Frame, RenderStyle, frame_of, render
from robotsim.video import VideoWriter, check_output_path
from scenarios.engine import run_hex


@dataclass(frozen=True)
class VideoConfig:
    """What to record."""

    world: Literal["hex", "physics"] = "physics"
    map: str = "paper"
    systems: tuple[str, ...] = ("pav", "mf", "mb")
    arbitrator: Literal["paper", "reliability"] = "paper"
    """The arbitrator: the paper's (Eq. 5) or the reliability-based one (the HUD then
    shows P_MB, chi_MB and chi_MF)."""
    train_episodes: int = 3000
    """Episodes of learning on the hex grid (fused engine) before recording."""
    episodes: int = 3
    """Episodes to record."""
    max_steps: int = 60
    """Decision limit of a recorded episode."""
    seed: int = 0
    tables: str = ""
    """Load learned tables (from ``robotsim train``) instead of training."""
    fps: float = 0.0
    """Frames per second; 0 = real time in physics (30), 4 in the hex world."""
    style: RenderStyle = field(default_factory=RenderStyle)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)

    def __post_init__(self) -> None:
        check_nested(self)
        check_range(self, "train_episodes", 0, MAX_EPISODES)
        check_range(self, "episodes", 1, 10_000)
        check_range(self, "max_steps", 1, MAX_STEPS)
        check_range(self, "fps", 0.0, 240.0)
        if 0 < self.fps < 0.1:
            raise ConfigError(f"VideoConfig.fps must be 0 (automatic) or 0.1..240, got {self.fps!r}")
        if self.world not in ("hex", "physics"):
            raise ConfigError(f"VideoConfig.world must be 'hex' or 'physics', got {self.world!r}")
        check_choice(self, "arbitrator", ("paper", "reliability"))
        if self.tables:
            from robotsim.files import check_input_file

            check_input_file(self.tables, "VideoConfig.tables: agent tables file", ConfigError)


class Recorder:
    """Turns world states into frames (with trails and HUD) and hands them to sinks."""

    def __init__(self, cfg: VideoConfig, agent: Agent, sinks: list[Any]) -> None:
        self.cfg, self.agent, self.sinks = cfg, agent, sinks
        self.episode = 0
        self.counts = np.zeros(3, dtype=np.int64)
        self.trail_prey: deque[tuple[float, float]] = deque(maxlen=max(1, cfg.style.trail))
        self.trail_pred: deque[tuple[float, float]] = deque(maxlen=max(1, cfg.style.trail))
        self.label = f"{cfg.world} world, map {cfg.map}"
        self.prev_area: int | None = None
        self.frames = 0

    def new_episode(self, episode: int) -> None:
        """Start episode ``episode``: clear the trails."""
        self.episode = episode
        self.trail_prey.clear()
        self.trail_pred.clear()

    def snap(self, world: Any) -> Frame:
        """The frame of the world's present state with the HUD's numbers."""
        arb = self.agent.arbitrator
        total = max(1, int(self.counts.sum()))
        hud: dict[str, Any] = {
            "episode": self.episode,
            "system": int(self.agent.last_system) if self.counts.sum() else None,
            "shares": tuple(float(c) / total for c in self.counts),
            "d_pos": arb.d_pos,
            "d_neg": arb.d_neg,
            "label": self.label,
        }
        if isinstance(arb, ReliabilityArbitrator):
            hud["reliability"] = (arb.p_mb, arb.chi_mb, arb.chi_mf)
        if isinstance(world, HexWorld):
            hud["prev_area"] = self.prev_area
        f = frame_of(world, **hud)
        self.trail_prey.append((f.prey.x, f.prey.y))
        self.trail_pred.append((f.predator.x, f.predator.y))
        return dataclasses.replace(
            f, trail_prey=tuple(self.trail_prey), trail_predator=tuple(self.trail_pred)
        )

    def emit(self, world: Any, card: tuple[str, ...] = ()) -> None:
        """Render the present state (with an outcome ``card``) and hand the image to every
        sink (video, GIF, PNGs)."""
        frame = self.snap(world)
        img = render(dataclasses.replace(frame, card=card) if card else frame, self.cfg.style)
        for sink in self.sinks:
            sink(img)
        self.frames += 1


def prepare_agent(cfg: VideoConfig, progress: bool = True) -> Agent:
    """An agent trained on the hex grid for ``train_episodes`` (or loaded from ``tables``)."""
    world_cfg = WorldConfig(map=cfg.map)
    agent_ss, world_ss = np.random.SeedSequence(cfg.seed).spawn(2)
    brain = BrainConfig(systems=cfg.systems, arbitrator=ArbitratorConfig(kind=cfg.arbitrator))
    agent = Agent(brain, agent_rngs(agent_ss), record=False)
    if cfg.tables:
        load_tables(agent, cfg.tables)
    elif cfg.train_episodes:
        rng = np.random.default_rng(world_ss)
        bar = tqdm(
            total=cfg.train_episodes, desc="train", unit="ep", disable=not progress, leave=False
        )
        left = cfg.train_episodes
        while left:
            n = min(500, left)
            run_hex(agent, world_cfg, rng, n)
            bar.update(n)
            left -= n
        bar.close()
    return agent


#: How long each episode's outcome card stays on screen (s).
OUTCOME_SECONDS = 1.5

#: What an episode's end says on its card.
OUTCOME_TEXT = {
    Termination.ESCAPED_HIDDEN: "escaped: hid behind an obstacle",
    Termination.ESCAPED_DISTANCE: "escaped: out of reach",
    Termination.TIMEOUT: "time-out: still within reach",
}


def video_fps(cfg: VideoConfig) -> float:
    """Frames per second: ``cfg.fps`` or one frame per control period (physics) or 4
    decisions per second (hex)."""
    return cfg.fps or (1.0 / cfg.physics.ctrl_dt if cfg.world == "physics" else 4.0)


def outcome_card(p: Any, cfg: VideoConfig) -> tuple[str, str]:
    """The two lines of an ended episode's card: how it ended, and when."""
    if cfg.world == "physics":
        when = f"after {p.step * cfg.physics.decision_dt:.1f} s ({p.step} decisions)"
    else:
        when = f"after {p.step} decisions"
    return OUTCOME_TEXT.get(p.reason, p.reason.label), when


def record(
    cfg: VideoConfig, agent: Agent, sinks: list[Any], progress: bool = True
) -> dict[str, Any]:
    """Play ``cfg.episodes`` episodes (the agent keeps learning) and send every frame to the sinks."""
    world_cfg = WorldConfig(map=cfg.map, max_steps=cfg.max_steps)
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 77]))
    world: HexWorld | PhysicsWorld
    if cfg.world == "physics":
        world = PhysicsWorld(world_cfg, cfg.physics, rng)
    else:
        world = HexWorld(world_cfg, rng)
    rec = Recorder(cfg, agent, sinks)
    if isinstance(world, PhysicsWorld):
        world.on_tick = rec.emit
    outcomes = []
    hold = max(1, round(OUTCOME_SECONDS * video_fps(cfg)))  # the outcome card's frames
    per_decision = cfg.physics.ticks if cfg.world == "physics" else 1  # frames per decision
    budget = 1 + cfg.max_steps * per_decision + hold  # the most frames an episode can take
    # The bar counts frames (one long episode moves it too); an episode that ends early
    # jumps it to its budget's end, so it reaches 100% with the last frame.
    bar = tqdm(total=cfg.episodes * budget, desc="record", unit="frame", disable=not progress,
               leave=False)  # fmt: skip
    for ep in range(cfg.episodes):
        rec.new_episode(ep)
        start = rec.frames
        p = world.reset()
        agent.episode_start()
        rec.emit(world)
        while not p.done:
            rec.prev_area = p.prey_area
            a = agent.act(p)
            rec.counts[agent.last_system] += 1
            nxt = world.step(a)
            agent.observe(Transition(p, a, nxt))
            if isinstance(world, HexWorld):
                rec.emit(world)
            p = nxt
            bar.update(ep * budget + rec.frames - start - bar.n)
        card = outcome_card(p, cfg)
        for _ in range(hold):
            rec.emit(world, card)
        outcomes.append(p.reason.label)
        bar.set_postfix_str(f"episode {ep + 1}/{cfg.episodes}: {p.reason.label}")
        bar.update((ep + 1) * budget - bar.n)
    bar.close()
    return {
        "frames": rec.frames,
        "outcomes": outcomes,
        "shares": (rec.counts / max(1, rec.counts.sum())).tolist(),
    }


def make_video(
    cfg: VideoConfig, out: str | Path | None, gif: str | Path | None = None, frames_dir: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """Train or load, then record to an MP4 (``out``), a GIF and/or PNG frames. Checks paths first."""
    if out is None and gif is None and frames_dir is None:
        raise ValueError("nothing to write: give an MP4 path, --gif or --frames")
    mp4 = check_output_path(out) if out is not None else None
    gif_path = check_output_path(gif, (".gif",)) if gif is not None else None
    frames_path = Path(frames_dir) if frames_dir is not None else None
    frames_tmp: Path | None = None
    if frames_path is not None:
        if frames_path.exists() and (not frames_path.is_dir() or any(frames_path.iterdir())):
            raise ValueError(f"--frames {frames_path} must be a new or empty folder")
        check_output_path(frames_path / "frame_00000.png", (".png",))
        frames_tmp = temporary_sibling(frames_path)
    WorldConfig(map=cfg.map)  # an unknown map fails here, before any work
    agent = prepare_agent(cfg, progress)
    fps = video_fps(cfg)
    sinks: list[Any] = []
    writer = VideoWriter(mp4, cfg.style.width, cfg.style.height, fps) if mp4 is not None else None
    gif_frames: list[np.ndarray] = []
    try:
        if frames_tmp is not None:  # PNGs go to a hidden sibling, renamed into place when done
            from robotsim.files import remove_stale_partials

            frames_tmp.parent.mkdir(parents=True, exist_ok=True)
            remove_stale_partials(frames_path)  # type: ignore[arg-type]
            frames_tmp.mkdir()
        if writer is not None:
            sinks.append(writer.write)
        if gif_path is not None:
            import cv2

            step = max(1, round(fps / 10))  # ~10 frames per second in slides
            counter = {"n": 0}

            def to_gif(img: np.ndarray) -> None:
                if counter["n"] % step == 0:
                    small = cv2.resize(
                        img, (img.shape[1] // 2, img.shape[0] // 2), interpolation=cv2.INTER_AREA
                    )
                    gif_frames.append(cv2.cvtColor(small, cv2.COLOR_BGR2RGB))
                counter["n"] += 1

            sinks.append(to_gif)
        if frames_path is not None:
            import cv2

            idx = {"n": 0}

            def to_png(img: np.ndarray) -> None:
                assert frames_tmp is not None
                if not cv2.imwrite(str(frames_tmp / f"frame_{idx['n']:05d}.png"), img):
                    raise OSError(f"cannot write frame {idx['n']} into {frames_path}")
                idx["n"] += 1

            sinks.append(to_png)
        result = record(cfg, agent, sinks, progress)
    except BaseException:
        if writer is not None:
            writer.abort()
        if frames_tmp is not None:
            shutil.rmtree(frames_tmp, ignore_errors=True)
        raise
    if writer is not None:
        result["mp4"] = str(writer.close())
    if frames_tmp is not None and frames_path is not None:
        if frames_path.exists():
            frames_path.rmdir()  # the empty folder checked above
        os.replace(frames_tmp, frames_path)
    if gif_path is not None:
        import imageio.v3 as iio

        with atomic_path(gif_path) as tmp:
            iio.imwrite(tmp, np.stack(gif_frames), extension=".gif", duration=100, loop=0)
        result["gif"] = str(gif_path)
    result["fps"] = fps
    return result
