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


def _pairs(world: object) -> dict[str, tuple[int, int]]:
    """A (prey, predator) pair of free tiles for each way a start can fail its conditions."""
    grid, t = world.grid, world.tables  # type: ignore[attr-defined]
    free = np.flatnonzero(~grid.obstacle & getattr(world, "clear", True))  # robots: room too
    c = grid.centres
    d = np.hypot(*(c[free][None, :, :] - c[free][:, None, :]).transpose(2, 0, 1)) / grid.side
    los = grid.los[np.ix_(free, free)].astype(bool)
    i, j = np.argwhere(d > 0.8)[0]
    out = {"far": (int(free[i]), int(free[j]))}
    i, j = np.argwhere(~los & (d < 0.4) & (d > 0))[0]
    out["hidden"] = (int(free[i]), int(free[j]))
    i, j = np.argwhere(t.start_ok[np.ix_(free, free)])[0]
    out["ok"] = (int(free[i]), int(free[j]))
    return out


@pytest.mark.parametrize("backend", ["hex", "physics"])
def test_a_given_start_is_checked_against_the_start_conditions(backend: str) -> None:
    env = gym.make(robotsim.ENV_ID, backend=backend, map="forest").unwrapped
    env.reset(seed=0)
    pairs = _pairs(env._world)
    with pytest.raises(ValueError, match=r"l apart, more than the start_max_distance of 0\.5 l \(options=\{'check_start': False\}"):
        env.reset(options={"start": pairs["far"]})
    with pytest.raises(ValueError, match=r"not in sight of each other"):
        env.reset(options={"start": pairs["hidden"]})
    _, info = env.reset(options={"start": pairs["far"], "check_start": False})  # placed anyway
    assert info["distance"] > 0.8 * env._world.grid.side
    with pytest.raises(ValueError, match="check_start must be True or False, got 'no'"):
        env.reset(options={"start": pairs["far"], "check_start": "no"})
    tile = pairs["far"][0]
    with pytest.raises(ValueError, match=r"prey and predator cannot share a tile$"):  # no hint
        env.reset(options={"start": (tile, tile)})
    if backend == "hex":
        env.reset(options={"start": pairs["ok"]})


def test_a_physics_start_needs_room_for_the_robots_and_a_clear_line() -> None:
    env = gym.make(robotsim.ENV_ID, backend="physics", map="forest").unwrapped
    env.reset(seed=0)
    w = env._world
    cramped = int(np.flatnonzero(~w.grid.obstacle & ~w.clear)[0])
    other = int(np.flatnonzero(w.tables.start_ok[cramped])[0]) if w.tables.start_ok[cramped].any() else 0
    for check in (True, False):  # no option places a robot where it does not fit: no hint
        with pytest.raises(ValueError, match=rf"the prey tile {cramped} has no room for the robots \(it lies[^(]*\)$"):
            env.reset(options={"start": (cramped, other), "check_start": check})
    ok = w.tables.start_ok & w.clear[:, None] & w.clear[None, :]
    cut = [(int(a), int(b)) for a, b in np.argwhere(ok) if not w._in_sight(w.grid.centres[a], w.grid.centres[b])]
    assert cut, "no hex start whose centre line the obstacles cut on this map"
    with pytest.raises(ValueError, match="an obstacle cuts the line between the centres"):
        env.reset(options={"start": cut[0]})
    good = next((int(a), int(b)) for a, b in np.argwhere(ok) if (int(a), int(b)) not in cut)
    env.reset(options={"start": good})


def test_the_vector_env_checks_given_starts_as_the_single_env() -> None:
    envs = gym.make_vec(robotsim.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", map="forest")
    envs.reset(seed=0)
    single = gym.make(robotsim.ENV_ID, map="forest").unwrapped
    single.reset(seed=0)
    pairs = _pairs(single._world)
    with pytest.raises(ValueError, match="l apart, more than the start_max_distance"):
        envs.reset(options={"start": pairs["far"]})
    envs.reset(options={"start": pairs["far"], "check_start": False})
    envs.reset(options={"start": pairs["ok"]})
