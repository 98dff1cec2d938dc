"""What the native vector envs share: seeds per sub-env and the reset-mask checks, both
as :class:`gymnasium.vector.SyncVectorEnv` does them (the same results and the same words)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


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
