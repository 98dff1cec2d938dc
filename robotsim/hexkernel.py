"""The HexWorld step as numba kernels over the shared :class:`~robotsim.hexworld.WorldTables`.

Same rules, same tables and the same random draws as :class:`~robotsim.hexworld.HexWorld`
(a test proves the trajectories equal); used where many decisions run without
Python in the loop: the fused training engine and the batch world of the GA.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from robotsim.hexworld import WorldConfig, WorldTables, world_tables

# Termination codes (same values as robotsim.percept.Termination).
RUNNING, ESCAPED_DISTANCE, ESCAPED_HIDDEN, TIMEOUT = 0, 1, 2, 3


class HexKernel(NamedTuple):
    """Everything a kernel step needs, as arrays and scalars (a numba-friendly tuple)."""

    tile_area: np.ndarray  # int64[n]
    target: np.ndarray  # int64[49 * 9]: padded target cell of (area, action)
    prey_step: np.ndarray  # int32[n, 81]
    prey_order: np.ndarray  # int8[n, 81, 6]
    neighbours: np.ndarray  # int64[n, 6]
    obstacle: np.ndarray  # bool[n]
    chase: np.ndarray  # int16/int32[n, n]
    los: np.ndarray  # uint8[n, n]
    fear_band: np.ndarray  # uint8[n, n]
    pair_code: np.ndarray  # uint8[n, n]
    cx: np.ndarray  # float64[n]
    cy: np.ndarray  # float64[n]
    start_prey: np.ndarray  # int64[k]: tiles a start can put the prey on
    start_ptr: np.ndarray  # int64[n + 1]: CSR rows of the predator tiles valid per prey tile
    start_idx: np.ndarray  # int64[...]
    levels: np.ndarray  # float64[6]: reward of each fear band
    escape: float  # escape distance in metres
    max_steps: int  # 0 = no limit
    prey_moves: int  # 2 (paper) or 1 (alternating)
    alternating: bool


def make_kernel(config: WorldConfig, tables: WorldTables | None = None) -> HexKernel:
    """The :class:`HexKernel` of a world config (tables are shared with HexWorld)."""
    grid = config.grid
    t = tables or world_tables(grid, config.start_max_distance, config.predator_wins_area)
    rows, cols = np.nonzero(t.start_ok)
    ptr = np.zeros(t.n_tiles + 1, dtype=np.int64)
    np.add.at(ptr, rows + 1, 1)
    return HexKernel(
        tile_area=np.ascontiguousarray(t.tile_area, dtype=np.int64),
        target=np.asarray(t.py_target, dtype=np.int64),
        prey_step=t.prey_step,
        prey_order=t.prey_order,
        neighbours=np.ascontiguousarray(grid.neighbours, dtype=np.int64),
        obstacle=np.ascontiguousarray(grid.obstacle),
        chase=grid.chase,
        los=grid.los,
        fear_band=t.fear_band,
        pair_code=t.pair_code,
        cx=np.ascontiguousarray(grid.centres[:, 0]),
        cy=np.ascontiguousarray(grid.centres[:, 1]),
        start_prey=t.start_prey.astype(np.int64),
        start_ptr=np.cumsum(ptr),
        start_idx=cols.astype(np.int64),
        levels=np.asarray(config.reward_levels, dtype=np.float64),
        escape=float(config.escape_distance * grid.side),
        max_steps=int(config.max_steps),
        prey_moves=2 if config.schedule == "paper" else 1,
        alternating=config.schedule == "alternating",
    )


@numba.njit(cache=True)
def draw_start(k: HexKernel, rng: np.random.Generator) -> tuple[int, int]:
    """A random valid start, drawing exactly as ``HexWorld.reset`` does."""
    prey = k.start_prey[rng.integers(0, len(k.start_prey))]
    lo, hi = k.start_ptr[prey], k.start_ptr[prey + 1]
    predator = k.start_idx[lo + rng.integers(0, hi - lo)]
    return prey, predator


@numba.njit(cache=True, inline="always")
def _prey_move(k: HexKernel, prey: int, target: int, predator: int) -> int:
    nxt = k.prey_step[prey, target]
    if nxt != predator:
        return nxt
    for j in range(6):
        slot = k.prey_order[prey, target, j]
        if slot < 0:
            break
        tile = k.neighbours[prey, slot]
        if tile >= 0 and tile != predator and not k.obstacle[tile]:
            return tile
    return prey


@numba.njit(cache=True)
def step(k: HexKernel, prey: int, predator: int, steps: int, action: int) -> tuple[int, int, int]:
    """One decision: returns (prey, predator, termination code); ``steps`` is before it."""
    target = k.target[k.tile_area[prey] * 9 + action]
    for _ in range(k.prey_moves):
        prey = _prey_move(k, prey, target, predator)
    if not k.alternating or (steps & 1) == 1:
        predator = k.chase[predator, prey]
    steps += 1
    d = math.hypot(k.cx[prey] - k.cx[predator], k.cy[prey] - k.cy[predator])
    if d > k.escape:
        return prey, predator, ESCAPED_DISTANCE
    if k.los[prey, predator] == 0:
        return prey, predator, ESCAPED_HIDDEN
    if steps == k.max_steps:
        return prey, predator, TIMEOUT
    return prey, predator, RUNNING


@numba.njit(cache=True, inline="always")
def state_of(k: HexKernel, prey: int, predator: int) -> int:
    """The 1176-state index of the pair (Sec. III-C)."""
    return k.tile_area[prey] * 24 + k.pair_code[prey, predator]


@numba.njit(cache=True, inline="always")
def reward_of(k: HexKernel, prey: int, predator: int) -> float:
    """The fear at the pair's distance (Sec. III-A)."""
    return k.levels[k.fear_band[prey, predator]]
