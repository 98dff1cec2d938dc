"""Where the hex tiles of a square arena lie: the layout alone, before any obstacle.

The geometry of :mod:`robotsim.hexgrid` (pointy-top hexagons, odd rows shifted by half
a tile and one tile shorter) that a map needs to check itself on load (a map whose
obstacles cover every tile centre is refused), kept apart from the grid so that maps
and grids import one way.
"""

from __future__ import annotations

import math

import numpy as np

SQRT3 = math.sqrt(3.0)
#: Default tiles per row: each of the 7x7 areas is then 6 tiles across.
DEFAULT_TILES_ACROSS = 42


def tile_count(tiles_across: int) -> int:
    """Tiles of a grid with ``tiles_across`` tiles per row (any arena side)."""
    n_rows = math.floor(tiles_across * SQRT3 / 1.5 + 1e-9)
    return n_rows * tiles_across - n_rows // 2

def axial_layout(n_rows: int, tiles_across: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Axial ``q``, ``r`` of every tile and the ``[row, col] -> index`` table (odd rows shorter)."""
    index_of = np.full((n_rows, tiles_across), -1, dtype=np.int64)
    qs: list[int] = []
    rs: list[int] = []
    for row in range(n_rows):
        n_cols = tiles_across if row % 2 == 0 else tiles_across - 1
        index_of[row, :n_cols] = np.arange(len(qs), len(qs) + n_cols)
        qs.extend(col - (row - (row & 1)) // 2 for col in range(n_cols))
        rs.extend([row] * n_cols)
    return np.asarray(qs, dtype=np.int64), np.asarray(rs, dtype=np.int64), index_of

def tile_centres(side: float, tiles_across: int = DEFAULT_TILES_ACROSS) -> np.ndarray:
    """Centres ``(n, 2)`` of the tiles of an arena of side ``side`` (metres)."""
    width = side / tiles_across
    row_height = 1.5 * width / SQRT3
    n_rows = math.floor(side / row_height + 1e-9)
    q, r, _ = axial_layout(n_rows, tiles_across)
    return np.stack(
        [width / 2.0 + width * (q + r / 2.0), row_height / 2.0 + row_height * r], axis=1
    )
