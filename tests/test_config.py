"""Configs: TOML -> typed dataclasses, with errors that name the key."""

from __future__ import annotations

import dataclasses
import math
import typing
from pathlib import Path

import pytest

from robotsim.config import ConfigError, from_mapping, to_mapping
from robotsim.hexworld import WorldConfig
from scenarios.train import TrainConfig


def test_round_trip() -> None:
    cfg = TrainConfig()
    assert from_mapping(TrainConfig, to_mapping(cfg)) == cfg


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("episodez = 3\n", "unknown key 'episodez'"),
        ("[brain.actor_critic]\nalfa = 0.1\n", "unknown key 'alfa'"),
        ("[brain.actor_critic]\nalpha = 1.5\n", "c.toml: brain.actor_critic.alpha must be <= 1.0, got 1.5"),
        (
            "[brain.actor_critic]\nalpha = 'big'\n",
            "brain.actor_critic.alpha must be a number, got str",
        ),
        ("episodes = 0\n", "c.toml: episodes must be >= 1"),
        ("episodes = 2.5\n", "episodes must be an integer"),
        ("[brain]\nsystems = ['pav', 'hab']\n", "unknown system 'hab'"),
        ("[brain]\nsystems = []\n", "at least one"),
        ("[brain.planner]\nmemory = 0\n", "c.toml: brain.planner.memory must be >= 1"),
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


def _config_classes() -> list[type]:
    """Every config dataclass of the project that has defaults for all its fields."""
    import importlib

    found: dict[str, type] = {}
    for module in (
        "robotsim.render", "robotsim.style", "robotsim.physics.drive", "robotsim.physics.config", "robotsim.hexworld",
        "controllers.actor_critic", "controllers.arbitration", "controllers.evolution",
        "controllers.agent", "controllers.planner", "scenarios.studies.config", "scenarios.video.config",
        "scenarios.train",
    ):  # fmt: skip
        mod = importlib.import_module(module)
        for name, obj in vars(mod).items():
            if (
                isinstance(obj, type)
                and dataclasses.is_dataclass(obj)
                and obj.__module__ == module
                and name.endswith(("Config", "Style", "Control"))
                and name != "StudyConfig"  # needs arms; its float fields are its nested configs'
            ):
                found[name] = obj
    return list(found.values())


@pytest.mark.parametrize("cls", _config_classes(), ids=lambda c: c.__name__)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_every_float_field_refuses_nan_and_inf(cls: type, bad: float) -> None:
    base = cls()
    hints = typing.get_type_hints(cls)
    floats = [f.name for f in dataclasses.fields(cls) if hints[f.name] in (float, float | None)]
    for name in floats:
        with pytest.raises(ConfigError, match=name):
            dataclasses.replace(base, **{name: bad})
        with pytest.raises(ConfigError, match=name):
            from_mapping(cls, {name: bad})


def test_config_sweep_covers_the_configs() -> None:
    names = {c.__name__ for c in _config_classes()}
    assert {"PhysicsConfig", "NoiseConfig", "WorldConfig", "ArbitratorConfig", "RenderStyle",
            "TransferConfig", "TrainConfig", "VideoConfig", "HeadingControl"} <= names  # fmt: skip


def test_a_bad_map_in_a_config_file_names_the_file_and_key(tmp_path: Path) -> None:
    from robotsim import MapError
    from scenarios.train import TrainConfig

    p = tmp_path / "run.toml"
    p.write_text('[world]\nmap = "papr"\n')
    with pytest.raises(ConfigError, match=r"run\.toml: world: map: unknown map 'papr'"):
        TrainConfig.from_toml(p)
    with pytest.raises(MapError, match="unknown map 'papr'"):  # still a MapError in code
        WorldConfig(map="papr")
