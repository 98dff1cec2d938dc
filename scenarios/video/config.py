"""What a video shows: the brains (named subsets of the three systems), the map, the
episodes, the frame size and style (``robotsim video``'s options as one config).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

from controllers.agent import BrainConfig
from controllers.arbitration import ArbitratorConfig
from robotsim.config import (
    MAX_EPISODES,
    MAX_SEED,
    MAX_STEPS,
    ConfigError,
    check_choice,
    check_nested,
    check_range,
)
from robotsim.files import check_input_file
from robotsim.hexworld import WorldConfig
from robotsim.layout import warn_undrawable
from robotsim.physics import PhysicsConfig
from robotsim.style import RenderStyle
from scenarios.engines.multi import PredatorConfig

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


#: The choices of ``VideoConfig.select``.
SELECTIONS = ("all", "escapes", "any-escape", "timeouts", "captures", "contrast")


#: How long the title card stays on screen by default (s).
TITLE_SECONDS = 2.5


#: How long each episode's outcome card stays on screen by default (s).
OUTCOME_SECONDS = 1.5


#: Frames per second of hex-world videos; each decision's moves are interpolated over
#: the frames of its time on screen (:func:`scenarios.video.episodes.frames_per_decision`).
HEX_FPS = 30.0


#: The layers ``VideoConfig.show`` may draw: the brain at work.
LAYERS = ("planner", "policy", "percept", "switches", "sight")


#: The most a video may be slowed down (``slow_motion``).
MAX_SLOW_MOTION = 16.0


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
    """The world recorded: the paper's hex grid or the pymunk robots."""
    map: str = "paper"
    """Built-in map name or path to a map TOML file."""
    systems: tuple[str, ...] = ("pav", "mf", "mb")
    """The brain's systems: any non-empty subset of ``pav``, ``mf``, ``mb`` (comma-separated
    on the command line)."""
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
    """Seed of the training and of the episodes (candidate ``k`` is seeded by ``(seed, 77, k)``)."""
    tables: str = ""
    """Load learned tables (from ``robotsim train``) instead of training."""
    fps: float = 0.0
    """Frames per second; 0: 30 (in the physics world one frame per control period, real
    time). A rate other than the control rate plays faster or slower than real time, and
    the video's speed badge says so."""
    slow_motion: float = 1.0
    """Play this many times slower than real time (1..16): in the physics world frames are
    interpolated between the control periods, in the hex world each decision's moves are
    drawn over that many more frames; no frame is skipped, and a badge on the map says
    the speed ("0.5x, slow motion")."""
    hex_pace: float = 0.0
    """Decisions per second a hex-world video shows at real time; 0: the robots' pace,
    one decision per ``physics.decision_dt`` (1.5 s), so that a hex and a robot video of
    the same brain run at the same speed. The hex world has no time of its own: its clock
    counts ``physics.decision_dt`` per decision, and its badge says so."""
    show: tuple[str, ...] = ()
    """Layers that show the brain at work (comma-separated on the command line):
    ``planner`` the planner's imagined rollouts of the current decision (faint paths from
    the prey over the areas its memory predicts; those of the action taken in its colour,
    a ring where one imagined an escape), ``policy`` the actor's probability of each of
    the nine moves as a heat over their areas, ``percept`` what the prey perceives (its
    3x3 areas framed, each marked O obstacle, P predator or E empty), ``switches`` a note
    by the prey when control passes to another system ("planner takes over"; the HUD's
    timeline marks every switch anyway), ``sight`` the predator's line of sight to the
    prey throughout (dashed while clear, cut where an obstacle stops it)."""
    freeze: float = 0.0
    """Seconds to hold the moment of an escape (its last frame, with the cut sight line)
    before the outcome card appears (0: none)."""
    crf: int = 26
    """H.264 quality (libx264's constant rate factor, 0..51): lower is better and larger;
    18 is visually lossless, 26 (the default) plenty for a talk, 32 a small file for a
    repository or a web page."""
    title_seconds: float = TITLE_SECONDS
    """How long the title card stays on screen (s)."""
    outcome_seconds: float = OUTCOME_SECONDS
    """How long each episode's outcome card stays on screen (s)."""
    select: Literal["all", "escapes", "any-escape", "timeouts", "captures", "contrast"] = "all"
    """Which candidate episodes are recorded: all, only clear escapes (the prey ends
    out of reach, or with its whole body hidden behind an obstacle from the predator's
    whole body, at least ``clear_distance`` from it), any escape (a corner graze near the
    predator included), only time-outs, only captures (of the first brain; captures need predators
    played by a policy, the chase stops short of the prey), or with ``compare`` only
    ``contrast``: those where the first brain escapes clearly and none of the others
    escapes (the clip of what a system adds; with ``reversal``, Fig. 8's: the first prey
    flees and hides, the others stay near the predator)."""
    clear_distance: float = 2.0
    """The least distance (m) between the prey and the predator at the end of a *clear*
    escape: 2 m is a fifth of the paper's 10 m arena, ten robot radii, so the two bodies
    stand well apart on screen at any drawing scale. ``--best`` never records a hidden
    escape that ends nearer (it reads as a capture, whatever the sight-line test says)."""
    best: int = 0
    """Record the N best of the selected candidates instead of the first N (0: off): escapes of 4 decisions or more first, whole-body hides before
    corner hides, the prey most hidden from the predator's whole body and with the most
    obstacle between them first (then those that began in the most danger, the
    quickest), then the time-outs with the least fear."""
    pool: int = 0
    """Candidate episodes to choose from (0: ``max(20, 5 x episodes)`` when ``select``
    or ``best`` choose, else just the episodes recorded)."""
    title: str = ""
    """A title card held for 2.5 s before the first episode (empty: none)."""
    compare: tuple[str, ...] = ()
    """Two to four brains side by side in one synchronised grid (``healthy``, ``ocd``,
    or subsets such as ``mf`` and ``pav,mf,mb``); the selection judges the first."""
    reversal: bool = False
    """Fig. 8's reward reversal: learn the training episodes on Fig. 8's task (escape at
    l/4), then the reversal episodes with the reward's sign reversed, and record reversed
    episodes (where there is nothing to avoid any more)."""
    reversal_episodes: int = 200
    """Episodes of learning after the reversal, before recording."""
    fault_compare: bool = False
    """Record the brain twice side by side, without and with ``physics.faults``, trained
    once, on the same starts and noise (the fault's effect on one escape); the selection
    judges the panel without the fault."""
    style: RenderStyle = field(default_factory=RenderStyle)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    predator: PredatorConfig = field(default_factory=PredatorConfig)
    """Who the prey meets in the recorded episodes: the paper's chase by default, or
    predators played by a policy (``--predator``, ``--predators``; the prey is trained, or
    loaded, as without them)."""

    def __post_init__(self) -> None:
        check_nested(self)
        warn_undrawable(self.title, "the title (--title)")
        if not self.predator.scripted and self.fault_compare:
            raise ConfigError("--fault-compare shows the paper's chase; drop --predator / --predators")
        if self.fault_compare:
            if not self.physics.faults:
                raise ConfigError("--fault-compare needs a fault: give --fault kind=...,...")
            if self.compare:
                raise ConfigError("--fault-compare shows one brain with and without its fault; drop --compare")
            if self.world != "physics":
                raise ConfigError("--fault-compare: faults act on the robots; use --world physics")
        elif self.physics.faults and self.world != "physics":
            raise ConfigError("--fault: faults act on the robots; use --world physics")
        check_range(self, "train_episodes", 0, MAX_EPISODES)
        check_range(self, "seed", 0, MAX_SEED)
        check_range(self, "episodes", 1, 10_000)
        check_range(self, "max_steps", 1, MAX_STEPS)
        check_range(self, "fps", 0.0, 240.0)
        check_range(self, "slow_motion", 1.0, MAX_SLOW_MOTION)
        check_range(self, "hex_pace", 0.0, 60.0)
        check_range(self, "freeze", 0.0, 60.0)
        check_range(self, "crf", 0, 51)
        bad = [name for name in self.show if name not in LAYERS]
        if bad or len(set(self.show)) != len(self.show):
            raise ConfigError(
                f"--show: {', '.join(bad) or 'a layer named twice'} is not a layer; name any of "
                f"{', '.join(LAYERS)}, comma-separated (e.g. --show planner,policy)"
            )
        check_range(self, "title_seconds", 0.0, 60.0)
        check_range(self, "outcome_seconds", 0.0, 60.0)
        check_range(self, "best", 0, 10_000)
        check_range(self, "pool", 0, 100_000)
        check_range(self, "reversal_episodes", 0, MAX_EPISODES)
        if 0 < self.fps < 0.1:
            raise ConfigError(f"VideoConfig.fps must be 0 (automatic) or 0.1..240, got {self.fps!r}")
        if self.world not in ("hex", "physics"):
            raise ConfigError(f"VideoConfig.world must be 'hex' or 'physics', got {self.world!r}")
        check_choice(self, "arbitrator", ("paper", "reliability"))
        check_choice(self, "select", SELECTIONS)
        check_range(self, "clear_distance", 0.0, 1000.0)
        if self.select == "captures" and self.predator.policy == "chase":
            raise ConfigError(
                "--select captures: the paper's chase stops short of the prey and never catches "
                "it; give --predator brain, random or a PPO model"
            )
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
        brain = BrainConfig(systems=self.systems, arbitrator=arb)
        if self.fault_compare:  # the title card names the brain and the faults in full
            faults = ", ".join(f.short() for f in self.physics.faults)
            return (Brain("no fault", brain), Brain(faults, brain))
        return (Brain(label, brain),)

    @property
    def grid(self) -> bool:
        """Whether the video is a grid of panels (``compare``, ``fault_compare``)."""
        return bool(self.compare) or self.fault_compare

    def physics_of(self, panel: int) -> PhysicsConfig:
        """The robots of panel ``panel``: with ``fault_compare``, the first has no fault."""
        if self.fault_compare and panel == 0:
            return dataclasses.replace(self.physics, faults=())
        return self.physics

    def world_config(self) -> WorldConfig:
        """The task of the recorded episodes."""
        if self.reversal:
            return WorldConfig(map=self.map, max_steps=self.max_steps, reward="reversed",
                               escape_distance=REVERSAL_ESCAPE,
                               start_max_distance=REVERSAL_ESCAPE)  # fmt: skip
        return WorldConfig(map=self.map, max_steps=self.max_steps)


class NoEpisodeFound(ValueError):
    """``select`` found no episode of its kind among the candidates."""
