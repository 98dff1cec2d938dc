"""Maps: a square arena of side ``l`` metres with polygonal obstacles (paper Fig. 2).

One file format, TOML::

    name = "paper"
    description = "optional text"
    side = 10.0                      # arena side l in metres, arena = [0, l] x [0, l]

    [[obstacles]]
    vertices = [[1.0, 1.0], [3.0, 1.0], [3.0, 2.0], [1.0, 2.0]]

Polygons are simple (not self-intersecting), may be concave, and lie inside the
arena. :func:`load_map` validates a file and raises :class:`MapError` naming the
field and value that are wrong.
"""

from __future__ import annotations

import functools
import hashlib
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from robotsim.files import read_text_file
from robotsim.tiling import DEFAULT_TILES_ACROSS, tile_centres

Vertex = tuple[float, float]
Polygon = tuple[Vertex, ...]

#: Limits on what a map may hold: beyond them no robot of this simulator moves meaningfully
#: or a check would take minutes. Errors name the limit.
MIN_SIDE, MAX_SIDE = 1.0, 1000.0
#: Most vertices one obstacle polygon may have (a map file with more is refused).
MAX_POLYGON_VERTICES = 1000
MAX_MAP_VERTICES = 10_000
MAX_MAP_BYTES = 1 << 20

_TOP_KEYS = {"name", "description", "side", "obstacles"}
_REQUIRED = ("name", "side")
_OBSTACLE_KEYS = {"vertices", "name"}


class MapError(ValueError):
    """A map file or map definition is malformed; the message names what is wrong."""


@dataclass(frozen=True)
class Map:
    """A square arena ``[0, side]^2`` with static polygon obstacles."""

    name: str
    """Short identifier, e.g. ``"paper"``."""
    side: float
    """Arena side length ``l`` in metres (the paper's map side)."""
    obstacles: tuple[Polygon, ...] = ()
    """Obstacle polygons, each a tuple of ``(x, y)`` vertices in metres."""
    description: str = ""
    """Free text shown by ``robotsim map list``."""

    def __post_init__(self) -> None:
        # Normalise to tuples so that maps hash (grids are cached per map).
        polys = tuple(tuple((float(x), float(y)) for x, y in poly) for poly in self.obstacles)
        object.__setattr__(self, "obstacles", polys)
        _validate(self, f"map {self.name!r}")

    @property
    def digest(self) -> str:
        """A short content hash, used as a cache key for grids and results."""
        h = hashlib.sha256(repr((self.side, self.obstacles)).encode())
        return h.hexdigest()[:16]

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask: which of the ``(n, 2)`` points lie inside some obstacle."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        inside = np.zeros(len(pts), dtype=bool)
        for poly in self.obstacles:
            inside |= points_in_polygon(pts, np.asarray(poly, dtype=np.float64))
        return inside


def points_in_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule point-in-polygon test, vectorised over ``points`` (n, 2)."""
    x, y = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    n = len(poly)
    for i in range(n):
        x1, y1 = poly[i]
        x2, y2 = poly[(i + 1) % n]
        crosses = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (x < x_cross)
    return inside


def _segments_cross(p1: Vertex, p2: Vertex, p3: Vertex, p4: Vertex) -> bool:
    """True when closed segments p1p2 and p3p4 intersect (touching counts)."""

    def orient(a: Vertex, b: Vertex, c: Vertex) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def on_segment(a: Vertex, b: Vertex, c: Vertex) -> bool:
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(
            a[1], b[1]
        )

    d1, d2 = orient(p3, p4, p1), orient(p3, p4, p2)
    d3, d4 = orient(p1, p2, p3), orient(p1, p2, p4)
    if (
        ((d1 > 0) != (d2 > 0))
        and d1 != 0
        and d2 != 0
        and ((d3 > 0) != (d4 > 0))
        and d3 != 0
        and d4 != 0
    ):
        return True
    return (
        (d1 == 0 and on_segment(p3, p4, p1))
        or (d2 == 0 and on_segment(p3, p4, p2))
        or (d3 == 0 and on_segment(p1, p2, p3))
        or (d4 == 0 and on_segment(p1, p2, p4))
    )


def polygon_self_intersects(poly: Polygon) -> bool:
    """True when two non-adjacent edges of the closed polygon touch or cross.

    All edge pairs at once with numpy (the same tests as ``_segments_cross``):
    O(n^2) in memory and time, a fraction of a second at :data:`MAX_POLYGON_VERTICES`.
    """
    p = np.asarray(poly, dtype=np.float64)
    n = len(p)
    a, b = p, np.roll(p, -1, axis=0)  # edge i runs a[i] -> b[i]

    def orient(o: np.ndarray, d: np.ndarray, q: np.ndarray) -> np.ndarray:
        # orientation of point q (axis 1) against segment o->d (axis 0)
        return (d[:, None, 0] - o[:, None, 0]) * (q[None, :, 1] - o[:, None, 1]) - (
            d[:, None, 1] - o[:, None, 1]
        ) * (q[None, :, 0] - o[:, None, 0])

    def on_segment(o: np.ndarray, d: np.ndarray, q: np.ndarray) -> np.ndarray:
        lo, hi = np.minimum(o, d), np.maximum(o, d)
        return (
            (lo[:, None, 0] <= q[None, :, 0]) & (q[None, :, 0] <= hi[:, None, 0])
            & (lo[:, None, 1] <= q[None, :, 1]) & (q[None, :, 1] <= hi[:, None, 1])
        )  # fmt: skip

    # [j, i]: edge j against the endpoints of edge i, and the transpose for the other way
    d1, d2 = orient(a, b, a).T, orient(a, b, b).T  # edge i's ends against edge j: [i, j]
    d3, d4 = orient(a, b, a), orient(a, b, b)  # edge j's ends against edge i: [i, j]
    proper = (d1 != 0) & (d2 != 0) & ((d1 > 0) != (d2 > 0))
    proper &= (d3 != 0) & (d4 != 0) & ((d3 > 0) != (d4 > 0))
    touch = (
        ((d1 == 0) & on_segment(a, b, a).T) | ((d2 == 0) & on_segment(a, b, b).T)
        | ((d3 == 0) & on_segment(a, b, a)) | ((d4 == 0) & on_segment(a, b, b))
    )  # fmt: skip
    i, j = np.triu_indices(n, k=2)
    keep = ~((i == 0) & (j == n - 1))  # the first and last edges share a vertex
    hit = (proper | touch)[i[keep], j[keep]]
    return bool(hit.any())


def polygon_area(poly: Polygon) -> float:
    """Unsigned shoelace area."""
    s = 0.0
    for i in range(len(poly)):
        x1, y1 = poly[i]
        x2, y2 = poly[(i + 1) % len(poly)]
        s += x1 * y2 - x2 * y1
    return abs(s) / 2.0


def _validate(m: Map, where: str) -> None:
    if not isinstance(m.name, str) or not m.name:
        raise MapError(f"{where}: 'name' must be a non-empty string, got {m.name!r}")
    if isinstance(m.side, bool) or not isinstance(m.side, int | float):
        raise MapError(f"{where}: 'side' must be a number, got {type(m.side).__name__} {m.side!r}")
    if not math.isfinite(m.side) or not MIN_SIDE <= m.side <= MAX_SIDE:
        raise MapError(
            f"{where}: 'side' must be a number of metres in {MIN_SIDE:g}..{MAX_SIDE:g}, got {m.side!r}"
        )
    total = sum(len(poly) for poly in m.obstacles)
    if total > MAX_MAP_VERTICES:
        raise MapError(
            f"{where}: {total} obstacle vertices in all, more than the limit of {MAX_MAP_VERTICES}"
        )
    for k, poly in enumerate(m.obstacles):
        at = f"{where}: obstacles[{k}].vertices"
        if len(poly) < 3:
            raise MapError(f"{at}: a polygon needs at least 3 vertices, got {len(poly)}")
        if len(poly) > MAX_POLYGON_VERTICES:
            raise MapError(
                f"{at}: {len(poly)} vertices, more than the limit of {MAX_POLYGON_VERTICES} per polygon"
            )
        for v, (x, y) in enumerate(poly):
            if not (0.0 <= x <= m.side and 0.0 <= y <= m.side):
                raise MapError(
                    f"{at}[{v}] = ({x}, {y}) lies outside the arena [0, {m.side}] x [0, {m.side}]"
                )
        if polygon_self_intersects(poly):
            raise MapError(f"{at}: polygon is self-intersecting or repeats a vertex (two of its edges cross or touch; do not repeat the first vertex at the end)")
        if polygon_area(poly) <= 0.0:
            raise MapError(f"{at}: polygon has zero area (all vertices on one line)")


def _as_number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MapError(f"{where} must be a number, got {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        raise MapError(f"{where} must be finite, got {value!r}")
    return float(value)


def map_from_mapping(data: Mapping[str, Any], source: str = "<map>") -> Map:
    """Build and validate a :class:`Map` from a parsed TOML table."""
    if not isinstance(data, Mapping):
        raise MapError(f"{source}: a map must be a TOML table")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise MapError(
            f"{source}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(_TOP_KEYS))})"
        )
    for key in _REQUIRED:
        if key not in data:
            raise MapError(f"{source}: missing required key {key!r}")
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        raise MapError(f"{source}: 'name' must be a non-empty string, got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise MapError(
            f"{source}: 'description' must be a string, got {type(description).__name__}"
        )
    side = _as_number(data["side"], f"{source}: 'side'")
    raw_obstacles = data.get("obstacles", [])
    if not isinstance(raw_obstacles, list):
        raise MapError(f"{source}: 'obstacles' must be an array of tables ([[obstacles]])")
    obstacles: list[Polygon] = []
    for k, ob in enumerate(raw_obstacles):
        at = f"{source}: obstacles[{k}]"
        if not isinstance(ob, Mapping):
            raise MapError(f"{at} must be a table with a 'vertices' key")
        bad = sorted(set(ob) - _OBSTACLE_KEYS)
        if bad:
            raise MapError(f"{at}: unknown key {bad[0]!r} (allowed: name, vertices)")
        if "vertices" not in ob:
            raise MapError(f"{at}: missing required key 'vertices'")
        verts = ob["vertices"]
        if not isinstance(verts, list):
            raise MapError(f"{at}.vertices must be a list of [x, y] pairs")
        poly: list[Vertex] = []
        for v, pair in enumerate(verts):
            if not isinstance(pair, list) or len(pair) != 2:
                raise MapError(f"{at}.vertices[{v}] must be an [x, y] pair, got {pair!r}")
            poly.append(
                (
                    _as_number(pair[0], f"{at}.vertices[{v}][0]"),
                    _as_number(pair[1], f"{at}.vertices[{v}][1]"),
                )
            )
        obstacles.append(tuple(poly))
    try:
        arena = Map(name=name, side=side, obstacles=tuple(obstacles), description=description)
    except MapError as exc:
        raise MapError(str(exc).replace(f"map {name!r}", source, 1)) from None
    if arena.contains(tile_centres(side, DEFAULT_TILES_ACROSS)).all():
        raise MapError(
            f"{source}: no free tile: the obstacles cover every tile centre of the arena"
        )
    return arena


@functools.cache
def _builtin_names() -> tuple[str, ...]:
    folder = resources.files("robotsim") / "maps"
    return tuple(
        sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))
    )


def builtin_maps() -> list[str]:
    """Names of the maps that ship with the package."""
    return list(_builtin_names())


@functools.cache
def _builtin(name: str) -> Map:
    res = resources.files("robotsim") / "maps" / f"{name}.toml"
    return _parse(res.read_text(encoding="utf-8"), f"built-in map {name!r}")


def _parse(text: str, source: str) -> Map:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MapError(f"{source}: not valid TOML: {exc}") from None
    return map_from_mapping(data, source)


def load_map(name_or_path: str | Path | Map) -> Map:
    """Load a built-in map by name (``"paper"``, ``"open"``, ``"forest"``) or a TOML file."""
    if isinstance(name_or_path, Map):
        return name_or_path
    text: str
    source: str
    candidate = Path(name_or_path)
    if str(name_or_path) in builtin_maps():
        return _builtin(str(name_or_path))
    if candidate.suffix == ".toml" or candidate.exists():
        text = read_text_file(candidate, "map file", MapError, MAX_MAP_BYTES)
        source = str(candidate)
    else:
        raise MapError(
            f"unknown map {str(name_or_path)!r}: not a built-in map ({', '.join(builtin_maps())}) "
            "and not a .toml file"
        )
    return _parse(text, source)
