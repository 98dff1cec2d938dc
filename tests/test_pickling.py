"""Worlds and envs pickle small and continue exactly where the copy was taken."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import robotsim
from robotsim import HexWorld, WorldConfig
from robotsim.physics import NoiseConfig, PhysicsConfig, PhysicsWorld

NOISY = PhysicsConfig(
    noise=NoiseConfig(
        wheel_speed=0.3, slip_longitudinal=0.3, pose_position=0.1, latency_s=2 / 30, predator_speed=0.3
    )
)


def rollout(world: Any, actions: list[int]) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    for a in actions:
        if world.reason:
            p = world.reset()
            out.append(("reset", p.prey_tile, p.predator_tile))
        p = world.step(a)
        out.append((p.state, p.reward, p.distance, int(p.reason)))
    return out


def test_hexworld_copy_mid_episode_continues_identically() -> None:
    world = HexWorld(WorldConfig(), np.random.default_rng(3))
    world.reset()
    rollout(world, [4, 4, 4])  # staying put: somewhere inside an episode
    assert world.steps > 0 and not world.reason
    blob = pickle.dumps(world)
    assert len(blob) < 20_000  # the tables travel as their recipe, not as tens of MB
    copies = [pickle.loads(blob), copy.deepcopy(world)]
    actions = np.random.default_rng(4).integers(0, 9, 3000).tolist()
    expected = rollout(world, actions)
    assert sum(1 for row in expected if row[0] == "reset") > 10
    for c in copies:
        assert c.tables is world.tables  # rebuilt from the in-process cache
        assert rollout(c, actions) == expected


@pytest.mark.parametrize("physics", [PhysicsConfig(), NOISY], ids=["plain", "noisy"])
def test_physics_world_copy_at_episode_start_continues_identically(
    physics: PhysicsConfig,
) -> None:
    world = PhysicsWorld(WorldConfig(max_steps=60), physics, np.random.default_rng(5))
    world.on_tick = lambda w: None  # hooks are not pickled (closures rarely pickle)
    world.reset()
    blob = pickle.dumps(world)
    assert len(blob) < 100_000
    twin = pickle.loads(blob)
    assert twin.on_tick is None
    actions = np.random.default_rng(6).integers(0, 9, 300).tolist()
    assert rollout(twin, actions) == rollout(world, actions)


@pytest.mark.parametrize(
    "make",
    [
        lambda: gym.make(robotsim.ENV_ID, map="forest"),
        lambda: gym.make(robotsim.ENV_ID, backend="physics", max_episode_steps=40),
    ],
    ids=["hex", "physics"],
)
def test_env_pickles_after_reset(make: Callable[[], gym.Env]) -> None:
    env = make().unwrapped
    env.reset(seed=11)
    twin = pickle.loads(pickle.dumps(env))
    actions = np.random.default_rng(12).integers(0, 9, 200).tolist()

    def run(e: gym.Env) -> list[tuple[int, float, bool]]:
        out = []
        for a in actions:
            obs, reward, terminated, truncated, _ = e.step(a)
            out.append((int(obs["state"]), float(reward), bool(terminated or truncated)))
            if terminated or truncated:
                e.reset()
        return out

    assert run(twin) == run(env)
