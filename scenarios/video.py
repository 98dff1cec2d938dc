"""Escape videos: train (or load) a prey, choose episodes, record them as MP4, GIF or PNGs.

Each recorded episode is a *candidate* of a pool: candidate ``k`` starts from the
trained brain (it keeps learning within the episode) in a world seeded by
``(seed, 77, k)``, so the same candidate replays bit for bit and every brain of a
comparison meets the same starts. ``select`` and ``best`` choose candidates from a
dry run of the pool (deterministic for a seed); a title card may open the video
and every episode ends on an outcome card. In the physics world a frame is drawn
after every control period (30 per simulated second); in the hex world each
decision's moves are interpolated over several frames, so hex videos are smooth at
30 fps too. ``compare`` renders two to four brains in one synchronised grid.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import os
import shutil
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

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
from robotsim.files import temporary_sibling
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.percept import Termination
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.progress import bar as tqdm
from robotsim.render import Frame, RenderStyle, Robot, frame_of, render, title_card
from robotsim.video import GifWriter, VideoWriter, check_output_path, write_still
from scenarios.engine import run_hex

#: Named brains for ``compare``: the prey of Fig. 8, healthy and "OCD" (its raised
#: kappa_modb_pos, scenarios/paper/fig8.toml).
NAMED_BRAINS: dict[str, tuple[tuple[str, ...], float]] = {
    "healthy": (("pav", "mf", "mb"), 1.0),
    "ocd": (("pav", "mf", "mb"), 10.0),
}
SYSTEM_LABELS = {"pav": "Pav", "mf": "MF", "mb": "MB"}
#: The most panels of a comparison.
MAX_PANELS = 4
#: Fig. 8's task: an escape is a distance over l/4, starts within l/4.
REVERSAL_ESCAPE = 0.25
#: How long the title card stays on screen (s).
TITLE_SECONDS = 2.5
#: Frames per second of hex-world videos; each decision is interpolated over
#: ``round(HEX_FPS / HEX_DECISIONS_PER_S)`` frames.
HEX_FPS = 30.0
HEX_DECISIONS_PER_S = 4.0


@dataclass(frozen=True)
class Brain:
    """One brain of a video: its label, its config and how it came to be."""

    name: str
    """What its panel says (``pav,mf,mb``, ``healthy``, ...)."""
    config: BrainConfig


def parse_brain(name: str, arbitrator: str = "paper") -> Brain:
    """A brain from a comparison's name: ``healthy``, ``ocd`` or a comma-separated subset
    of ``pav,mf,mb``; anything else is a :class:`~robotsim.config.ConfigError` naming it."""
    key = name.strip().lower()
    if key in NAMED_BRAINS:
        named, kappa = NAMED_BRAINS[key]
        arb = ArbitratorConfig(kind=arbitrator, kappa_modb_pos=kappa)  # type: ignore[arg-type]
        # (no brackets in drawn text: the font sets them apart, "( 10 )")
        label = f"{'OCD' if key == 'ocd' else key}, kappa {kappa:g}"  # kappa_modb_pos
        return Brain(label, BrainConfig(systems=named, arbitrator=arb))
    systems = tuple(s.strip() for s in key.split(",") if s.strip())
    bad = [s for s in systems if s not in SYSTEM_LABELS]
    if not systems or bad or len(set(systems)) != len(systems):
        raise ConfigError(
            f"--compare: {name!r} is not a brain: name one of {', '.join(NAMED_BRAINS)} or a "
            f"comma-separated subset of pav,mf,mb (such as 'mf' or 'pav,mf,mb')"
        )
    arb = ArbitratorConfig(kind=arbitrator)  # type: ignore[arg-type]
    return Brain(" + ".join(SYSTEM_LABELS[s] for s in systems),
                 BrainConfig(systems=systems, arbitrator=arb))  # fmt: skip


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
    """Frames per second; 0 = real time in physics (30), 30 in the hex world (each
    decision interpolated over 8 frames)."""
    select: Literal["all", "escapes", "timeouts", "contrast"] = "all"
    """Which candidate episodes are recorded: all, only escapes, only time-outs (of the
    first brain), or with ``compare`` only ``contrast``: those where the first brain
    escapes and none of the others does (the clip of what a system adds)."""
    best: int = 0
    """Record the ``best`` best of the selected candidates instead of the first
    ``episodes`` (0: off): escapes that began in the most danger (strongest fear at the
    start) first, the quickest among equals, then the time-outs with the least fear."""
    pool: int = 0
    """Candidate episodes to choose from (0: ``max(20, 5 x episodes)`` when ``select``
    or ``best`` choose, else just the episodes recorded)."""
    title: str = ""
    """A title card held for 2.5 s before the first episode (empty: none)."""
    compare: tuple[str, ...] = ()
    """Two to four brains side by side in one synchronised grid (``healthy``, ``ocd``,
    or subsets such as ``mf`` and ``pav,mf,mb``); ``select``/``best`` judge the first."""
    reversal: bool = False
    """Fig. 8's reward reversal: learn ``train_episodes`` on Fig. 8's task (escape at l/4),
    then ``reversal_episodes`` with the reward's sign reversed, and record reversed
    episodes (where there is nothing to avoid any more)."""
    reversal_episodes: int = 200
    """Episodes of learning after the reversal, before recording."""
    style: RenderStyle = field(default_factory=RenderStyle)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)

    def __post_init__(self) -> None:
        check_nested(self)
        check_range(self, "train_episodes", 0, MAX_EPISODES)
        check_range(self, "episodes", 1, 10_000)
        check_range(self, "max_steps", 1, MAX_STEPS)
        check_range(self, "fps", 0.0, 240.0)
        check_range(self, "best", 0, 10_000)
        check_range(self, "pool", 0, 100_000)
        check_range(self, "reversal_episodes", 0, MAX_EPISODES)
        if 0 < self.fps < 0.1:
            raise ConfigError(f"VideoConfig.fps must be 0 (automatic) or 0.1..240, got {self.fps!r}")
        if self.world not in ("hex", "physics"):
            raise ConfigError(f"VideoConfig.world must be 'hex' or 'physics', got {self.world!r}")
        check_choice(self, "arbitrator", ("paper", "reliability"))
        check_choice(self, "select", ("all", "escapes", "timeouts", "contrast"))
        if self.select == "contrast" and not self.compare:
            raise ConfigError(
                "--select contrast needs --compare: it keeps the episodes where the first "
                "brain escapes and the others do not"
            )
        if self.compare:
            if not 2 <= len(self.compare) <= MAX_PANELS:
                raise ConfigError(
                    f"--compare takes 2 to {MAX_PANELS} brains, got {len(self.compare)}: "
                    f"{' '.join(self.compare)}"
                )
            for name in self.compare:
                parse_brain(name, self.arbitrator)
            if self.tables:
                raise ConfigError("--tables loads one brain; --compare trains each of its brains")
        if self.pool and self.pool < self.count:
            raise ConfigError(
                f"--pool {self.pool} must hold at least the {self.count} episodes recorded "
                "(--episodes or --best)"
            )
        if self.tables:
            from robotsim.files import check_input_file

            check_input_file(self.tables, "VideoConfig.tables: agent tables file", ConfigError)

    @property
    def count(self) -> int:
        """How many episodes are recorded."""
        return self.best or self.episodes

    @property
    def candidates(self) -> int:
        """The size of the pool of candidate episodes."""
        if self.pool:
            return self.pool
        return max(20, 5 * self.count) if self.select != "all" or self.best else self.count

    @property
    def brains(self) -> tuple[Brain, ...]:
        """The brains recorded: the ``compare`` list, or one of ``systems``."""
        if self.compare:
            return tuple(parse_brain(n, self.arbitrator) for n in self.compare)
        arb = ArbitratorConfig(kind=self.arbitrator)
        label = " + ".join(SYSTEM_LABELS.get(s, s) for s in self.systems)
        return (Brain(label, BrainConfig(systems=self.systems, arbitrator=arb)),)

    def world_config(self) -> WorldConfig:
        """The task of the recorded episodes."""
        if self.reversal:
            return WorldConfig(map=self.map, max_steps=self.max_steps, reward="reversed",
                               escape_distance=REVERSAL_ESCAPE,
                               start_max_distance=REVERSAL_ESCAPE)  # fmt: skip
        return WorldConfig(map=self.map, max_steps=self.max_steps)


class NoEpisodeFound(ValueError):
    """``select`` found no episode of its kind among the candidates."""


class Recorder:
    """Turns world states into frames (with trails and HUD) and hands them to sinks."""

    def __init__(self, cfg: VideoConfig, agent: Agent, sinks: list[Any], label: str = "") -> None:
        self.cfg, self.agent, self.sinks = cfg, agent, sinks
        self.episode = 0
        self.counts = np.zeros(3, dtype=np.int64)
        self.trail_prey: deque[tuple[float, float]] = deque(maxlen=max(1, cfg.style.trail))
        self.trail_pred: deque[tuple[float, float]] = deque(maxlen=max(1, cfg.style.trail))
        self.label = label or f"{cfg.world} world, map {cfg.map}"
        self.prev_area: int | None = None
        self.frames = 0

    def new_episode(self, episode: int) -> None:
        """Start episode ``episode``: clear the trails."""
        self.episode = episode
        self.trail_prey.clear()
        self.trail_pred.clear()

    def snap(self, world: Any, **override: Any) -> Frame:
        """The frame of the world's present state with the HUD's numbers (``override``
        replaces frame fields, e.g. interpolated robots)."""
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
        if override:
            f = dataclasses.replace(f, **override)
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


def train_brain(cfg: VideoConfig, brain: BrainConfig, progress: bool = True,
                desc: str = "train") -> Agent:  # fmt: skip
    """An agent trained on the hex grid for ``train_episodes`` (and, with ``reversal``,
    ``reversal_episodes`` more with the reward reversed), or loaded from ``tables``."""
    agent_ss, world_ss = np.random.SeedSequence(cfg.seed).spawn(2)
    agent = Agent(brain, agent_rngs(agent_ss), record=False)
    if cfg.tables:
        load_tables(agent, cfg.tables)
        return agent
    phases = [(WorldConfig(map=cfg.map), cfg.train_episodes)]
    if cfg.reversal:
        before = WorldConfig(map=cfg.map, escape_distance=REVERSAL_ESCAPE,
                             start_max_distance=REVERSAL_ESCAPE)  # fmt: skip
        after = dataclasses.replace(cfg.world_config(), max_steps=100)  # Fig. 8's cap
        phases = [(before, cfg.train_episodes), (after, cfg.reversal_episodes)]
    rng = np.random.default_rng(world_ss)
    total = sum(n for _, n in phases)
    bar = tqdm(total=total, desc=desc, unit="ep", disable=not progress or not total, leave=False)
    for world_cfg, episodes in phases:
        left = episodes
        while left:
            n = min(500, left)
            run_hex(agent, world_cfg, rng, n)
            bar.update(n)
            left -= n
    bar.refresh()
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
#: ... with the reward reversed (Fig. 8), where there is nothing left to escape from
#: (the predator's closeness is now rewarded) and an escape still ends the episode.
OUTCOME_TEXT_REVERSED = {
    Termination.ESCAPED_HIDDEN: "escaped anyway: hid behind an obstacle",
    Termination.ESCAPED_DISTANCE: "escaped anyway: went out of reach",
    Termination.TIMEOUT: "time-out: stayed within reach",
}
#: A hidden escape in which obstacles hid only part of the prey (its centre, at a corner).
OUTCOME_CORNER = {False: "escaped: out of sight at an obstacle's corner",
                  True: "escaped anyway: out of sight at an obstacle's corner"}  # fmt: skip


def hud_status(reason: Termination, hidden: float, reversal: bool) -> str:
    """The HUD's short word for how an episode ended, the same as its card's."""
    head = "escaped anyway" if reversal else "escaped"
    if reason == Termination.ESCAPED_HIDDEN:
        return f"{head}: " + ("hidden" if hidden >= 1.0 else "at a corner")
    if reason == Termination.ESCAPED_DISTANCE:
        return f"{head}: out of reach"
    return "time-out" if reason == Termination.TIMEOUT else reason.label.replace("_", " ")


def video_fps(cfg: VideoConfig) -> float:
    """Frames per second: ``cfg.fps`` or one frame per control period (physics) or 30
    (hex, each decision interpolated)."""
    return cfg.fps or (1.0 / cfg.physics.ctrl_dt if cfg.world == "physics" else HEX_FPS)


def frames_per_decision(cfg: VideoConfig) -> int:
    """Frames drawn per decision: the control periods of one (physics) or the frames a
    hex decision's moves are interpolated over."""
    if cfg.world == "physics":
        return cfg.physics.ticks
    return max(1, round(video_fps(cfg) / HEX_DECISIONS_PER_S))


def episode_frames(cfg: VideoConfig, steps: int) -> int:
    """The frames :func:`play` draws for an episode of ``steps`` decisions: the start, one
    per control period and the state after the last decision (physics), or the start and
    the interpolated frames of each decision (hex)."""
    if cfg.world == "physics":
        return 2 + steps * cfg.physics.ticks
    return 1 + steps * frames_per_decision(cfg)


def _decisions(n: int) -> str:
    return "decision" if n == 1 else "decisions"


def outcome_card(
    reason: Termination, steps: int, cfg: VideoConfig, hidden: float = 1.0
) -> tuple[str, str]:
    """The two lines of an ended episode's card: how it ended, and when. A hidden escape
    with ``hidden`` < 1 (only part of the prey behind the obstacle) says it was at a corner."""
    if cfg.world == "physics":
        when = f"after {steps * cfg.physics.decision_dt:.1f} s, {steps} {_decisions(steps)}"
    else:
        when = f"after {steps} {_decisions(steps)}"
    if reason == Termination.ESCAPED_HIDDEN and hidden < 1.0:
        return OUTCOME_CORNER[cfg.reversal], when
    text = OUTCOME_TEXT_REVERSED if cfg.reversal else OUTCOME_TEXT
    return text.get(reason, reason.label), when


#: The fewest decisions of an escape that ``--best`` takes first: a shorter one (the
#: prey out of sight after a move or two) shows too little of the brain at work.
STORY_DECISIONS = 4


@dataclass(frozen=True)
class Outcome:
    """How a candidate episode ended."""

    candidate: int
    reason: Termination
    steps: int
    mean_fear: float
    start_fear: float = 0.0
    """The fear at the start (-5: the predator next to the prey)."""
    hidden: float = 0.0
    """How much of the prey obstacles hid from the predator at the end of a hidden escape
    (``hidden_share`` of the world: 1 = all of it; 0 for other endings)."""
    cover: float = 0.0
    """The same for a disc three times the prey's radius: how much room to spare the
    hiding place had (0 for other endings)."""
    shadow: float = 0.0
    """The same from the predator's whole body (``hidden_share(from_body=True)``): 1 when
    no part of the predator sees any part of the prey, an obstacle plainly between them;
    below 1 when the predator's centre is just behind an obstacle's corner (0 for other
    endings)."""
    depth: float = 0.0
    """How plainly an obstacle stands between them (``sight_depth`` of the world: the
    least length of the sight lines between their bodies inside obstacles, m on the
    robots, tiles on the hex grid; 0 for other endings or when a line is clear)."""

    @property
    def rank(self) -> tuple[int, bool, float, float, float, float, float, float]:
        """Sort key, best first: escapes of at least :data:`STORY_DECISIONS` decisions
        before shorter ones; among them those in which the prey ended most hidden (its whole body
        behind an obstacle before one at a corner, before an escape out of reach; among
        whole-body hides, those hidden from the predator's whole body too, then those with
        the most obstacle between them, to a tenth, then the most room to spare), then
        those that began in the most danger (the strongest fear at the start), the
        quickest among equals; then time-outs with the least fear."""
        if self.reason.escaped:
            return (0, self.steps < STORY_DECISIONS, -self.hidden, -self.shadow,
                    -round(self.depth, 1), -self.cover, self.start_fear, float(self.steps))  # fmt: skip
        return (1, False, 0.0, 0.0, 0.0, 0.0, -self.mean_fear, 0.0)


def _world(cfg: VideoConfig, candidate: int) -> HexWorld | PhysicsWorld:
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 77, candidate]))
    if cfg.world == "physics":
        return PhysicsWorld(cfg.world_config(), cfg.physics, rng)
    return HexWorld(cfg.world_config(), rng)


def play(
    cfg: VideoConfig, agent: Agent, candidate: int, rec: Recorder | None = None, shown: int = 0
) -> tuple[Outcome, list[Frame]]:
    """Play candidate episode ``candidate`` with a copy of ``agent`` (which learns within
    the episode); with a recorder, also the frames of it, interpolated in the hex world,
    numbered ``shown`` on the HUD (the recorded episode's place in the video, from 1; 0:
    the candidate's number)."""
    agent = copy.deepcopy(agent)
    world = _world(cfg, candidate)
    frames: list[Frame] = []
    if rec is not None:
        rec.agent = agent
        rec.new_episode(shown or candidate)
        if isinstance(world, PhysicsWorld):
            world.on_tick = lambda w: frames.append(rec.snap(w))
    p = world.reset()
    start_fear = p.reward
    agent.episode_start()
    if rec is not None:
        frames.append(rec.snap(world))
    fear = 0.0
    headings = [math.pi / 2, math.pi / 2]
    k = frames_per_decision(cfg)
    while not p.done:
        a = agent.act(p)
        if rec is not None:
            rec.prev_area = p.prey_area
            rec.counts[agent.last_system] += 1
        nxt = world.step(a)
        agent.observe(Transition(p, a, nxt))
        fear += nxt.reward
        if rec is not None and isinstance(world, HexWorld):
            frames += _interpolated(rec, world, p, a, nxt, k, headings)
        p = nxt
    if isinstance(world, PhysicsWorld):
        world.on_tick = None
        if rec is not None:  # the state after the last decision (its step and fear)
            frames.append(rec.snap(world))
    hidden = cover = shadow = depth = 0.0
    if p.reason == Termination.ESCAPED_HIDDEN:
        hidden, cover = world.hidden_share(), world.hidden_share(spread=3.0)
        shadow, depth = world.hidden_share(from_body=True), world.sight_depth()
    outcome = Outcome(candidate, p.reason, p.step, fear / max(1, p.step), start_fear, hidden,
                      cover, shadow, depth)  # fmt: skip
    if frames:  # the HUD says how it ended in the card's words
        status = hud_status(p.reason, hidden, cfg.reversal)
        frames = [f if f.status in ("", "running") else dataclasses.replace(f, status=status)
                  for f in frames]  # fmt: skip
    return outcome, frames


def _interpolated(rec: Recorder, world: HexWorld, p: Any, action: int, nxt: Any, k: int,
                  headings: list[float]) -> list[Frame]:  # fmt: skip
    """``k`` frames of one hex decision: the prey along the tiles it crossed, the predator
    from its tile to the next, heading where they move."""
    c = world.grid.centres
    moves = world.prey_moves
    path = [p.prey_tile, *world.tables.prey_path(p.prey_tile, p.predator_tile, action, moves)]
    if path[-1] != nxt.prey_tile:  # (never expected) fall back to the straight line
        path = [p.prey_tile, nxt.prey_tile]
    pred = [p.predator_tile, nxt.predator_tile]
    out = []
    for i in range(1, k + 1):
        t = i / k
        robots = []
        for j, tiles in enumerate((path, pred)):
            seg = min(int(t * (len(tiles) - 1)), len(tiles) - 2)
            u = t * (len(tiles) - 1) - seg
            (x0, y0), (x1, y1) = c[tiles[seg]], c[tiles[seg + 1]]
            if (x1, y1) != (x0, y0):
                headings[j] = math.atan2(y1 - y0, x1 - x0)
            robots.append(Robot(float(x0 + (x1 - x0) * u), float(y0 + (y1 - y0) * u), headings[j]))
        extra = {} if i == k else {"blocked_at": None}  # sight is tested where the moves end
        out.append(rec.snap(world, prey=robots[0], predator=robots[1], **extra))
    return out


def choose(cfg: VideoConfig, agents: list[Agent], progress: bool = True) -> list[Outcome]:
    """The candidates to record: the first ``count`` of the pool, or with ``select`` /
    ``best`` the ones a dry run of the pool picks (no frames drawn; the first brain's
    outcomes, or with ``select = "contrast"`` every brain's). A selection that finds none
    is a :class:`ValueError` naming it."""
    if cfg.select == "all" and not cfg.best:
        return [Outcome(k, Termination.NONE, 0, 0.0) for k in range(cfg.count)]
    keep: dict[str, Callable[[list[Outcome]], bool]] = {
        "all": lambda outs: True,
        "escapes": lambda outs: outs[0].reason.escaped,
        "timeouts": lambda outs: not outs[0].reason.escaped,
        "contrast": lambda outs: outs[0].reason.escaped
        and not any(o.reason.escaped for o in outs[1:]),
    }
    judged = agents if cfg.select == "contrast" else agents[:1]
    found: list[Outcome] = []
    bar = tqdm(total=cfg.candidates, desc="choose", unit="ep", disable=not progress, leave=False)
    for k in range(cfg.candidates):
        outs = [play(cfg, agent, k)[0] for agent in judged]
        bar.update(1)
        if keep[cfg.select](outs):
            found.append(outs[0])
            bar.set_postfix_str(f"{len(found)} found")
            if not cfg.best and len(found) == cfg.count:
                bar.total = bar.n  # enough found: the bar ends here, at 100%
                break
    bar.refresh()
    bar.close()
    if not found:
        if cfg.select == "contrast":
            what = (f"no episode where {cfg.compare[0]} escapes and "
                    f"{' and '.join(cfg.compare[1:])} do not")  # fmt: skip
        else:
            what = {"escapes": "no escape", "timeouts": "no time-out", "all": "no episode"}[cfg.select]
        hint = {"escapes": "a larger --max-steps (now {m}), more --train-episodes",
                "timeouts": "a smaller --max-steps (now {m}), fewer --train-episodes",
                "contrast": "another --train-episodes or --max-steps (now {m})",
                "all": "a larger --pool"}[cfg.select].format(m=cfg.max_steps)  # fmt: skip
        raise NoEpisodeFound(
            f"--select {cfg.select}: {what} among the {cfg.candidates} candidate episodes "
            f"(seed {cfg.seed}); try {hint}, a larger --pool or another --seed"
        )
    if cfg.best:
        found = sorted(sorted(found, key=lambda o: o.rank)[: cfg.best], key=lambda o: o.candidate)
    if len(found) < cfg.count:
        print(f"note: --select {cfg.select} found {len(found)} of {cfg.count} episodes "
              f"among {cfg.candidates} candidates; recording those")  # fmt: skip
    return found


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
    if not cfg.compare:
        return cfg.style
    cols, rows = (2, 1) if len(cfg.compare) <= 2 else (2, 2)
    return dataclasses.replace(cfg.style, width=cfg.style.width // cols // 2 * 2,
                               height=cfg.style.height // rows // 2 * 2)  # fmt: skip


def record(
    cfg: VideoConfig, agents: Agent | list[Agent], sinks: list[Any], progress: bool = True,
    chosen: list[Outcome] | None = None, desc: str = "record",
) -> dict[str, Any]:  # fmt: skip
    """Play the chosen candidates with every brain and send each (composed) frame to the
    sinks (``desc``: the progress bar's name)."""
    agents = [agents] if isinstance(agents, Agent) else agents
    brains = cfg.brains
    chosen = chosen if chosen is not None else choose(cfg, agents, progress)
    style = panel_style(cfg)
    world_label = f"{cfg.world} world, map {cfg.map}" + (", reward reversed" if cfg.reversal else "")
    # a comparison's panels are labelled by brain (the world is on the title card)
    recs = [Recorder(cfg, a, [], b.name if cfg.compare else world_label)
            for a, b in zip(agents, brains, strict=True)]  # fmt: skip
    _note_fit(style, recs[0].label, cfg.arbitrator == "reliability")
    fps = video_fps(cfg)
    hold = max(1, round(OUTCOME_SECONDS * fps))  # the outcome card's frames
    budget = episode_frames(cfg, cfg.max_steps) + hold  # the most frames of an episode
    title = max(1, round(TITLE_SECONDS * fps)) if cfg.title else 0
    # The bar counts frames (one long episode moves it too). An episode whose length the
    # dry run of the pool measured counts its own frames; any other counts its most
    # frames (exact for a --select contrast grid, whose other brains timed out) until it
    # is played, before its frames are drawn, so the total is exact from the last
    # episode's start and the bar ends at 100%.
    def planned_frames(o: Outcome) -> int:
        if o.reason == Termination.NONE or cfg.compare:  # unmeasured, or a grid
            return budget
        return episode_frames(cfg, o.steps) + hold

    planned = [planned_frames(o) for o in chosen]
    bar = tqdm(total=title + sum(planned), desc=desc, unit="frame",
               disable=not progress, leave=False)  # fmt: skip
    frames = 0

    def emit(img: np.ndarray) -> None:
        nonlocal frames
        for sink in sinks:
            sink(img)
        frames += 1

    if title:
        card = title_card(cfg.style, cfg.title, _subtitle(cfg, brains))
        for _ in range(title):
            emit(card)
        bar.update(title)
    outcomes: list[list[str]] = [[] for _ in brains]
    said: list[list[str]] = [[] for _ in brains]
    for n, cand in enumerate(chosen):
        played = [play(cfg, a, cand.candidate, r, shown=n + 1)
                  for a, r in zip(agents, recs, strict=True)]  # fmt: skip
        length = max(len(fr) for _, fr in played)
        cards = [outcome_card(out.reason, out.steps, cfg, out.hidden) for out, _ in played]
        planned[n] = length + hold
        done = title + sum(planned[:n])
        bar.total = title + sum(planned)
        bar.refresh()
        for t in range(length + hold):
            imgs = []
            for (_, fr), lines in zip(played, cards, strict=True):
                # a panel whose episode has ended holds its last frame under its card
                f = fr[t] if t < len(fr) else dataclasses.replace(fr[-1], card=lines)
                imgs.append(render(f, style))
            emit(imgs[0] if not cfg.compare else
                 compose(imgs, cfg.style.width, cfg.style.height, cfg.style.background))  # fmt: skip
            if t % 10 == 0:
                bar.update(done + t + 1 - bar.n)
        for i, ((out, _), lines) in enumerate(zip(played, cards, strict=True)):
            outcomes[i].append(out.reason.label)
            said[i].append(f"{lines[0]}, {lines[1]}")
        bar.set_postfix_str(f"episode {n + 1}/{len(chosen)}: {cards[0][0]}")
        bar.update(done + planned[n] - bar.n)
    bar.refresh()
    bar.close()
    result: dict[str, Any] = {
        "frames": frames,
        "outcomes": outcomes[0],
        "cards": said[0],
        "candidates": [c.candidate for c in chosen],
        "shares": (recs[0].counts / max(1, recs[0].counts.sum())).tolist(),
    }
    if cfg.compare:
        result["panels"] = {b.name: o for b, o in zip(brains, outcomes, strict=True)}
        result["panel_cards"] = {b.name: o for b, o in zip(brains, said, strict=True)}
    return result


def _note_fit(style: RenderStyle, label: str, reliability: bool) -> None:
    """Say so when the HUD cannot be drawn as the style asks (text set smaller, or no HUD)."""
    from robotsim.render import layout, text_scale

    if not style.hud:
        return
    lay = layout(style, label, reliability)
    asked = text_scale(style)
    size = f"{style.width}x{style.height}"
    if not lay.boxes:
        print(f"note: a {size} frame (or panel) has no room for the HUD; it is left out")
    elif lay.font < 0.8 * asked:  # in the style's own units (text_scale grows with the frame)
        fitted = style.font_scale * lay.font / asked
        print(f"note: the HUD's text is set at font_scale {fitted:.2f}, not {style.font_scale:g}, "
              f"to fit a {size} frame (or panel); a larger --size makes room")  # fmt: skip


def _subtitle(cfg: VideoConfig, brains: tuple[Brain, ...]) -> tuple[str, ...]:
    who = " | ".join(b.name for b in brains)
    lines = [f"prey brain: {who}" if len(brains) == 1 else f"brains: {who}",
             f"{cfg.world} world, map {cfg.map}, seed {cfg.seed}"]  # fmt: skip
    if cfg.reversal:
        lines.append(f"after the reward reversal and {cfg.reversal_episodes} episodes of learning")
    return tuple(lines)


def make_video(
    cfg: VideoConfig, out: str | Path | None, gif: str | Path | None = None, frames_dir: str | Path | None = None,
    progress: bool = True, still: str | Path | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Train or load, choose the episodes, then record to an MP4 (``out``), a GIF, PNG
    frames and/or a ``still`` (the last frame: the last outcome card, as a small PNG).
    Paths and names are checked first; nothing is written until the episodes are
    chosen, and a failure leaves no partial file."""
    if out is None and gif is None and frames_dir is None and still is None:
        raise ValueError("nothing to write: give an MP4 path, --gif, --frames or --still")
    mp4 = check_output_path(out) if out is not None else None
    gif_path = check_output_path(gif, (".gif",)) if gif is not None else None
    still_path = check_output_path(still, (".png",)) if still is not None else None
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
        for b in brains
    ]
    chosen = choose(cfg, agents, progress)
    fps = video_fps(cfg)
    sinks: list[Any] = []
    writer = VideoWriter(mp4, cfg.style.width, cfg.style.height, fps) if mp4 is not None else None
    every = max(1, round(fps / 10))  # ~10 fps in slides
    gif_writer = (
        GifWriter(gif_path, cfg.style.width, cfg.style.height, fps, every)
        if gif_path is not None else None
    )  # fmt: skip
    last: list[np.ndarray] = []  # the last frame, for the still
    try:
        if frames_tmp is not None:  # PNGs go to a hidden sibling, renamed into place when done
            from robotsim.files import remove_stale_partials

            frames_tmp.parent.mkdir(parents=True, exist_ok=True)
            remove_stale_partials(frames_path)  # type: ignore[arg-type]
            frames_tmp.mkdir()
        if writer is not None:
            sinks.append(writer.write)
        if gif_writer is not None:
            sinks.append(gif_writer.write)
        if still_path is not None:

            def keep_last(img: np.ndarray) -> None:
                last[:] = [img]

            sinks.append(keep_last)
        if frames_path is not None:
            assert frames_tmp is not None
            sinks.append(_png_sink(frames_tmp, frames_path))
        result = record(cfg, agents, sinks, progress, chosen)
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
    result["fps"] = fps
    return result


def _png_sink(folder: Path, final: Path) -> Callable[[np.ndarray], None]:
    """Every frame as ``frame_NNNNN.png`` into ``folder`` (renamed to ``final`` when done)."""
    import cv2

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
    from robotsim.viewer import Viewer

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
