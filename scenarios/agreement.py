"""How closely the physics world follows the hex world: one decision from the same start.

:func:`decision_agreement` places both worlds' robots on the same start tiles, takes
one action in each (noise off) and compares where the prey ends: same 7x7 area,
same tile, and the hex-tile distance between the two. :func:`random_episodes` runs a
random prey in the physics world and reports how long it touched walls or obstacles
and whether the predator ever touched it.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.physics import PhysicsConfig, PhysicsWorld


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
            why[f"{hops} tile{'s' if hops != 1 else ''} from the hex world's tile"] += 1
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


def random_episodes(
    world: WorldConfig, physics: PhysicsConfig, episodes: int = 1000, seed: int = 0
) -> ContactStats:
    """A prey taking uniformly random area actions, ``episodes`` episodes."""
    pw = PhysicsWorld(world, physics, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    contact = total = 0.0
    touches = 0
    gap = np.inf
    for _ in range(episodes):
        p = pw.reset()
        while not p.done:
            p = pw.step(int(rng.integers(9)))
        contact += pw.contact_time
        total += pw.steps * physics.decision_dt
        touches += pw.touch_time > 0
        gap = min(gap, pw.min_gap)
    return ContactStats(episodes, total, contact / total, touches, float(gap))
