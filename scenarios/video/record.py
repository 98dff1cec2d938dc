"""Recording: episodes rendered into frames, composed into panels with title and outcome
cards, encoded to H.264 MP4 / GIF / PNG, or played in the live viewer.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from controllers.agent import Agent
from robotsim.files import remove_stale_partials, temporary_sibling
from robotsim.hexworld import HexWorld
from robotsim.layout import layout, text_scale
from robotsim.percept import Termination
from robotsim.physics import PhysicsWorld
from robotsim.physics.presets import PRESET_NAMES
from robotsim.progress import bar as tqdm
from robotsim.render import Frame, render, title_card
from robotsim.style import RenderStyle
from robotsim.subtitles import Track
from robotsim.subtitles import check_path as check_subtitles
from robotsim.subtitles import write as write_subtitles
from robotsim.video import GifWriter, VideoWriter, check_output_path, write_still
from robotsim.viewer import Viewer
from scenarios.video.config import Brain, VideoConfig
from scenarios.video.episodes import (
    Outcome,
    Recorder,
    choose,
    episode_frames,
    outcome_card,
    panel_world,
    play_candidate,
    train_brain,
    video_fps,
    world_label,
)


def compose(panels: list[np.ndarray], width: int, height: int, background: tuple[int, int, int]) -> np.ndarray:
    """Two to four panel images in one frame: side by side for two, 2 x 2 for three or four."""
    cols, rows = (2, 1) if len(panels) <= 2 else (2, 2)
    img = _blank(width, height, background).copy()  # a copy: filling 6 MB is ~15x slower
    pw, ph = width // cols, height // rows
    for i, p in enumerate(panels):
        x, y = (i % cols) * pw, (i // cols) * ph
        img[y : y + p.shape[0], x : x + p.shape[1]] = p
    return img


@functools.lru_cache(maxsize=4)
def _blank(width: int, height: int, background: tuple[int, int, int]) -> np.ndarray:
    img = np.empty((height, width, 3), np.uint8)
    img[:] = background
    img.setflags(write=False)
    return img


def panel_style(cfg: VideoConfig) -> RenderStyle:
    """The style of one panel: the frame's, or its share of the grid with ``compare``."""
    if not cfg.grid:
        return cfg.style
    cols, rows = (2, 1) if len(cfg.brains) <= 2 else (2, 2)
    return dataclasses.replace(cfg.style, width=cfg.style.width // cols // 2 * 2,
                               height=cfg.style.height // rows // 2 * 2)  # fmt: skip


def record(
    cfg: VideoConfig, agents: Agent | list[Agent], sinks: list[Any], progress: bool = True,
    chosen: list[Outcome] | None = None, desc: str = "record",
    world_of: Callable[[int], HexWorld | PhysicsWorld] | None = None,
    trajectory: list[list[Frame]] | None = None, notes: tuple[str, ...] = (),
    observe: Callable[[int, tuple[Frame, ...] | None], None] | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Play the chosen candidates with every brain and send each (composed) frame to the
    sinks (``desc``: the progress bar's name; ``world_of(candidate)``: the world to play a
    candidate in, instead of its own, one brain only, the HUD then numbering the episode
    ``candidate + 1``; ``trajectory``: receives the first brain's frames of each candidate,
    the data of what was drawn; ``notes``: more lines for the title card; ``observe``:
    called once per emitted frame with its index in the video and the panel frames it
    shows, ``None`` for a title-card frame: what the subtitles are timed by)."""
    if world_of is not None and (cfg.grid or not isinstance(agents, Agent)):
        raise ValueError("record: world_of plays one brain's episodes")
    agents = [agents] if isinstance(agents, Agent) else agents
    brains = cfg.brains
    chosen = chosen if chosen is not None else choose(cfg, agents, progress)
    style = panel_style(cfg)
    label = world_label(cfg)
    # a comparison's panels are labelled by brain (the world is on the title card)
    recs = [Recorder(cfg, a, [], b.name if cfg.grid else label)
            for a, b in zip(agents, brains, strict=True)]  # fmt: skip
    if cfg.grid:  # every panel laid out for the longest label: the same map size and text
        longest = max((r.label for r in recs), key=len)
        for r in recs:
            r.layout_label = longest
    _note_fit(style, recs[0].label, cfg.arbitrator == "reliability", cfg.world == "physics", cfg.show)
    fps = video_fps(cfg)
    hold = round(cfg.outcome_seconds * fps)  # the outcome card's frames
    freeze = round(cfg.freeze * fps)  # the moment of an escape, held before its card
    budget = episode_frames(cfg, cfg.max_steps) + freeze + hold  # the most frames of an episode
    title = round(cfg.title_seconds * fps) if cfg.title else 0
    # The bar counts frames (one long episode moves it too). An episode whose length the
    # dry run of the pool measured counts its own frames; any other counts its most
    # frames (exact for a --select contrast grid, whose other brains timed out) until it
    # is played, before its frames are drawn, so the total is exact from the last
    # episode's start and the bar ends at 100%.
    def planned_frames(o: Outcome) -> int:
        if o.reason == Termination.NONE or cfg.grid:  # unmeasured, or a grid
            return budget
        return episode_frames(cfg, o.steps) + (freeze if o.reason.escaped else 0) + hold

    planned = [planned_frames(o) for o in chosen]
    bar = tqdm(total=title + sum(planned), desc=desc, unit="frame",
               disable=not progress, leave=False)  # fmt: skip
    frames = 0

    def emit(img: np.ndarray, shown: tuple[Frame, ...] | None = None) -> None:
        nonlocal frames
        for sink in sinks:
            sink(img)
        if observe is not None:
            observe(frames, shown)
        frames += 1

    if title:
        card = title_card(cfg.style, cfg.title, (*_subtitle(cfg, brains), *notes))
        for _ in range(title):
            emit(card)
        bar.update(title)
    outcomes: list[list[str]] = [[] for _ in brains]
    said: list[list[str]] = [[] for _ in brains]
    measures: list[list[str]] = [[] for _ in brains]
    clear: list[bool] = []  # the first brain's episodes: clear escapes
    for n, cand in enumerate(chosen):
        world = world_of(cand.candidate) if world_of is not None else None
        shown = cand.candidate + 1 if world_of is not None else n + 1
        played = [play_candidate(cfg, a, cand.candidate, r, shown=shown,
                                 world=world if world is not None else panel_world(cfg, cand.candidate, i))
                  for i, (a, r) in enumerate(zip(agents, recs, strict=True))]  # fmt: skip
        if trajectory is not None:
            trajectory.append(played[0][1])
        cards = [outcome_card(out.reason, out.steps, cfg, out.hidden, out.shadow) for out, _ in played]
        # an escape's last frame is held (frozen) before its card shows
        held = [len(fr) + (freeze if out.reason.escaped else 0) for out, fr in played]
        length = max(held)
        planned[n] = length + hold
        done = title + sum(planned[:n])
        bar.total = title + sum(planned)
        bar.refresh()
        for t in range(length + hold):
            imgs, showing = [], []
            for (_, fr), lines, end in zip(played, cards, held, strict=True):
                # a panel whose episode has ended holds its last frame (frozen, then
                # under its card)
                f = fr[t] if t < len(fr) else fr[-1] if t < end else dataclasses.replace(fr[-1], card=lines)
                imgs.append(render(f, style))
                showing.append(f)
            emit(imgs[0] if not cfg.grid else
                 compose(imgs, cfg.style.width, cfg.style.height, cfg.style.background),
                 tuple(showing))  # fmt: skip
            if t % 10 == 0:
                bar.update(done + t + 1 - bar.n)
        for i, ((out, _), lines) in enumerate(zip(played, cards, strict=True)):
            outcomes[i].append(out.reason.label)
            said[i].append(f"{lines[0]}, {lines[1]}")
            measures[i].append(out.describe(cfg))
        clear.append(played[0][0].clear)
        bar.set_postfix_str(f"episode {n + 1}/{len(chosen)}: {cards[0][0]}")
        bar.update(done + planned[n] - bar.n)
    bar.refresh()
    bar.close()
    result: dict[str, Any] = {
        "frames": frames,
        "outcomes": outcomes[0],
        "cards": said[0],
        "measures": measures[0],
        "clear": clear,
        "candidates": [c.candidate for c in chosen],
        "shares": ((total := recs[0].video_counts + recs[0].counts) / max(1, total.sum())).tolist(),
    }
    if cfg.grid:
        result["panels"] = {b.name: o for b, o in zip(brains, outcomes, strict=True)}
        result["panel_cards"] = {b.name: o for b, o in zip(brains, said, strict=True)}
        result["panel_measures"] = {b.name: o for b, o in zip(brains, measures, strict=True)}
    return result


def _note_fit(style: RenderStyle, label: str, reliability: bool, wheels: bool,
              layers: tuple[str, ...] = ()) -> None:  # fmt: skip
    """Say so when the HUD cannot be drawn as the style asks (text set smaller, or no HUD)."""

    if not style.hud:
        return
    lay = layout(style, label, reliability, wheels, layers)
    asked = text_scale(style)
    size = f"{style.width}x{style.height}"
    if not lay.boxes:
        print(f"note: a {size} frame (or panel) has no room for the HUD; it is left out")
    elif lay.font < 0.8 * asked:  # in the style's own units (text_scale grows with the frame)
        fitted = style.font_scale * lay.font / asked
        print(f"note: the HUD's text is set at font_scale {fitted:.2f}, not {style.font_scale:g}, "
              f"to fit a {size} frame (or panel); a larger --size or --hud simple makes room")  # fmt: skip


def _subtitle(cfg: VideoConfig, brains: tuple[Brain, ...]) -> tuple[str, ...]:
    who = " | ".join(b.name for b in brains)
    robots = ""
    if cfg.world == "physics" and cfg.physics.preset:  # a real robot, in its scaled arena
        robots = f", {PRESET_NAMES.get(cfg.physics.preset, cfg.physics.preset)} robots"
    lines = [f"prey brain: {who}" if len(brains) == 1 else f"brains: {who}",
             f"{cfg.world} world{robots}, map {cfg.map}, seed {cfg.seed}"]  # fmt: skip
    if cfg.reversal:
        lines.append(f"after the reward reversal and {cfg.reversal_episodes} episodes of learning")
    if cfg.fault_compare:
        arb = "reliability arbitrator" if cfg.arbitrator == "reliability" else "the paper's arbitrator"
        lines[0] = f"one prey brain ({' + '.join(cfg.systems)}, {arb}) on the same start, twice"
        lines += [f"fault: {f.label()}" for f in cfg.physics.faults]
    return tuple(lines)


def make_video(
    cfg: VideoConfig, out: str | Path | None, gif: str | Path | None = None, frames_dir: str | Path | None = None,
    progress: bool = True, still: str | Path | None = None, subtitles: str | Path | None = None,
    still_at: float | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Train or load, choose the episodes, then record to an MP4 (``out``), a GIF, PNG
    frames, a ``still`` (the last frame: the last outcome card, as a small PNG; with
    ``still_at``, the frame at that many seconds into the video, or the last) and/or
    ``subtitles`` (the events in words on the video's clock, .vtt or .srt:
    :mod:`robotsim.subtitles`). Paths and names are checked first; nothing is written
    until the episodes are chosen, and a failure leaves no partial file."""
    if out is None and gif is None and frames_dir is None and still is None and subtitles is None:
        raise ValueError("nothing to write: give an MP4 path, --gif, --frames, --still or --subtitles")
    mp4 = check_output_path(out, name="--out") if out is not None else None
    gif_path = check_output_path(gif, (".gif",), "--gif") if gif is not None else None
    still_path = check_output_path(still, (".png",), "--still") if still is not None else None
    if still_at is not None:
        if still_path is None:
            raise ValueError("--still-at says which frame --still writes: give --still FILE.png too")
        if not (math.isfinite(still_at) and still_at >= 0):
            raise ValueError(f"--still-at must be a time in seconds >= 0, got {still_at!r}")
    subs_path = check_subtitles(subtitles, "--subtitles") if subtitles is not None else None
    frames_path = Path(frames_dir) if frames_dir is not None else None
    frames_tmp: Path | None = None
    if frames_path is not None:
        if frames_path.exists() and (not frames_path.is_dir() or any(frames_path.iterdir())):
            raise ValueError(f"--frames {frames_path} must be a new or empty folder")
        check_output_path(frames_path / "frame_00000.png", (".png",))
        frames_tmp = temporary_sibling(frames_path)
    if mp4 is not None and (cfg.style.width % 2 or cfg.style.height % 2):
        raise ValueError(
            f"an MP4 needs an even frame size, got {cfg.style.width}x{cfg.style.height}"
        )
    cfg.world_config()  # an unknown map fails here, before any work
    brains = cfg.brains
    agents = [
        train_brain(cfg, b.config, progress, desc=f"train {b.name}" if cfg.compare else "train")
        for b in (brains[:1] if cfg.fault_compare else brains)  # one brain, with and without its fault
    ]
    if cfg.fault_compare:
        agents.append(agents[0])
    chosen = choose(cfg, agents, progress)
    fps = video_fps(cfg)
    sinks: list[Any] = []
    writer = VideoWriter(mp4, cfg.style.width, cfg.style.height, fps, crf=cfg.crf) if mp4 is not None else None
    every = max(1, round(fps / 10))  # ~10 fps in slides
    gif_writer = (
        GifWriter(gif_path, cfg.style.width, cfg.style.height, fps, every)
        if gif_path is not None else None
    )  # fmt: skip
    last: list[np.ndarray] = []  # the last frame, for the still
    track = Track(fps, cfg.title) if subs_path is not None else None  # the subtitles' events
    try:
        if frames_tmp is not None:  # PNGs go to a hidden sibling, renamed into place when done

            frames_tmp.parent.mkdir(parents=True, exist_ok=True)
            remove_stale_partials(frames_path)  # type: ignore[arg-type]
            frames_tmp.mkdir()
        if writer is not None:
            sinks.append(writer.write)
        if gif_writer is not None:
            sinks.append(gif_writer.write)
        if still_path is not None:

            at = None if still_at is None else round(still_at * fps)
            seen = [0]

            def keep_last(img: np.ndarray) -> None:  # the last frame, or the one at still_at
                if at is None or seen[0] <= at:
                    last[:] = [img]
                seen[0] += 1

            sinks.append(keep_last)
        if frames_path is not None:
            assert frames_tmp is not None
            sinks.append(_png_sink(frames_tmp, frames_path))
        result = record(cfg, agents, sinks, progress, chosen, observe=track)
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
        result["frames_dir"] = str(frames_path)
    if gif_writer is not None:
        result["gif"] = str(gif_writer.close())
    if still_path is not None and last:
        result["still"] = str(write_still(still_path, last[-1]))
    if track is not None and subs_path is not None:
        result["subtitles"] = str(write_subtitles(subs_path, track.cues()))
    result["fps"] = fps
    return result


def _png_sink(folder: Path, final: Path) -> Callable[[np.ndarray], None]:
    """Every frame as ``frame_NNNNN.png`` into ``folder`` (renamed to ``final`` when done)."""

    counter: Iterator[int] = iter(range(10**12))

    def to_png(img: np.ndarray) -> None:
        n = next(counter)
        if not cv2.imwrite(str(folder / f"frame_{n:05d}.png"), img):
            raise OSError(f"cannot write frame {n} into {final}")

    return to_png


class _Quit(Exception):
    """The viewer's window was closed."""


def view(cfg: VideoConfig, speed: float = 1.0, progress: bool = True) -> dict[str, Any]:
    """Train or load, choose the episodes and play them in a window (the frames of
    :func:`make_video`), with pause, step and speed keys (:class:`robotsim.viewer.Viewer`)."""

    cfg.world_config()  # an unknown map fails here, before any work
    viewer = Viewer(cfg.style.width, cfg.style.height, video_fps(cfg), speed=speed,
                    title=cfg.title or "robotsim view")  # fmt: skip
    try:
        viewer.show(title_card(cfg.style, "training the prey ...", _subtitle(cfg, cfg.brains)))
        agents = [train_brain(cfg, b.config, progress) for b in cfg.brains]
        chosen = choose(cfg, agents, progress)

        def show(img: np.ndarray) -> None:
            if not viewer.show(img):
                raise _Quit

        try:
            result = record(cfg, agents, [show], progress, chosen, desc="play")
        except _Quit:
            return {"frames": viewer.frames, "quit": True, "fps": video_fps(cfg)}
    finally:
        viewer.close()
    result["fps"] = video_fps(cfg)
    return result
