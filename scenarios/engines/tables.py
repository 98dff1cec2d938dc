"""What an engine returns: the per-episode table and the per-step log of a run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class EpisodeTable:
    """Per-episode results of a run (arrays of equal length)."""

    steps: np.ndarray  # int64
    reward_sum: np.ndarray  # float64
    reason: np.ndarray  # int64 Termination code
    system_steps: np.ndarray  # int64 (n, 3): steps controlled by pav, mf, mb
    contacts: np.ndarray  # int64: prey-obstacle contacts (physics world; 0 on the grid)

    @property
    def mean_fear(self) -> np.ndarray:
        """Mean fear (reward) per step of each episode."""
        return self.reward_sum / np.maximum(self.steps, 1)


@dataclass
class StepTable:
    """Per-step log of a run: system that acted, TD error, filters (after the step's
    update), reward, and whether the step left the aggregated state unchanged."""

    system: np.ndarray  # int8
    delta: np.ndarray
    d_pos: np.ndarray
    d_neg: np.ndarray
    reward: np.ndarray
    same: np.ndarray  # int8: 1 when s' == s (and the episode went on)
