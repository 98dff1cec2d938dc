"""Stable-Baselines3 on robotsim's native vector envs: :class:`SB3VecEnv`.

SB3 trains on its own ``VecEnv`` API (``reset`` returns observations only, ``step``
returns ``dones`` and a list of info dicts, an ended sub-env is reset at once with
its last observation in ``info["terminal_observation"]``) and has no adapter for a
:class:`gymnasium.vector.VectorEnv`. :class:`SB3VecEnv` is one, for a vector env in
Gymnasium's ``SAME_STEP`` autoreset mode (the mode that matches SB3's): it gives
what SB3's ``DummyVecEnv`` over the same single envs gives (observations, float32
rewards, dones, infos with ``TimeLimit.truncated`` and ``terminal_observation``,
``reset_infos``, seeding by ``seed()``), while all sub-envs step in one call::

    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from robotsim.sb3 import SB3VecEnv

    venv = VecMonitor(SB3VecEnv(gym.make_vec(
        "robotsim/PredatorAvoidance-v0", num_envs=8, vectorization_mode="vector_entry_point",
        backend="physics", action="wheels", observation="vector", hold_time=0.2,
        autoreset_mode="SameStep")))
    PPO("MlpPolicy", venv).learn(100_000)

Needs Stable-Baselines3 (``pip install -e '.[rl]'``); importing this module without
it raises ``ImportError``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices


def unbatch(infos: dict[str, Any], i: int) -> dict[str, Any]:
    """Sub-env ``i``'s info dict from a vector env's batched infos (the keys its mask
    marks, nested dicts unbatched alike)."""
    out: dict[str, Any] = {}
    for key, value in infos.items():
        if key.startswith("_"):
            continue
        mask = infos.get(f"_{key}")
        if mask is not None and not mask[i]:
            continue
        if isinstance(value, dict):
            out[key] = unbatch(value, i)
        else:
            item = value[i]  # a number as a Python number, as a single env gives it
            out[key] = item.item() if isinstance(item, np.generic) else item
    return out


class SB3VecEnv(VecEnv):
    """A Gymnasium vector env (``autoreset_mode="SameStep"``) as an SB3 ``VecEnv``."""

    def __init__(self, env: VectorEnv) -> None:
        mode = env.metadata.get("autoreset_mode")
        if mode is not AutoresetMode.SAME_STEP:
            raise ValueError(
                "SB3VecEnv needs a vector env with autoreset_mode='SameStep' (SB3 resets an "
                f"ended sub-env within the step), got {mode}"
            )
        self.env = env  # (before VecEnv's __init__, which asks it for its render mode)
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> Any:
        """Reset every sub-env (with the seeds and options given since the last reset, as
        SB3's ``DummyVecEnv``); returns the batched observations."""
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] if self._options and all(o == self._options[0] for o in self._options) else None
        if any(self._options) and options is None:
            raise ValueError("SB3VecEnv passes the same reset options to every sub-env")
        obs, infos = self.env.reset(seed=seeds, options=options or None)  # type: ignore[arg-type]
        self.reset_infos = [unbatch(infos, i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Keep the actions for :meth:`step_wait` (the step itself runs there)."""
        self._actions = actions

    def step_wait(self) -> tuple[Any, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step every sub-env: (observations, float32 rewards, dones, one info per sub-env),
        an ended sub-env reset with its last observation in ``terminal_observation``."""
        assert self._actions is not None, "step_async first"
        obs, reward, terminated, truncated, infos = self.env.step(self._actions)
        dones = terminated | truncated
        final = infos.get("final_info", {})
        out = []
        for i in range(self.num_envs):
            if dones[i]:  # the last step's info, as DummyVecEnv keeps it; the reset's apart
                info = unbatch(final, i)
                info["terminal_observation"] = infos["final_obs"][i]
                reset = unbatch(infos, i)  # the new episode's (without the last one's keys)
                reset.pop("final_obs", None)
                reset.pop("final_info", None)
                self.reset_infos[i] = reset
            else:
                info = unbatch(infos, i)
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            out.append(info)
        return obs, reward.astype(np.float32), dones, out

    def close(self) -> None:
        """Close the vector env."""
        self.env.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One frame per sub-env (``render_mode="rgb_array"``; ``None`` each without)."""
        frames: Any = self.env.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    # Attribute access: the vector env has one set of attributes for all sub-envs.
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """A sub-env's attribute, once per sub-env asked for: the vector env's
        ``single_<name>`` where it has one (``action_space`` is a sub-env's), else its
        ``<name>`` (one value for all sub-envs)."""
        value = getattr(self.env, f"single_{attr_name}", None)
        if value is None:
            value = getattr(self.env, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of the vector env (all sub-envs at once)."""
        if list(self._get_indices(indices)) != list(range(self.num_envs)):
            raise ValueError("SB3VecEnv sets attributes of all sub-envs at once (indices=None)")
        setattr(self.env, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """Call a method of the vector env once (it acts on all sub-envs: ``indices`` must
        be all of them); its result once per sub-env."""
        if list(self._get_indices(indices)) != list(range(self.num_envs)):
            raise ValueError(
                f"SB3VecEnv calls {method_name!r} on the vector env, which acts on all sub-envs "
                "at once (indices=None)"
            )
        result = getattr(self.env, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        """False for each: the sub-envs are rows of one env, with no Gymnasium wrappers."""
        return [False for _ in self._get_indices(indices)]
