"""Run a fixed (non-learning or learning) controller on a world for some episodes."""

from __future__ import annotations

from dataclasses import dataclass

from controllers.base import Controller, Transition
from robotsim.hexworld import HexWorld


@dataclass(frozen=True)
class EpisodeStats:
    """One episode's outcome: its length, mean fear per step and why it ended."""

    episode: int
    steps: int
    mean_fear: float
    reason: str


def run_episodes(
    world: HexWorld, controller: Controller, episodes: int, learn: bool = False
) -> list[EpisodeStats]:
    """Play ``episodes`` episodes; with ``learn`` the controller observes each transition."""
    out = []
    for ep in range(episodes):
        percept = world.reset()
        total, steps = 0.0, 0
        while not percept.done:
            action = controller.act(percept)
            nxt = world.step(action)
            if learn:
                controller.observe(Transition(percept, action, nxt))
            total += nxt.reward
            steps += 1
            percept = nxt
        out.append(EpisodeStats(ep, steps, total / steps, percept.reason.label))
    return out
