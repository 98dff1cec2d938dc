"""What the brain sees: the :class:`Percept` both worlds produce, and why an episode ended."""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np


class Termination(IntEnum):
    """Why an episode ended (``NONE`` while it runs)."""

    NONE = 0
    ESCAPED_DISTANCE = 1
    """Prey-predator distance exceeded the escape distance (l/2 by default)."""
    ESCAPED_HIDDEN = 2
    """An obstacle blocks the line of sight between prey and predator."""
    TIMEOUT = 3
    """The step limit was reached."""
    CAPTURED = 4
    """A predator caught the prey (multi-agent env only, :mod:`robotsim.multi`: a predator
    stepped onto the prey's tile, or on the robots touched it); the paper's scripted
    chase never does."""

    @property
    def escaped(self) -> bool:
        """Whether the episode ended by an escape (by distance or hidden)."""
        return self in (Termination.ESCAPED_DISTANCE, Termination.ESCAPED_HIDDEN)

    @property
    def label(self) -> str:
        """A short human-readable name (``escaped hidden``, ``time-out``, ...)."""
        return _LABELS[self]


_LABELS = {
    Termination.NONE: "running",
    Termination.ESCAPED_DISTANCE: "escaped_distance",
    Termination.ESCAPED_HIDDEN: "escaped_hidden",
    Termination.TIMEOUT: "timeout",
    Termination.CAPTURED: "captured",
}


class Percept(NamedTuple):
    """One observation of the prey, identical in the hex and the physics world.

    ``reward`` is the fear felt at this percept's positions (Sec. III-A): after a
    step it is the reward of that step, after a reset the fear at the start.
    """

    state: int
    """The 1176-state index (area x direction sector x distance band, Sec. III-C)."""
    neighbourhood: np.ndarray
    """The 27-value 1-of-3 coded Moore neighbourhood (Sec. III-B), read-only uint8."""
    reward: float
    """Fear/pain at these positions: -5..0 (sign flipped under reversed fear)."""
    distance: float
    """Prey-predator distance in metres (between tile centres in the hex world)."""
    prey_tile: int
    predator_tile: int
    prey_area: int
    predator_area: int
    reason: Termination
    """``Termination.NONE`` while the episode runs."""
    step: int
    """Decisions taken in this episode so far."""

    @property
    def done(self) -> bool:
        """Whether the episode has ended (escape, capture or time-out)."""
        return self.reason != Termination.NONE

    @property
    def terminated(self) -> bool:
        """The episode ended by escape or capture (a true terminal state, V = 0)."""
        return self.reason in (
            Termination.ESCAPED_DISTANCE, Termination.ESCAPED_HIDDEN, Termination.CAPTURED
        )  # fmt: skip

    @property
    def truncated(self) -> bool:
        """Whether the episode was cut by the step limit (Gymnasium's ``truncated``)."""
        return self.reason == Termination.TIMEOUT
