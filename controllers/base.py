"""The controller protocol every system of the brain implements (act / observe)."""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from robotsim.areas import N_ACTIONS, N_STATES, NEIGHBOURHOOD_SIZE
from robotsim.percept import Percept


class Transition(NamedTuple):
    """One decision as the learners see it: ``percept --action--> next_percept``.

    ``next_percept.reward`` is the reward of the step and ``next_percept.terminated``
    says whether the episode ended by escape (then V(next) = 0).
    """

    percept: Percept
    action: int
    next_percept: Percept


def check_percept(p: object, where: str) -> None:
    """A percept's state indexes the learners' tables in numba (no bounds checks there)
    and its reward feeds them: both are checked, with an error naming ``where``."""
    if not isinstance(p, Percept):
        raise TypeError(f"{where}: expected a Percept (from a world's reset/step), got {p!r}")
    s = p.state
    if isinstance(s, bool) or not isinstance(s, int | np.integer) or not 0 <= s < N_STATES:
        raise ValueError(f"{where}: state must be an integer in 0..{N_STATES - 1}, got {s!r}")
    if not isinstance(p.reward, int | float | np.floating) or not math.isfinite(p.reward):
        raise ValueError(f"{where}: reward must be a finite number, got {p.reward!r}")
    if len(p.neighbourhood) != NEIGHBOURHOOD_SIZE:
        raise ValueError(
            f"{where}: neighbourhood must have {NEIGHBOURHOOD_SIZE} bits, got {len(p.neighbourhood)}"
        )


def check_transition(t: object, where: str) -> None:
    """:func:`check_percept` for both percepts, and the action in 0..8."""
    if not isinstance(t, Transition):
        raise TypeError(f"{where}: expected a Transition, got {t!r}")
    a = t.action
    if isinstance(a, bool) or not isinstance(a, int | np.integer) or not 0 <= a < N_ACTIONS:
        raise ValueError(f"{where}: action must be an integer in 0..{N_ACTIONS - 1}, got {a!r}")
    check_percept(t.percept, f"{where} (percept)")
    check_percept(t.next_percept, f"{where} (next_percept)")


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
        """A uniformly random action 0..8."""
        return int(self.rng.integers(9))

    def observe(self, transition: Transition) -> None:
        """A random prey learns nothing."""
        return None
