"""What the native vector envs share: their argument checks, seeds per sub-env, the
reset-mask checks and the batched infos, all as :class:`gymnasium.vector.SyncVectorEnv`
does them (the same results and the same words)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode


def seed_list(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """One seed (or ``None``) per sub-env, as ``SyncVectorEnv.reset`` spreads them."""
    if seed is None:
        return [None] * n
    if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, str | bytes | bool) or not isinstance(seed, Sequence | np.ndarray):
        raise ValueError(
            f"seed must be an integer, None or a list of {n} integers or None (one per "
            f"sub-env), got {seed!r}"
        )
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(
            f"If seeds are passed as a list the length must match num_envs={n} "
            f"but got length={len(seeds)}."
        )
    return seeds


def check_reset_mask(mask: Any, n: int) -> None:
    """The checks, in the same words, of ``SyncVectorEnv.reset``."""
    if not isinstance(mask, np.ndarray):
        raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
    if mask.shape != (n,):
        raise ValueError(f"`options['reset_mask']` must have shape `({n},)`, got {mask.shape}")
    if mask.dtype != np.bool_:
        raise TypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
    if not mask.any():
        raise ValueError(
            "`options['reset_mask']` must contain a boolean array with at least one True "
            f"value, got reset_mask={mask}"
        )



def check_settings(
    render_mode: str | None, render_modes: list[str], max_episode_steps: Any, autoreset_mode: Any
) -> AutoresetMode:
    """Refuse an unknown render mode, a time limit that is not a positive integer (or
    None) and an unknown autoreset mode by name; returns the autoreset mode."""
    if render_mode is not None and render_mode not in render_modes:
        raise ValueError(f"unknown render_mode {render_mode!r}; use None or 'rgb_array'")
    if max_episode_steps is not None and (
        isinstance(max_episode_steps, bool)
        or not isinstance(max_episode_steps, int | np.integer)
        or max_episode_steps < 1
    ):
        raise ValueError(
            f"max_episode_steps must be a positive integer or None, got {max_episode_steps!r}"
        )
    try:
        return AutoresetMode(autoreset_mode)
    except ValueError:
        known = ", ".join(repr(m.value) for m in AutoresetMode)
        raise ValueError(
            f"unknown autoreset_mode {autoreset_mode!r}; choose an AutoresetMode or one of {known}"
        ) from None


def batched_infos(values: dict[str, np.ndarray], mask: np.ndarray | None, n: int) -> dict[str, Any]:
    """Infos as ``SyncVectorEnv`` batches them: per key its array and its mask ``_key`` of
    the sub-envs that report (``mask``; ``None``: all); elsewhere the arrays hold what
    SyncVectorEnv leaves there (0, or ``None`` in an object array)."""
    infos: dict[str, Any] = {}
    everyone = np.ones((len(values), n), dtype=np.bool_)  # one allocation
    for j, (key, value) in enumerate(values.items()):
        if mask is None:
            infos[key] = value
            infos[f"_{key}"] = everyone[j]
        else:
            fill: Any = None if value.dtype == object else 0
            infos[key] = np.where(mask, value, fill)
            infos[f"_{key}"] = mask.copy()
    return infos


class SubEnvSeeds:
    """Each sub-env's own generator and seed, as ``SyncVectorEnv`` keeps them (a mixin of
    the native vector envs: set ``num_envs``, then call ``_init_seeds()``)."""

    num_envs: int

    def _init_seeds(self) -> None:
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._seeds: list[int | None] = [None] * self.num_envs

    def _seed_rows(self, seeds: list[int | None], rows: np.ndarray) -> None:
        """Seed the sub-envs of ``rows`` whose entry in ``seeds`` is not None."""
        for i in rows.tolist():
            if seeds[i] is not None:
                self._rngs[i], self._seeds[i] = seeding.np_random(seeds[i])

    def _rng(self, i: int) -> np.random.Generator:
        """Sub-env ``i``'s generator, made from fresh entropy on first use (as ``Env.np_random``)."""
        rng = self._rngs[i]
        if rng is None:
            rng, self._seeds[i] = seeding.np_random()
            self._rngs[i] = rng
        return rng

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """The sub-envs' generators (as ``SyncVectorEnv.np_random``)."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def np_random_seed(self) -> tuple[int, ...]:
        """The sub-envs' seeds (-1 for a generator of unknown seed, as Gymnasium's)."""
        for i in range(self.num_envs):
            self._rng(i)
        return tuple(-1 if s is None else s for s in self._seeds)
