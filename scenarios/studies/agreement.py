"""How closely the physics world follows the hex world: one decision from the same start.

:func:`decision_agreement` places both worlds' robots on the same start tiles, takes
one action in each (noise off) and compares where the prey ends: same 7x7 area,
same tile, and the hex-tile distance between the two. :func:`random_episodes` runs a
random prey in the physics world and reports how long it touched walls or obstacles
and whether the predator ever touched it. :func:`transfer` trains a brain on the hex
grid and plays it from the same held-out starts in both worlds, with and without
noise, beside a random prey.
"""

from __future__ import annotations

import copy
import dataclasses
import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controllers.agent import Agent, BrainConfig
from controllers.base import Controller, RandomController
from robotsim.files import write_text_atomic
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.percept import Percept, Termination
from robotsim.physics import NoiseConfig, PhysicsConfig, PhysicsWorld
from robotsim.progress import bar as tqdm
from scenarios.engines.objects import StepHook, play_objects
from scenarios.engines.play import fresh_brain, play

ESCAPES = (int(Termination.ESCAPED_DISTANCE), int(Termination.ESCAPED_HIDDEN))


@dataclass
class Agreement:
    pairs: int
    same_area: float
    same_tile: float
    within_one_tile: float
    differing: Counter[str] = field(default_factory=Counter)
    """Why the areas differ, by case (how far the prey is from the hex world's tile)."""


def decision_agreement(
    world: WorldConfig, physics: PhysicsConfig, pairs: int = 1000, seed: int = 0
) -> Agreement:
    """Same-area share over ``pairs`` random (start, action) pairs, one decision each."""
    hw = HexWorld(world, np.random.default_rng(seed))
    pw = PhysicsWorld(world, physics, np.random.default_rng(seed + 1))
    rng = np.random.default_rng(seed + 2)
    grid = hw.grid
    same_area = same_tile = near = 0
    why: Counter[str] = Counter()
    done = 0
    while done < pairs:
        s = hw.draw_starts(1)[0]
        start = (int(s[0]), int(s[1]))
        if not (pw.clear[start[0]] and pw.clear[start[1]]):
            continue
        action = int(rng.integers(9))
        hw.reset(start)
        pw.reset(start)
        h, p = hw.step(action), pw.step(action)
        done += 1
        same_area += h.prey_area == p.prey_area
        same_tile += h.prey_tile == p.prey_tile
        hops = grid.hex_distance(h.prey_tile, p.prey_tile)
        near += hops <= 1
        if h.prey_area != p.prey_area:
            why[f"{hops} tile{'s' if hops != 1 else ''} off"] += 1
    return Agreement(pairs, same_area / pairs, same_tile / pairs, near / pairs, why)


@dataclass
class ContactStats:
    episodes: int
    sim_seconds: float
    contact_share: float
    """Share of simulated time the prey touched a wall or obstacle."""
    touch_episodes: int
    """Episodes in which the predator and the prey touched."""
    min_gap: float
    """Smallest gap between the two bodies over all episodes (m)."""


class _Contacts(StepHook):
    """Per episode of the robots: time in contact, predator touches, the smallest gap."""

    def __init__(self) -> None:
        self.contact = 0.0
        self.seconds = 0.0
        self.touches = 0
        self.gap = np.inf

    def episode_end(self, world: HexWorld | PhysicsWorld, last: Percept) -> None:
        assert isinstance(world, PhysicsWorld)
        self.contact += world.contact_time
        self.seconds += world.steps * world.physics.decision_dt
        self.touches += world.touch_time > 0
        self.gap = min(self.gap, world.min_gap)


def random_episodes(
    world: WorldConfig, physics: PhysicsConfig, episodes: int = 1000, seed: int = 0
) -> ContactStats:
    """A prey taking uniformly random area actions, ``episodes`` episodes."""
    pw = PhysicsWorld(world, physics, np.random.default_rng(seed))
    watch = _Contacts()
    play_objects(RandomController(np.random.default_rng(seed + 1)), pw, episodes,
                         learn=False, hook=watch)  # fmt: skip
    total = watch.seconds
    return ContactStats(episodes, total, watch.contact / total, watch.touches, float(watch.gap))


# -- transfer of a hex-trained brain ------------------------------------------------------------

#: Each noise source at a middle level (half of the maximum the invariant tests use).
MIDDLE_NOISE: dict[str, NoiseConfig] = {
    "wheel speed 0.15": NoiseConfig(wheel_speed=0.15),
    "longitudinal slip 0.25": NoiseConfig(slip_longitudinal=0.25),
    "lateral slip 0.15": NoiseConfig(slip_lateral=0.15),
    "pose position 0.1 m": NoiseConfig(pose_position=0.1),
    "pose heading 0.15 rad": NoiseConfig(pose_heading=0.15),
    "latency 67 ms (2 control periods)": NoiseConfig(latency_s=2 / 30),
    "predator speed +-25%": NoiseConfig(predator_speed=0.25),
}


@dataclass
class EvalRow:
    """One brain in one world over the held-out starts."""

    name: str
    escape_rate: float
    mean_fear: float
    """Mean over episodes of the episode's mean fear per step."""
    mean_fear_ci: float
    """Half-width of the 95% interval of ``mean_fear`` (normal approximation)."""
    steps: float
    """Mean decisions per episode."""
    contact_share: float = 0.0
    touch_episodes: int = 0


def evaluate(
    name: str,
    controller: Agent | Controller,
    world: HexWorld | PhysicsWorld,
    starts: np.ndarray,
) -> EvalRow:
    """Play one episode from each start; ``controller`` keeps learning as it plays."""
    watch = _Contacts() if isinstance(world, PhysicsWorld) else None
    ep, _ = play_objects(controller, world, len(starts), starts=starts, hook=watch)
    f = ep.reward_sum / ep.steps
    total = watch.seconds if watch is not None else 0.0
    return EvalRow(
        name,
        int(np.isin(ep.reason, ESCAPES).sum()) / len(starts),
        float(f.mean()),
        float(1.96 * f.std(ddof=1) / np.sqrt(len(f))),
        int(ep.steps.sum()) / len(starts),
        watch.contact / total if watch is not None and total else 0.0,
        watch.touches if watch is not None else 0,
    )


def held_out_starts(world: WorldConfig, physics: PhysicsConfig, n: int, seed: int) -> np.ndarray:
    """``n`` starts valid in both worlds (room for the robots), from their own stream."""
    pw = PhysicsWorld(world, physics, np.random.default_rng(0))
    hw = HexWorld(world, np.random.default_rng(np.random.SeedSequence([seed, 7117])))
    out: list[np.ndarray] = []
    while len(out) < n:
        out.extend(s for s in hw.draw_starts(n) if pw.clear[s[0]] and pw.clear[s[1]])
    return np.array(out[:n])


@dataclass
class Transfer:
    train_episodes: int
    starts: int
    rows: list[EvalRow]

    def row(self, name: str) -> EvalRow:
        """The evaluation row of the brain named ``name``."""
        return next(r for r in self.rows if r.name == name)


def transfer(
    world: WorldConfig | None = None,
    physics: PhysicsConfig | None = None,
    train_episodes: int = 20000,
    starts: int = 1000,
    seed: int = 0,
    noise: dict[str, NoiseConfig] | None = None,
    progress: bool = False,
) -> Transfer:
    """A brain (all three systems) trained on the hex grid with the fused engine, then
    played from the same held-out starts in the hex world, in the physics world with
    noise off and with each noise source in ``noise``; a random prey beside it."""

    world = world or WorldConfig()
    physics = physics or PhysicsConfig()
    noise = MIDDLE_NOISE if noise is None else noise
    agent, rng = fresh_brain(BrainConfig(), seed)
    play(agent, HexWorld(world, rng), train_episodes)
    pool = held_out_starts(world, physics, starts, seed)
    worlds: list[tuple[str, Any]] = [
        ("hex grid", lambda rng: HexWorld(world, rng)),
        ("robots, no noise", lambda rng: PhysicsWorld(world, physics, rng)),
    ]
    for label, n in noise.items():
        ph = dataclasses.replace(physics, noise=n)
        worlds.append((f"robots, {label}", lambda rng, ph=ph: PhysicsWorld(world, ph, rng)))
    rows = []
    bar = tqdm(total=len(worlds) + 2, desc="transfer", disable=not progress, leave=False)
    for k, (label, make) in enumerate(worlds):
        rng = np.random.default_rng(np.random.SeedSequence([seed, 9, k]))
        rows.append(evaluate(label, copy.deepcopy(agent), make(rng), pool))
        bar.update(1)
    for k, (label, make) in enumerate(worlds[:2]):
        rng = np.random.default_rng(np.random.SeedSequence([seed, 10, k]))
        rows.append(evaluate(f"random prey, {label}", RandomController(rng), make(rng), pool))
        bar.update(1)
    bar.close()
    return Transfer(train_episodes, starts, rows)


def markdown(t: Transfer) -> str:
    """The transfer table as Markdown (docs/physics.md's)."""
    hex_row = t.rows[0]
    lines = [
        "| brain, world | escape rate | mean fear per step (95% CI) | decisions per episode "
        "| minus the hex grid: escape, fear | prey touching walls | episodes the predator touched |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in t.rows:
        rel = (
            f"{r.escape_rate - hex_row.escape_rate:+.3f}, {r.mean_fear - hex_row.mean_fear:+.3f}"
            if not r.name.startswith("random")
            else ""
        )
        phys = "robots" in r.name
        lines.append(
            f"| {r.name} | {r.escape_rate:.3f} | {r.mean_fear:.3f} (+-{r.mean_fear_ci:.3f}) "
            f"| {r.steps:.1f} | {rel} | {f'{r.contact_share:.2%}' if phys else ''} "
            f"| {r.touch_episodes if phys else ''} |"
        )
    return "\n".join(lines)


def report(
    out: Path, map_name: str = "paper", seed: int = 0, quick: bool = False, progress: bool = True
) -> str:
    """All three measurements for a map, written to ``out/agreement.json`` and
    ``out/agreement.md``; returns the Markdown."""

    world, physics = WorldConfig(map=map_name), PhysicsConfig()
    scale = (100, 100, 2000, 100) if quick else (1000, 1000, 20000, 1000)
    a = decision_agreement(world, physics, pairs=scale[0], seed=seed)
    c = random_episodes(world, physics, episodes=scale[1], seed=seed)
    t = transfer(world, physics, train_episodes=scale[2], starts=scale[3], seed=seed,
                 noise={} if quick else None, progress=progress)  # fmt: skip
    differing = ", ".join(f"{why}: {n}" for why, n in sorted(a.differing.items())) or "none"
    text = "\n".join(
        [
            f"# The physics world against the hex world (map {map_name}, seed {seed}"
            f"{', quick' if quick else ''})",
            "",
            f"One decision from {a.pairs} random (start, action) pairs: same 7x7 area "
            f"{a.same_area:.1%}, same tile {a.same_tile:.1%}, within one tile "
            f"{a.within_one_tile:.1%}; where the areas differ, the prey is {differing}.",
            "",
            f"{c.episodes} episodes of a random prey ({c.sim_seconds:,.0f} simulated s): prey "
            f"touching walls or obstacles {c.contact_share:.2%} of the time; episodes with "
            f"the predator touching the prey: {c.touch_episodes}; smallest gap {c.min_gap:.3f} m.",
            "",
            f"Transfer: all three systems trained for {t.train_episodes} hex episodes, "
            f"{t.starts} held-out starts. An episode ends by an escape or at the cap of "
            f"{world.max_steps} decisions ({world.max_steps * physics.decision_dt:.0f} s on the "
            "robots): the escape rate is the share escaped within it. \"Minus the hex grid\" is "
            "each row's value less the hex grid row's; fear is a negative signal (0 is none), "
            "so a + difference in fear is less fear.",
            "",
            markdown(t),
            "",
        ]
    )
    data = {
        "map": map_name,
        "seed": seed,
        "quick": quick,
        "agreement": {**dataclasses.asdict(a), "differing": dict(a.differing)},
        "contacts": dataclasses.asdict(c),
        "transfer": dataclasses.asdict(t),
    }
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "agreement.json", json.dumps(data, indent=2))
    write_text_atomic(out / "agreement.md", text)
    return text
