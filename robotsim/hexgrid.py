"""The hexagonal tessellation of the arena (paper Sec. III-A, Fig. 2).

Regular pointy-top hexagons in axial coordinates ``(q, r)``; rows run along +x and
odd rows are shifted by half a tile, so the centre of axial ``(q, r)`` is
``(x0 + w * (q + r / 2), y0 + h * r)`` with ``w`` the centre spacing along a row
and ``h = 1.5 * w / sqrt(3)`` the row spacing. Every tile whose centre lies in the
arena exists; all six neighbours of a tile are at distance ``w`` (the property the
paper's Fig. 2 caption names).

A tile is an obstacle when its centre is inside an obstacle polygon. Line of sight
between two tiles holds when the hex line between them crosses no obstacle tile;
the line is always drawn from the lower to the higher tile index, so sight is
symmetric by construction. The all-pairs tables (sight, the predator's next step)
are computed once per (map, resolution) with numba and shared.
"""

from __future__ import annotations

import functools
import math
import os
from typing import Any

import numba
import numpy as np

from robotsim.maps import Map, MapError
from robotsim.tiling import DEFAULT_TILES_ACROSS, SQRT3, axial_layout, tile_count

#: Axial offsets of the six neighbours, counter-clockwise from east (E, NE, NW, W, SW, SE).
AXIAL_DIRECTIONS = np.array([(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)], dtype=np.int64)
#: Bytes of all-pairs tables per pair of tiles at their peak (the sight and chase tables
#: and the world's distance, band and start tables with their float64 temporaries).
PAIR_TABLE_BYTES = 64


def max_table_bytes() -> int:
    """The limit on all-pairs tables: ``ROBOTSIM_MAX_TABLE_GIB`` GiB (default 4)."""

    raw = os.environ.get("ROBOTSIM_MAX_TABLE_GIB", "4")
    try:
        gib = float(raw)
    except ValueError:
        raise ValueError(f"ROBOTSIM_MAX_TABLE_GIB must be a number of GiB, got {raw!r}") from None
    return int(gib * 2**30)



def check_table_memory(tiles_across: int) -> None:
    """Refuse, before anything is built, a resolution whose tables would not fit."""
    n = tile_count(tiles_across)
    need = PAIR_TABLE_BYTES * n * n
    limit = max_table_bytes()
    if need > limit:
        raise ValueError(
            f"tiles_across={tiles_across} gives {n} tiles, whose all-pairs tables need about "
            f"{need / 2**30:.1f} GiB, more than the limit of {limit / 2**30:.1f} GiB "
            "(set ROBOTSIM_MAX_TABLE_GIB to raise it, or use fewer tiles across)"
        )


# Tie-breaking nudge for hex lines that pass exactly between two tiles.
_EPS_Q, _EPS_R = 1e-6, 2e-6


@numba.njit(cache=True, inline="always")
def tile_at(q: int, r: int, index_of: np.ndarray) -> int:
    """The tile index at axial ``(q, r)`` (-1 outside the grid), from the ``[row, col]`` table."""
    n_rows, n_cols = index_of.shape
    if r < 0 or r >= n_rows:
        return -1
    col = q + (r - (r & 1)) // 2
    if col < 0 or col >= n_cols:
        return -1
    return index_of[r, col]


@numba.njit(cache=True, inline="always")
def round_axial(qf: float, rf: float) -> tuple[int, int]:
    """Fractional axial coordinates rounded to the nearest hex (cube rounding)."""
    sf = -qf - rf
    q, r, s = round(qf), round(rf), round(sf)
    dq, dr, ds = abs(q - qf), abs(r - rf), abs(s - sf)
    if dq > dr and dq > ds:
        q = -r - s
    elif dr > ds:
        r = -q - s
    return int(q), int(r)


@numba.njit(cache=True)
def _line_tile(aq: int, ar: int, bq: int, br: int, i: int, n: int, index_of: np.ndarray) -> int:
    """Tile index of sample ``i`` of ``n`` on the hex line a -> b (-1 outside the arena)."""
    t = i / n
    qf = aq + (bq - aq) * t + _EPS_Q
    rf = ar + (br - ar) * t + _EPS_R
    q, r = round_axial(qf, rf)
    return tile_at(q, r, index_of)


@numba.njit(cache=True)
def _hex_distance(aq: int, ar: int, bq: int, br: int) -> int:
    dq, dr = aq - bq, ar - br
    return (abs(dq) + abs(dr) + abs(dq + dr)) // 2


@numba.njit(cache=True)
def _pair_tables(
    q: np.ndarray,
    r: np.ndarray,
    blocked: np.ndarray,
    neighbours: np.ndarray,
    centres: np.ndarray,
    index_of: np.ndarray,
    los: np.ndarray,
    chase: np.ndarray,
) -> None:
    """Fill ``los[a, b]`` (sight) and ``chase[a, b]`` (predator at a, prey at b: next tile)."""
    n_tiles = len(q)
    for a in range(n_tiles):
        los[a, a] = 0 if blocked[a] else 1
        chase[a, a] = a
        for b in range(a + 1, n_tiles):
            if blocked[a] or blocked[b]:
                los[a, b] = 0
                los[b, a] = 0
                chase[a, b] = a
                chase[b, a] = b
                continue
            n = _hex_distance(q[a], r[a], q[b], r[b])
            clear = 1
            for i in range(1, n):
                t = _line_tile(q[a], r[a], q[b], r[b], i, n, index_of)
                if t < 0 or blocked[t]:
                    clear = 0
                    break
            los[a, b] = clear
            los[b, a] = clear
            # The predator walks the same canonical line, one tile per move.
            chase[a, b] = _line_tile(q[a], r[a], q[b], r[b], 1, n, index_of)
            chase[b, a] = _line_tile(q[a], r[a], q[b], r[b], n - 1, n, index_of)
    # Where the line's next tile is blocked (sight lost), take the free neighbour
    # closest to the prey if it gets closer; adjacent to the prey, stay.
    for a in range(n_tiles):
        if blocked[a]:
            continue
        for b in range(n_tiles):
            if a == b or blocked[b]:
                continue
            nxt = chase[a, b]
            if nxt == b:
                chase[a, b] = a
                continue
            if nxt >= 0 and not blocked[nxt]:
                continue
            bx, by = centres[b, 0], centres[b, 1]
            best = a
            best_d = (centres[a, 0] - bx) ** 2 + (centres[a, 1] - by) ** 2
            for k in range(6):
                nb = neighbours[a, k]
                if nb < 0 or blocked[nb] or nb == b:
                    continue
                d = (centres[nb, 0] - bx) ** 2 + (centres[nb, 1] - by) ** 2
                if d < best_d - 1e-12:
                    best, best_d = nb, d
            chase[a, b] = best




class HexGrid:
    """Regular hexagons covering a :class:`~robotsim.maps.Map` (axial coordinates).

    Build one with :func:`hex_grid`, which caches grids per (map, resolution).
    """

    def __init__(self, arena: Map, tiles_across: int = DEFAULT_TILES_ACROSS) -> None:
        if isinstance(tiles_across, bool) or not isinstance(tiles_across, int) or tiles_across < 7:
            raise ValueError(f"tiles_across must be an integer >= 7, got {tiles_across!r}")
        self.map = arena
        self.tiles_across = tiles_across
        side = arena.side
        self.side = side
        self.width = side / tiles_across
        """Distance between the centres of neighbouring tiles (metres)."""
        self.size = self.width / SQRT3
        """Hexagon circumradius (metres)."""
        self.row_height = 1.5 * self.size
        self.x0 = self.width / 2.0
        self.y0 = self.row_height / 2.0
        self.n_rows = math.floor(side / self.row_height + 1e-9)
        q, r, index_of = axial_layout(self.n_rows, tiles_across)
        self.q, self.r, self.index_of = q, r, index_of
        self.n_tiles = len(q)
        self.centres = np.stack(
            [self.x0 + self.width * (q + r / 2.0), self.y0 + self.row_height * r], axis=1
        )
        nbq = q[:, None] + AXIAL_DIRECTIONS[None, :, 0]
        nbr = r[:, None] + AXIAL_DIRECTIONS[None, :, 1]
        col = nbq + (nbr - (nbr & 1)) // 2
        inside = (nbr >= 0) & (nbr < self.n_rows) & (col >= 0) & (col < tiles_across)
        self.neighbours = np.where(
            inside,
            index_of[np.clip(nbr, 0, self.n_rows - 1), np.clip(col, 0, tiles_across - 1)],
            -1,
        )
        # Area of each tile by the paper's inequality (Sec. III-B). Along x the centres
        # sit on a half-tile lattice and often exactly on an area boundary, so x is
        # binned in exact integers (boundaries go to the higher area); y in floats.
        half_x = 2 * q + r + 1  # x / (w / 2)
        ai = np.clip((half_x * 7) // (2 * tiles_across), 0, 6)
        aj = np.clip(np.floor(self.centres[:, 1] * 7 / side).astype(np.int64), 0, 6)
        self.tile_area = aj * 7 + ai
        """Index of the 7x7 area holding each tile (``j * 7 + i``)."""
        self.obstacle = arena.contains(self.centres)
        self.free_tiles = np.flatnonzero(~self.obstacle)
        if len(self.free_tiles) == 0:
            raise MapError(
                f"map {arena.name!r}: no free tile (every tile centre at {tiles_across} tiles "
                "across lies inside an obstacle)"
            )
        for arr in (
            self.q,
            self.r,
            self.index_of,
            self.centres,
            self.neighbours,
            self.obstacle,
            self.tile_area,
        ):
            arr.setflags(write=False)
        self._los: np.ndarray | None = None
        self._chase: np.ndarray | None = None

    def __reduce__(self) -> tuple[Any, tuple[Map, int]]:
        # Pickled as its recipe: the tables are derived data (tens of MB) and cached.
        return hex_grid, (self.map, self.tiles_across)

    def __repr__(self) -> str:
        return (
            f"HexGrid(map={self.map.name!r}, tiles_across={self.tiles_across}, "
            f"n_tiles={self.n_tiles}, free={len(self.free_tiles)})"
        )

    # -- geometry -----------------------------------------------------------------
    def tile_at_axial(self, q: int, r: int) -> int:
        """Index of the tile at axial ``(q, r)``, or -1 when it lies outside the arena."""
        if r < 0 or r >= self.n_rows:
            return -1
        col = q + (r - (r & 1)) // 2
        if col < 0 or col >= self.index_of.shape[1]:
            return -1
        return int(self.index_of[r, col])

    def pose_to_tile(self, x: float, y: float) -> int:
        """The tile whose hexagon contains the point (the nearest tile centre)."""
        rf = (y - self.y0) / self.row_height
        qf = (x - self.x0) / self.width - rf / 2.0
        q, r = round_axial(qf, rf)
        tile = self.tile_at_axial(q, r)
        if tile >= 0:
            return tile
        # Beyond the outermost centres (the arena's rim), fall back to the nearest centre.
        d2 = (self.centres[:, 0] - x) ** 2 + (self.centres[:, 1] - y) ** 2
        return int(np.argmin(d2))

    def obstacle_samples(
        self, a: tuple[float, float], b: tuple[float, float]
    ) -> tuple[list[tuple[float, float]], float]:
        """The points of the line ``a`` -> ``b``, sampled every third of a tile (ends
        excluded), that lie on obstacle tiles, from ``a`` on, and the spacing of the
        samples (m): how far obstacles cut a sight line, and where they first do."""
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        n = max(2, math.ceil(length / (self.size / 3)))
        on = []
        for i in range(1, n):
            x, y = a[0] + (b[0] - a[0]) * i / n, a[1] + (b[1] - a[1]) * i / n
            t = self.pose_to_tile(x, y)
            if t >= 0 and self.obstacle[t]:
                on.append((x, y))
        return on, length / n

    def distance(self, a: int, b: int) -> float:
        """Euclidean distance between two tile centres (metres)."""
        ca, cb = self.centres[a], self.centres[b]
        return float(math.hypot(ca[0] - cb[0], ca[1] - cb[1]))

    def hex_distance(self, a: int, b: int) -> int:
        """Number of single-tile moves between two tiles, ignoring obstacles."""
        return int(_hex_distance(self.q[a], self.r[a], self.q[b], self.r[b]))

    def hex_line(self, a: int, b: int) -> list[int]:
        """Tiles on the hex line from ``a`` to ``b``, both included.

        The line is drawn from the lower to the higher index (and reversed for
        ``a > b``) so that ``hex_line(a, b) == hex_line(b, a)[::-1]``.
        """
        lo, hi = (a, b) if a <= b else (b, a)
        n = self.hex_distance(lo, hi)
        if n == 0:
            return [a]
        line = [
            int(_line_tile(self.q[lo], self.r[lo], self.q[hi], self.r[hi], i, n, self.index_of))
            for i in range(n + 1)
        ]
        return line if a <= b else line[::-1]

    def line_of_sight(self, a: int, b: int) -> bool:
        """True when the hex line between two free tiles crosses no obstacle tile."""
        return bool(self.los[a, b])

    # -- all-pairs tables (lazy, shared) -----------------------------------------------
    def _build_pair_tables(self) -> None:
        n = self.n_tiles
        check_table_memory(self.tiles_across)
        los = np.zeros((n, n), dtype=np.uint8)
        chase = np.zeros((n, n), dtype=np.int16 if n < 2**15 else np.int32)
        _pair_tables(
            self.q, self.r, self.obstacle, self.neighbours, self.centres, self.index_of, los, chase
        )
        los.setflags(write=False)
        chase.setflags(write=False)
        self._los, self._chase = los, chase

    @property
    def los(self) -> np.ndarray:
        """``(n, n)`` uint8 table: 1 where two free tiles see each other."""
        if self._los is None:
            self._build_pair_tables()
        assert self._los is not None
        return self._los

    @property
    def chase(self) -> np.ndarray:
        """``(n, n)`` table: the predator's next tile when it is at ``a`` and the prey at ``b``.

        One step along the hex line toward the prey; where that tile is blocked, the
        free neighbour that gets closest to the prey (if it gets closer); never the
        prey's own tile.
        """
        if self._chase is None:
            self._build_pair_tables()
        assert self._chase is not None
        return self._chase


@functools.lru_cache(maxsize=8)
def hex_grid(arena: Map, tiles_across: int = DEFAULT_TILES_ACROSS) -> HexGrid:
    """The (cached) :class:`HexGrid` of a map at a resolution."""
    return HexGrid(arena, tiles_across)
