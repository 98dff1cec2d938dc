"""The Gymnasium env: checker, seeding, spaces, errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import robotsim


@pytest.fixture
def no_window(monkeypatch: pytest.MonkeyPatch) -> None:
    """Gymnasium's checker also makes the env with every declared render mode, "human"
    included, whose window needs a display: SDL's dummy driver stands in for one (the
    window itself is tested under Xvfb in test_viewer.py)."""
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def test_registered_and_checked(no_window: None) -> None:
    env = gym.make(robotsim.ENV_ID)
    check_env(env.unwrapped)
    assert env.action_space == gym.spaces.Discrete(9)
    assert env.observation_space["state"] == gym.spaces.Discrete(1176)
    assert env.spec is not None and env.spec.max_episode_steps == 200


def test_checked_with_rendering(no_window: None) -> None:
    env = gym.make(robotsim.ENV_ID, render_mode="rgb_array", map="forest")
    check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8


def rollout(seed: int, steps: int = 1000):
    env = gym.make(robotsim.ENV_ID)
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = []
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out.append(
            (
                int(obs["state"]),
                obs["neighbourhood"].tobytes(),
                reward,
                terminated,
                truncated,
                info["reason"],
            )
        )
        if terminated or truncated:
            obs, info = env.reset()
    return out


def test_same_seed_same_rollout() -> None:
    a, b = rollout(123), rollout(123)
    assert a == b
    assert a != rollout(124)
    assert any(r[3] for r in a) and any(r[4] for r in a)  # both ends occur


@pytest.mark.parametrize("bad", [-1, 9, 4.5])
def test_bad_action(bad: object) -> None:
    env = gym.make(robotsim.ENV_ID).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"0\.\.8"):
        env.step(bad)


def test_info_and_reward() -> None:
    env = gym.make(robotsim.ENV_ID)
    _, info = env.reset(seed=1)
    assert set(info) >= {"distance", "fear", "reason"}
    _, reward, *_rest, info = env.step(4)
    assert reward == info["fear"] and reward in (-5.0, -4.0, -3.0, -2.0, -1.0, 0.0)


def test_unknown_backend_and_options() -> None:
    with pytest.raises(ValueError, match="unknown backend"):
        gym.make(robotsim.ENV_ID, backend="mujoco")
    env = gym.make(robotsim.ENV_ID)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(seed=0, options={"teleport": 1})
