"""The Gymnasium env: checker, seeding, spaces, errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import robotsim

#: Gymnasium's own checker, as a user runs it: every backend, action and observation kind,
#: in a fresh process with no display and no SDL driver chosen (the checker also makes the
#: env with every declared render mode, "human" included).
HEADLESS_CHECK = """
import warnings
import gymnasium as gym
from gymnasium.utils.env_checker import check_env
import robotsim
kinds = [dict(backend="hex"), dict(backend="physics"),
         dict(backend="physics", action="wheels"), dict(backend="physics", observation="pose"),
         dict(backend="physics", observation="vector", action="wheels")]
with warnings.catch_warnings(record=True) as seen:
    warnings.simplefilter("default")
    for kw in kinds:
        check_env(gym.make(robotsim.ENV_ID, **kw).unwrapped)
        env = gym.make(robotsim.ENV_ID, render_mode="human", **kw)
        env.reset(seed=0)
        env.step(env.action_space.sample())
        env.close()
ours = [str(w.message) for w in seen if "render_mode='human'" in str(w.message)]
print(len(ours), ours[:1])
"""


def test_gymnasiums_checker_passes_on_a_machine_without_a_display() -> None:
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER")}  # fmt: skip
    out = subprocess.run([sys.executable, "-c", HEADLESS_CHECK], env=env, capture_output=True,
                         text=True, timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    count, first = out.stdout.strip().split(" ", 1)
    assert count == "1", out.stdout  # one warning, however many envs draw off-screen
    assert "no display" in first and "drawn off-screen" in first


def test_registered_and_checked() -> None:
    env = gym.make(robotsim.ENV_ID)
    check_env(env.unwrapped)
    assert env.action_space == gym.spaces.Discrete(9)
    assert env.observation_space["state"] == gym.spaces.Discrete(1176)
    assert env.spec is not None and env.spec.max_episode_steps == 200


def test_checked_with_rendering() -> None:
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
