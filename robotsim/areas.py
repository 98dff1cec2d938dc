"""The coarse 7x7 areas, the 9 actions, the 1176 states and the fear (paper Sec. III-A to III-C).

* Area ``A_{i,j}`` holds the tiles whose centre satisfies
  ``l (i-1)/7 <= c_x <= l i/7`` and ``l (j-1)/7 <= c_y <= l j/7`` (Sec. III-B). Here
  areas are 0-based, ``area = j * 7 + i`` with ``i`` along x; a centre exactly on
  a boundary goes to the higher area (it satisfies both inequalities).
* Category of an area: ``obstacle`` when >= 20% of its tiles are obstacles, else
  ``predator`` when the predator's tile is in it, else ``empty``. Areas outside the
  arena count as ``obstacle``. (Which of obstacle/predator wins is an option.)
* The Pavlovian input: the categories of the prey's area and its 8 Moore
  neighbours, 1-of-3 coded: 27 values, cell-major, cells ordered
  ``k = (dy + 1) * 3 + (dx + 1)`` so that cell 4 is the prey's own area.
* Actions: 9, action ``k`` heads for the centre of Moore cell ``k``.
* State: prey area (49) x direction of the predator (8 sectors of the
  prey->predator angle, sector 0 centred on +x) x distance band (< l/10,
  l/10..l/4, >= l/4): ``state = area * 24 + sector * 3 + band``.
* Fear (the reward): -5, -4, -3, -2, -1, 0 by distance bands of 0.1l, 0.25l,
  0.3l, 0.4l, 0.5l (Sec. III-A).
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

AREAS_PER_SIDE = 7
N_AREAS = AREAS_PER_SIDE * AREAS_PER_SIDE
N_ACTIONS = 9
N_SECTORS = 8
N_DISTANCE_BANDS = 3
N_STATES = N_AREAS * N_SECTORS * N_DISTANCE_BANDS  # 1176
N_CATEGORIES = 3
NEIGHBOURHOOD_SIZE = N_ACTIONS * N_CATEGORIES  # 27
OBSTACLE_AREA_FRACTION = 0.2

#: (dx, dy) of each Moore cell / action, in action order; index 4 is "stay in own area".
MOORE_OFFSETS: tuple[tuple[int, int], ...] = tuple(
    (dx, dy) for dy in (-1, 0, 1) for dx in (-1, 0, 1)
)
#: Fear band edges as fractions of the map side, and the reward of each band (Sec. III-A).
FEAR_EDGES = (0.1, 0.25, 0.3, 0.4, 0.5)
#: Fear (reward) per distance band, nearest band first (Sec. III-A).
FEAR_LEVELS = (-5.0, -4.0, -3.0, -2.0, -1.0, 0.0)
#: Distance band edges of the state (Sec. III-C), as fractions of the map side.
STATE_DISTANCE_EDGES = (0.1, 0.25)


class Category(IntEnum):
    """Category of a 7x7 area (Sec. III-B)."""

    OBSTACLE = 0
    PREDATOR = 1
    EMPTY = 2


def area_of_point(x: float, y: float, side: float) -> int:
    """Area index of a point, by the paper's inequality (boundaries go to the higher area)."""
    i = min(max(math.floor(x * AREAS_PER_SIDE / side), 0), AREAS_PER_SIDE - 1)
    j = min(max(math.floor(y * AREAS_PER_SIDE / side), 0), AREAS_PER_SIDE - 1)
    return j * AREAS_PER_SIDE + i


def areas_of_points(points: np.ndarray, side: float) -> np.ndarray:
    """Vectorised :func:`area_of_point` over ``(n, 2)`` points."""
    ij = np.floor(np.asarray(points) * AREAS_PER_SIDE / side).astype(np.int64)
    ij = np.clip(ij, 0, AREAS_PER_SIDE - 1)
    return ij[:, 1] * AREAS_PER_SIDE + ij[:, 0]


def area_centre(ax: int, ay: int, side: float) -> tuple[float, float]:
    """Centre of the area at column ``ax``, row ``ay`` (may lie outside the arena)."""
    cell = side / AREAS_PER_SIDE
    return ((ax + 0.5) * cell, (ay + 0.5) * cell)


def action_target(area: int, action: int, side: float) -> tuple[float, float]:
    """The point action ``action`` heads for from ``area``: a Moore neighbour's centre."""
    dx, dy = MOORE_OFFSETS[action]
    return area_centre(area % AREAS_PER_SIDE + dx, area // AREAS_PER_SIDE + dy, side)


def fear(distance: float, side: float) -> float:
    """The reward (fear/pain) at prey-predator distance ``distance`` (Sec. III-A)."""
    ratio = distance / side
    for edge, level in zip(FEAR_EDGES, FEAR_LEVELS, strict=False):
        if ratio < edge:
            return level
    return FEAR_LEVELS[-1]


def fear_band(distances: np.ndarray, side: float) -> np.ndarray:
    """Index into :data:`FEAR_LEVELS` for each distance (vectorised :func:`fear`)."""
    return np.searchsorted(np.asarray(FEAR_EDGES) * side, distances, side="right").astype(np.uint8)


def fear_band_of(distance: float, side: float) -> int:
    """:func:`fear_band` of one distance (the same comparisons, without an array)."""
    band = 0
    for edge in FEAR_EDGES:
        if distance >= edge * side:
            band += 1
    return band


def distance_band(distances: np.ndarray, side: float) -> np.ndarray:
    """State distance band 0, 1, 2 (< l/10, l/10..l/4, >= l/4), vectorised."""
    edges = np.asarray(STATE_DISTANCE_EDGES) * side
    return np.searchsorted(edges, distances, side="right").astype(np.uint8)


def direction_sector(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """One of 8 sectors of the angle of (dx, dy); sector 0 is centred on +x, counter-clockwise."""
    angle = np.arctan2(dy, dx)
    return (np.floor((angle + np.pi / 8) / (np.pi / 4)).astype(np.int64) % N_SECTORS).astype(
        np.uint8
    )


def state_index(area: int, sector: int, band: int) -> int:
    """The 1176-state index of Sec. III-C."""
    return (area * N_SECTORS + sector) * N_DISTANCE_BANDS + band


def decode_state(state: int) -> tuple[int, int, int]:
    """Inverse of :func:`state_index`: (area, sector, band)."""
    area, rest = divmod(state, N_SECTORS * N_DISTANCE_BANDS)
    sector, band = divmod(rest, N_DISTANCE_BANDS)
    return area, sector, band


def obstacle_areas(tile_area: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
    """Boolean per area: at least 20% of its tiles are obstacles (empty areas count as obstacle)."""
    total = np.bincount(tile_area, minlength=N_AREAS)
    blocked = np.bincount(tile_area, weights=obstacle.astype(np.float64), minlength=N_AREAS)
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(total > 0, blocked / np.maximum(total, 1), 1.0)
    return frac >= OBSTACLE_AREA_FRACTION


def area_categories(
    area_is_obstacle: np.ndarray, predator_area: int, predator_wins: bool = False
) -> np.ndarray:
    """Category of each of the 49 areas with the predator in ``predator_area``."""
    cats = np.where(area_is_obstacle, Category.OBSTACLE, Category.EMPTY).astype(np.int64)
    if predator_wins or not area_is_obstacle[predator_area]:
        cats[predator_area] = Category.PREDATOR
    return cats


def neighbourhood_table(area_is_obstacle: np.ndarray, predator_wins: bool = False) -> np.ndarray:
    """``(49, 49, 27)`` uint8: the 1-of-3 coded Moore neighbourhood for (prey area, predator area).

    On a static map the Pavlovian input depends on these two areas only, so the
    whole input space is this table.
    """
    table = np.zeros((N_AREAS, N_AREAS, NEIGHBOURHOOD_SIZE), dtype=np.uint8)
    for pred in range(N_AREAS):
        cats = area_categories(area_is_obstacle, pred, predator_wins)
        for prey in range(N_AREAS):
            px, py = prey % AREAS_PER_SIDE, prey // AREAS_PER_SIDE
            for k, (dx, dy) in enumerate(MOORE_OFFSETS):
                ax, ay = px + dx, py + dy
                inside = 0 <= ax < AREAS_PER_SIDE and 0 <= ay < AREAS_PER_SIDE
                cat = cats[ay * AREAS_PER_SIDE + ax] if inside else Category.OBSTACLE
                table[prey, pred, k * N_CATEGORIES + int(cat)] = 1
    table.setflags(write=False)
    return table
