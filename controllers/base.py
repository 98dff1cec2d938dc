"""The controller protocol every system of the brain implements (act / observe)."""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from robotsim.percept import Percept


class Transition(NamedTuple):
    """One decision as the learners see it: ``percept --action--> next_percept``.

    ``next_percept.reward`` is the reward of the step and ``next_percept.terminated``
    says whether the episode ended by escape (then V(next) = 0).
    """

    percept: Percept
    action: int
    next_percept: Percept


@runtime_checkable
class Controller(Protocol):
    """A system that picks one of the 9 actions from a percept."""

    def act(self, percept: Percept) -> int:
        """The action index (0..8) to take in ``percept``."""
        ...

    def observe(self, transition: Transition) -> None:
        """Learn from a transition (a no-op for fixed controllers)."""
        ...


class RandomController:
    """Uniformly random actions, drawn from its own generator (the baseline)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def act(self, percept: Percept) -> int:
        return int(self.rng.integers(9))

    def observe(self, transition: Transition) -> None:
        return None
