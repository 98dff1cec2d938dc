"""The hand-written escape policy beats a random prey by a clear margin."""

from __future__ import annotations

import numpy as np

from controllers.base import RandomController
from controllers.heuristic import EscapeHeuristic
from robotsim import HexWorld, WorldConfig
from scenarios.engines.objects import play_objects


def mean_fear(controller, seed: int = 11, episodes: int = 1000) -> float:
    world = HexWorld(WorldConfig(), np.random.default_rng(seed))
    ep, _ = play_objects(controller, world, episodes, learn=False)
    return float(np.mean(ep.mean_fear))


def test_heuristic_beats_random_on_paper_map() -> None:
    heuristic = mean_fear(EscapeHeuristic(WorldConfig()))
    random = mean_fear(RandomController(np.random.default_rng(0)))
    # Measured with these seeds: heuristic -2.33, random -4.27 per step (margin 1.94).
    assert heuristic - random > 1.5, (heuristic, random)
