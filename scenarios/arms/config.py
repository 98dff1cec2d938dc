"""What an arms race runs: the worlds, the seeds, the rounds, how long each side trains.

Per world and seed, round 0 trains the prey brain against the paper's scripted chase
for ``prey_episodes`` episodes (as ``robotsim train`` does); each round r = 1..``rounds``
then trains a predator r with PPO (Stable-Baselines3) for ``predator_steps`` decisions
against the frozen prey of round r-1, measures that prey against the chase and every
predator so far, trains the prey ``prey_episodes`` more episodes against predator r,
and measures it again. The schema is documented in docs/arms-race.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

from controllers.agent import BrainConfig
from robotsim.config import (
    ConfigError,
    FileName,
    check_nested,
    check_range,
    from_mapping,
    load_toml,
)
from robotsim.hexworld import WorldConfig
from robotsim.multi.env import PREDATOR_REWARDS
from robotsim.physics import PhysicsConfig

WORLDS = ("hex", "physics")


@dataclass(frozen=True)
class PPOConfig:
    """Stable-Baselines3 PPO's settings for training a predator (SB3's defaults but the
    rollout and minibatch, smaller for the short episodes of this task)."""

    n_steps: int = 512
    """Decisions per rollout."""
    batch_size: int = 128
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    ent_coef: float = 0.01
    """Entropy bonus: keeps the predator exploring its seven (or nine) moves."""

    def __post_init__(self) -> None:
        check_range(self, "n_steps", 2, 1_000_000)
        check_range(self, "batch_size", 2, 1_000_000)
        check_range(self, "n_epochs", 1, 1000)
        check_range(self, "learning_rate", 0.0, 1.0, low_open=True)
        check_range(self, "gamma", 0.0, 1.0)
        check_range(self, "gae_lambda", 0.0, 1.0)
        check_range(self, "ent_coef", 0.0, 10.0)


@dataclass(frozen=True)
class ArmsRaceConfig:
    """An arms race between the prey brain and PPO predators (see the module)."""

    worlds: tuple[Literal["hex", "physics"], ...] = ("hex", "physics")
    """The worlds to race in: the hex grid, the robots, or both."""
    seeds: int = 5
    """Independent races per world (each its own prey and predators): the 95% intervals
    are over these."""
    rounds: int = 3
    """Predator-then-prey rounds after the prey's training against the chase."""
    prey_episodes: int = 1000
    """Episodes the prey learns for: against the chase first, then in each round."""
    predator_steps: int = 20_000
    """PPO's decisions of training per predator."""
    eval_episodes: int = 200
    """Episodes of each measurement (a frozen prey against one opponent)."""
    predator_reward: Literal["closeness", "capture"] = "closeness"
    """What PPO's predator is paid: the negative of the prey's fear each step, or
    ``capture_reward`` when it catches the prey."""
    capture_reward: float = 10.0
    predator_action_hex: Literal["hex", "area"] = "hex"
    """A predator's moves on the grid: its six neighbours and stay, or area actions."""
    predator_action_robots: Literal["area", "wheels"] = "area"
    """A predator's actions on the robots: area actions (a tile per decision) or wheels."""
    world: WorldConfig = field(default_factory=WorldConfig)
    brain: BrainConfig = field(default_factory=BrainConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)

    def __post_init__(self) -> None:
        check_nested(self)
        worlds = tuple(self.worlds)
        object.__setattr__(self, "worlds", worlds)
        if not worlds or len(set(worlds)) != len(worlds) or any(w not in WORLDS for w in worlds):
            raise ConfigError(
                f"ArmsRaceConfig.worlds must be distinct names among {', '.join(WORLDS)}, got {list(worlds)}"
            )
        check_range(self, "seeds", 2, 1000)
        check_range(self, "rounds", 1, 100)
        check_range(self, "prey_episodes", 1, 10_000_000)
        check_range(self, "predator_steps", 1, 100_000_000)
        check_range(self, "eval_episodes", 1, 1_000_000)
        check_range(self, "capture_reward", -1e6, 1e6)
        if self.predator_reward not in PREDATOR_REWARDS:
            raise ConfigError(
                f"ArmsRaceConfig.predator_reward must be one of {', '.join(PREDATOR_REWARDS)}, "
                f"got {self.predator_reward!r}"
            )
        if self.predator_action_hex not in ("hex", "area"):
            raise ConfigError(f"ArmsRaceConfig.predator_action_hex must be 'hex' or 'area', got {self.predator_action_hex!r}")
        if self.predator_action_robots not in ("area", "wheels"):
            raise ConfigError(
                f"ArmsRaceConfig.predator_action_robots must be 'area' or 'wheels', got {self.predator_action_robots!r}"
            )
        if self.world.max_steps <= 0:
            raise ConfigError("ArmsRaceConfig.world.max_steps must be > 0 (episodes must end)")
        if self.ppo.batch_size > self.ppo.n_steps:
            raise ConfigError(
                f"ArmsRaceConfig.ppo.batch_size ({self.ppo.batch_size}) must not exceed n_steps "
                f"({self.ppo.n_steps}): a rollout is cut into minibatches"
            )

    @classmethod
    def from_toml(cls, path: str | Path) -> ArmsRaceConfig:
        p = Path(path)
        return from_mapping(cls, load_toml(p), where=FileName(p.name))

    def quick(self) -> ArmsRaceConfig:
        """A smoke scale: 2 seeds, 2 rounds, a tenth of the training, 50-episode measurements."""
        return replace(
            self, seeds=2, rounds=2, prey_episodes=max(1, self.prey_episodes // 10),
            predator_steps=max(self.ppo.n_steps, self.predator_steps // 10), eval_episodes=50,
        )  # fmt: skip

    def predator_action(self, world: str) -> str:
        """The predators' action kind in ``world``."""
        return self.predator_action_hex if world == "hex" else self.predator_action_robots
