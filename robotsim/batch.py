"""BatchHexWorld: the HexWorld over many episodes at once (numba), same trajectories.

Each row is one episode with its own start; ``step(actions)`` advances every
running episode by one decision with exactly the rules (and the kernel) of
:class:`~robotsim.hexworld.HexWorld`, so for the same starts and actions the two
agree step by step (a test proves it). Finished episodes stay finished.
"""

from __future__ import annotations

import numba
import numpy as np

from robotsim import hexkernel as K
from robotsim.hexworld import WorldConfig


@numba.njit(cache=True)
def _step_all(k, prey, pred, steps, reason, reward, actions):
    tiles, pairs, centres, target, levels = k.tiles, k.pairs, k.centres, k.target, k.levels
    for i in range(len(prey)):
        if reason[i] != 0:
            reward[i] = 0.0
            continue
        p, q, code, word = K.step(
            tiles, pairs, centres, target, k.escape, k.max_steps, k.prey_moves, k.alternating,
            prey[i], pred[i], steps[i], actions[i],
        )  # fmt: skip
        prey[i], pred[i] = p, q
        steps[i] += 1
        reason[i] = code
        reward[i] = K.reward_of(levels, word)


@numba.njit(cache=True)
def _observe_all(tiles, pairs, prey, pred, state):
    for i in range(len(prey)):
        state[i] = K.state_of(tiles, prey[i], pairs[prey[i], pred[i]])


class BatchHexWorld:
    """``n`` HexWorld episodes stepped together; arrays of tiles, rewards and reasons."""

    def __init__(self, config: WorldConfig, starts: np.ndarray) -> None:
        starts = np.asarray(starts, dtype=np.int64)
        if starts.ndim != 2 or starts.shape[1] != 2:
            raise ValueError(f"starts must have shape (n, 2), got {starts.shape}")
        self.config = config
        self.kernel = K.make_kernel(config)
        grid = config.grid
        bad = (starts < 0) | (starts >= grid.n_tiles)
        if bad.any() or grid.obstacle[starts].any() or (starts[:, 0] == starts[:, 1]).any():
            raise ValueError("every start must put prey and predator on two different free tiles")
        self.prey = starts[:, 0].copy()
        self.predator = starts[:, 1].copy()
        n = len(starts)
        self.steps = np.zeros(n, dtype=np.int64)
        self.reason = np.zeros(n, dtype=np.int64)
        """Termination code per episode (0 while it runs)."""
        self.reward = np.zeros(n, dtype=np.float64)
        """Reward of the last step (0 for episodes that had already ended)."""

    def __len__(self) -> int:
        return len(self.prey)

    @property
    def done(self) -> np.ndarray:
        return self.reason != 0

    def states(self) -> np.ndarray:
        """The 1176-state index of every episode."""
        out = np.empty(len(self), dtype=np.int64)
        _observe_all(self.kernel.tiles, self.kernel.pairs, self.prey, self.predator, out)
        return out

    def step(self, actions: np.ndarray) -> np.ndarray:
        """Advance every running episode; returns the rewards (0 where already done)."""
        a = np.asarray(actions)
        if a.shape != (len(self),) or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(
                f"actions must be an integer array of shape ({len(self)},), got {a.dtype} {a.shape}"
            )
        if ((a < 0) | (a > 8)).any():
            raise ValueError("actions must lie in 0..8")
        _step_all(
            self.kernel,
            self.prey,
            self.predator,
            self.steps,
            self.reason,
            self.reward,
            a.astype(np.int64),
        )
        return self.reward
