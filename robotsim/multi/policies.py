"""Who plays an agent of the ParallelEnv: a policy on that agent's observation.

A :class:`Policy` is told of each episode start, picks an action from the agent's
observation and info, and is shown what followed (a learner may learn from it):

* :class:`CallablePolicy`: any function of the observation;
* :class:`RandomPolicy`: uniform actions from the agent's action space, seeded;
* :class:`SB3Policy`: a Stable-Baselines3 model (``SB3Policy.load(path, env, agent)``
  checks that the model's spaces are the agent's);
* the three-system brain as a predator: :class:`controllers.predator.BrainPredator`.

The paper's chase is not a policy: it reacts to the prey's move within the decision,
which an agent acting on the decision's start cannot see, so it runs inside the env
(``parallel_env(predator="chase")``). :class:`scenarios.engines.multi.PreyView` and
:class:`~scenarios.engines.multi.PredatorView` put policies in the other agents' seats.
"""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
from gymnasium import spaces


@runtime_checkable
class Policy(Protocol):
    """An agent's player: ``reset`` at each episode start, ``act`` each step, ``observe``
    after it (the reward, the next observation, whether the episode ended)."""

    def reset(self) -> None:
        """An episode starts."""
        ...

    def act(self, observation: Any, info: dict[str, Any]) -> Any:
        """The agent's action from its observation and info."""
        ...

    def observe(
        self, observation: Any, reward: float, terminated: bool, truncated: bool, info: dict[str, Any]
    ) -> None:
        """What followed the action: the next observation, the reward, the episode's end."""
        ...


class CallablePolicy:
    """A function of the observation as a policy (learns nothing)."""

    def __init__(self, fn: Callable[[Any], Any]) -> None:
        if not callable(fn):
            raise TypeError(f"CallablePolicy needs a callable, got {type(fn).__name__}")
        self.fn = fn

    def reset(self) -> None:
        """Nothing to reset."""

    def act(self, observation: Any, info: dict[str, Any]) -> Any:
        """The function's action for the observation."""
        return self.fn(observation)

    def observe(self, observation: Any, reward: float, terminated: bool, truncated: bool,
                info: dict[str, Any]) -> None:  # fmt: skip
        """A fixed function learns nothing."""


class RandomPolicy:
    """Uniform random actions of ``space``, from a generator seeded with ``seed``."""

    def __init__(self, space: spaces.Space[Any], seed: int) -> None:
        self.space = space
        self.space.seed(seed)

    def reset(self) -> None:
        """Nothing to reset."""

    def act(self, observation: Any, info: dict[str, Any]) -> Any:
        """A uniform sample of the action space."""
        return self.space.sample()

    def observe(self, observation: Any, reward: float, terminated: bool, truncated: bool,
                info: dict[str, Any]) -> None:  # fmt: skip
        """A random player learns nothing."""


class SB3Policy:
    """A Stable-Baselines3 model's ``predict`` as a policy (frozen: it does not learn here)."""

    def __init__(self, model: Any, deterministic: bool = True) -> None:
        self.model = model
        self.deterministic = deterministic

    @classmethod
    def load(cls, path: str | Path, observation_space: spaces.Space[Any],
             action_space: spaces.Space[Any], where: str = "predator model",
             deterministic: bool = True) -> SB3Policy:  # fmt: skip
        """Load a PPO model zip and check that it observes and acts in the given spaces
        (the agent's); a clear error names the file and what does not match."""
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"{where} {str(p)!r}: no such file")
        if not zipfile.is_zipfile(p):
            raise ValueError(f"{where} {str(p)!r}: not a Stable-Baselines3 model (.zip)")
        try:
            from stable_baselines3 import PPO  # optional extra: pip install -e '.[rl]'
        except ImportError as exc:  # pragma: no cover - the dev extra installs it
            raise ImportError(f"{where}: loading it needs Stable-Baselines3 (pip install -e '.[rl]')") from exc
        try:
            model = PPO.load(p, device="cpu")
        except Exception as exc:
            raise ValueError(f"{where} {str(p)!r}: cannot be read as a PPO model ({exc})") from None
        check_spaces(model.observation_space, model.action_space, observation_space, action_space,
                     f"{where} {str(p)!r}")  # fmt: skip
        return cls(model, deterministic)

    def reset(self) -> None:
        """Nothing to reset (the policy is feed-forward)."""

    def act(self, observation: Any, info: dict[str, Any]) -> Any:
        """The model's action (its most likely one when ``deterministic``)."""
        action, _ = self.model.predict(observation, deterministic=self.deterministic)
        return int(action) if np.ndim(action) == 0 else action

    def observe(self, observation: Any, reward: float, terminated: bool, truncated: bool,
                info: dict[str, Any]) -> None:  # fmt: skip
        """A frozen model learns nothing here (it is trained through ``PredatorView``)."""


def check_spaces(
    model_obs: spaces.Space[Any], model_act: spaces.Space[Any], obs: spaces.Space[Any],
    act: spaces.Space[Any], where: str,
) -> None:  # fmt: skip
    """A one-line error naming ``where`` when a model's spaces are not the agent's."""
    for what, mine, theirs in (("observation", model_obs, obs), ("action", model_act, act)):
        if mine != theirs:
            raise ValueError(
                f"{where}: its {what} space {brief(mine)} is not this agent's {brief(theirs)} "
                "(trained on another env: check backend, observation and predator_action)"
            )


def brief(space: spaces.Space[Any]) -> str:
    """A space in a few words (a Box's bounds are arrays of hundreds of numbers)."""
    if isinstance(space, spaces.Box):
        return f"Box(shape={space.shape}, dtype={space.dtype})"
    if isinstance(space, spaces.Dict):
        return "Dict(" + ", ".join(f"{k}={brief(v)}" for k, v in space.spaces.items()) + ")"
    return str(space)
