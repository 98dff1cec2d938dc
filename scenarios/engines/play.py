"""One place that plays episodes of a brain, and one way to split a run's seed.

:func:`play` is what every command calls to play an :class:`~controllers.agent.Agent` in
a world: on a fused engine where one applies (the hex grid always; the robots when the
world has no ``on_tick`` hook and Chipmunk's C calls are reachable), else on the objects
loop (:func:`~scenarios.engines.objects.play_objects`). The engines are tested to give
the same episodes, so the choice changes speed, never numbers.

:func:`split_seed` is the one seed split of the project: a run's seed gives the world's
stream first and the brain's second (``SeedSequence(seed).spawn(n)``; extra streams
after them). ``robotsim train --seed S``, ``robotsim video --seed S`` and a run of the
store with seed ``S`` therefore train the same brain.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from controllers.agent import Agent, BrainConfig, agent_rngs
from robotsim import hexkernel as K
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.physics import PhysicsWorld
from scenarios.engines.hex import pavlovian_table, run_hex
from scenarios.engines.objects import EpisodeWorld, StepHook, play_objects
from scenarios.engines.physics import run_physics
from scenarios.engines.physics import supported as physics_fused
from scenarios.engines.tables import EpisodeTable, StepTable

Engine = Literal["fused", "python"]
"""``fused``: a numba engine where one applies; ``python``: the objects loop."""


def split_seed(
    seed: int | list[int] | np.random.SeedSequence, extra: int = 0
) -> tuple[np.random.SeedSequence, ...]:
    """``(world, agent, *extra)`` seed sequences of a run: the project's one split."""
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return tuple(root.spawn(2 + extra))


def fresh_brain(
    brain: BrainConfig, seed: int | list[int] | np.random.SeedSequence
) -> tuple[Agent, np.random.Generator]:
    """A new agent of ``brain`` and its world's generator, both from ``seed``."""
    world_ss, agent_ss = split_seed(seed)
    return Agent(brain, agent_rngs(agent_ss), record=False), np.random.default_rng(world_ss)


class HexTables:
    """The hex engine's per-world tables (move kernel, Pavlovian action table), built once
    and reused across the chunks of one run."""

    def __init__(self, agent: Agent, config: WorldConfig) -> None:
        self.config = config
        self.kernel = K.make_kernel(config)
        self.pav_table = pavlovian_table(agent, config)


def play(
    agent: Agent,
    world: HexWorld | PhysicsWorld | EpisodeWorld,
    episodes: int,
    *,
    log_steps: bool = False,
    engine: Engine = "fused",
    hook: StepHook | None = None,
    tables: HexTables | None = None,
) -> tuple[EpisodeTable, StepTable | None]:
    """Play ``episodes`` episodes of ``world`` with ``agent`` (learning unless
    ``agent.learning`` is False), on a fused engine where it applies.

    A ``hook`` needs every step, so it always runs on the objects loop. ``tables``: the
    hex engine's tables of this agent and world, to skip rebuilding them per call."""
    if engine not in ("fused", "python"):
        raise ValueError(f"engine must be 'fused' or 'python', got {engine!r}")
    if engine == "fused" and hook is None:
        if isinstance(world, HexWorld):
            if tables is None or tables.config is not world.config:
                tables = HexTables(agent, world.config)
            return run_hex(agent, world.config, world.rng, episodes, log_steps,
                           kernel=tables.kernel, pav_table=tables.pav_table)  # fmt: skip
        if isinstance(world, PhysicsWorld) and physics_fused(world):
            return run_physics(agent, world, episodes, log_steps)
    return play_objects(agent, world, episodes, log_steps=log_steps, hook=hook)
