"""The objects loop: episodes played through ``world.reset/step`` and ``act/observe``.

The one Python episode loop of the project. Every caller that cannot use a fused engine
(a controller that is not an :class:`~controllers.agent.Agent`, a world with an
``on_tick`` hook, a caller that needs every step: videos, the CI checks' invariants,
agreement and transfer measurements) plays its episodes here; the fused engines
(:mod:`scenarios.engines.hex`, :mod:`scenarios.engines.physics`) are proved to give the
same numbers as this loop, and :func:`scenarios.engines.play.play` picks between them.

Per episode: ``reset``, the agent's ``episode_start``, the hook's ``episode_start``; per
decision: ``act``, the hook's ``before_step``, ``world.step``,
``observe`` (when learning), the hook's ``after_step``. An :class:`~controllers.agent.Agent` is told of each
episode start (its filters may reset); a plain controller is not.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from controllers.agent import Agent, StepLog
from controllers.base import Controller, Transition
from robotsim.hexworld import HexWorld
from robotsim.percept import Percept
from robotsim.physics import PhysicsWorld
from scenarios.engines.tables import DrawLog, EpisodeTable, StepTable


class EpisodeWorld(Protocol):
    """What the loop needs of a world: :class:`~robotsim.hexworld.HexWorld`,
    :class:`~robotsim.physics.world.PhysicsWorld`, or a view such as
    :class:`scenarios.engines.multi.PreyView` (the prey among policy-played predators)."""

    def reset(self, start: Any = None) -> Percept:
        """A new episode (at ``start`` when given): the first percept."""
        ...

    def step(self, action: int) -> Percept:
        """One decision: the next percept."""
        ...


class StepHook:
    """What a caller may do inside the loop; every method is a no-op here (subclass it)."""

    def episode_start(self, world: Any, first: Percept) -> None:
        """After the reset (and the agent's ``episode_start``), before the first decision
        (``world``: the one played, a :class:`~robotsim.hexworld.HexWorld`,
        :class:`~robotsim.physics.world.PhysicsWorld` or a view such as ``PreyView``)."""

    def before_step(self, percept: Percept, action: int, system: int) -> None:
        """After the brain chose ``action`` (``system``: who chose it; -1 for a plain
        controller), before the world moves."""

    def after_step(self, percept: Percept, action: int, nxt: Percept, delta: float) -> None:
        """After the world moved and the brain learned (``delta``: the TD error; 0.0 for a
        plain controller or when not learning)."""

    def episode_end(self, world: Any, last: Percept) -> None:
        """After the last decision of an episode (``last.done`` is true)."""


def play_objects(
    controller: Agent | Controller,
    world: HexWorld | PhysicsWorld | EpisodeWorld,
    episodes: int,
    *,
    learn: bool = True,
    starts: Sequence[tuple[int, int]] | np.ndarray | None = None,
    log_steps: bool = False,
    hook: StepHook | None = None,
) -> tuple[EpisodeTable, StepTable | None]:
    """Play ``episodes`` episodes of ``world`` with ``controller``.

    ``learn``: the controller observes each transition (an agent whose ``learning`` is
    False still updates its filters, as documented there). ``starts``: one ``(prey,
    predator)`` tile pair per episode instead of the world's random starts.
    ``log_steps``: also return the agent's per-step log (agents only)."""
    agent = controller if isinstance(controller, Agent) else None
    if starts is not None and len(starts) != episodes:
        raise ValueError(f"play_objects: {len(starts)} starts for {episodes} episodes")
    if log_steps:
        if agent is None:
            raise ValueError("play_objects: a step log needs an Agent")
        agent.log = StepLog()
    steps = np.zeros(episodes, np.int64)
    total = np.zeros(episodes)
    reason = np.zeros(episodes, np.int64)
    sys_steps = np.zeros((episodes, 3), np.int64)
    contacts = np.zeros(episodes, np.int64)
    draws = DrawLog(episodes)
    for e in range(episodes):
        p = world.reset() if starts is None else world.reset((int(starts[e][0]), int(starts[e][1])))
        draws.add(e, getattr(world, "episode_draws", {}))
        if agent is not None:
            agent.episode_start()
        if hook is not None:
            hook.episode_start(world, p)
        while not p.done:
            a = controller.act(p)
            system = int(agent.last_system) if agent is not None else -1
            if hook is not None:
                hook.before_step(p, a, system)
            nxt = world.step(a)
            delta = 0.0
            if learn:
                delta = controller.observe(Transition(p, a, nxt)) or 0.0
            steps[e] += 1
            total[e] += nxt.reward
            if system >= 0:
                sys_steps[e, system] += 1
            if hook is not None:
                hook.after_step(p, a, nxt, delta)
            p = nxt
        reason[e] = int(p.reason)
        contacts[e] = getattr(world, "contacts", 0)
        if isinstance(world, PhysicsWorld) and world.physics.faults:  # when each fault struck
            draws.add(e, world.struck_times())
        if hook is not None:
            hook.episode_end(world, p)
    log = None
    if log_steps and agent is not None and agent.log is not None:
        arr = agent.log.as_arrays()
        log = StepTable(**{f.name: arr[f.name] for f in dataclasses.fields(StepTable)})
        agent.log = None
    return EpisodeTable(steps, total, reason, sys_steps, contacts, draws.columns), log
