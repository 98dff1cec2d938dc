"""The HexWorld step as numba kernels over packed copies of :class:`~robotsim.hexworld.WorldTables`.

Same rules, same tables and the same random draws as :class:`~robotsim.hexworld.HexWorld`
(a test proves the trajectories equal); used where many decisions run without
Python in the loop: the fused training engine, the batch world and the GA.

The tables are packed into three arrays because numba pays for every array passed
to a function (reference counting): with three arrays a step costs ~50 ns, with
the fifteen unpacked tables ~500 ns.

* ``tiles`` int32 ``(n, 575)``: per tile its area, obstacle flag, 6 neighbours, the
  prey's obstacle-aware move toward each of the 81 padded target cells, and the
  neighbour preference order for each target (81 x 6);
* ``pairs`` int32 ``(n, n)``, for (prey or predator at ``a``, other at ``b``): bits
  16+ the predator's next tile (``chase``), bit 15 line of sight, bits 12-14 the fear
  band, bits 0-4 ``sector * 3 + distance band`` (the state's pair code);
* ``centres`` float64 ``(n, 2)``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from robotsim.hexworld import WorldConfig, WorldTables, world_tables

# Termination codes (same values as robotsim.percept.Termination).
RUNNING, ESCAPED_DISTANCE, ESCAPED_HIDDEN, TIMEOUT = 0, 1, 2, 3

# Column layout of ``tiles``.
COL_AREA, COL_OBSTACLE, COL_NEIGHBOURS, COL_STEP = 0, 1, 2, 8
N_TARGETS = 81
COL_ORDER = COL_STEP + N_TARGETS
N_COLS = COL_ORDER + N_TARGETS * 6
# Bit layout of ``pairs``.
CHASE_SHIFT, LOS_BIT, FEAR_SHIFT, CODE_MASK = 16, 15, 12, 31


class HexKernel(NamedTuple):
    """Everything a kernel step needs: three packed tables and the task's scalars."""

    tiles: np.ndarray
    pairs: np.ndarray
    centres: np.ndarray
    target: np.ndarray  # int32[49 * 9]: padded target cell of (area, action)
    levels: np.ndarray  # float64[6]: reward of each fear band
    start_prey: np.ndarray  # int64[k]: tiles a start can put the prey on
    start_ptr: np.ndarray  # int64[n + 1]: CSR rows of valid predator tiles per prey tile
    start_idx: np.ndarray  # int64[...]
    escape: float  # escape distance in metres
    max_steps: int  # 0 = no limit
    prey_moves: int  # 2 (paper) or 1 (alternating)
    alternating: bool


def make_kernel(config: WorldConfig, tables: WorldTables | None = None) -> HexKernel:
    """The :class:`HexKernel` of a world config (built from the tables HexWorld uses)."""
    grid = config.grid
    t = tables or world_tables(grid, config.start_max_distance, config.predator_wins_area)
    n = t.n_tiles
    if n >= 2**15:
        raise ValueError(f"the packed kernel supports < 32768 tiles, got {n}")
    tiles = np.zeros((n, N_COLS), dtype=np.int32)
    tiles[:, COL_AREA] = t.tile_area
    tiles[:, COL_OBSTACLE] = grid.obstacle
    tiles[:, COL_NEIGHBOURS : COL_NEIGHBOURS + 6] = grid.neighbours
    tiles[:, COL_STEP : COL_STEP + N_TARGETS] = t.prey_step
    tiles[:, COL_ORDER:] = t.prey_order.reshape(n, -1)
    pairs = (
        (grid.chase.astype(np.int32) << CHASE_SHIFT)
        | (grid.los.astype(np.int32) << LOS_BIT)
        | (t.fear_band.astype(np.int32) << FEAR_SHIFT)
        | t.pair_code.astype(np.int32)
    )
    rows, cols = np.nonzero(t.start_ok)
    counts = np.bincount(rows, minlength=n)
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return HexKernel(
        tiles=tiles,
        pairs=pairs,
        centres=np.ascontiguousarray(grid.centres, dtype=np.float64),
        target=np.asarray(t.py_target, dtype=np.int32),
        levels=np.asarray(config.reward_levels, dtype=np.float64),
        start_prey=t.start_prey_for(config.start_sampling).astype(np.int64),
        start_ptr=ptr,
        start_idx=cols.astype(np.int64),
        escape=float(config.escape_distance * grid.side),
        max_steps=int(config.max_steps),
        prey_moves=2 if config.schedule == "paper" else 1,
        alternating=config.schedule == "alternating",
    )


@numba.njit(cache=True)
def draw_start(
    start_prey: np.ndarray, start_ptr: np.ndarray, start_idx: np.ndarray, rng: np.random.Generator
) -> tuple[int, int]:
    """A random valid start, drawing exactly as ``HexWorld.reset`` does."""
    prey = start_prey[rng.integers(0, len(start_prey))]
    lo, hi = start_ptr[prey], start_ptr[prey + 1]
    predator = start_idx[lo + rng.integers(0, hi - lo)]
    return prey, predator


@numba.njit(cache=True)
def step(
    tiles: np.ndarray,
    pairs: np.ndarray,
    centres: np.ndarray,
    target: np.ndarray,
    escape: float,
    max_steps: int,
    prey_moves: int,
    alternating: bool,
    prey: int,
    predator: int,
    steps: int,
    action: int,
) -> tuple[int, int, int, int]:
    """One decision (``steps`` decisions done before it).

    Returns ``(prey, predator, termination code, pair word)``; the pair word of
    the new positions gives the reward (:func:`reward_of`) and state (:func:`state_of`).
    """
    goal = target[tiles[prey, COL_AREA] * 9 + action]
    for _ in range(prey_moves):
        nxt = tiles[prey, COL_STEP + goal]
        if nxt == predator:  # first choice taken by the predator: next best free neighbour
            nxt = prey
            for j in range(6):
                slot = tiles[prey, COL_ORDER + goal * 6 + j]
                if slot < 0:
                    break
                tile = tiles[prey, COL_NEIGHBOURS + slot]
                if tile >= 0 and tile != predator and tiles[tile, COL_OBSTACLE] == 0:
                    nxt = tile
                    break
        prey = nxt
    if not alternating or (steps & 1) == 1:
        predator = pairs[predator, prey] >> CHASE_SHIFT
    steps += 1
    word = pairs[prey, predator]
    d = math.hypot(centres[prey, 0] - centres[predator, 0], centres[prey, 1] - centres[predator, 1])
    if d > escape:
        return prey, predator, ESCAPED_DISTANCE, word
    if (word >> LOS_BIT) & 1 == 0:
        return prey, predator, ESCAPED_HIDDEN, word
    if steps == max_steps:
        return prey, predator, TIMEOUT, word
    return prey, predator, RUNNING, word


@numba.njit(cache=True, inline="always")
def state_of(tiles: np.ndarray, prey: int, word: int) -> int:
    """The 1176-state index (Sec. III-C) from the prey's tile and the pair word."""
    return tiles[prey, COL_AREA] * 24 + (word & CODE_MASK)


@numba.njit(cache=True, inline="always")
def reward_of(levels: np.ndarray, word: int) -> float:
    """The fear of the pair word's distance band (Sec. III-A)."""
    return levels[(word >> FEAR_SHIFT) & 7]
