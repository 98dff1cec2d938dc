"""The paper's experiments as configs: one TOML file per figure, its arms and its runs.

Each experiment is one file in ``scenarios/paper/`` (an :class:`ExperimentConfig`) whose
arms become :class:`~scenarios.runs.spec.RunSpec` runs, one per seed (and a kappa sweep
for Fig. 8). Nothing here is tuned to the paper's figures.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal

from controllers.agent import BrainConfig
from controllers.arbitration import ArbitratorConfig
from robotsim.config import (
    MAX_EPISODES,
    MAX_SEEDS,
    MAX_STEPS,
    ConfigError,
    check_range,
    from_mapping,
    load_toml,
    to_mapping,
)
from robotsim.hexworld import WorldConfig
from scenarios.runs.spec import RunSpec

EXPERIMENTS = ("fig3", "fig4", "fig5", "fig6", "table1", "fig7", "fig8")


#: Table I of the paper: average reward increase for the first e episodes.
PAPER_TABLE1 = {100: 0.1375, 200: 0.1723, 300: 0.1891, 500: 0.1772, 750: 0.1565, 1000: 0.1283}


#: Names that become file names and HTML ids.
SAFE_NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")


@dataclass(frozen=True)
class ArmConfig:
    """One prey of an experiment."""

    name: str
    systems: tuple[str, ...]
    kappa_modb_pos: float = 1.0
    """The arbitrator's positive-surprise threshold (raised for the "OCD" prey)."""


@dataclass(frozen=True)
class ExperimentConfig:
    """One figure of the paper: its arms, episode counts, seeds and plot settings."""

    name: str
    title: str
    claim: str
    """The paper's claim, quoted or closely paraphrased."""
    kind: Literal["convergence", "comparison", "shares", "ocd"]
    arms: tuple[ArmConfig, ...] = ()
    episodes: int = 20000
    """Episodes per run (the paper gives none; chosen so the curves flatten)."""
    seeds: int = 10
    """Independent runs per arm (the paper: 10)."""
    window: int = 1000
    """Moving-average width over episodes (the captions: 1000)."""
    zoom_episodes: int = 2000
    """The right-hand panels: the first this-many episodes ..."""
    zoom_window: int = 100
    """... with this moving average (1000 would hide the early part)."""
    reversal_episodes: int = 0
    """Fig. 8: episodes after the reward reversal."""
    reversal_reward: Literal["reversed", "neutral"] = "reversed"
    escape_distance: float = 0.5
    start_max_distance: float = 0.5
    max_steps: int = 2000
    """A safety cap on decisions per episode, not the paper's (it gives none): long enough
    that no episode of the paper's experiments reaches it (the report gives the share
    that did, per arm)."""
    reversal_max_steps: int = 0
    """Fig. 8: the cap after the reward reversal, where escaping takes "theoretically
    infinite" time (Sec. IV): the window over which time to escape is measured
    (0: ``max_steps``)."""
    sweep: tuple[float, ...] = ()
    """Fig. 8: the kappa_modb_pos values of the sweep."""
    sweep_seeds: int = 3
    table_e: tuple[int, ...] = ()
    share_window: int = 5000
    quick_episodes: int = 2000
    quick_seeds: int = 3
    quick_reversal_episodes: int = 500

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not SAFE_NAME.fullmatch(self.name):
            raise ConfigError(
                f"ExperimentConfig.name must be 1-64 letters, digits, '_' or '-' (it names "
                f"files), got {self.name!r}"
            )
        check_range(self, "episodes", 1, MAX_EPISODES)
        check_range(self, "seeds", 1, MAX_SEEDS)
        check_range(self, "window", 1, MAX_EPISODES)
        check_range(self, "reversal_episodes", 0, MAX_EPISODES)
        check_range(self, "max_steps", 1, MAX_STEPS)
        check_range(self, "reversal_max_steps", 0, MAX_STEPS)
        if self.kind == "ocd" and self.reversal_episodes == 0:
            raise ConfigError(f"{self.name}: an 'ocd' experiment needs reversal_episodes > 0")
        if not self.arms:
            raise ConfigError(f"{self.name}: no arms")

    def scaled(self, quick: bool) -> ExperimentConfig:
        """This experiment at the quick smoke scale (``quick``), or unchanged."""
        if not quick:
            return self
        return dataclasses.replace(
            self,
            episodes=self.quick_episodes,
            seeds=min(self.seeds, self.quick_seeds),
            reversal_episodes=self.quick_reversal_episodes if self.reversal_episodes else 0,
            window=min(self.window, max(50, self.quick_episodes // 20)),
            zoom_episodes=min(self.zoom_episodes, self.quick_episodes),
            sweep_seeds=min(self.sweep_seeds, 2),
            share_window=min(self.share_window, 2000),
        )

    @property
    def digest(self) -> str:
        """A hash of the whole config (the manifest refuses mixing runs of different configs)."""
        return hashlib.sha256(json.dumps(to_mapping(self), sort_keys=True).encode()).hexdigest()[
            :16
        ]


def load_experiment(name: str, folder: Path | None = None) -> ExperimentConfig:
    """The config of one experiment (``table1`` is part of ``fig6``)."""
    stem = "fig6" if name == "table1" else name
    if stem not in EXPERIMENTS:
        raise ConfigError(f"unknown experiment {name!r}; choose from {', '.join(EXPERIMENTS)}")
    if folder is not None:
        path = folder / f"{stem}.toml"
        data = load_toml(path)
        where = path.name
    else:
        text = (resources.files("scenarios") / "paper" / f"{stem}.toml").read_text()

        data, where = tomllib.loads(text), f"scenarios/paper/{stem}.toml"
    return from_mapping(ExperimentConfig, data, where=where)


# -- the runs of an experiment ------------------------------------------------------------------
def experiment_world(cfg: ExperimentConfig) -> WorldConfig:
    """The task of an experiment's runs (its escape distance, start distance and cap)."""
    return WorldConfig(
        escape_distance=cfg.escape_distance,
        start_max_distance=cfg.start_max_distance,
        max_steps=cfg.max_steps,
    )


def arm_brain(arm: ArmConfig) -> BrainConfig:
    """The brain of an arm: its systems, and its ``kappa_modb_pos`` (Fig. 8's OCD prey)."""
    return BrainConfig(
        systems=arm.systems, arbitrator=ArbitratorConfig(kappa_modb_pos=arm.kappa_modb_pos)
    )


def arm_specs(cfg: ExperimentConfig, arm: ArmConfig, seeds: Sequence[int]) -> list[RunSpec]:
    """The runs of one arm for ``seeds`` (with the reversal phase where the experiment has one)."""
    world = experiment_world(cfg)
    reversal = (
        dataclasses.replace(
            world, reward=cfg.reversal_reward, max_steps=cfg.reversal_max_steps or cfg.max_steps
        )
        if cfg.reversal_episodes
        else None
    )
    return [
        RunSpec(
            arm_brain(arm),
            world,
            cfg.episodes,
            seed,
            cfg.reversal_episodes,
            reversal,
            f"{cfg.name}/{arm.name}/{seed}",
        )
        for seed in seeds
    ]


def sweep_arms(cfg: ExperimentConfig) -> list[ArmConfig]:
    """The arms of the kappa_modb_pos sweep (Fig. 8's supplement), one per value."""
    base = cfg.arms[0]
    return [
        dataclasses.replace(base, name=f"kappa_modb_pos={k:g}", kappa_modb_pos=k) for k in cfg.sweep
    ]


def experiment_specs(cfg: ExperimentConfig) -> list[RunSpec]:
    """Every run an experiment needs: its arms for all seeds, then its sweep."""
    specs = [s for arm in cfg.arms for s in arm_specs(cfg, arm, range(cfg.seeds))]
    for arm in sweep_arms(cfg):
        specs += arm_specs(cfg, arm, range(cfg.sweep_seeds))
    return specs
