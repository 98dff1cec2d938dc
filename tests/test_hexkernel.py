"""The numba kernel step gives exactly HexWorld's trajectories (same starts, same actions)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from robotsim import HexWorld, WorldConfig
from robotsim import hexkernel as K


@numba.njit(cache=True)
def _kernel_rollouts(k, rng, actions):
    n_ep, n_steps = actions.shape
    out = np.full((n_ep, n_steps + 1, 4), -1, dtype=np.int64)
    rewards = np.zeros((n_ep, n_steps + 1))
    for e in range(n_ep):
        prey, pred = K.draw_start(k.start_prey, k.start_ptr, k.start_idx, rng)
        word = k.pairs[prey, pred]
        out[e, 0] = prey, pred, K.state_of(k.tiles, prey, word), 0
        rewards[e, 0] = K.reward_of(k.levels, word)
        for s in range(n_steps):
            prey, pred, code, word = K.step(
                k.tiles, k.pairs, k.centres, k.target, k.escape, k.max_steps, k.prey_moves,
                k.alternating, prey, pred, s, actions[e, s],
            )  # fmt: skip
            out[e, s + 1] = prey, pred, K.state_of(k.tiles, prey, word), code
            rewards[e, s + 1] = K.reward_of(k.levels, word)
            if code != 0:
                break
    return out, rewards


@pytest.mark.parametrize(
    "cfg",
    [
        WorldConfig(),
        WorldConfig(map="forest", max_steps=50),
        WorldConfig(map="open", schedule="alternating", escape_distance=0.3, start_max_distance=0.3),
    ],
    ids=["paper", "forest", "open-alternating"],
)
def test_kernel_equals_hexworld(cfg: WorldConfig) -> None:
    n_ep, n_steps = 600, 120
    actions = np.random.default_rng(9).integers(0, 9, size=(n_ep, n_steps))
    k = K.make_kernel(cfg)
    fast, rewards = _kernel_rollouts(k, np.random.default_rng(4), actions)
    world = HexWorld(cfg, np.random.default_rng(4))
    for e in range(n_ep):
        p = world.reset()
        assert tuple(fast[e, 0, :3]) == (p.prey_tile, p.predator_tile, p.state)
        assert rewards[e, 0] == p.reward
        for s in range(n_steps):
            p = world.step(int(actions[e, s]))
            assert tuple(fast[e, s + 1]) == (p.prey_tile, p.predator_tile, p.state, int(p.reason))
            assert rewards[e, s + 1] == p.reward
            if p.done:
                break
