"""Configs: TOML -> typed dataclasses, with errors that name the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from robotsim.config import ConfigError, from_mapping, to_mapping
from scenarios.train import TrainConfig


def test_round_trip() -> None:
    cfg = TrainConfig()
    assert from_mapping(TrainConfig, to_mapping(cfg)) == cfg


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("episodez = 3\n", "unknown key 'episodez'"),
        ("[brain.actor_critic]\nalfa = 0.1\n", "unknown key 'alfa'"),
        ("[brain.actor_critic]\nalpha = 1.5\n", "ActorCriticConfig.alpha must be <= 1.0, got 1.5"),
        (
            "[brain.actor_critic]\nalpha = 'big'\n",
            "brain.actor_critic.alpha must be a number, got str",
        ),
        ("episodes = 0\n", "TrainConfig.episodes must be >= 1"),
        ("episodes = 2.5\n", "episodes must be an integer"),
        ("[brain]\nsystems = ['pav', 'hab']\n", "unknown system 'hab'"),
        ("[brain]\nsystems = []\n", "at least one"),
        ("[brain.planner]\nmemory = 0\n", "PlannerConfig.memory must be >= 1"),
        ("[brain.arbitrator]\nsecond_test = 'maybe'\n", "second_test must be one of"),
        ("[world]\nschedule = 'random'\n", "schedule must be one of"),
        ("[world]\nmax_steps = 0\n", "max_steps must be > 0"),
        ("backend = 'mujoco'\n", "backend must be one of"),
        ("[world\n", "not valid TOML"),
    ],
)
def test_bad_config_is_named(tmp_path: Path, text: str, needle: str) -> None:
    p = tmp_path / "c.toml"
    p.write_text(text)
    with pytest.raises(ConfigError) as err:
        TrainConfig.from_toml(p)
    assert needle in str(err.value)
