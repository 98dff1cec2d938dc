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
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.agent import Agent, BrainConfig, load_tables
from controllers.arbitration import ReliabilityArbitrator, System
from controllers.planner import NO_STATE, TERMINAL
from robotsim import areas as A
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.multi.hex import prey_path
from robotsim.percept import Termination
from robotsim.physics import PhysicsWorld
from robotsim.progress import bar as tqdm
from robotsim.render import Frame, Robot, frame_of, render
from scenarios.engines.multi import PreyView
from scenarios.engines.objects import StepHook, play_objects
from scenarios.engines.play import fresh_brain, play
from scenarios.video.config import (
    HEX_FPS,
    REVERSAL_ESCAPE,
    NoEpisodeFound,
    VideoConfig,
)


class Recorder:
    """Turns world states into frames (with trails and HUD) and hands them to sinks."""

    def __init__(self, cfg: VideoConfig, agent: Agent, sinks: list[Any], label: str = "") -> None:
        self.cfg, self.agent, self.sinks = cfg, agent, sinks
        self.episode = 0
        self.counts = np.zeros(3, dtype=np.int64)
        """Decisions each system has controlled in this episode (the HUD's shares)."""
        self.video_counts = np.zeros(3, dtype=np.int64)
        """The same over the episodes recorded before this one."""
        self.trail_prey: deque[tuple[float, float]] = deque(maxlen=max(1, cfg.style.trail))
        self.trail_pred: deque[tuple[float, float]] = deque(maxlen=max(1, cfg.style.trail))
        self.label = label or world_label(cfg)
        self.layout_label = ""
        """The label the HUD is laid out for (a grid's longest: its panels alike)."""
        self.prev_area: int | None = None
        self.frames = 0
        self.layers = frozenset(cfg.show)
        """The brain's layers drawn (``VideoConfig.show``)."""
        self.decision: dict[str, Any] = {}
        """The current decision's layer data (frame fields), kept for its frames."""
        self.switch_left = 0
        """Frames the switch note stays on."""
        self.switch_label = ""
        self.history: list[tuple[int, float]] = []
        """The episode's decisions so far: the system in control and the reward it earned
        (the HUD's timeline)."""
        self.badge = speed_badge(cfg)

    def new_episode(self, episode: int) -> None:
        """Start episode ``episode``: clear the trails and the HUD's shares (they are the
        episode's own: ``video_counts`` keeps the video's)."""
        self.episode = episode
        self.video_counts += self.counts
        self.counts = np.zeros(3, dtype=np.int64)
        self.history = []
        self.decision = {}
        self.switch_left = 0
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
            "layout_label": self.layout_label,
            "history": tuple(self.history),
            "horizon": self.cfg.max_steps,
            "badge": self.badge,
            "sight": "sight" in self.layers,
            "layers": self.cfg.show,
            **self.decision,
        }
        if self.switch_left > 0:
            hud["switch_label"] = self.switch_label
            self.switch_left -= 1
        if isinstance(arb, ReliabilityArbitrator):
            hud["reliability"] = (arb.p_mb, arb.chi_mb, arb.chi_mf)
        if isinstance(world, PreyView):  # the prey among predators: the nearest's world, the others
            world, others = world.drawable()
            hud.update(others)
        elif hasattr(world, "frame_fields"):  # a k-robot world filming itself per control period
            hud.update(world.frame_fields())
        if isinstance(world, HexWorld):
            hud["prev_area"] = self.prev_area
        if self.cfg.world == "hex":  # the clock counts a decision per decision_dt
            hud["clock"] = len(self.history) * decision_seconds(self.cfg)
        f = frame_of(world, **hud)
        if override:
            f = dataclasses.replace(f, **override)
        self.trail_prey.append((f.prey.x, f.prey.y))
        self.trail_pred.append((f.predator.x, f.predator.y))
        return dataclasses.replace(
            f, trail_prey=tuple(self.trail_prey), trail_predator=tuple(self.trail_pred)
        )

    def watch(self, agent: Agent) -> None:
        """Play ``agent`` (a copy for one episode); with the ``planner`` layer, its planner
        keeps each decision's generator state, to replay the rollouts it imagined."""
        self.agent = agent
        if "planner" in self.layers and agent.planner is not None:
            agent.planner.watched = np.empty(0)

    def decide(self, percept: Any, action: int, system: int, prey: tuple[float, float],
               side: float) -> None:  # fmt: skip
        """Take the layers' data of a decision (``prey``: where the prey is as it takes it;
        ``side``: the arena's, m), drawn on its frames."""
        if not self.layers:
            return
        layers, agent = self.layers, self.agent
        d: dict[str, Any] = {"decision_area": int(percept.prey_area)}
        if "policy" in layers and System.MODEL_FREE in agent.systems:
            d["policy"] = tuple(float(p) for p in agent.actor_critic.probabilities(percept.state))
        if "percept" in layers:
            cells = np.asarray(percept.neighbourhood).reshape(9, 3)
            d["percept_cells"] = tuple(int(np.argmax(c)) for c in cells)
        planner = agent.planner
        if ("planner" in layers and system == System.MODEL_BASED and planner is not None
                and planner.watched is not None and planner.watched.size):  # fmt: skip
            chosen, paths = planner.imagined(percept.state, planner.watched)
            if chosen == action:  # (always: the same draws as the decision's)
                d["imagined"] = _imagined_paths(paths, action, prey, side)
        self.decision = d
        if "switches" in layers and self.history and self.history[-1][0] != system:
            self.switch_label = SWITCH_NOTES[system]
            per_second = (1.0 / self.cfg.physics.ctrl_dt if self.cfg.world == "physics"
                          else frames_per_decision(self.cfg) / decision_seconds(self.cfg))  # fmt: skip
            self.switch_left = max(1, round(SWITCH_SECONDS * per_second))

    def emit(self, world: Any, card: tuple[str, ...] = ()) -> None:
        """Render the present state (with an outcome ``card``) and hand the image to every
        sink (video, GIF, PNGs)."""
        frame = self.snap(world)
        img = render(dataclasses.replace(frame, card=card) if card else frame, self.cfg.style)
        for sink in self.sinks:
            sink(img)
        self.frames += 1


#: The ``switches`` layer's note for the system that takes control.
SWITCH_NOTES = ("reflex takes over", "habit takes over", "planner takes over")


#: How long the switch note stays on (simulated s).
SWITCH_SECONDS = 1.5


def _imagined_paths(paths: np.ndarray, action: int, prey: tuple[float, float], side: float
                    ) -> tuple[tuple[bool, bool, tuple[tuple[float, float], ...]], ...]:  # fmt: skip
    """The planner's imagined rollouts (:meth:`MonteCarloPlanner.imagined`'s states) as
    paths in metres: from the prey through the centre of each imagined state's area, each
    rollout a little apart from the others of its first action (so a bundle shows how
    many took that way). Per rollout: began with ``action``, imagined an escape, points."""
    cell = side / A.AREAS_PER_SIDE
    n_act, k_roll, _ = paths.shape
    out = []
    for a in range(n_act):
        for k in range(k_roll):
            row = paths[a, k]
            if row[0] == NO_STATE:
                continue
            off = ((k - (k_roll - 1) / 2) / max(k_roll, 1)) * 0.3 * cell
            pts = [prey]
            escaped = False
            for st in row:
                if st == NO_STATE:
                    break
                if st == TERMINAL:
                    escaped = True
                    break
                area = int(st) // (A.N_SECTORS * A.N_DISTANCE_BANDS)
                cx, cy = A.area_centre(area % 7, area // 7, side)
                pts.append((cx + off, cy + off))
            if len(pts) > 1 or escaped:
                out.append((a == action, escaped, tuple(pts)))
    return tuple(out)


def train_brain(cfg: VideoConfig, brain: BrainConfig, progress: bool = True,
                desc: str = "train") -> Agent:  # fmt: skip
    """An agent trained on the hex grid for ``train_episodes`` (and, with ``reversal``,
    ``reversal_episodes`` more with the reward reversed), or loaded from ``tables``."""
    agent, rng = fresh_brain(brain, cfg.seed)
    if cfg.tables:
        load_tables(agent, cfg.tables)
        return agent
    phases = [(WorldConfig(map=cfg.map), cfg.train_episodes)]
    if cfg.reversal:
        before = WorldConfig(map=cfg.map, escape_distance=REVERSAL_ESCAPE,
                             start_max_distance=REVERSAL_ESCAPE)  # fmt: skip
        after = dataclasses.replace(cfg.world_config(), max_steps=100)  # Fig. 8's cap
        phases = [(before, cfg.train_episodes), (after, cfg.reversal_episodes)]
    total = sum(n for _, n in phases)
    bar = tqdm(total=total, desc=desc, unit="ep", disable=not progress or not total, leave=False)
    for world_cfg, episodes in phases:
        world = HexWorld(world_cfg, rng)
        left = episodes
        while left:
            n = min(500, left)
            play(agent, world, n)
            bar.update(n)
            left -= n
    bar.refresh()
    bar.close()
    return agent


#: What an episode's end says on its card.
OUTCOME_TEXT = {
    Termination.ESCAPED_HIDDEN: "escaped: hid behind an obstacle",
    Termination.ESCAPED_DISTANCE: "escaped: out of reach",
    Termination.TIMEOUT: "time-out: still within reach",
    Termination.CAPTURED: "caught: a predator reached it",
}


#: ... with the reward reversed (Fig. 8), where there is nothing left to escape from
#: (the predator's closeness is now rewarded) and an escape still ends the episode.
OUTCOME_TEXT_REVERSED = {
    Termination.ESCAPED_HIDDEN: "escaped anyway: hid behind an obstacle",
    Termination.ESCAPED_DISTANCE: "escaped anyway: went out of reach",
    Termination.TIMEOUT: "time-out: stayed within reach",
    Termination.CAPTURED: "caught: a predator reached it",
}


#: A hidden escape in which obstacles hid only part of the prey (its centre, at a corner).
OUTCOME_CORNER = {False: "escaped: out of sight at an obstacle's corner",
                  True: "escaped anyway: out of sight at an obstacle's corner"}  # fmt: skip


def hud_status(reason: Termination, hidden: float, reversal: bool, shadow: float = 1.0) -> str:
    """The HUD's short word for how an episode ended, the same as its card's."""
    head = "escaped anyway" if reversal else "escaped"
    if reason == Termination.ESCAPED_HIDDEN:
        return f"{head}: " + ("hidden" if hidden >= 1.0 and shadow >= 1.0 else "at a corner")
    if reason == Termination.ESCAPED_DISTANCE:
        return f"{head}: out of reach"
    if reason == Termination.CAPTURED:
        return "caught"
    return "time-out" if reason == Termination.TIMEOUT else reason.label.replace("_", " ")


def video_fps(cfg: VideoConfig) -> float:
    """Frames per second: ``cfg.fps``, or one frame per control period (physics) or 30
    (hex, each decision interpolated)."""
    return cfg.fps or (1.0 / cfg.physics.ctrl_dt if cfg.world == "physics" else HEX_FPS)


def decision_seconds(cfg: VideoConfig) -> float:
    """Simulated seconds of one decision: the robots' ``decision_dt``; the hex world's
    clock counts the same per decision (it has no time of its own)."""
    return cfg.physics.decision_dt


def frames_per_decision(cfg: VideoConfig) -> int:
    """Frames drawn per decision: the control periods of one (physics, times
    ``slow_motion``) or the frames a hex decision's moves are interpolated over (its
    time on screen, ``1 / hex_pace`` s or the robots' ``decision_dt``, times
    ``slow_motion``)."""
    if cfg.world == "physics":
        return max(1, round(cfg.physics.ticks * cfg.slow_motion))
    seconds = 1.0 / cfg.hex_pace if cfg.hex_pace else decision_seconds(cfg)
    return max(1, round(video_fps(cfg) * seconds * cfg.slow_motion))


def playback_speed(cfg: VideoConfig) -> float:
    """Simulated seconds shown per second of video: 1 is real time, 0.5 half speed."""
    return decision_seconds(cfg) * video_fps(cfg) / frames_per_decision(cfg)


def speed_badge(cfg: VideoConfig) -> str:
    """What the badge on the map says of the video's speed: nothing for a robot video at
    real time; "0.5x, slow motion", "2x"; a hex video says what a decision counts for."""
    speed = playback_speed(cfg)
    parts = [f"hex grid: 1 decision = {decision_seconds(cfg):g} s"] if cfg.world == "hex" else []
    if abs(speed - 1.0) > 0.005:
        parts.append(f"{speed:.2g}x, slow motion" if speed < 1 else f"{speed:.2g}x")
    elif parts:
        parts.append("real time")
    return ", ".join(parts)


def episode_frames(cfg: VideoConfig, steps: int) -> int:
    """The frames :func:`play_candidate` draws for an episode of ``steps`` decisions: the
    start, one per control period (times ``slow_motion``, interpolated) and the state
    after the last decision (physics), or the start and the interpolated frames of each
    decision (hex)."""
    if cfg.world == "physics":
        return 1 + round((1 + steps * cfg.physics.ticks) * cfg.slow_motion)
    return 1 + steps * frames_per_decision(cfg)


def slowed(frames: list[Frame], factor: float) -> list[Frame]:
    """``frames`` (one per control period) played ``factor`` times slower: frame ``j``
    shows the moment ``j / factor`` periods in, the robots interpolated between the two
    frames around it (the HUD, trails and sight line those of the earlier), so nothing
    is skipped and motion stays smooth. ``len(frames) - 1`` periods become
    ``round((len(frames) - 1) * factor)``."""
    if factor == 1.0 or len(frames) < 2:
        return frames
    n = len(frames)
    out = []
    for j in range(1 + round((n - 1) * factor)):
        t = j / factor
        i = min(int(t), n - 1)
        u = t - i
        if u < 1e-9 or i == n - 1:
            out.append(frames[i])
            continue
        a, b = frames[i], frames[i + 1]
        others = a.others
        if len(b.others) == len(a.others):
            others = tuple(_between(p, q, u) for p, q in zip(a.others, b.others, strict=True))
        clock = None if a.clock is None or b.clock is None else a.clock + (b.clock - a.clock) * u
        out.append(dataclasses.replace(a, prey=_between(a.prey, b.prey, u), others=others,
                                       predator=_between(a.predator, b.predator, u), clock=clock,
                                       blocked_at=None))  # fmt: skip
    return out


def _between(a: Robot, b: Robot, u: float) -> Robot:
    """A robot a fraction ``u`` of the way from pose ``a`` to pose ``b`` (the heading the
    short way round)."""
    heading = a.heading
    if a.heading is not None and b.heading is not None:
        turn = (b.heading - a.heading + math.pi) % (2 * math.pi) - math.pi
        heading = a.heading + turn * u
    return dataclasses.replace(a, x=a.x + (b.x - a.x) * u, y=a.y + (b.y - a.y) * u, heading=heading)


def _decisions(n: int) -> str:
    return "decision" if n == 1 else "decisions"


def outcome_card(
    reason: Termination, steps: int, cfg: VideoConfig, hidden: float = 1.0, shadow: float = 1.0
) -> tuple[str, str]:
    """The two lines of an ended episode's card: how it ended, and when. A hidden escape
    with ``hidden`` < 1 (only part of the prey behind the obstacle) or ``shadow`` < 1 (part
    of the predator sees part of it past a corner) says it was at a corner."""
    if cfg.world == "physics":
        when = f"after {steps * cfg.physics.decision_dt:.1f} s, {steps} {_decisions(steps)}"
    else:
        when = f"after {steps} {_decisions(steps)}"
    if reason == Termination.ESCAPED_HIDDEN and (hidden < 1.0 or shadow < 1.0):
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
    distance: float = 0.0
    """The prey-predator distance at the end (m, between centres; the nearest predator)."""
    clear: bool = False
    """A *clear* escape (:func:`is_clear`): out of reach, or the whole body hidden from the
    predator's whole body, at least ``clear_distance`` from it."""
    near_distance: bool = False
    """A hidden escape that ends nearer the predator than ``clear_distance``."""

    @property
    def near(self) -> bool:
        """A hidden escape that ends nearer than ``clear_distance``: on screen it reads as
        a capture, so ``--best`` never records it."""
        return self.reason == Termination.ESCAPED_HIDDEN and self.near_distance

    @property
    def rank(self) -> tuple[int, bool, float, float, float, float, float, float]:
        """Sort key, best first: clear escapes (:func:`is_clear`) before other escapes;
        among each, escapes of at least :data:`STORY_DECISIONS` decisions before shorter
        ones; then those in which the prey ended most hidden (its whole body behind an
        obstacle before one at a corner, before an escape out of reach; among whole-body
        hides, those hidden from the predator's whole body too, then those with the most
        obstacle between them, to a tenth, then the most room to spare), then those that
        began in the most danger (the strongest fear at the start), the quickest among
        equals; then time-outs with the least fear."""
        if self.reason.escaped:
            return (0 if self.clear else 1, self.steps < STORY_DECISIONS, -self.hidden, -self.shadow,
                    -round(self.depth, 1), -self.cover, self.start_fear, float(self.steps))  # fmt: skip
        return (2, False, 0.0, 0.0, 0.0, 0.0, -self.mean_fear, 0.0)

    def describe(self, cfg: VideoConfig) -> str:
        """The measures behind the choice, for the command's report: the distance, how
        much of the prey was hidden, the obstacle between them, and whether it was clear."""
        text = f"{self.distance:.1f} m from the predator"
        if self.reason == Termination.ESCAPED_HIDDEN:
            unit = "m" if cfg.world == "physics" else "tiles"
            seen = "from its whole body" if self.shadow >= 1.0 else "from its centre only"
            text += (f", {self.hidden:.0%} of the body hidden {seen}, {self.depth:.2f} {unit} of "
                     "obstacle between")  # fmt: skip
        if self.reason.escaped:
            text += (", a clear escape" if self.clear else
                     f", not clear (clear: the whole body hidden from the predator's whole body, "
                     f"at least {cfg.clear_distance:g} m away)")  # fmt: skip
        return text


def is_clear(reason: Termination, distance: float, hidden: float, shadow: float,
             clear_distance: float) -> bool:  # fmt: skip
    """Whether an escape reads as one on screen: the prey out of reach (the task's escape
    distance), or its whole body hidden behind an obstacle from the predator's whole body
    (``hidden`` and ``shadow`` 1: an obstacle plainly between them) at least
    ``clear_distance`` from it. A corner graze, a prey hidden only from the predator's
    centre (a sight line between their bodies clear), or a hide next to the predator is
    not."""
    if reason == Termination.ESCAPED_DISTANCE:
        return True
    return (reason == Termination.ESCAPED_HIDDEN and hidden >= 1.0 and shadow >= 1.0
            and distance >= clear_distance)  # fmt: skip


def _world(cfg: VideoConfig, candidate: int) -> HexWorld | PhysicsWorld | PreyView:
    return panel_world(cfg, candidate, len(cfg.brains) - 1)


def world_label(cfg: VideoConfig) -> str:
    """The HUD's label: the world and the map, or with predators other than the paper's
    one chase the world and who they are (the label has room for about 26 characters
    at 640 px: the map gives way)."""
    p = cfg.predator
    if p.scripted:
        label = f"{cfg.world} world, map {cfg.map}"
    else:
        world = "robots" if cfg.world == "physics" else "hex"
        s = "s" if p.count > 1 else ""
        who = {"chase": f"chaser{s}", "brain": f"brain predator{s}", "random": f"random predator{s}"}
        label = f"{world}, {p.count} {who.get(p.policy, f'PPO predator{s}')}"
    return label + (", reward reversed" if cfg.reversal else "")


def panel_world(cfg: VideoConfig, candidate: int, panel: int) -> HexWorld | PhysicsWorld | PreyView:
    """Candidate ``candidate``'s world for panel ``panel`` (the panels of a
    ``fault_compare`` differ in their faults alone: the same start and noise draws); with
    predators played by policies, the prey's view among them (each candidate's policies
    seeded by ``(seed, 78, candidate)``)."""
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 77, candidate]))
    if not cfg.predator.scripted:
        physics = cfg.physics_of(panel) if cfg.world == "physics" else None
        return cfg.predator.prey_view(cfg.world, cfg.world_config(), physics, rng,
                                      np.random.SeedSequence([cfg.seed, 78, candidate]))  # fmt: skip
    if cfg.world == "physics":
        return PhysicsWorld(cfg.world_config(), cfg.physics_of(panel), rng)
    return HexWorld(cfg.world_config(), rng)


class _Filming(StepHook):
    """The recorder's view of an episode: the HUD's counts before each step, the frames
    of a hex decision after it (a physics world films itself through ``on_tick``)."""

    def __init__(self, cfg: VideoConfig, world: HexWorld | PhysicsWorld | PreyView, rec: Recorder | None,
                 frames: list[Frame]) -> None:  # fmt: skip
        self.world, self.rec, self.frames = world, rec, frames
        self.before: tuple[int, list[int]] = (-1, [])
        """The prey's and the predators' tiles before a hex decision (several predators)."""
        self.k = frames_per_decision(cfg)
        self.headings = [math.pi / 2, math.pi / 2]
        self.fear = 0.0
        self.start_fear = math.nan
        self.last: Any = None
        self.system = 0

    def episode_start(self, world: Any, first: Any) -> None:
        self.start_fear = first.reward
        if self.rec is not None:
            physics = self.rec.cfg.world == "physics"
            self.frames.append(self.rec.snap(world, **({"clock": 0.0} if physics else {})))

    def before_step(self, percept: Any, action: int, system: int) -> None:
        if self.rec is not None:
            if self.frames:
                last = self.frames[-1]
                self.rec.decide(percept, action, system, (last.prey.x, last.prey.y), last.grid.side)
            self.rec.prev_area = percept.prey_area
            self.rec.counts[system] += 1
            self.system = system
            hexes = self.world.hex_world if isinstance(self.world, PreyView) else None
            if hexes is not None:
                self.before = (hexes.prey, list(hexes.predators))

    def after_step(self, percept: Any, action: int, nxt: Any, delta: float) -> None:
        self.fear += nxt.reward
        if self.rec is not None:
            self.rec.history.append((self.system, float(nxt.reward)))
        if self.rec is not None and isinstance(self.world, HexWorld):
            self.frames += _interpolated(self.rec, self.world, percept, action, nxt, self.k,
                                         self.headings)  # fmt: skip
        elif self.rec is not None and isinstance(self.world, PreyView) and self.world.hex_world is not None:
            self.frames += _interpolated_among(self.rec, self.world, self.before, action, self.k,
                                               self.headings)  # fmt: skip

    def episode_end(self, world: Any, last: Any) -> None:
        self.last = last


def play_candidate(
    cfg: VideoConfig, agent: Agent, candidate: int, rec: Recorder | None = None, shown: int = 0,
    world: HexWorld | PhysicsWorld | PreyView | None = None,
) -> tuple[Outcome, list[Frame]]:  # fmt: skip
    """Play candidate episode ``candidate`` with a copy of ``agent`` (which learns within
    the episode); with a recorder, also the frames of it, interpolated in the hex world,
    numbered ``shown`` on the HUD (the recorded episode's place in the video, from 1; 0:
    the candidate's number). ``world``: play its next episode instead of the candidate's
    own world (a caller that replayed a run up to the episode to show)."""
    agent = copy.deepcopy(agent)
    world = _world(cfg, candidate) if world is None else world
    frames: list[Frame] = []
    if rec is not None:
        rec.watch(agent)
        rec.new_episode(shown or candidate)
        if isinstance(world, PhysicsWorld) or (isinstance(world, PreyView) and cfg.world == "physics"):
            dt = cfg.physics.ctrl_dt

            def film(w: Any) -> None:  # a frame per control period, on the episode's clock
                ticks[0] += 1
                frames.append(rec.snap(w, clock=ticks[0] * dt))

            ticks = [0]
            world.on_tick = film
    filming = _Filming(cfg, world, rec, frames)
    play_objects(agent, world, 1, hook=filming)
    p = filming.last
    assert p is not None
    if isinstance(world, PhysicsWorld) or (isinstance(world, PreyView) and cfg.world == "physics"):
        world.on_tick = None
        if rec is not None:  # the state after the last decision (its step and fear)
            frames.append(rec.snap(world, clock=ticks[0] * cfg.physics.ctrl_dt))
            frames = slowed(frames, cfg.slow_motion)
    hidden = cover = shadow = depth = 0.0
    if p.reason == Termination.ESCAPED_HIDDEN:
        hidden, cover = world.hidden_share(), world.hidden_share(spread=3.0)
        shadow, depth = world.hidden_share(from_body=True), world.sight_depth()
    clear = is_clear(p.reason, p.distance, hidden, shadow, cfg.clear_distance)
    outcome = Outcome(candidate, p.reason, p.step, filming.fear / max(1, p.step), filming.start_fear, hidden,
                      cover, shadow, depth, p.distance, clear, p.distance < cfg.clear_distance)  # fmt: skip
    if frames:  # the HUD says how it ended in the card's words
        status = hud_status(p.reason, hidden, cfg.reversal, shadow)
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
        robots = _along(c, (path, pred), i / k, headings)
        extra = {} if i == k else {"blocked_at": None}  # sight is tested where the moves end
        out.append(rec.snap(world, prey=robots[0], predator=robots[1], clock=_clock(rec, i / k), **extra))
    return out


def _clock(rec: Recorder, part: float) -> float:
    """The clock a fraction ``part`` of the way through the decision just taken (a hex
    decision lasts ``decision_dt`` on the clock)."""
    return (len(rec.history) - 1 + part) * decision_seconds(rec.cfg)


def _along(c: np.ndarray, tracks: Any, t: float, headings: list[float]) -> list[Robot]:
    """The robots a fraction ``t`` of the way along their tracks (tile lists, centres
    ``c``), each heading where it moves (``headings``, one per track, kept when it stays)."""
    robots = []
    for j, tiles in enumerate(tracks):
        seg = min(int(t * (len(tiles) - 1)), len(tiles) - 2)
        u = t * (len(tiles) - 1) - seg
        (x0, y0), (x1, y1) = c[tiles[seg]], c[tiles[seg + 1]]
        if (x1, y1) != (x0, y0):
            headings[j] = math.atan2(y1 - y0, x1 - x0)
        robots.append(Robot(float(x0 + (x1 - x0) * u), float(y0 + (y1 - y0) * u), headings[j]))
    return robots


def _interpolated_among(rec: Recorder, view: PreyView, before: tuple[int, list[int]], action: int,
                        k: int, headings: list[float]) -> list[Frame]:  # fmt: skip
    """``k`` frames of one hex decision among several predators: the prey along the tiles
    it crossed (around every predator's tile), each predator from its tile to the next."""
    w = view.hex_world
    assert w is not None
    c = w.grid.centres
    prey0, preds0 = before
    path = [prey0, *prey_path(w.tables, prey0, set(preds0), action, w.base.prey_moves)]
    if path[-1] != w.prey:  # (never expected) fall back to the straight line
        path = [prey0, w.prey]
    tracks = [path, *([q0, q1] for q0, q1 in zip(preds0, w.predators, strict=True))]
    while len(headings) < len(tracks):
        headings.append(math.pi / 2)
    out = []
    for i in range(1, k + 1):
        robots = _along(c, tracks, i / k, headings)
        near = w.nearest
        extra: dict[str, Any] = {} if i == k else {"blocked_at": None}
        frame = rec.snap(view, prey=robots[0], predator=robots[1 + near], clock=_clock(rec, i / k),
                         others=tuple(r for j, r in enumerate(robots[1:]) if j != near), **extra)  # fmt: skip
        out.append(frame)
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
        "escapes": lambda outs: outs[0].clear,
        "any-escape": lambda outs: outs[0].reason.escaped,
        "captures": lambda outs: outs[0].reason == Termination.CAPTURED,
        "timeouts": lambda outs: not outs[0].reason.escaped,
        "contrast": lambda outs: outs[0].clear and not any(o.reason.escaped for o in outs[1:]),
    }
    judged = agents if cfg.select == "contrast" else agents[:1]
    found: list[list[Outcome]] = []  # each kept candidate's outcomes, every judged brain's
    near = 0  # escapes that end near the predator, which --best never records
    bar = tqdm(total=cfg.candidates, desc="choose", unit="ep", disable=not progress, leave=False)
    for k in range(cfg.candidates):
        outs = [play_candidate(cfg, agent, k, world=panel_world(cfg, k, i))[0]
                for i, agent in enumerate(judged)]  # fmt: skip
        bar.update(1)
        if cfg.best and outs[0].near and cfg.select in ("all", "any-escape"):
            near += 1  # (the other selections never keep them)
        elif keep[cfg.select](outs):
            found.append(outs)
            bar.set_postfix_str(f"{len(found)} found")
            if not cfg.best and len(found) == cfg.count:
                bar.total = bar.n  # enough found: the bar ends here, at 100%
                break
    bar.refresh()
    bar.close()
    left_out = (f" ({near} hidden escapes that end nearer than {cfg.clear_distance:g} m to the "
                f"predator were left out: on screen they read as captures)") if near else ""  # fmt: skip
    if not found:
        if cfg.select == "contrast":
            what = (f"no episode where {cfg.compare[0]} escapes clearly and "
                    f"{' and '.join(cfg.compare[1:])} do not escape")  # fmt: skip
        else:
            what = {"escapes": "no clear escape", "any-escape": "no escape", "timeouts": "no time-out",
                    "captures": "no capture", "all": "no episode"}[cfg.select]  # fmt: skip
        hint = {"escapes": "a larger --max-steps (now {m}), more --train-episodes, a smaller "
                           "--clear-distance (now {d:g} m) or --select any-escape",
                "any-escape": "a larger --max-steps (now {m}), more --train-episodes",
                "timeouts": "a smaller --max-steps (now {m}), fewer --train-episodes",
                "captures": "more --predators, a larger --max-steps (now {m}), fewer --train-episodes",
                "contrast": "another --train-episodes or --max-steps (now {m})",
                "all": "a larger --pool"}[cfg.select].format(m=cfg.max_steps, d=cfg.clear_distance)  # fmt: skip
        raise NoEpisodeFound(
            f"--select {cfg.select}: {what} among the {cfg.candidates} candidate episodes "
            f"(seed {cfg.seed}){left_out}; try {hint}, a larger --pool or another --seed"
        )
    if cfg.best:
        found = sorted(sorted(found, key=_contrast_rank)[: cfg.best], key=lambda o: o[0].candidate)
    if left_out:
        print(f"note: --best{left_out}")
    chosen = [outs[0] for outs in found]
    if len(chosen) < cfg.count:
        print(f"note: --select {cfg.select} found {len(chosen)} of {cfg.count} episodes "
              f"among {cfg.candidates} candidates; recording those")  # fmt: skip
    return chosen


def _contrast_rank(outs: list[Outcome]) -> tuple[Any, ...]:
    """Sort key of a kept candidate, best first: the first brain's :attr:`Outcome.rank`;
    with other brains judged (``--select contrast``), after its clearness and length,
    those where the others stayed nearest the predator (the largest mean size of their
    reward: fear or, reversed, the reward of its closeness), so that the contrast shows
    on screen."""
    first = outs[0].rank
    if len(outs) == 1:
        return first
    stayed = min(abs(o.mean_fear) for o in outs[1:])
    return (*first[:2], -round(stayed, 1), *first[2:])
