"""The three-system brain as a predator (a policy of :mod:`robotsim.multi`).

The brain hunts with the machinery it flees with: its percept is the predator's
discrete observation of the multi-agent env (the prey's table read from the predator's
tile: its area, the prey's direction sector and distance band, its 3x3 areas with the
prey where the predator would be), its actions are area actions (the env's
``predator_action="area"``: one tile toward that area) and its reward is the
closeness, the negative of the prey's fear (0 far away .. 5 at the prey). Every learner
learns from every transition as in :class:`~controllers.agent.Agent`; with closeness
never below 0 the arbitrator's Pavlovian test (last reward < -3) never passes, so the
evolved flight reflex, a prey's, never takes a predator's control.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from controllers.agent import Agent
from controllers.base import Transition
from robotsim.areas import N_ACTIONS, N_DISTANCE_BANDS, N_SECTORS, NEIGHBOURHOOD_SIZE
from robotsim.percept import Percept, Termination

_BY_LABEL = {t.label: t for t in Termination}


class BrainPredator:
    """An :class:`~controllers.agent.Agent` playing a predator agent (see the module)."""

    def __init__(self, agent: Agent) -> None:
        if not isinstance(agent, Agent):
            raise TypeError(f"BrainPredator needs an Agent, got {type(agent).__name__}")
        self.agent = agent
        self._percept: Percept | None = None
        self._action = -1
        self._steps = 0

    def reset(self) -> None:
        """An episode starts (the agent's filters may reset)."""
        self.agent.episode_start()
        self._percept = None
        self._action = -1
        self._steps = 0

    def act(self, observation: Any, info: dict[str, Any]) -> int:
        """The area action (0..8) the brain picks from the predator's observation."""
        if self._percept is None:
            self._percept = percept_of(observation, info, 0)
        a = self.agent.act(self._percept)
        if not 0 <= a < N_ACTIONS:  # pragma: no cover - the agent's own contract
            raise AssertionError(a)
        self._action = a
        return a

    def observe(self, observation: Any, reward: float, terminated: bool, truncated: bool,
                info: dict[str, Any]) -> None:  # fmt: skip
        """Learn from the step (the reward used is the closeness in ``info``)."""
        del reward, terminated, truncated  # the percept carries them (closeness, reason)
        self._steps += 1
        nxt = percept_of(observation, info, self._steps)
        if self._percept is not None and self._action >= 0:
            self.agent.observe(Transition(self._percept, self._action, nxt))
        self._percept = nxt


def percept_of(observation: Any, info: dict[str, Any], step: int) -> Percept:
    """A predator's :class:`~robotsim.percept.Percept` from its discrete observation and
    info (``fear``, ``distance``, ``reason``, the tiles): reward = closeness = -fear."""
    if not isinstance(observation, dict) or "state" not in observation:
        raise ValueError(
            "a brain predator needs the discrete observation (observation='discrete'), got "
            f"{type(observation).__name__}"
        )
    state = int(observation["state"])
    nbh = np.asarray(observation["neighbourhood"], dtype=np.uint8)
    if nbh.shape != (NEIGHBOURHOOD_SIZE,):
        raise ValueError(f"neighbourhood must have {NEIGHBOURHOOD_SIZE} bits, got shape {nbh.shape}")
    own, prey = int(info["predator_tile"]), int(info["prey_tile"])
    return Percept(state, nbh, -float(info["fear"]) + 0.0, float(info["distance"]), own, prey,
                   state // (N_SECTORS * N_DISTANCE_BANDS), -1, _BY_LABEL[info["reason"]], step)  # fmt: skip
